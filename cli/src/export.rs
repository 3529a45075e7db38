//! `kestrel mission export`: a mission's detections and its suspected defects as GeoJSON (RFC
//! 7946: WGS84 longitude, latitude and height, for QGIS, geopandas or a web map) or CSV (one row
//! each, local and, with an origin, geographic coordinates); its flown routes as flight plans
//! (`flight_plan`: QGroundControl `.plan`, `QGC WPL 110`, KML). Everything comes from U0's public
//! REST API (`/spec`, `/report` for the flagged elements, `/detections`), so any client can build
//! the same.

use std::path::Path;

use anyhow::{Context, Result, bail};
use kestrel_client::Rest;
use kestrel_core::MissionSpec;
use kestrel_core::geo::GeoOrigin;
use kestrel_core::sphere::SphereGrid;
use kestrel_server::mission_report::MissionReport;
use serde::{Deserialize, Serialize};

/// What `--format` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// A GeoJSON FeatureCollection of Point features (needs an origin).
    Geojson,
    /// CSV, one row per defect and per detection.
    Csv,
    /// One UAV's flown route as a QGroundControl `.plan` (needs an origin and `--uav`).
    Plan,
    /// One UAV's flown route as a `QGC WPL 110` waypoint list (needs an origin and `--uav`).
    Wpl,
    /// Every UAV's track and shots and the suspected defects, as KML for Google Earth (needs an origin).
    Kml,
}

/// Where an export is placed on the globe and written (`kestrel mission export`, `kestrel plan`).
#[derive(clap::Args, Debug)]
pub struct Placement {
    /// WGS84 origin of the mission's local frame, LAT,LON,ALT (default: the spec's).
    #[arg(long, value_parser = parse_origin, allow_hyphen_values = true)]
    pub origin: Option<GeoOrigin>,
    /// The UAV (0-based) whose route a plan or wpl file holds; may be left out for a fleet of one.
    #[arg(long)]
    pub uav: Option<u32>,
    /// Write to this file instead of standard output.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

/// One detection as `GET /missions/{id}/detections` gives it.
#[derive(Deserialize)]
pub(crate) struct Detection {
    id: i64,
    step: i64,
    uav: i64,
    task: usize,
    element: usize,
    quality: f64,
    scores: [f64; 4],
    c_coarse: f64,
}

/// One exported thing, a defect or a detection: the CSV row and the GeoJSON properties.
#[derive(Serialize)]
pub(crate) struct Row {
    /// `defect` (an element U0 flagged as suspected) or `detection` (one screening result).
    kind: &'static str,
    /// The detection's id; for a defect, `<task>-<element>`.
    id: String,
    /// Step of the detection; for a defect, empty.
    step: Option<i64>,
    /// UAV that took the image; for a defect, empty.
    uav: Option<i64>,
    /// Task point.
    task: usize,
    /// Element index (band × sectors + sector) and its band and sector (eq 5).
    element: usize,
    band: u32,
    sector: u32,
    /// The defect class scored highest (for a defect, over all its detections; empty when none
    /// of its detections is stored, as in the no-screening ablation).
    class: Option<String>,
    /// That class's confidence.
    confidence: Option<f64>,
    /// c_coarse (eq 10): the detection's, or the element's highest.
    c_coarse: f64,
    /// Image quality of the detection; for a defect, Q_final (eq 12).
    quality: f64,
    /// Importance weight ω (eq 6), key or normal element class; for a defect only.
    weight: Option<f64>,
    element_class: Option<String>,
    /// Fine views accepted and the fine task's status (done, expired, ...); for a defect only.
    fine_views: Option<u32>,
    fine_status: Option<kestrel_core::env::FineStatus>,
    /// Position of the element's centre on its task point's sphere, local east-north-up metres.
    x_m: f64,
    y_m: f64,
    z_m: f64,
    /// The same in WGS84, when the mission has an origin.
    lat_deg: Option<f64>,
    lon_deg: Option<f64>,
    alt_m: Option<f64>,
}

/// Where an element is: its band and sector, its centre in the local frame and in WGS84.
struct Place {
    band: u32,
    sector: u32,
    local: kestrel_core::Vec3,
    geo: Option<kestrel_core::geo::Geodetic>,
}

impl Row {
    /// A row of `kind` for element `element` of task point `task`, at `place`; the rest empty or zero.
    fn at(kind: &'static str, id: String, task: usize, element: usize, place: &Place) -> Row {
        Row {
            kind,
            id,
            step: None,
            uav: None,
            task,
            element,
            band: place.band,
            sector: place.sector,
            class: None,
            confidence: None,
            c_coarse: 0.0,
            quality: 0.0,
            weight: None,
            element_class: None,
            fine_views: None,
            fine_status: None,
            x_m: place.local.x,
            y_m: place.local.y,
            z_m: place.local.z,
            lat_deg: place.geo.map(|g| g.lat_deg),
            lon_deg: place.geo.map(|g| g.lon_deg),
            alt_m: place.geo.map(|g| g.alt_m),
        }
    }
}

/// Mission `id`'s spec, as U0 flies it (`GET /missions/{id}/spec`).
pub(crate) async fn mission_spec(rest: &Rest, id: &str) -> Result<MissionSpec> {
    serde_json::from_value(rest.get_json(&format!("/missions/{id}/spec")).await?)
        .context("U0's mission spec does not parse")
}

/// Mission `id`'s report (`GET /missions/{id}/report`): its flagged elements above all.
pub(crate) async fn mission_report(rest: &Rest, id: &str) -> Result<MissionReport> {
    serde_json::from_value(rest.get_json(&format!("/missions/{id}/report?format=json")).await?)
        .context("U0's mission report does not parse")
}

/// Every page of a mission's detections.
pub(crate) async fn detections(rest: &Rest, id: &str) -> Result<Vec<Detection>> {
    #[derive(Deserialize)]
    struct Page {
        detections: Vec<Detection>,
        next_cursor: Option<i64>,
    }
    let (mut all, mut cursor) = (Vec::new(), 0);
    loop {
        let page: Page = serde_json::from_value(
            rest.get_json(&format!("/missions/{id}/detections?limit=10000&cursor={cursor}")).await?,
        )
        .context("U0's detections page does not parse")?;
        all.extend(page.detections);
        match page.next_cursor {
            Some(c) => cursor = c,
            None => return Ok(all),
        }
    }
}

/// The rows of a mission: its suspected defects first, then every detection, placed with
/// `origin` (or the spec's) when there is one.
pub(crate) fn rows(
    spec: &MissionSpec,
    report: &MissionReport,
    detections: &[Detection],
    origin: Option<GeoOrigin>,
) -> Result<Vec<Row>> {
    let origin = origin.or(spec.origin);
    let grids: Vec<SphereGrid> = spec.task_points.iter().map(SphereGrid::new).collect();
    let place = |task: usize, element: usize| -> Result<Place> {
        let grid = grids.get(task).filter(|g| element < g.len());
        let grid =
            grid.with_context(|| format!("U0 reports element {element} of task point {task}, not in the spec"))?;
        let (id, local) = (grid.id(element), grid.point(element));
        Ok(Place { band: id.band, sector: id.sector, local, geo: origin.map(|o| o.to_geodetic(&local)) })
    };

    let mut rows = Vec::new();
    for f in &report.flagged {
        let (task, element) = (f.task as usize, f.element as usize);
        rows.push(Row {
            class: f.identified.clone(),
            confidence: f.confidence,
            c_coarse: f.c_coarse,
            quality: f.q_final,
            weight: Some(f.weight),
            element_class: Some(f.class.clone()),
            fine_views: f.fine_status.as_ref().map(|_| f.views.len() as u32),
            fine_status: f.fine_status,
            ..Row::at("defect", format!("{task}-{element}"), task, element, &place(task, element)?)
        });
    }
    for d in detections {
        let top = kestrel_core::screening::top_class(&d.scores);
        rows.push(Row {
            step: Some(d.step),
            uav: Some(d.uav),
            class: Some(top.name().to_string()),
            confidence: Some(d.scores[top.index()]),
            c_coarse: d.c_coarse,
            quality: d.quality,
            ..Row::at("detection", d.id.to_string(), d.task, d.element, &place(d.task, d.element)?)
        });
    }
    Ok(rows)
}

/// The rows as an RFC 7946 FeatureCollection; each row's fields are its feature's properties.
pub(crate) fn geojson(id: &str, spec: &MissionSpec, origin: GeoOrigin, rows: &[Row]) -> Result<String> {
    let mut features = Vec::with_capacity(rows.len());
    for row in rows {
        let (Some(lon), Some(lat), Some(alt)) = (row.lon_deg, row.lat_deg, row.alt_m) else {
            bail!("a row without WGS84 coordinates");
        };
        features.push(serde_json::json!({
            "type": "Feature",
            "id": format!("{}:{}", row.kind, row.id),
            "geometry": { "type": "Point", "coordinates": [lon, lat, alt] },
            "properties": serde_json::to_value(row)?,
        }));
    }
    let doc = serde_json::json!({
        "type": "FeatureCollection",
        // Foreign members (RFC 7946 §6.1): which mission, and the frame the local metres are in.
        "mission": id,
        "name": spec.name,
        "origin": origin,
        "features": features,
    });
    Ok(serde_json::to_string_pretty(&doc)? + "\n")
}

/// The rows as CSV, a header line first.
pub(crate) fn csv(rows: &[Row]) -> Result<String> {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    for row in rows {
        w.serialize(row)?;
    }
    Ok(String::from_utf8(w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?)?)
}

/// Writes mission `id` in `format` to `out` (standard output without one). `origin` overrides
/// the spec's; every format but CSV needs one of the two. `uav` picks the UAV of a flight plan.
pub async fn export(
    rest: &Rest,
    id: &str,
    format: Format,
    origin: Option<GeoOrigin>,
    uav: Option<u32>,
    out: Option<&Path>,
) -> Result<()> {
    let spec = mission_spec(rest, id).await?;
    let geo = origin.or(spec.origin);
    let text = match (format, geo) {
        (Format::Csv, _) => csv(&rows(&spec, &mission_report(rest, id).await?, &detections(rest, id).await?, origin)?)?,
        (_, None) => {
            let name = format!("{format:?}").to_lowercase();
            bail!(
                "--format {name}: mission {id} has no origin, and {name} positions are WGS84; pass --origin LAT,LON,ALT \
                 or give the mission spec an \"origin\" {{\"lat_deg\", \"lon_deg\", \"alt_m\"}}"
            )
        }
        (Format::Geojson, Some(origin)) => {
            let rows = rows(&spec, &mission_report(rest, id).await?, &detections(rest, id).await?, Some(origin))?;
            geojson(id, &spec, origin, &rows)?
        }
        (Format::Plan, Some(origin)) => {
            crate::flight_plan::plan(&spec, &origin, &crate::flight_plan::shots(rest, id).await?, uav)?
        }
        (Format::Wpl, Some(origin)) => {
            crate::flight_plan::wpl(&spec, &origin, &crate::flight_plan::shots(rest, id).await?, uav)?
        }
        (Format::Kml, Some(origin)) => {
            let report = mission_report(rest, id).await?;
            crate::flight_plan::kml(id, &spec, &origin, &crate::flight_plan::shots(rest, id).await?, &report.flagged)
        }
    };
    match out {
        Some(path) => std::fs::write(path, text).with_context(|| format!("--out: cannot write {}", path.display())),
        None => crate::output::print(&text),
    }
}

/// Parses `LAT,LON,ALT` (degrees, degrees, metres above the WGS84 ellipsoid).
pub fn parse_origin(s: &str) -> Result<GeoOrigin, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [lat, lon, alt] = parts.as_slice() else {
        return Err(format!("expected LAT,LON,ALT (e.g. 47.3769,8.5417,408), got {s:?}"));
    };
    let num = |name: &str, v: &str| v.parse::<f64>().map_err(|_| format!("{name} {v:?} is not a number"));
    let origin =
        GeoOrigin { lat_deg: num("latitude", lat)?, lon_deg: num("longitude", lon)?, alt_m: num("altitude", alt)? };
    origin.check("origin").map_err(|e| format!("{}: {}", e.field, e.reason))?;
    Ok(origin)
}
