//! The mission report a person reads once a mission has flown: its metrics, the accuracy per
//! defect category, every element U0 flagged with its fine views (quality, angle from the
//! element's normal, which UAV), and the planted defects it missed. `GET /missions/{id}/report`
//! serves it as JSON or HTML; `kestrel mission report` writes both, with each fine view
//! re-rendered beside it.

use std::collections::HashMap;

use kestrel_core::defect::DefectClass;
use kestrel_core::sphere::{ElementId, SphereGrid};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A fine view U0 accepted.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct FineView {
    /// The UAV that shot it (0-based).
    pub uav: u32,
    /// The step its upload finished.
    pub step: u32,
    /// Effective quality at U0 (eq 9).
    pub quality: f64,
    /// Angle between the camera's direction and the element's outward normal, degrees.
    pub incidence_deg: f64,
    /// The camera's direction in the element's tangent frame [normal, east, up].
    pub view_local: [f64; 3],
    /// Seed of U0's screening of it; with the real detector at U0 (`kestrel serve --screener
    /// onnx`) it re-renders exactly the image U0 scored.
    pub seed: u64,
}

impl From<&kestrel_core::env::AcceptedView> for FineView {
    fn from(v: &kestrel_core::env::AcceptedView) -> Self {
        FineView {
            uav: v.uav,
            step: v.step,
            quality: v.quality,
            incidence_deg: v.incidence_deg(),
            view_local: [v.view_local.x, v.view_local.y, v.view_local.z],
            seed: v.seed,
        }
    }
}

/// The mission the report is of.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct ReportedMission {
    /// Mission id.
    pub id: String,
    /// Name.
    pub name: String,
    /// Where it is in its life.
    #[schema(schema_with = crate::rest::openapi::mission_status)]
    pub status: crate::store::MissionStatus,
    /// Steps flown.
    pub step: i64,
    /// Most steps it may take.
    pub horizon: i64,
    /// Episode seed.
    pub seed: i64,
    /// Policy flown.
    pub policy: String,
    /// UAVs and task points.
    pub uavs: i64,
    /// Task points.
    pub task_points: i64,
    /// Detections stored.
    pub detections: i64,
}

/// One metric, as `kestrel eval` names it.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct Metric {
    /// Stable name.
    pub name: String,
    /// Value (a flag reads 0 or 1).
    pub value: f64,
}

/// One defect category's outcome.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct ClassAccuracy {
    /// crack, corrosion, loosening or deformation.
    pub class: String,
    /// Defects of this class planted in the mission (the simulation's truth).
    pub planted: u32,
    /// Of those, flagged as suspected.
    pub flagged: u32,
    /// The share flagged with this class (the mission's `accuracy_<class>`); none when none planted.
    pub accuracy: Option<f64>,
}

/// An element U0 flagged as a suspected defect.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct FlaggedElement {
    /// Task point.
    pub task: u32,
    /// Element index, and its band and sector (eq 5).
    pub element: u32,
    /// Elevation band d.
    pub band: u32,
    /// Azimuth sector b.
    pub sector: u32,
    /// key or normal.
    pub class: String,
    /// Importance weight ω (eq 6).
    pub weight: f64,
    /// The class planted there, or none: a false alarm.
    pub planted: Option<String>,
    /// The class its detections scored highest; none when no detection of it is stored (the
    /// no-screening ablation flags from uploads, not screenings).
    pub identified: Option<String>,
    /// That class's highest confidence.
    pub confidence: Option<f64>,
    /// Highest c_coarse (eq 10).
    pub c_coarse: f64,
    /// Q_final (eq 12).
    pub q_final: f64,
    /// Its fine task's status (done, expired, ...), if one was raised.
    #[schema(value_type = Option<String>)]
    pub fine_status: Option<kestrel_core::env::FineStatus>,
    /// The fine views U0 accepted.
    pub views: Vec<FineView>,
}

/// A planted defect U0 never flagged.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct MissedDefect {
    /// Task point.
    pub task: u32,
    /// Element index.
    pub element: u32,
    /// Its class.
    pub class: String,
}

/// The whole report.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct MissionReport {
    /// Which mission.
    pub mission: ReportedMission,
    /// Every metric, so far if it is still running.
    pub metrics: Vec<Metric>,
    /// Per defect category.
    pub accuracy: Vec<ClassAccuracy>,
    /// Every flagged element, task point by task point.
    pub flagged: Vec<FlaggedElement>,
    /// Planted defects never flagged.
    pub missed: Vec<MissedDefect>,
}

/// What the report is built from, as U0 stores it.
pub(crate) struct Inputs<'a> {
    /// The mission row.
    pub record: &'a crate::store::MissionRecord,
    /// Its spec.
    pub spec: &'a kestrel_core::MissionSpec,
    /// Its elements.
    pub elements: &'a [crate::store::ElementRecord],
    /// Its fine tasks.
    pub tasks: &'a [crate::store::FineTaskRecord],
    /// Per element, the highest confidence of each class.
    pub scores: &'a [(i64, i64, [f64; 4])],
}

/// Builds the report.
pub(crate) fn build(inputs: &Inputs<'_>) -> MissionReport {
    let Inputs { record, spec, elements, tasks, scores } = inputs;
    // A mission that has not committed a step yet has no metrics; the report then has none.
    let metrics: Option<kestrel_core::metrics::EpisodeMetrics> = serde_json::from_str(&record.metrics_json).ok();
    let metric_rows: Vec<Metric> =
        metrics.iter().flat_map(|m| m.scalars()).map(|(name, value)| Metric { name, value }).collect();
    let grids: Vec<SphereGrid> = spec.task_points.iter().map(SphereGrid::new).collect();
    // The planted defects, by (task, element index).
    let mut planted: HashMap<(u32, u32), DefectClass> = HashMap::new();
    for (j, t) in spec.task_points.iter().enumerate() {
        for d in &t.defects {
            let index = grids[j].index(ElementId { band: d.element[0], sector: d.element[1] }) as u32;
            planted.insert((j as u32, index), d.class);
        }
    }
    let scores: HashMap<(u32, u32), [f64; 4]> = scores.iter().map(|&(t, e, s)| ((t as u32, e as u32), s)).collect();
    let fine: HashMap<(u32, u32), &crate::store::FineTaskRecord> =
        tasks.iter().map(|t| ((t.task as u32, t.element as u32), t)).collect();
    let mut flagged = Vec::new();
    let mut flagged_set = std::collections::HashSet::new();
    for e in elements.iter().filter(|e| e.suspected) {
        let key = (e.task as u32, e.element as u32);
        flagged_set.insert(key);
        let top = scores.get(&key).map(|s| (kestrel_core::screening::top_class(s), s));
        let id = grids.get(key.0 as usize).filter(|g| (key.1 as usize) < g.len()).map(|g| g.id(key.1 as usize));
        let task = fine.get(&key);
        flagged.push(FlaggedElement {
            task: key.0,
            element: key.1,
            band: id.map_or(0, |i| i.band),
            sector: id.map_or(0, |i| i.sector),
            class: e.class.clone(),
            weight: e.weight,
            planted: planted.get(&key).map(|c| c.name().to_string()),
            identified: top.map(|(k, _)| k.name().to_string()),
            confidence: top.map(|(k, s)| s[k.index()]),
            c_coarse: e.c_coarse,
            q_final: e.q_final,
            fine_status: task.map(|t| t.status),
            views: task
                .and_then(|t| serde_json::from_str::<Vec<kestrel_core::env::AcceptedView>>(&t.views_json).ok())
                .unwrap_or_default()
                .iter()
                .map(FineView::from)
                .collect(),
        });
    }
    let mut missed: Vec<MissedDefect> = planted
        .iter()
        .filter(|(key, _)| !flagged_set.contains(key))
        .map(|(&(task, element), class)| MissedDefect { task, element, class: class.name().to_string() })
        .collect();
    missed.sort_by_key(|m| (m.task, m.element));
    let accuracy = DefectClass::ALL
        .iter()
        .map(|c| ClassAccuracy {
            class: c.name().to_string(),
            planted: planted.values().filter(|p| *p == c).count() as u32,
            flagged: planted.iter().filter(|(k, p)| *p == c && flagged_set.contains(*k)).count() as u32,
            accuracy: metrics.as_ref().and_then(|m| m.detection_accuracy[c.index()]),
        })
        .collect();
    MissionReport {
        mission: ReportedMission {
            id: record.id.clone(),
            name: record.name.clone(),
            status: record.status,
            step: record.step,
            horizon: record.horizon,
            seed: record.seed,
            policy: record.policy.clone(),
            uavs: record.uavs,
            task_points: record.task_points,
            detections: record.detections,
        },
        metrics: metric_rows,
        accuracy,
        flagged,
        missed,
    }
}

/// Text for HTML: the five characters that could open markup, escaped.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;").replace('\'', "&#39;")
}

/// A number as the tables show it.
pub fn num(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 { format!("{v:.0}") } else { format!("{v:.3}") }
}

/// The style sheet of every report page (screen and print).
pub const STYLE: &str = "body{font:14px/1.45 system-ui,sans-serif;margin:1.5rem;color:#1d2430}\
    table{border-collapse:collapse;margin:.4rem 0 1.2rem}\
    th,td{border:1px solid #d9dee6;padding:.2rem .5rem;text-align:left;vertical-align:top}th{background:#eef1f5}\
    td.n{text-align:right;font-variant-numeric:tabular-nums}.muted{color:#6b7585}img{display:block;margin:.2rem 0}";

/// The page's title and the mission's line: id, status, progress, fleet, policy and seed.
pub fn heading(report: &MissionReport) -> String {
    let m = &report.mission;
    format!(
        "<h1>Mission report: {}</h1><p>{} · {} · step {}/{} · {} UAVs, {} task points · {} detections · policy {} · seed {}</p>",
        esc(&m.name),
        esc(&m.id),
        esc(m.status.name()),
        m.step,
        m.horizon,
        m.uavs,
        m.task_points,
        m.detections,
        esc(&m.policy),
        m.seed
    )
}

/// Every metric, as a table.
pub fn metrics_table(report: &MissionReport) -> String {
    let mut out = String::from("<table><tr><th>metric</th><th>value</th></tr>");
    for x in &report.metrics {
        out += &format!("<tr><td>{}</td><td class=\"n\">{}</td></tr>", esc(&x.name), num(x.value));
    }
    out + "</table>"
}

/// Planted, flagged and accuracy per defect category, as a table.
pub fn accuracy_table(report: &MissionReport) -> String {
    let mut out = String::from(
        "<table><tr><th>class</th><th>planted</th><th>flagged</th><th>accuracy (flagged with the right class)</th></tr>",
    );
    for a in &report.accuracy {
        let acc = a.accuracy.map_or("—".to_string(), num);
        out += &format!(
            "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{acc}</td></tr>",
            esc(&a.class),
            a.planted,
            a.flagged
        );
    }
    out + "</table>"
}

/// One flagged element's fine views, a line each: which UAV, when, quality and angle.
pub fn view_line(v: &FineView) -> String {
    format!(
        "U{} at step {}: quality {}, {}° from the normal",
        v.uav + 1,
        v.step,
        num(v.quality),
        num(v.incidence_deg.round())
    )
}

/// The planted defects never flagged, as a table (or "None."); `place` adds a position column.
pub fn missed_table(report: &MissionReport, place: &dyn Fn(&MissedDefect) -> Option<String>) -> String {
    if report.missed.is_empty() {
        return "<p>None.</p>".into();
    }
    let with_place = report.missed.first().and_then(place).is_some();
    let mut out = String::from("<table><tr><th>task point</th><th>element</th><th>class</th>");
    if with_place {
        out += "<th>where</th>";
    }
    out += "</tr>";
    for x in &report.missed {
        out +=
            &format!("<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td>", x.task, x.element, esc(&x.class));
        if with_place {
            out += &format!("<td>{}</td>", esc(&place(x).unwrap_or_default()));
        }
        out += "</tr>";
    }
    out + "</table>"
}

/// The report as one HTML page (no script, no outside resource), as U0 serves it: the metrics,
/// the accuracy per category, the flagged elements in task order and the missed defects.
pub fn html(report: &MissionReport) -> String {
    let mut out = format!(
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Mission report</title><style>{STYLE}</style></head><body>"
    );
    out += &heading(report);
    out += "<h2>Metrics</h2>";
    out += &metrics_table(report);
    out += "<h2>Accuracy per category</h2>";
    out += &accuracy_table(report);
    out += &format!(
        "<h2>Flagged elements ({})</h2><p class=\"muted\">Each element U0 flagged as a suspected defect, \
         with the class planted there (none: a false alarm), the class its detections scored highest, and the fine views \
         U0 accepted: which UAV, its quality (eq 9) and its angle from the element's normal.</p>\
         <table><tr><th>task point</th><th>element (band, sector)</th><th>planted</th><th>identified</th><th>c_coarse</th>\
         <th>Q_final</th><th>fine task</th><th>fine views</th></tr>",
        report.flagged.len()
    );
    for f in &report.flagged {
        let views: Vec<String> = f.views.iter().map(view_line).collect();
        out += &format!(
            "<tr><td class=\"n\">{}</td><td>{} ({}, {})</td><td>{}</td><td>{} {}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td><td>{}</td></tr>",
            f.task,
            f.element,
            f.band,
            f.sector,
            f.planted.as_deref().map_or("none (false alarm)".to_string(), esc),
            f.identified.as_deref().map_or("—".to_string(), esc),
            f.confidence.map_or(String::new(), num),
            num(f.c_coarse),
            num(f.q_final),
            f.fine_status.map_or("—".to_string(), |s| esc(s.name())),
            if views.is_empty() { "—".to_string() } else { views.join("<br>") }
        );
    }
    out += &format!("</table><h2>Planted defects never flagged ({})</h2>", report.missed.len());
    out += &missed_table(report, &|_| None);
    out += "</body></html>\n";
    out
}
