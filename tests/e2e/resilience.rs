//! Failures: a worker SIGKILLed mid-mission, U0 SIGKILLed and restarted mid-mission. Either way
//! the mission finishes with exactly the in-process metrics and every detection stored once.

use std::time::Duration;

use kestrel_core::Preset;

use crate::harness::*;

#[tokio::test(flavor = "multi_thread")]
async fn a_killed_workers_leases_expire_and_another_worker_finishes_the_mission() {
    let dir = temp_dir("worker-kill");
    let server = Server::start(&dir, 600);
    let mut doomed = Worker::start(&server, 8, "doomed");
    let rest = server.rest();
    let m = submit(&rest, "small", 33, true).await;
    wait_for(&rest, &m.id, Duration::from_secs(60), |m| m.step >= 40).await;
    doomed.kill();
    let _rescuer = Worker::start(&server, 8, "rescuer");
    let done = wait_for(&rest, &m.id, Duration::from_secs(120), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed);
    let (expected, expected_detections) = in_process(Preset::Small, 33);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics).unwrap();
    assert_eq!(got, expected);
    let stored = stored_detections(server.db(), &m.id).await;
    assert_eq!(stored as u64, expected_detections, "no detection lost or stored twice");
    let log = server.log_text();
    assert!(log.contains("lease expired"), "the doomed worker's leases should have expired");
}

#[tokio::test(flavor = "multi_thread")]
async fn u0_killed_and_restarted_resumes_the_mission_to_completion() {
    restart_mid_mission("server-kill", 1).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn u0_restarted_from_an_older_snapshot_replays_the_steps_since_exactly() {
    restart_mid_mission("server-kill-replay", 7).await;
}

async fn restart_mid_mission(name: &str, snapshot_every: u32) {
    let dir = temp_dir(name);
    let mut server = Server::builder(&dir, 1000).snapshot_every(snapshot_every).start();
    let _w = Worker::start(&server, 8, "steady");
    let m = submit(&server.rest(), "small", 44, true).await;
    let before = wait_for(&server.rest(), &m.id, Duration::from_secs(60), |m| m.step >= 50).await;
    server.kill_and_restart();
    let done = wait_for(&server.rest(), &m.id, Duration::from_secs(120), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed);
    assert!(done.step > before.step);
    let (expected, expected_detections) = in_process(Preset::Small, 44);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics).unwrap();
    assert_eq!(got, expected, "the resumed mission must end exactly as an uninterrupted one");
    let stored = stored_detections(server.db(), &m.id).await;
    assert_eq!(stored as u64, expected_detections, "no detection lost or stored twice across the restart");
    let log = server.log_text();
    let resumed = log.lines().find(|l| l.contains("mission resumed")).expect("the restarted U0 resumed the mission");
    let step: u32 = resumed
        .split("step=")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .expect("step");
    assert_eq!(step % snapshot_every, 0, "resumed from the last snapshot: {resumed}");
    assert!(step + snapshot_every > 50, "the mission had passed step 50 before the kill: {resumed}");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_job_whose_worker_dies_is_restarted_by_another_and_succeeds() {
    let dir = temp_dir("job-kill");
    let server = Server::start(&dir, 600);
    let mut doomed = Worker::start(&server, 1, "doomed");
    let rest = server.rest();
    let spec = serde_json::json!({ "scenario": "small", "method": "greedy-fine", "episodes": 60, "seed": 7 });
    let job = rest.post_json("/jobs", &serde_json::json!({ "kind": "eval", "spec": spec })).await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    let start = std::time::Instant::now();
    loop {
        let m = rest.get_json(&format!("/jobs/{id}/metrics")).await.unwrap();
        if !m["metrics"].as_array().unwrap().is_empty() {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "the job never reported");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let first_worker = rest.get_json(&format!("/jobs/{id}")).await.unwrap()["worker_id"].clone();
    assert!(first_worker.is_string());
    doomed.kill();
    let _rescuer = Worker::start(&server, 1, "rescuer");
    let done = wait_job(&rest, &id, Duration::from_secs(180)).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_ne!(done["worker_id"], first_worker, "a second worker finished it");
    let steps: std::collections::BTreeSet<i64> =
        rest.get_json(&format!("/jobs/{id}/metrics")).await.unwrap()["metrics"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["step"].as_i64().unwrap())
            .collect();
    assert_eq!(steps, (0..60).collect(), "every episode reported once");
}
