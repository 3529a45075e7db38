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
use kestrel_core::screening::{Defect, ElementInView};
use kestrel_core::sphere::SphereGrid;
use kestrel_screener::detector::{Detector, DetectorOptions};
use kestrel_screener::evidence::{self, EvidenceRequest};
use kestrel_server::mission_report::{FlaggedElement, MissionReport};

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

/// Renders every accepted view of every flagged element into `dir/images`, with boxes
/// ([`kestrel_screener::evidence`], as U0's image route draws them); returns how many it wrote
/// and how many detections it drew.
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
        for (k, v) in f.views.iter().enumerate() {
            let frame = [ElementInView {
                task: f.task,
                element: f.element,
                quality: v.quality,
                view_local: kestrel_core::Vec3::from(v.view_local),
                defect,
            }];
            let caption = vec![
                format!("task {} element {} (b{} s{})", f.task, f.element, f.band, f.sector),
                format!("fine view {} of {}: U{} step {}", k + 1, f.views.len(), v.uav + 1, v.step),
                format!("quality {:.2}, {:.0} deg off normal", v.quality, v.incidence_deg),
            ];
            let picture =
                evidence::draw(&EvidenceRequest { frame: &frame, index: 0, seed: v.seed, caption }, detector.as_mut())?;
            drawn += picture.detections.len();
            let path = dir.join(image_name(f, k));
            std::fs::write(&path, &picture.png).with_context(|| format!("cannot write {}", path.display()))?;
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
