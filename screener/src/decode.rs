//! From a YOLO output tensor to detections: the two common layouts, told apart by shape, and
//! class-wise non-maximum suppression.
//!
//! - YOLOv5 style `[1, N, 5 + nc]`: (cx, cy, w, h, objectness, class probabilities...), score =
//!   objectness × class probability.
//! - YOLOv8 style `[1, 4 + nc, N]`: (cx, cy, w, h, class probabilities...) per column.

/// A box in input-image pixels (x0, y0, x1, y1) with its class and confidence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// Left.
    pub x0: f32,
    /// Top.
    pub y0: f32,
    /// Right.
    pub x1: f32,
    /// Bottom.
    pub y1: f32,
    /// Class index.
    pub class: usize,
    /// Confidence in [0, 1].
    pub score: f32,
}

impl Detection {
    /// Intersection over union with another box.
    pub fn iou(&self, o: &Detection) -> f32 {
        let iw = (self.x1.min(o.x1) - self.x0.max(o.x0)).max(0.0);
        let ih = (self.y1.min(o.y1) - self.y0.max(o.y0)).max(0.0);
        let inter = iw * ih;
        let union = (self.x1 - self.x0) * (self.y1 - self.y0) + (o.x1 - o.x0) * (o.y1 - o.y0) - inter;
        if union <= 0.0 { 0.0 } else { inter / union }
    }
}

/// Which layout an output tensor has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Layout {
    /// `[1, N, 5 + nc]` with objectness.
    YoloV5 {
        /// Candidate boxes.
        boxes: usize,
        /// Classes.
        classes: usize,
    },
    /// `[1, 4 + nc, N]`, channels first, no objectness.
    YoloV8 {
        /// Candidate boxes.
        boxes: usize,
        /// Classes.
        classes: usize,
    },
}

impl Layout {
    /// Tells the layout from the output shape. With `classes` known (from metadata) the shape
    /// must match it; without, the smaller axis is taken as the per-box one (N is in the
    /// hundreds or more for any real input size).
    pub(crate) fn from_shape(shape: &[i64], classes: Option<usize>) -> Result<Layout, String> {
        let dims: Vec<usize> = match shape {
            [1, a, b] if *a > 0 && *b > 0 => vec![*a as usize, *b as usize],
            _ => return Err(format!("expected a YOLO output of shape [1, A, B], got {shape:?}")),
        };
        let (a, b) = (dims[0], dims[1]);
        match classes {
            Some(nc) if a == 4 + nc && b != 5 + nc => Ok(Layout::YoloV8 { boxes: b, classes: nc }),
            Some(nc) if b == 5 + nc && a != 4 + nc => Ok(Layout::YoloV5 { boxes: a, classes: nc }),
            Some(nc) if a == 4 + nc && b == 5 + nc => {
                // Degenerate tiny shape: prefer the channel-first (v8) reading, as exporters do today.
                Ok(Layout::YoloV8 { boxes: b, classes: nc })
            }
            Some(nc) => Err(format!(
                "output shape {shape:?} fits neither [1, 4 + {nc}, N] (YOLOv8) nor [1, N, 5 + {nc}] (YOLOv5) for {nc} classes"
            )),
            None if a < b && a > 4 => Ok(Layout::YoloV8 { boxes: b, classes: a - 4 }),
            None if b < a && b > 5 => Ok(Layout::YoloV5 { boxes: a, classes: b - 5 }),
            None => Err(format!("cannot tell the YOLO layout of output shape {shape:?} without the class count")),
        }
    }

    /// Number of classes.
    pub(crate) fn classes(&self) -> usize {
        match *self {
            Layout::YoloV5 { classes, .. } | Layout::YoloV8 { classes, .. } => classes,
        }
    }
}

/// Candidate boxes above `conf`, one per (box, class) pair that passes, before NMS.
pub(crate) fn candidates(layout: Layout, data: &[f32], conf: f32) -> Vec<Detection> {
    let mut out = Vec::new();
    let push = |out: &mut Vec<Detection>, cx: f32, cy: f32, w: f32, h: f32, class: usize, score: f32| {
        if score > conf && w > 0.0 && h > 0.0 {
            out.push(Detection {
                x0: cx - w / 2.0,
                y0: cy - h / 2.0,
                x1: cx + w / 2.0,
                y1: cy + h / 2.0,
                class,
                // Quantised outputs can overshoot 1 a little; a confidence stays a probability.
                score: score.min(1.0),
            });
        }
    };
    match layout {
        Layout::YoloV8 { boxes: n, classes: nc } => {
            for i in 0..n {
                let at = |k: usize| data[k * n + i];
                for c in 0..nc {
                    let s = at(4 + c);
                    if s > conf {
                        push(&mut out, at(0), at(1), at(2), at(3), c, s);
                    }
                }
            }
        }
        Layout::YoloV5 { boxes: n, classes: nc } => {
            let stride = 5 + nc;
            for i in 0..n {
                let row = &data[i * stride..(i + 1) * stride];
                let obj = row[4];
                if obj <= conf {
                    continue;
                }
                for c in 0..nc {
                    push(&mut out, row[0], row[1], row[2], row[3], c, obj * row[5 + c]);
                }
            }
        }
    }
    out
}

/// Class-wise greedy NMS: highest score first, dropping same-class boxes with IoU above
/// `iou`; keeps at most `max_det`, best first.
pub(crate) fn nms(mut dets: Vec<Detection>, iou: f32, max_det: usize) -> Vec<Detection> {
    dets.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut keep: Vec<Detection> = Vec::new();
    for d in dets {
        if keep.len() >= max_det {
            break;
        }
        if keep.iter().all(|k| k.class != d.class || k.iou(&d) <= iou) {
            keep.push(d);
        }
    }
    keep
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_told_apart_by_shape() {
        assert_eq!(Layout::from_shape(&[1, 8, 1344], Some(4)), Ok(Layout::YoloV8 { boxes: 1344, classes: 4 }));
        assert_eq!(Layout::from_shape(&[1, 6300, 9], Some(4)), Ok(Layout::YoloV5 { boxes: 6300, classes: 4 }));
        assert_eq!(Layout::from_shape(&[1, 84, 8400], None), Ok(Layout::YoloV8 { boxes: 8400, classes: 80 }));
        assert_eq!(Layout::from_shape(&[1, 25200, 85], None), Ok(Layout::YoloV5 { boxes: 25200, classes: 80 }));
        assert!(Layout::from_shape(&[1, 7, 1344], Some(4)).is_err());
        assert!(Layout::from_shape(&[2, 8, 1344], Some(4)).is_err());
        assert!(Layout::from_shape(&[1, 8], Some(4)).is_err());
    }

    #[test]
    fn both_layouts_decode_the_same_box() {
        // One box at (50, 60) 20x10, class 2 at 0.9; v5 splits it into objectness 0.9 x 1.0.
        let n = 3;
        let mut v8 = vec![0.0f32; (4 + 4) * n];
        for (k, v) in [50.0, 60.0, 20.0, 10.0, 0.0, 0.0, 0.9, 0.0].into_iter().enumerate() {
            v8[k * n + 1] = v;
        }
        let mut v5 = vec![0.0f32; n * 9];
        v5[9..18].copy_from_slice(&[50.0, 60.0, 20.0, 10.0, 0.9, 0.0, 0.0, 1.0, 0.0]);
        let a = candidates(Layout::YoloV8 { boxes: n, classes: 4 }, &v8, 0.25);
        let b = candidates(Layout::YoloV5 { boxes: n, classes: 4 }, &v5, 0.25);
        assert_eq!(a, b);
        assert_eq!(a, vec![Detection { x0: 40.0, y0: 55.0, x1: 60.0, y1: 65.0, class: 2, score: 0.9 }]);
    }

    #[test]
    fn nms_keeps_the_best_of_overlapping_boxes_per_class() {
        let d = |x0: f32, class, score| Detection { x0, y0: 0.0, x1: x0 + 10.0, y1: 10.0, class, score };
        let kept = nms(vec![d(0.0, 0, 0.5), d(1.0, 0, 0.9), d(1.0, 1, 0.8), d(30.0, 0, 0.4)], 0.5, 10);
        assert_eq!(kept, vec![d(1.0, 0, 0.9), d(1.0, 1, 0.8), d(30.0, 0, 0.4)]);
        assert_eq!(nms(vec![d(0.0, 0, 0.5), d(30.0, 0, 0.4)], 0.5, 1).len(), 1);
    }
}
