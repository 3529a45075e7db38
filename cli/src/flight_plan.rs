//! The routes a mission's UAVs flew, as flight plans a ground station opens: a QGroundControl
//! `.plan` (its JSON mission format) or a `QGC WPL 110` waypoint list for one UAV, and a KML
//! document of every UAV's track, its shots and the suspected defects for Google Earth.
//!
//! Each shot U0 recorded (`GET /missions/{id}/shots`) becomes one MAVLink waypoint
//! (`MAV_CMD_NAV_WAYPOINT`, facing the gimbal's aim) followed by its camera actions: point the
//! gimbal at the aim (`MAV_CMD_DO_SET_ROI_LOCATION`), zoom to the shot's focal length when it
//! changes (`MAV_CMD_SET_CAMERA_ZOOM`, 0 % of the range for f_min, 100 % for f_max), and take one
//! image (`MAV_CMD_IMAGE_START_CAPTURE`). Heights are metres above the mission's origin, which
//! the local frame's z measures (MAVLink's `MAV_FRAME_GLOBAL_RELATIVE_ALT` with the origin as
//! home's level, and KML's `relativeToGround` with the origin taken as ground level).

use std::fmt::Write as _;

use anyhow::{Result, bail};
use kestrel_core::MissionSpec;
use kestrel_core::Vec3;
use kestrel_core::geo::GeoOrigin;
use kestrel_server::mission_report::{FlaggedElement, esc};
use serde::Deserialize;

/// One shot as `GET /missions/{id}/shots` gives it.
#[derive(Deserialize)]
pub struct ShotView {
    /// Step it was taken in.
    pub(crate) step: i64,
    /// UAV index.
    pub(crate) uav: i64,
    /// Where the UAV stood, local metres.
    pub(crate) position: [f64; 3],
    /// Where its gimbal aimed, local metres.
    pub(crate) aim: [f64; 3],
    /// `fine` or `coarse`.
    pub(crate) resolution: String,
    /// Surface elements in view.
    pub(crate) elements: i64,
    /// For a shot of the planner's take-off plan (`kestrel plan`), not yet flown: the task point
    /// it surveys; `step` is then its place in the UAV's plan.
    #[serde(skip)]
    pub(crate) planned_task: Option<u32>,
}

/// Every shot of mission `id`.
pub async fn shots(rest: &kestrel_client::Rest, id: &str) -> Result<Vec<ShotView>> {
    #[derive(Deserialize)]
    struct List {
        shots: Vec<ShotView>,
    }
    let list: List = serde_json::from_value(rest.get_json(&format!("/missions/{id}/shots")).await?)
        .map_err(|e| anyhow::anyhow!("U0's shots do not parse: {e}"))?;
    Ok(list.shots)
}

/// MAVLink commands (common.xml) the plans use.
const NAV_WAYPOINT: u16 = 16;
const NAV_TAKEOFF: u16 = 22;
const DO_SET_ROI_LOCATION: u16 = 195;
const SET_CAMERA_ZOOM: u16 = 531;
const IMAGE_START_CAPTURE: u16 = 2000;
/// MAVLink frames: absolute (home), relative to home's altitude (waypoints), no position (actions).
const FRAME_GLOBAL: u8 = 0;
const FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;
const FRAME_MISSION: u8 = 2;
/// `ZOOM_TYPE_RANGE`: the zoom as a share of the lens's range, in percent.
const ZOOM_TYPE_RANGE: f64 = 2.0;

/// One mission item: a MAVLink command with its frame and seven parameters (NaN: unused).
struct Item {
    /// MAV_CMD.
    command: u16,
    /// MAV_FRAME.
    frame: u8,
    /// param1..4, then latitude, longitude and altitude (x, y, z).
    params: [f64; 7],
}

/// A position in WGS84 with its height above the origin.
#[derive(Clone, Copy)]
struct Place {
    lat: f64,
    lon: f64,
    /// Metres above the origin's level.
    height: f64,
}

fn place(origin: &GeoOrigin, local: [f64; 3]) -> Place {
    let g = origin.to_geodetic(&Vec3::from(local));
    Place { lat: g.lat_deg, lon: g.lon_deg, height: g.alt_m - origin.alt_m }
}

/// Heading from `from` to `to`, degrees clockwise from north (MAVLink's yaw).
fn heading(from: [f64; 3], to: [f64; 3]) -> f64 {
    let (east, north) = (to[0] - from[0], to[1] - from[1]);
    if east == 0.0 && north == 0.0 { 0.0 } else { east.atan2(north).to_degrees().rem_euclid(360.0) }
}

/// One UAV's shots as mission items: take-off, then per shot a waypoint and its camera actions.
fn items(origin: &GeoOrigin, shots: &[&ShotView]) -> Vec<Item> {
    let nan = f64::NAN;
    let mut out = Vec::with_capacity(1 + 4 * shots.len());
    if let Some(first) = shots.first() {
        let p = place(origin, first.position);
        out.push(Item {
            command: NAV_TAKEOFF,
            frame: FRAME_GLOBAL_RELATIVE_ALT,
            params: [0.0, 0.0, 0.0, nan, p.lat, p.lon, p.height],
        });
    }
    let mut zoom: Option<bool> = None;
    for (k, s) in shots.iter().enumerate() {
        let p = place(origin, s.position);
        let yaw = heading(s.position, s.aim);
        out.push(Item {
            command: NAV_WAYPOINT,
            frame: FRAME_GLOBAL_RELATIVE_ALT,
            params: [0.0, 0.0, 0.0, yaw, p.lat, p.lon, p.height],
        });
        let aim = place(origin, s.aim);
        out.push(Item {
            command: DO_SET_ROI_LOCATION,
            frame: FRAME_GLOBAL_RELATIVE_ALT,
            params: [0.0, nan, nan, nan, aim.lat, aim.lon, aim.height],
        });
        let fine = s.resolution == "fine";
        if zoom != Some(fine) {
            let percent = if fine { 100.0 } else { 0.0 };
            out.push(Item {
                command: SET_CAMERA_ZOOM,
                frame: FRAME_MISSION,
                params: [ZOOM_TYPE_RANGE, percent, nan, nan, 0.0, 0.0, nan],
            });
            zoom = Some(fine);
        }
        // Camera 0 (all), no interval, one image, its sequence number.
        out.push(Item {
            command: IMAGE_START_CAPTURE,
            frame: FRAME_MISSION,
            params: [0.0, 0.0, 1.0, (k + 1) as f64, 0.0, 0.0, nan],
        });
    }
    out
}

/// UAV `uav`'s shots, or an error naming `--uav` when the fleet has no such UAV.
fn shots_of<'a>(spec: &MissionSpec, shots: &'a [ShotView], uav: Option<u32>) -> Result<(usize, Vec<&'a ShotView>)> {
    let n = spec.uavs.len();
    let uav = match uav {
        Some(u) if (u as usize) < n => u as usize,
        Some(u) => bail!("--uav {u}: the mission has {n} UAVs, numbered 0 to {}", n - 1),
        None if n == 1 => 0,
        None => bail!("--uav: a flight plan is one UAV's; pick one of 0 to {} (the KML format holds them all)", n - 1),
    };
    Ok((uav, shots.iter().filter(|s| s.uav == uav as i64).collect()))
}

/// Home: the ground (the origin's level) below UAV `uav`'s start, which the waypoints' relative
/// heights count from.
fn home(origin: &GeoOrigin, spec: &MissionSpec, uav: usize) -> kestrel_core::geo::Geodetic {
    let start = spec.uavs[uav].start;
    origin.to_geodetic(&Vec3::new(start.x, start.y, 0.0))
}

/// A parameter as the `.plan` format writes it: NaN is JSON's null.
fn param(v: f64) -> serde_json::Value {
    if v.is_nan() { serde_json::Value::Null } else { serde_json::json!(v) }
}

/// A QGroundControl `.plan` file (JSON, mission version 2) of UAV `uav`'s flown route.
pub fn plan(spec: &MissionSpec, origin: &GeoOrigin, shots: &[ShotView], uav: Option<u32>) -> Result<String> {
    let (uav, mine) = shots_of(spec, shots, uav)?;
    let home = home(origin, spec, uav);
    let items: Vec<serde_json::Value> = items(origin, &mine)
        .iter()
        .enumerate()
        .map(|(k, it)| {
            let mut item = serde_json::json!({
                "type": "SimpleItem",
                "autoContinue": true,
                "command": it.command,
                "doJumpId": k + 1,
                "frame": it.frame,
                "params": it.params.iter().map(|&v| param(v)).collect::<Vec<_>>(),
            });
            if it.frame == FRAME_GLOBAL_RELATIVE_ALT {
                item["AMSLAltAboveTerrain"] = serde_json::Value::Null;
                item["Altitude"] = param(it.params[6]);
                item["AltitudeMode"] = serde_json::json!(1);
            }
            item
        })
        .collect();
    let doc = serde_json::json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            // MAV_AUTOPILOT_GENERIC on a MAV_TYPE_QUADROTOR.
            "firmwareType": 0,
            "vehicleType": 2,
            "cruiseSpeed": spec.uavs[uav].max_speed,
            "hoverSpeed": spec.uavs[uav].max_speed,
            "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_m],
            "items": items,
        },
        "geoFence": { "version": 2, "circles": [], "polygons": [] },
        "rallyPoints": { "version": 2, "points": [] },
    });
    Ok(serde_json::to_string_pretty(&doc)? + "\n")
}

/// A `QGC WPL 110` list of UAV `uav`'s flown route: home first (item 0, absolute altitude), then
/// the items, tab-separated as QGroundControl, Mission Planner and pymavlink read them.
pub fn wpl(spec: &MissionSpec, origin: &GeoOrigin, shots: &[ShotView], uav: Option<u32>) -> Result<String> {
    let (uav, mine) = shots_of(spec, shots, uav)?;
    let home = home(origin, spec, uav);
    let mut out = String::from("QGC WPL 110\n");
    let row = |out: &mut String, seq: usize, current: u8, frame: u8, command: u16, p: &[f64; 7]| {
        let v = |x: f64| if x.is_nan() { "0".to_string() } else { format!("{x}") };
        let _ = writeln!(
            out,
            "{seq}\t{current}\t{frame}\t{command}\t{}\t{}\t{}\t{}\t{:.8}\t{:.8}\t{:.3}\t1",
            v(p[0]),
            v(p[1]),
            v(p[2]),
            v(p[3]),
            p[4],
            p[5],
            if p[6].is_nan() { 0.0 } else { p[6] },
        );
    };
    row(&mut out, 0, 1, FRAME_GLOBAL, NAV_WAYPOINT, &[0.0, 0.0, 0.0, 0.0, home.lat_deg, home.lon_deg, home.alt_m]);
    for (k, it) in items(origin, &mine).iter().enumerate() {
        row(&mut out, k + 1, 0, it.frame, it.command, &it.params);
    }
    Ok(out)
}

/// KML coordinates: longitude, latitude, height.
fn coords(p: Place) -> String {
    format!("{:.8},{:.8},{:.3}", p.lon, p.lat, p.height)
}

/// A KML 2.2 document: per UAV a folder with its track (a LineString from its start through
/// every shot) and one Point per shot; and a folder of the suspected defects U0 flagged.
pub fn kml(id: &str, spec: &MissionSpec, origin: &GeoOrigin, shots: &[ShotView], flagged: &[FlaggedElement]) -> String {
    let mut out = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n",
    );
    let _ = writeln!(out, "<name>{}</name>", esc(&format!("{} ({id})", spec.name)));
    out += "<Style id=\"coarse\"><IconStyle><color>ffffaa00</color><scale>0.6</scale></IconStyle></Style>\n";
    out += "<Style id=\"fine\"><IconStyle><color>ff00aaff</color><scale>0.8</scale></IconStyle></Style>\n";
    out += "<Style id=\"defect\"><IconStyle><color>ff0000ff</color><scale>1.1</scale></IconStyle></Style>\n";
    for (i, u) in spec.uavs.iter().enumerate() {
        let mine: Vec<&ShotView> = shots.iter().filter(|s| s.uav == i as i64).collect();
        let _ = writeln!(out, "<Folder><name>UAV {i}</name>");
        let mut line = vec![coords(place(origin, [u.start.x, u.start.y, u.start.z]))];
        line.extend(mine.iter().map(|s| coords(place(origin, s.position))));
        let _ = writeln!(
            out,
            "<Placemark><name>UAV {i} track</name><LineString><altitudeMode>relativeToGround</altitudeMode>\
             <coordinates>{}</coordinates></LineString></Placemark>",
            line.join(" ")
        );
        for s in &mine {
            let (name, description) = match s.planned_task {
                Some(j) => {
                    (format!("UAV {i} planned shot {}", s.step + 1), format!("survey of task point {j}, coarse image"))
                }
                None => (
                    format!("UAV {i} shot at step {}", s.step),
                    format!("{} image, {} elements in view", s.resolution, s.elements),
                ),
            };
            let _ = writeln!(
                out,
                "<Placemark><name>{}</name><description>{}</description><styleUrl>#{}</styleUrl>\
                 <Point><altitudeMode>relativeToGround</altitudeMode><coordinates>{}</coordinates></Point></Placemark>",
                esc(&name),
                esc(&description),
                if s.resolution == "fine" { "fine" } else { "coarse" },
                coords(place(origin, s.position)),
            );
        }
        out += "</Folder>\n";
    }
    out += "<Folder><name>Suspected defects</name>\n";
    let grids: Vec<kestrel_core::sphere::SphereGrid> =
        spec.task_points.iter().map(kestrel_core::sphere::SphereGrid::new).collect();
    for f in flagged {
        let Some(grid) = grids.get(f.task as usize).filter(|g| (f.element as usize) < g.len()) else { continue };
        let p = grid.point(f.element as usize);
        let class = f.identified.as_deref().unwrap_or("unscored");
        let _ = writeln!(
            out,
            "<Placemark><name>{}</name><description>task point {}, element {} (band {}, sector {}): {} {}, weight {:.2}, Q_final {:.2}</description>\
             <styleUrl>#defect</styleUrl><Point><altitudeMode>relativeToGround</altitudeMode><coordinates>{}</coordinates></Point></Placemark>",
            esc(class),
            f.task,
            f.element,
            f.band,
            f.sector,
            esc(&f.class),
            f.confidence.map_or(String::new(), |c| format!("confidence {c:.2}")),
            f.weight,
            f.q_final,
            coords(place(origin, [p.x, p.y, p.z])),
        );
    }
    out += "</Folder>\n</Document>\n</kml>\n";
    out
}
