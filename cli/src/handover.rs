//! The inspection report a person hands over: one self-contained HTML file (every picture
//! inlined, the site map as inline SVG, no script and no outside resource) and a PDF of the same.
//!
//! It holds the site map; the suspected defects ranked by importance ω, then by confidence, each
//! with its evidence pictures (the coarse image that flagged it and every accepted fine view), its
//! position and its views; the planted defects that were missed (a simulation knows them; a real
//! flight would not); and the metrics. The PDF is Chromium's print of the HTML
//! ([`print_pdf`]): the same document, laid out once, page breaks kept off the defect cards.

use std::path::Path;

use anyhow::{Context, Result, bail};
use base64::Engine as _;
use kestrel_core::MissionSpec;
use kestrel_core::geo::GeoOrigin;
use kestrel_core::sphere::SphereGrid;
use kestrel_report::site_map::{Mark, Site, SiteMap};
use kestrel_server::mission_report::{self as page, FlaggedElement, MissionReport, esc, num};

use crate::flight_plan::ShotView;

/// One picture of a defect: what it shows, and the PNG.
pub struct Picture {
    /// Caption under it.
    pub label: String,
    /// The PNG file's bytes.
    pub png: Vec<u8>,
}

/// Everything the document is made from.
pub struct Inputs<'a> {
    /// U0's report of the mission.
    pub report: &'a MissionReport,
    /// Its spec.
    pub spec: &'a MissionSpec,
    /// Every shot its UAVs took.
    pub shots: &'a [ShotView],
    /// The WGS84 origin of its local frame, if it has one.
    pub origin: Option<GeoOrigin>,
    /// Per flagged element (in the report's order), its pictures.
    pub pictures: &'a [Vec<Picture>],
}

/// The defect classes' colours on the map (crack, corrosion, loosening, deformation, unscored), as CSS.
fn class_colour(class: Option<&str>) -> String {
    let k = class.and_then(kestrel_core::defect::DefectClass::from_name).map_or(4, |c| c.index());
    let c = kestrel_report::site_map::CLASS_COLOURS[k];
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// The flagged elements in the order the document lists them: by importance ω to the three
/// decimals it shows (the closed loop leaves weights a hair apart), then by confidence (unscored
/// last), then in task order.
pub fn ranked(report: &MissionReport) -> Vec<usize> {
    let shown = |w: f64| (w * 1000.0).round();
    let mut order: Vec<usize> = (0..report.flagged.len()).collect();
    order.sort_by(|&a, &b| {
        let (fa, fb) = (&report.flagged[a], &report.flagged[b]);
        shown(fb.weight)
            .total_cmp(&shown(fa.weight))
            .then(fb.confidence.unwrap_or(-1.0).total_cmp(&fa.confidence.unwrap_or(-1.0)))
            .then((fa.task, fa.element).cmp(&(fb.task, fb.element)))
    });
    order
}

/// Where element `element` of task point `task` is: local metres, and WGS84 with an origin.
fn position(grids: &[SphereGrid], origin: Option<GeoOrigin>, task: u32, element: u32) -> Option<String> {
    let grid = grids.get(task as usize).filter(|g| (element as usize) < g.len())?;
    let p = grid.point(element as usize);
    let mut s = format!("x {:.1} m, y {:.1} m, z {:.1} m", p.x, p.y, p.z);
    if let Some(o) = origin {
        let g = o.to_geodetic(&p);
        s += &format!(" · {:.6}°, {:.6}°, {:.1} m", g.lat_deg, g.lon_deg, g.alt_m);
    }
    Some(s)
}

/// The site map of the mission, as SVG.
fn site_map(inputs: &Inputs<'_>, grids: &[SphereGrid]) -> Result<String> {
    let Inputs { report, spec, shots, .. } = inputs;
    let at = |task: u32, element: u32| {
        grids.get(task as usize).filter(|g| (element as usize) < g.len()).map(|g| {
            let p = g.point(element as usize);
            (p.x, p.y)
        })
    };
    let class = |name: Option<&str>| name.and_then(kestrel_core::defect::DefectClass::from_name).map(|c| c.index());
    let map = SiteMap {
        title: format!("{}: sites, tracks and defects (local metres)", report.mission.name),
        sites: spec
            .task_points
            .iter()
            .enumerate()
            .map(|(j, t)| Site { at: (t.center.x, t.center.y), radius: t.radius, label: format!("T{j}") })
            .collect(),
        tracks: spec
            .uavs
            .iter()
            .enumerate()
            .map(|(i, u)| {
                std::iter::once((u.start.x, u.start.y))
                    .chain(shots.iter().filter(|s| s.uav == i as i64).map(|s| (s.position[0], s.position[1])))
                    .collect()
            })
            .collect(),
        flagged: report
            .flagged
            .iter()
            .filter_map(|f| Some(Mark { at: at(f.task, f.element)?, class: class(f.identified.as_deref()) }))
            .collect(),
        missed: report
            .missed
            .iter()
            .filter_map(|m| Some(Mark { at: at(m.task, m.element)?, class: class(Some(&m.class)) }))
            .collect(),
        classes: kestrel_core::defect::DefectClass::ALL.iter().map(|c| c.name().to_string()).collect(),
    };
    map.svg().map_err(|e| anyhow::anyhow!("the site map: {e}"))
}

/// JPEG quality of the inlined pictures: the caption's 8-pixel font stays crisp, and a picture
/// takes about a quarter of its PNG (the PNGs under images/ keep every pixel as screened).
const JPEG_QUALITY: u8 = 90;

/// `png` re-encoded as JPEG, for inlining: Chromium lays out and prints a page of JPEGs several
/// times faster than the same page of noisy, barely compressible PNGs.
fn jpeg(png: &[u8]) -> Result<Vec<u8>> {
    let rgb = image::load_from_memory_with_format(png, image::ImageFormat::Png)
        .context("an evidence picture is not a PNG")?
        .to_rgb8();
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY)
        .encode_image(&rgb)
        .context("cannot encode an evidence picture as JPEG")?;
    Ok(out)
}

/// One defect's card: rank, class and confidence, weight, where, planted truth, views, pictures.
fn card(rank: usize, f: &FlaggedElement, place: Option<String>, pictures: &[Picture]) -> Result<String> {
    let identified = match (&f.identified, f.confidence) {
        (Some(c), Some(p)) => format!("{} {}", esc(c), num(p)),
        _ => "unscored".to_string(),
    };
    let mut out = format!(
        "<section class=\"defect\"><h3><span class=\"dot\" style=\"background:{}\"></span>#{rank} · {identified} · {} element, ω {}</h3>",
        class_colour(f.identified.as_deref()),
        esc(&f.class),
        num(f.weight)
    );
    out += &format!(
        "<p>task point {}, element {} (band {}, sector {}) · {} · Q_final {} · c_coarse {} · fine task {} · planted: {}</p>",
        f.task,
        f.element,
        f.band,
        f.sector,
        esc(&place.unwrap_or_default()),
        num(f.q_final),
        num(f.c_coarse),
        f.fine_status.map_or("none".to_string(), |s| esc(s.name())),
        f.planted.as_deref().map_or("nothing (a false alarm; the simulation's truth)".to_string(), |c| {
            format!("{} (the simulation's truth)", esc(c))
        }),
    );
    if !f.views.is_empty() {
        out += "<p class=\"muted\">";
        out += &f.views.iter().map(page::view_line).collect::<Vec<_>>().join(" · ");
        out += "</p>";
    }
    out += "<div class=\"pictures\">";
    for p in pictures {
        out += &format!(
            "<figure><img src=\"data:image/jpeg;base64,{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
            base64::engine::general_purpose::STANDARD.encode(jpeg(&p.png)?),
            esc(&p.label),
            esc(&p.label)
        );
    }
    Ok(out + "</div></section>")
}

/// The document.
pub fn document(inputs: &Inputs<'_>) -> Result<String> {
    let report = inputs.report;
    let grids: Vec<SphereGrid> = inputs.spec.task_points.iter().map(SphereGrid::new).collect();
    let mut out = format!(
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'unsafe-inline'; img-src data:\">\
         <title>Inspection report: {}</title><style>{}\
         .defect{{break-inside:avoid;border:1px solid #d9dee6;border-radius:6px;padding:.4rem .8rem;margin:.6rem 0}}\
         .defect h3{{margin:.2rem 0;font-size:15px}}.dot{{display:inline-block;width:.8em;height:.8em;border-radius:50%;margin-right:.4em;border:1px solid #000}}\
         .pictures{{display:flex;flex-wrap:wrap;gap:.5rem}}figure{{margin:0;width:190px}}figcaption{{font-size:11px;color:#6b7585}}\
         .pictures img{{width:190px;height:auto;image-rendering:pixelated}}\
         .map svg{{max-width:100%;height:auto}}h2{{break-after:avoid}}\
         @page{{size:A4;margin:12mm}}@media print{{body{{margin:0}}}}</style></head><body>",
        esc(&report.mission.name),
        page::STYLE
    );
    out += &page::heading(report);
    let origin = match inputs.origin {
        Some(o) => format!(
            "Positions are local metres (x east, y north, z up) from the origin at {:.6}°, {:.6}°, {:.1} m (WGS84), and WGS84 beside them.",
            o.lat_deg, o.lon_deg, o.alt_m
        ),
        None => "Positions are local metres (x east, y north, z up); the mission has no WGS84 origin.".into(),
    };
    out += &format!(
        "<p>{} suspected defects, {} planted defects missed. {origin}</p>",
        report.flagged.len(),
        report.missed.len()
    );
    out += "<h2>Site map</h2><div class=\"map\">";
    out += &site_map(inputs, &grids)?;
    out += "</div>";
    out += &format!(
        "<h2>Suspected defects ({}), by importance then confidence</h2><p class=\"muted\">Each with the coarse image that \
         flagged it and every fine view U0 accepted, re-drawn as screened: the planted defect boxed in green (the \
         simulation's truth), the detector's detections in red, and what the picture is beneath it.</p>",
        report.flagged.len()
    );
    for (rank, &k) in ranked(report).iter().enumerate() {
        let f = &report.flagged[k];
        let pictures = inputs.pictures.get(k).map_or(&[][..], Vec::as_slice);
        out += &card(rank + 1, f, position(&grids, inputs.origin, f.task, f.element), pictures)?;
    }
    out += &format!(
        "<h2>Planted defects never flagged ({})</h2><p class=\"muted\">A simulation knows where it planted defects, so \
         it can list what the fleet missed; a report of a real flight could not.</p>",
        report.missed.len()
    );
    out += &page::missed_table(report, &|m| position(&grids, inputs.origin, m.task, m.element));
    out += "<h2>Accuracy per category</h2>";
    out += &page::accuracy_table(report);
    out += "<h2>Metrics</h2>";
    out += &page::metrics_table(report);
    out += "</body></html>\n";
    Ok(out)
}

/// The Chromium to print with: `$KESTREL_CHROMIUM`, else the first of the usual names on `PATH`.
fn chromium() -> Option<std::path::PathBuf> {
    if let Some(p) = std::env::var_os("KESTREL_CHROMIUM") {
        return Some(p.into());
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |dir| dir.join(name)))
        .find(|p| p.is_file())
}

/// Prints `html` (a local file) to `pdf` with headless Chromium, A4, without its header and
/// footer. Chromium refuses to run as root inside its sandbox; as root it runs without.
pub fn print_pdf(html: &Path, pdf: &Path) -> Result<()> {
    let Some(browser) = chromium() else {
        bail!(
            "no Chromium to print the PDF with: install it (Debian: apt-get install chromium) or set KESTREL_CHROMIUM"
        );
    };
    let html = std::fs::canonicalize(html).with_context(|| format!("cannot find {}", html.display()))?;
    // A file: URL, percent-encoded, so a folder named with '#', '%' or '?' is still the file.
    let url =
        url::Url::from_file_path(&html).map_err(|()| anyhow::anyhow!("{} is not an absolute path", html.display()))?;
    // A PDF left from an earlier run must not pass for this one.
    match std::fs::remove_file(pdf) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(e).with_context(|| format!("cannot replace {}", pdf.display()));
        }
        _ => {}
    }
    let profile = std::env::temp_dir().join(format!("kestrel-chromium-{}", std::process::id()));
    let mut cmd = std::process::Command::new(&browser);
    cmd.args(["--headless", "--disable-gpu", "--no-pdf-header-footer", "--no-first-run"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--print-to-pdf={}", pdf.display()));
    #[cfg(unix)]
    if nix::unistd::geteuid().is_root() {
        cmd.arg("--no-sandbox");
    }
    let printed = run_bounded(cmd.arg(url.as_str()), PRINT_TIMEOUT);
    let _ = std::fs::remove_dir_all(&profile);
    let (success, stderr) = printed.with_context(|| format!("cannot run {}", browser.display()))?;
    if !success || !pdf.is_file() {
        bail!("{} could not print the PDF: {}", browser.display(), stderr.trim());
    }
    Ok(())
}

/// How long Chromium may take to print: the paper-default report takes seconds, and a browser
/// that hangs must not hang `kestrel demo` with it.
const PRINT_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(300);

/// Runs `cmd` to its end or for `limit` at most (then kills it): whether it succeeded, and what
/// it wrote on standard error.
fn run_bounded(cmd: &mut std::process::Command, limit: std::time::Duration) -> std::io::Result<(bool, String)> {
    use std::io::Read as _;
    let mut child = cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped()).spawn()?;
    let mut stderr = child.stderr.take();
    // Read on a thread, so a chatty child never blocks on a full pipe.
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        if let Some(e) = stderr.as_mut() {
            let _ = e.read_to_string(&mut text);
        }
        text
    });
    let start = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok((status.success(), reader.join().unwrap_or_default()));
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            // Its helpers may hold the pipe open: the reader is left to end with them.
            return Ok((false, format!("no answer within {} s; stopped", limit.as_secs())));
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use kestrel_server::mission_report::ReportedMission;

    #[cfg(unix)]
    #[test]
    fn a_printer_that_never_answers_is_stopped_and_one_that_fails_says_why() {
        let mut hung = std::process::Command::new("sleep");
        hung.arg("600");
        let (ok, why) = run_bounded(&mut hung, std::time::Duration::from_millis(200)).unwrap();
        assert!(!ok && why.contains("no answer within"), "{why}");
        let mut failing = std::process::Command::new("sh");
        failing.args(["-c", "echo cannot open the page >&2; exit 3"]);
        assert_eq!(run_bounded(&mut failing, PRINT_TIMEOUT).unwrap(), (false, "cannot open the page\n".to_string()));
        let mut fine = std::process::Command::new("true");
        assert!(run_bounded(&mut fine, PRINT_TIMEOUT).unwrap().0);
    }

    fn flagged(element: u32, weight: f64, confidence: Option<f64>) -> FlaggedElement {
        FlaggedElement {
            task: 0,
            element,
            band: 0,
            sector: element,
            class: "key".into(),
            weight,
            planted: None,
            identified: confidence.map(|_| "crack".into()),
            confidence,
            c_coarse: 0.5,
            q_final: 0.5,
            fine_status: None,
            views: Vec::new(),
        }
    }

    #[test]
    fn defects_rank_by_the_weight_shown_then_by_confidence() {
        let mission = ReportedMission {
            id: "m".into(),
            name: "m".into(),
            status: kestrel_client::MissionStatus::Completed,
            step: 1,
            horizon: 2,
            seed: 0,
            policy: "greedy-fine".into(),
            uavs: 1,
            task_points: 1,
            detections: 0,
        };
        let report = MissionReport {
            mission,
            metrics: Vec::new(),
            accuracy: Vec::new(),
            flagged: vec![
                flagged(0, 0.5, Some(0.99)),
                flagged(1, 0.999_999_999_8, Some(0.97)),
                flagged(2, 0.999_999_999_9, Some(0.90)),
                flagged(3, 1.0, None),
                flagged(4, 1.0, Some(0.98)),
            ],
            missed: Vec::new(),
        };
        // Weights a hair apart count as the 1.000 they show; within them, surer first, unscored last.
        assert_eq!(ranked(&report), [4, 1, 2, 3, 0]);
    }
}
