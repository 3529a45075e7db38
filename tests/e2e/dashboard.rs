//! The dashboard from a real browser: headless Chromium (Debian's package) against a U0 with a
//! paper-default mission in flight and a training job running. `tests/python/dashboard_check.py`
//! drives it with Playwright; its screenshots land in `target/e2e-screenshots/`.

use std::process::Command;
use std::time::Duration;

use crate::harness::*;

#[tokio::test(flavor = "multi_thread")]
async fn the_dashboard_shows_the_fleet_moving_the_sphere_grid_and_a_growing_curve_with_no_console_error() {
    let dir = temp_dir("dashboard");
    // 2 s a step: the 342-step mission lasts over 11 minutes, so it is still in flight while the
    // browser looks even on a loaded CI machine, where Chromium has taken 5 minutes over the pages
    // (at 300 ms a step the mission ended before the browser reached the map, which then never moved).
    let server = Server::builder(&dir, 3000).args(&["--step-interval-ms", "2000"]).start();
    let _w: Vec<Worker> = (0..3).map(|i| Worker::start(&server, 3, &format!("w{i}"))).collect();
    let rest = server.rest();
    let m = submit(&rest, "paper-default", 1000, true).await;
    // A screened survey image first, so the sphere view has a cell with a picture to click.
    wait_for(&rest, &m.id, Duration::from_secs(120), |m| m.detections > 0).await;
    let spec = serde_json::json!({ "algo": "maddpg", "scenario": "simple_spread", "seed": 3, "episodes": 100000 });
    let job = rest.post_json("/jobs", &serde_json::json!({ "kind": "train", "spec": spec })).await.unwrap();
    let job = job["id"].as_str().unwrap().to_string();

    let shots = repo().join("target/e2e-screenshots");
    let o = Command::new(venv().join("bin/python"))
        .arg(repo().join("tests/python/dashboard_check.py"))
        .args([&server.http, &server.tokens.viewer, &m.id, &job])
        .arg(&shots)
        .output()
        .expect("python");
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "dashboard_check: {text}");
    let seen: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|_| panic!("{text}"));
    // The mission was in flight the whole time (else a still map says nothing of the dashboard).
    assert_eq!(rest.mission(&m.id).await.unwrap().status, kestrel_client::MissionStatus::Running, "{seen}");
    assert_eq!(seen["console_errors"], serde_json::json!([]), "{seen}");
    assert_eq!(seen["token_left_in_address"], false, "{seen}");
    let spec = kestrel_core::Preset::PaperDefault.generate(1000);
    assert_eq!(seen["uavs_on_map"].as_u64(), Some(spec.uavs.len() as u64), "{seen}");
    assert_eq!(seen["map_uavs_attr"].as_u64(), Some(spec.uavs.len() as u64), "{seen}");
    assert_eq!(seen["task_points_on_map"].as_u64(), Some(spec.task_points.len() as u64), "{seen}");
    assert_eq!(seen["map_moved"], true, "{seen}");
    assert_eq!(seen["queue_heading"], 1, "{seen}");
    let task = &spec.task_points[seen["sphere_task"].as_u64().unwrap() as usize];
    let cells = u64::from(task.bands * task.sectors);
    assert!(seen["sphere_detection_rows"].as_u64() > Some(0), "an imaged task point lists its detections: {seen}");
    assert_eq!(seen["grid_cells"].as_u64(), Some(cells), "{seen}");
    assert_eq!(seen["grid_cells_attr"].as_u64(), Some(cells), "{seen}");
    assert_eq!(seen["picture"]["width"].as_u64(), Some(256), "a clicked cell shows its picture: {seen}");
    assert!(["best", "coarse"].contains(&seen["picture"]["view"].as_str().unwrap_or("")), "{seen}");
    let points = seen["curve_points"].as_array().unwrap();
    assert!(points[1].as_u64() > points[0].as_u64(), "the reward curve grew between polls: {seen}");
    for page in ["missions", "mission", "sphere", "job"] {
        assert!(shots.join(format!("{page}.png")).is_file(), "{page}.png");
    }
}
