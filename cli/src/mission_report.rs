//! `kestrel mission report ID --out DIR`: U0's mission report (`GET /missions/{id}/report`) as
//! `report.json`, the document a person hands over (`report.html`, self-contained, and
//! `report.pdf`: [`crate::handover`]), the mission's GeoJSON and CSV exports beside them, and the
//! pictures under `images/`. Each flagged element's pictures are the coarse image that flagged
//! it, as U0's image route draws it, and each accepted fine view rendered as the real screener
//! renders it (the element's scene, the view's quality and direction, and the seed U0 screened it
//! with: the very image U0 scored when it runs the detector, `kestrel serve --screener onnx`),
//! the planted defect's box in green and the detector's detections in red.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use kestrel_client::Rest;
use kestrel_core::MissionSpec;
use kestrel_core::screening::ElementInView;
use kestrel_core::sphere::SphereGrid;
use kestrel_screener::detector::{Detector, DetectorOptions};
use kestrel_screener::evidence::{self, EvidenceRequest};
use kestrel_server::mission_report::{FlaggedElement, MissionReport};

use crate::handover::Picture;

/// The file of picture `k` of a flagged element, relative to the report folder.
fn image_name(f: &FlaggedElement, k: usize) -> String {
    format!("images/t{}-e{}-{}.png", f.task, f.element, k + 1)
}

/// Renders every accepted view of every flagged element ([`kestrel_screener::evidence`], as U0's
/// image route draws them); per flagged element, its views' pictures; and how many detections
/// were drawn.
fn render_views(
    report: &MissionReport,
    spec: &MissionSpec,
    detector: &mut Option<Detector>,
) -> Result<(Vec<Vec<Picture>>, usize)> {
    let grids: Vec<SphereGrid> = spec.task_points.iter().map(SphereGrid::new).collect();
    let (mut all, mut drawn) = (Vec::new(), 0);
    for f in &report.flagged {
        let defect = spec.planted_defect(&grids, f.task, f.element);
        let best = evidence::best_view(f.views.iter().map(|v| v.quality));
        let mut pictures = Vec::new();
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
            let label = format!("fine view {}{}", k + 1, if Some(k) == best { ", the best" } else { "" });
            pictures.push(Picture { label, png: picture.png });
        }
        all.push(pictures);
    }
    Ok((all, drawn))
}

/// Writes the report of mission `id` into `dir`: report.json, the self-contained report.html
/// and its report.pdf, the pictures under images/, and the GeoJSON (with an origin) and CSV
/// exports. With `model`, fine views' detections come from that ONNX detector instead of the
/// shipped one; `images: false` skips the pictures.
pub async fn write(rest: &Rest, id: &str, dir: &Path, images: bool, model: Option<PathBuf>) -> Result<()> {
    let json = rest.get_json(&format!("/missions/{id}/report?format=json")).await?;
    let report: MissionReport = serde_json::from_value(json.clone()).context("U0's mission report does not parse")?;
    let spec = crate::export::mission_spec(rest, id).await?;
    let shots = crate::flight_plan::shots(rest, id).await?;
    std::fs::create_dir_all(dir).with_context(|| format!("--out: cannot create {}", dir.display()))?;
    let written = |name: &str| dir.join(name).display().to_string();
    std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("--out: cannot write in {}", dir.display()))?;
    let views: usize = report.flagged.iter().map(|f| f.views.len()).sum();
    let mut notes = Vec::new();
    let mut pictures: Vec<Vec<Picture>> = report.flagged.iter().map(|_| Vec::new()).collect();
    if images {
        // The coarse image that flagged each element, as U0 draws it (with its own detector).
        for (f, p) in report.flagged.iter().zip(pictures.iter_mut()) {
            match rest.get_bytes(&format!("/missions/{id}/elements/{}/{}/image?view=coarse", f.task, f.element)).await {
                Ok(png) => p.push(Picture { label: "coarse image that flagged it".to_string(), png }),
                Err(kestrel_client::ClientError::Api { status: 404, message, .. }) => {
                    notes.push(format!("task {} element {}: {message}", f.task, f.element))
                }
                Err(e) => return Err(e.into()),
            }
        }
        if views > 0 {
            let model = model.unwrap_or_else(kestrel_screener::onnx_screener::shipped_model);
            let mut detector = match Detector::load(&model, DetectorOptions::default()) {
                Ok(d) => Some(d),
                Err(e) => {
                    notes.push(format!("no detections drawn on the fine views: {e}"));
                    None
                }
            };
            let (fine, drawn) = render_views(&report, &spec, &mut detector)?;
            for (p, f) in pictures.iter_mut().zip(fine) {
                p.extend(f);
            }
            notes.push(format!("{views} fine views re-rendered, {drawn} detections drawn"));
        }
        std::fs::create_dir_all(dir.join("images"))
            .with_context(|| format!("--out: cannot create {}", dir.display()))?;
        for (f, p) in report.flagged.iter().zip(&pictures) {
            for (k, picture) in p.iter().enumerate() {
                let path = dir.join(image_name(f, k));
                std::fs::write(&path, &picture.png).with_context(|| format!("cannot write {}", path.display()))?;
            }
        }
    }
    let origin = spec.origin;
    let html = crate::handover::document(&crate::handover::Inputs {
        report: &report,
        spec: &spec,
        shots: &shots,
        origin,
        pictures: &pictures,
    })?;
    let html_path = dir.join("report.html");
    std::fs::write(&html_path, html).with_context(|| format!("--out: cannot write in {}", dir.display()))?;
    let mut files = vec![written("report.json"), written("report.html")];
    match crate::handover::print_pdf(&html_path, &dir.join("report.pdf")) {
        Ok(()) => files.push(written("report.pdf")),
        Err(e) => notes.push(format!("no PDF: {e:#}")),
    }
    // The tables beside it, from the report and spec already here and the detections fetched once.
    let rows = crate::export::rows(&spec, &report, &crate::export::detections(rest, id).await?, None)?;
    let write = |name: &str, text: String| {
        std::fs::write(dir.join(name), text).with_context(|| format!("--out: cannot write {}", written(name)))
    };
    write("mission.csv", crate::export::csv(&rows)?)?;
    files.push(written("mission.csv"));
    if let Some(origin) = origin {
        write("mission.geojson", crate::export::geojson(id, &spec, origin, &rows)?)?;
        files.push(written("mission.geojson"));
    }
    let pictures: usize = pictures.iter().map(Vec::len).sum();
    crate::output::print(&format!(
        "mission {} {}: {} flagged elements ({} views, {pictures} pictures), {} planted defects missed; wrote {}\n{}",
        report.mission.id,
        report.mission.status,
        report.flagged.len(),
        views,
        report.missed.len(),
        files.join(", "),
        notes.iter().map(|n| format!("  {n}\n")).collect::<String>(),
    ))
}
