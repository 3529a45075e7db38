//! Data that peers read: task points imported from GeoJSON, a mission flown on them, and its
//! defects and detections exported as GeoJSON and CSV, checked with geojson-pydantic (the model
//! and its JSON Schema) and PROJ, and the data set's data.yaml resolved as Ultralytics does, from
//! another folder.

use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

use crate::harness::*;

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// `tests/python/interchange_check.py` on `file`, run from `cwd`; its JSON line.
fn check(what: &str, file: &Path, cwd: &Path) -> serde_json::Value {
    let o = Command::new(venv().join("bin/python"))
        .arg(repo().join("tests/python/interchange_check.py"))
        .args([what, file.to_str().unwrap()])
        .current_dir(cwd)
        .output()
        .expect("python");
    assert!(o.status.success(), "interchange_check {what}: {}", text(&o));
    serde_json::from_slice(&o.stdout).expect("a JSON line")
}

const SITES: &str = r#"{"type": "FeatureCollection", "features": [
  {"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.5417, 47.3769, 420.0]}, "properties": {"name": "pylon A", "radius_m": 9}},
  {"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.5440, 47.3781, 455.0]}, "properties": {"name": "pylon B"}},
  {"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.5398, 47.3790, 430.0]}, "properties": {"name": "mast", "radius_m": 7}}
]}"#;

#[tokio::test(flavor = "multi_thread")]
async fn geojson_sites_fly_and_export_as_geojson_and_csv_that_peers_read() {
    let dir = temp_dir("interchange");
    std::fs::write(dir.join("sites.geojson"), SITES).unwrap();
    let o = kestrel()
        .args(["scenario", "--preset", "small", "--seed", "5", "--sites"])
        .arg(dir.join("sites.geojson"))
        .arg("--out")
        .arg(dir.join("mission.json"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let spec: kestrel_core::MissionSpec =
        serde_json::from_str(&std::fs::read_to_string(dir.join("mission.json")).unwrap()).unwrap();
    let origin = spec.origin.expect("the spec carries its origin");
    assert_eq!(spec.task_points.len(), 3);
    let b = origin.to_geodetic(&spec.task_points[1].center);
    assert!((b.lon_deg - 8.5440).abs() < 1e-9 && (b.lat_deg - 47.3781).abs() < 1e-9 && (b.alt_m - 455.0).abs() < 1e-6);

    let server = Server::start(&dir, 3000);
    let _w = Worker::start(&server, 4, "w1");
    let rest = server.rest();
    let body = serde_json::json!({ "spec": spec, "lockstep": true });
    let m = create_mission(&rest, &body).await.expect("submitted");
    let done = wait_for(&rest, &m.id, Duration::from_secs(180), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let elements = rest.get_json(&format!("/missions/{}/elements", m.id)).await.unwrap();
    let suspected = elements["elements"].as_array().unwrap().iter().filter(|e| e["suspected"] == true).count();
    assert!(suspected > 0, "nothing suspected: nothing to export");

    let export = |format: &str, out: &Path, extra: &[&str]| {
        kestrel()
            .args(["mission", "export", &m.id, "--format", format, "--http", &server.http, "--out"])
            .arg(out)
            .args(extra)
            .env("KESTREL_TOKEN", &server.tokens.viewer)
            .output()
            .unwrap()
    };
    let geojson = dir.join("mission.geojson");
    let o = export("geojson", &geojson, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let found = check("geojson", &geojson, &dir);
    assert_eq!(found["kinds"]["detection"].as_u64(), Some(done.detections), "{found}");
    assert_eq!(found["kinds"]["defect"].as_u64(), Some(suspected as u64), "{found}");
    // Every defect sits on its site's sphere: within its radius (and a little) of the site.
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&geojson).unwrap()).unwrap();
    for f in doc["features"].as_array().unwrap() {
        let p = &f["properties"];
        let t = &spec.task_points[p["task"].as_u64().unwrap() as usize];
        let at =
            kestrel_core::Vec3::new(p["x_m"].as_f64().unwrap(), p["y_m"].as_f64().unwrap(), p["z_m"].as_f64().unwrap());
        assert!(((at - t.center).norm() - t.radius).abs() < 1e-6, "{f}");
    }

    let csv = dir.join("mission.csv");
    let o = export("csv", &csv, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    for column in ["kind", "task", "element", "class", "c_coarse", "x_m", "lat_deg", "lon_deg", "alt_m"] {
        assert!(header.iter().any(|h| h == column), "{column} not in {header:?}");
    }
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len() as u64, done.detections + suspected as u64);
    let lat = header.iter().position(|h| h == "lat_deg").unwrap();
    assert!(rows.iter().all(|r| r[lat].parse::<f64>().is_ok_and(|v| (v - 47.378).abs() < 0.01)));

    // A mission without an origin: CSV without WGS84 columns filled, GeoJSON refused with the fix.
    let plain = submit(&rest, "small", 6, false).await;
    wait_for(&rest, &plain.id, Duration::from_secs(60), |m| m.detections > 0).await;
    let o = kestrel()
        .args(["mission", "export", &plain.id, "--format", "csv", "--http", &server.http])
        .env("KESTREL_TOKEN", &server.tokens.viewer)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let mut reader = csv::Reader::from_reader(o.stdout.as_slice());
    let lat = reader.headers().unwrap().iter().position(|h| h == "lat_deg").unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert!(!rows.is_empty() && rows.iter().all(|r| r[lat].is_empty()), "no WGS84 without an origin");
    let o = kestrel()
        .args(["mission", "export", &plain.id, "--format", "geojson", "--http", &server.http])
        .env("KESTREL_TOKEN", &server.tokens.viewer)
        .output()
        .unwrap();
    assert!(!o.status.success() && text(&o).contains("--origin LAT,LON,ALT"), "{}", text(&o));
    let o = kestrel()
        .args(["mission", "export", &plain.id, "--format", "geojson", "--http", &server.http])
        .args(["--origin", "-33.86,151.21,20", "--out"])
        .arg(dir.join("plain.geojson"))
        .env("KESTREL_TOKEN", &server.tokens.viewer)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    check("geojson", &dir.join("plain.geojson"), &dir);
    let o = kestrel()
        .args(["mission", "export", &plain.id, "--format", "geojson", "--origin", "95,8,0", "--http", &server.http])
        .output()
        .unwrap();
    assert!(!o.status.success() && text(&o).contains("origin.lat_deg"), "{}", text(&o));
}

#[test]
fn the_data_set_resolves_as_ultralytics_resolves_it_from_any_folder() {
    let dir = temp_dir("data-yaml");
    let o =
        kestrel().args(["dataset", "--images", "10", "--seed", "2", "--out", "ds"]).current_dir(&dir).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    // From a folder that is neither the data set's nor its parent.
    let elsewhere = dir.join("somewhere/else");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let found = check("data-yaml", &dir.join("ds/data.yaml"), &elsewhere);
    assert_eq!(found["names"], serde_json::json!(["crack", "corrosion", "loosening", "deformation"]), "{found}");
    assert_eq!(found["images"], serde_json::json!({"train": 8, "val": 2}), "{found}");
}

#[tokio::test(flavor = "multi_thread")]
async fn flown_routes_export_as_flight_plans_that_ground_station_readers_load() {
    let dir = temp_dir("flight-plans");
    let server = Server::start(&dir, 3000);
    let _w = Worker::start(&server, 4, "w1");
    let rest = server.rest();
    let m = submit(&rest, "small", 21, true).await;
    let done = wait_for(&rest, &m.id, Duration::from_secs(180), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let metrics: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();
    let shots = rest.get_json(&format!("/missions/{}/shots", m.id)).await.unwrap();
    let shots = shots["shots"].as_array().unwrap().clone();
    assert_eq!(shots.len() as u32, metrics.shots, "one row per image the metrics count");
    let spec = kestrel_core::Preset::Small.generate(21);
    let origin = "47.3769,8.5417,408";

    let export = |format: &str, out: &Path, extra: &[&str]| {
        kestrel()
            .args(["mission", "export", &m.id, "--format", format, "--origin", origin, "--http", &server.http, "--out"])
            .arg(out)
            .args(extra)
            .env("KESTREL_TOKEN", &server.tokens.viewer)
            .output()
            .unwrap()
    };
    let mut fine_total = 0;
    for uav in 0..spec.uavs.len() {
        let mine: Vec<&serde_json::Value> = shots.iter().filter(|s| s["uav"] == uav).collect();
        let fine = mine.iter().filter(|s| s["resolution"] == "fine").count();
        fine_total += fine;
        let (plan, wpl) = (dir.join(format!("uav{uav}.plan")), dir.join(format!("uav{uav}.waypoints")));
        let o = export("plan", &plan, &["--uav", &uav.to_string()]);
        assert!(o.status.success(), "{}", text(&o));
        let o = export("wpl", &wpl, &["--uav", &uav.to_string()]);
        assert!(o.status.success(), "{}", text(&o));
        // pymavlink loads the list; the .plan holds the same items after its home, and MAVSDK's
        // QGroundControl importer reads them all.
        let read = check("wpl", &wpl, &dir);
        let from_plan = check("plan", &plan, &dir);
        for found in [&read, &from_plan, &from_plan["mavsdk"]] {
            assert_eq!(found["commands"]["16"].as_u64(), Some(mine.len() as u64), "a waypoint per shot: {found}");
            assert_eq!(found["commands"]["2000"].as_u64(), Some(mine.len() as u64), "an image per shot: {found}");
            assert_eq!(found["commands"]["195"].as_u64(), Some(mine.len() as u64), "the gimbal aimed: {found}");
            assert_eq!(found["commands"]["22"].as_u64(), Some(1), "one take-off: {found}");
        }
        assert_eq!(read["count"].as_u64(), from_plan["count"].as_u64().map(|n| n + 1), "{read} {from_plan}");
        assert_eq!(read["waypoints"].as_array().unwrap().len(), mine.len());
        // Home is on the ground below the UAV's start: the origin's level, from which the
        // waypoints' relative heights count.
        for home in [&read["home"], &from_plan["home"]] {
            assert!((home[2].as_f64().unwrap() - 408.0).abs() < 0.1, "{home}");
        }
        for (w, p) in read["waypoints"].as_array().unwrap().iter().zip(from_plan["waypoints"].as_array().unwrap()) {
            // The list rounds to 8 decimals of a degree (1 mm) and to 1 mm of height.
            for (k, tolerance) in [1e-7, 1e-7, 1e-3].into_iter().enumerate() {
                assert!((w[k].as_f64().unwrap() - p[k].as_f64().unwrap()).abs() < tolerance, "{w} {p}");
            }
            assert!((w[0].as_f64().unwrap() - 47.3769).abs() < 0.01 && (w[1].as_f64().unwrap() - 8.5417).abs() < 0.01);
        }
        // A waypoint's height is the shot's height above the origin: its local z, and a few
        // centimetres of the Earth's curvature this far (under a kilometre) from the origin.
        if let (Some(w), Some(s)) = (read["waypoints"].as_array().unwrap().first(), mine.first()) {
            let z = s["position"][2].as_f64().unwrap();
            assert!((w[2].as_f64().unwrap() - z).abs() < 0.1, "{w} vs {s}");
        }
    }
    assert!(fine_total > 0, "the mission took fine images");

    // KML: a folder per UAV with its track and a point per shot, and the suspected defects.
    let kml = dir.join("mission.kml");
    let o = export("kml", &kml, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let found = check("kml", &kml, &dir);
    for uav in 0..spec.uavs.len() {
        let mine = shots.iter().filter(|s| s["uav"] == uav).count() as u64;
        let folder = &found["folders"][format!("UAV {uav}")];
        assert_eq!(folder["Point"].as_u64().unwrap_or(0), mine, "{found}");
        assert_eq!(folder["LineString"].as_u64(), Some(1), "{found}");
    }
    let elements = rest.get_json(&format!("/missions/{}/elements", m.id)).await.unwrap();
    let suspected = elements["elements"].as_array().unwrap().iter().filter(|e| e["suspected"] == true).count();
    assert_eq!(found["folders"]["Suspected defects"]["Point"].as_u64(), Some(suspected as u64), "{found}");

    // A plan is one UAV's: without --uav, or with one the fleet lacks, it says so; without an
    // origin it asks for one.
    let o = export("plan", &dir.join("x.plan"), &[]);
    assert!(!o.status.success() && text(&o).contains("--uav"), "{}", text(&o));
    let o = export("wpl", &dir.join("x.wpl"), &["--uav", "9"]);
    assert!(!o.status.success() && text(&o).contains("--uav 9"), "{}", text(&o));
    let o = kestrel()
        .args(["mission", "export", &m.id, "--format", "kml", "--http", &server.http])
        .env("KESTREL_TOKEN", &server.tokens.viewer)
        .output()
        .unwrap();
    assert!(!o.status.success() && text(&o).contains("--origin LAT,LON,ALT"), "{}", text(&o));
}

#[test]
fn the_take_off_plan_exports_as_flight_plans_too() {
    let dir = temp_dir("take-off-plan");
    let mut env = kestrel_core::Environment::new(
        kestrel_core::Preset::Small.generate(21),
        kestrel_core::eval::Method::Planner.options(),
    )
    .unwrap();
    env.reset(21);
    let planned = env.planned_surveys();
    let plan = |format: &str, out: &Path, extra: &[&str]| {
        kestrel()
            .args(["plan", "--scenario", "small", "--seed", "21", "--origin", "47.3769,8.5417,408", "--format", format])
            .arg("--out")
            .arg(out)
            .args(extra)
            .output()
            .unwrap()
    };
    for (uav, tour) in planned.iter().enumerate() {
        let wpl = dir.join(format!("plan{uav}.waypoints"));
        let o = plan("wpl", &wpl, &["--uav", &uav.to_string()]);
        assert!(o.status.success(), "{}", text(&o));
        let read = check("wpl", &wpl, &dir);
        assert_eq!(read["commands"]["16"].as_u64(), Some(tour.len() as u64), "a waypoint per planned shot: {read}");
        let qgc = dir.join(format!("plan{uav}.plan"));
        let o = plan("plan", &qgc, &["--uav", &uav.to_string()]);
        assert!(o.status.success(), "{}", text(&o));
        let found = check("plan", &qgc, &dir);
        assert_eq!(found["commands"]["2000"].as_u64(), Some(tour.len() as u64), "{found}");
        assert_eq!(found["mavsdk"]["commands"]["16"].as_u64(), Some(tour.len() as u64), "MAVSDK imports it: {found}");
    }
    let kml = dir.join("plan.kml");
    let o = plan("kml", &kml, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let found = check("kml", &kml, &dir);
    for (uav, tour) in planned.iter().enumerate() {
        assert_eq!(found["folders"][format!("UAV {uav}")]["Point"].as_u64(), Some(tour.len() as u64), "{found}");
    }
    let o = kestrel().args(["plan", "--scenario", "small", "--format", "kml"]).output().unwrap();
    assert!(!o.status.success() && text(&o).contains("--origin"), "{}", text(&o));
}
