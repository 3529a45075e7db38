//! Mean average precision as pycocotools computes it for boxes (area range "all", up to
//! `max_dets` detections per image and class, IoU thresholds 0.50:0.05:0.95, 101-point
//! interpolated precision), plus per-class precision and recall at an operating threshold.
//! A committed fixture from pycocotools checks this to 1e-4 (`tests/map_matches_pycocotools.rs`).

/// A box, COCO style: left, top, width, height in pixels.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CocoBox {
    /// Image it belongs to.
    pub image: u32,
    /// Class index.
    pub class: usize,
    /// Left, top, width, height.
    pub bbox: [f64; 4],
    /// Confidence (ignored for ground truth).
    #[serde(default)]
    pub score: f64,
}

/// The results of an evaluation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MapReport {
    /// mAP at IoU 0.5.
    pub map50: f64,
    /// mAP averaged over IoU 0.50:0.05:0.95.
    pub map50_95: f64,
    /// AP at IoU 0.5 per class (None where the class has no ground truth).
    pub ap50: Vec<Option<f64>>,
    /// AP over 0.50:0.95 per class.
    pub ap50_95: Vec<Option<f64>>,
    /// Precision per class at the operating threshold (IoU 0.5).
    pub precision: Vec<Option<f64>>,
    /// Recall per class at the operating threshold (IoU 0.5).
    pub recall: Vec<Option<f64>>,
    /// Ground-truth boxes per class.
    pub ground_truth: Vec<usize>,
}

fn iou(d: &[f64; 4], g: &[f64; 4]) -> f64 {
    let (dx1, dy1, gx1, gy1) = (d[0] + d[2], d[1] + d[3], g[0] + g[2], g[1] + g[3]);
    let iw = (dx1.min(gx1) - d[0].max(g[0])).max(0.0);
    let ih = (dy1.min(gy1) - d[1].max(g[1])).max(0.0);
    let inter = iw * ih;
    let union = d[2] * d[3] + g[2] * g[3] - inter;
    if union <= 0.0 { 0.0 } else { inter / union }
}

/// Greedy matching of one image's detections of one class (sorted by score, best first) to its
/// ground truth at IoU threshold `t`, as pycocotools' `evaluateImg`: true/false per detection.
fn match_image(dets: &[&CocoBox], gts: &[&CocoBox], t: f64) -> Vec<bool> {
    let mut taken = vec![false; gts.len()];
    dets.iter()
        .map(|d| {
            let mut best = None;
            let mut best_iou = t.min(1.0 - 1e-10);
            for (g, gt) in gts.iter().enumerate() {
                if taken[g] {
                    continue;
                }
                let v = iou(&d.bbox, &gt.bbox);
                if v < best_iou {
                    continue;
                }
                best_iou = v;
                best = Some(g);
            }
            match best {
                Some(g) => {
                    taken[g] = true;
                    true
                }
                None => false,
            }
        })
        .collect()
}

/// Evaluates detections against ground truth over `classes` classes.
pub fn evaluate(gts: &[CocoBox], dets: &[CocoBox], classes: usize, max_dets: usize, conf: f64) -> MapReport {
    let thresholds: Vec<f64> = (0..10).map(|i| 0.5 + 0.05 * i as f64).collect();
    let mut images: Vec<u32> = gts.iter().chain(dets).map(|b| b.image).collect();
    images.sort_unstable();
    images.dedup();
    let mut report = MapReport {
        map50: 0.0,
        map50_95: 0.0,
        ap50: vec![None; classes],
        ap50_95: vec![None; classes],
        precision: vec![None; classes],
        recall: vec![None; classes],
        ground_truth: vec![0; classes],
    };
    for c in 0..classes {
        let n_gt = gts.iter().filter(|g| g.class == c).count();
        report.ground_truth[c] = n_gt;
        if n_gt == 0 {
            continue;
        }
        // Per image: detections sorted by score (stable, as numpy's mergesort), cut to max_dets.
        let mut per_image: Vec<(Vec<&CocoBox>, Vec<&CocoBox>)> = Vec::new();
        for &img in &images {
            let mut d: Vec<&CocoBox> = dets.iter().filter(|b| b.image == img && b.class == c).collect();
            d.sort_by(|a, b| b.score.total_cmp(&a.score));
            d.truncate(max_dets);
            let g: Vec<&CocoBox> = gts.iter().filter(|b| b.image == img && b.class == c).collect();
            per_image.push((d, g));
        }
        let mut aps = Vec::new();
        for &t in &thresholds {
            let mut scored: Vec<(f64, bool)> = Vec::new();
            for (d, g) in &per_image {
                let m = match_image(d, g, t);
                scored.extend(d.iter().zip(m).map(|(b, tp)| (b.score, tp)));
            }
            // Stable sort by descending score over the concatenation, as accumulate() does.
            scored.sort_by(|a, b| b.0.total_cmp(&a.0));
            aps.push(average_precision(&scored, n_gt));
            if (t - 0.5).abs() < 1e-9 {
                let kept: Vec<&(f64, bool)> = scored.iter().filter(|(s, _)| *s >= conf).collect();
                let tp = kept.iter().filter(|(_, tp)| *tp).count();
                report.precision[c] = Some(if kept.is_empty() { 0.0 } else { tp as f64 / kept.len() as f64 });
                report.recall[c] = Some(tp as f64 / n_gt as f64);
            }
        }
        report.ap50[c] = Some(aps[0]);
        report.ap50_95[c] = Some(aps.iter().sum::<f64>() / aps.len() as f64);
    }
    let mean = |v: &[Option<f64>]| {
        let xs: Vec<f64> = v.iter().flatten().copied().collect();
        if xs.is_empty() { 0.0 } else { xs.iter().sum::<f64>() / xs.len() as f64 }
    };
    report.map50 = mean(&report.ap50);
    report.map50_95 = mean(&report.ap50_95);
    report
}

/// 101-point interpolated AP of score-sorted (score, is-true-positive) pairs.
fn average_precision(scored: &[(f64, bool)], n_gt: usize) -> f64 {
    let mut tp = 0.0;
    let mut fp = 0.0;
    let mut recall = Vec::with_capacity(scored.len());
    let mut precision = Vec::with_capacity(scored.len());
    for &(_, is_tp) in scored {
        if is_tp {
            tp += 1.0
        } else {
            fp += 1.0
        }
        recall.push(tp / n_gt as f64);
        precision.push(tp / (tp + fp + f64::EPSILON));
    }
    for i in (1..precision.len()).rev() {
        if precision[i] > precision[i - 1] {
            precision[i - 1] = precision[i];
        }
    }
    let mut sum = 0.0;
    for k in 0..101 {
        // np.linspace(0, 1, 101): k * 0.01, with the end point exactly 1.
        let r = if k == 100 { 1.0 } else { k as f64 * 0.01 };
        // searchsorted(recall, r, side="left")
        let idx = recall.partition_point(|&x| x < r);
        if idx < precision.len() {
            sum += precision[idx];
        }
    }
    sum / 101.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(image: u32, class: usize, x: f64, score: f64) -> CocoBox {
        CocoBox { image, class, bbox: [x, 0.0, 10.0, 10.0], score }
    }

    #[test]
    fn perfect_detections_score_one_and_misses_lower_it() {
        let gts = vec![b(0, 0, 0.0, 0.0), b(1, 0, 50.0, 0.0)];
        let r = evaluate(&gts, &[b(0, 0, 0.0, 0.9), b(1, 0, 50.0, 0.8)], 1, 100, 0.5);
        assert!((r.map50 - 1.0).abs() < 1e-12);
        assert_eq!(r.recall[0], Some(1.0));
        let r = evaluate(&gts, &[b(0, 0, 0.0, 0.9)], 1, 100, 0.5);
        assert!(r.map50 < 0.6 && r.map50 > 0.4, "{}", r.map50);
        assert_eq!(r.recall[0], Some(0.5));
    }

    #[test]
    fn classes_without_ground_truth_do_not_count() {
        let r = evaluate(&[b(0, 0, 0.0, 0.0)], &[b(0, 0, 0.0, 0.9), b(0, 1, 0.0, 0.9)], 2, 100, 0.5);
        assert_eq!(r.ap50[1], None);
        assert!((r.map50 - 1.0).abs() < 1e-12);
    }
}
