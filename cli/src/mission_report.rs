//! `kestrel mission report ID --out DIR`: U0's mission report (`GET /missions/{id}/report`) as
//! `report.json` and `report.html`, with each accepted fine view rendered as the real screener
//! renders it (the element's scene, the view's quality and direction, and the seed U0 screened it
//! with: the very image U0 scored when it runs the detector, `kestrel serve --screener onnx`)
//! under `images/`, the planted defect's box in green and the detector's detections in red.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use kestrel_client::Rest;
use kestrel_core::MissionSpec;
use kestrel_core::mission::DefectSpec;
use kestrel_core::screening::{Defect, ScreeningRng};
use kestrel_core::sphere::SphereGrid;
use kestrel_screener::detector::{Detector, DetectorOptions};
use kestrel_screener::render::{self, Scene, Shot};
use kestrel_server::mission_report::{FlaggedElement, MissionReport};

/// Side of the re-rendered views (the detector's input).
const SIZE: u32 = 256;
const GREEN: [u8; 3] = [40, 200, 60];
const RED: [u8; 3] = [230, 40, 40];

/// A rectangle's outline, `width` pixels wide, clipped to the image.
fn outline(rgb: &mut [u8], size: u32, [x0, y0, x1, y1]: [f32; 4], colour: [u8; 3], width: i64) {
    let s = i64::from(size);
    let (x0, y0, x1, y1) = (x0 as i64, y0 as i64, x1 as i64, y1 as i64);
    let mut put = |x: i64, y: i64| {
        if (0..s).contains(&x) && (0..s).contains(&y) {
            let i = ((y * s + x) * 3) as usize;
            rgb[i..i + 3].copy_from_slice(&colour);
        }
    };
    for w in 0..width {
        for x in x0..=x1 {
            put(x, y0 + w);
            put(x, y1 - w);
        }
        for y in y0..=y1 {
            put(x0 + w, y);
            put(x1 - w, y);
        }
    }
}

/// The planted defect of element `element` of task point `task`, as the screener draws it.
fn defect_at(spec: &MissionSpec, grids: &[SphereGrid], task: u32, element: u32) -> Option<Defect> {
    let t = spec.task_points.get(task as usize)?;
    let id = grids.get(task as usize)?.id(element as usize);
    t.defects.iter().find(|d| d.element == [id.band, id.sector]).map(DefectSpec::screened)
}

/// The file of view `k` of a flagged element, relative to the report folder.
fn image_name(f: &FlaggedElement, k: usize) -> String {
    format!("images/t{}-e{}-v{}.png", f.task, f.element, k + 1)
}

/// Renders every accepted view of every flagged element into `dir/images`, with boxes; returns
/// how many it wrote and how many detections it drew.
fn render_views(
    report: &MissionReport,
    spec: &MissionSpec,
    dir: &Path,
    detector: &mut Option<Detector>,
) -> Result<(usize, usize)> {
    let grids: Vec<SphereGrid> = spec.task_points.iter().map(SphereGrid::new).collect();
    std::fs::create_dir_all(dir.join("images")).with_context(|| format!("--out: cannot create {}", dir.display()))?;
    let (mut written, mut drawn) = (0, 0);
    for f in &report.flagged {
        let defect = defect_at(spec, &grids, f.task, f.element);
        let scene = Scene::for_element(f.task, f.element, defect.as_ref());
        for (k, v) in f.views.iter().enumerate() {
            let shot = Shot { quality: v.quality, view_local: kestrel_core::Vec3::from(v.view_local) };
            let mut img = render::render(&scene, &shot, SIZE, &mut ScreeningRng::new(v.seed));
            let detections = match detector {
                Some(d) => d.detect(&img.rgb, SIZE as usize, SIZE as usize)?,
                None => Vec::new(),
            };
            let px = SIZE as f32;
            for l in &img.labels {
                let b = [
                    (l.cx - l.w / 2.0) * px,
                    (l.cy - l.h / 2.0) * px,
                    (l.cx + l.w / 2.0) * px,
                    (l.cy + l.h / 2.0) * px,
                ];
                outline(&mut img.rgb, SIZE, b, GREEN, 2);
            }
            for d in &detections {
                outline(&mut img.rgb, SIZE, [d.x0, d.y0, d.x1, d.y1], RED, 1);
            }
            drawn += detections.len();
            let path = dir.join(image_name(f, k));
            kestrel_screener::dataset::write_png(&path, SIZE, &img.rgb)
                .with_context(|| format!("cannot write {}", path.display()))?;
            written += 1;
        }
    }
    Ok((written, drawn))
}

/// Writes the report of mission `id` into `dir`; with `model`, detections come from that ONNX
/// detector instead of the shipped one; `images: false` skips the re-renders.
pub async fn write(rest: &Rest, id: &str, dir: &Path, images: bool, model: Option<PathBuf>) -> Result<()> {
    let json = rest.get_json(&format!("/missions/{id}/report?format=json")).await?;
    let report: MissionReport = serde_json::from_value(json.clone()).context("U0's mission report does not parse")?;
    let spec = crate::export::mission_spec(rest, id).await?;
    std::fs::create_dir_all(dir).with_context(|| format!("--out: cannot create {}", dir.display()))?;
    std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("--out: cannot write in {}", dir.display()))?;
    let views: usize = report.flagged.iter().map(|f| f.views.len()).sum();
    let mut note = String::new();
    let pictures = if images && views > 0 {
        let model = model.unwrap_or_else(kestrel_screener::onnx_screener::shipped_model);
        let mut detector = match Detector::load(&model, DetectorOptions::default()) {
            Ok(d) => Some(d),
            Err(e) => {
                note = format!(" (no detections drawn: {e})");
                None
            }
        };
        let (written, drawn) = render_views(&report, &spec, dir, &mut detector)?;
        note = format!(
            "; {written} fine views re-rendered in {}, {drawn} detections drawn{note}",
            dir.join("images").display()
        );
        true
    } else {
        false
    };
    let html = kestrel_server::mission_report::html(&report, &|f, k| pictures.then(|| image_name(f, k)));
    std::fs::write(dir.join("report.html"), html)
        .with_context(|| format!("--out: cannot write in {}", dir.display()))?;
    crate::output::print(&format!(
        "mission {} {}: {} flagged elements ({} views), {} planted defects missed; wrote {} and {}{note}\n",
        report.mission.id,
        report.mission.status,
        report.flagged.len(),
        views,
        report.missed.len(),
        dir.join("report.json").display(),
        dir.join("report.html").display(),
    ))
}
