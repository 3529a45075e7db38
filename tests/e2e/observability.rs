//! `/metrics` from outside: Prometheus' own checker accepts a scrape taken mid-mission, the
//! counters move as the mission and a job run, and they agree with what the store holds.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Duration;

use kestrel_core::Preset;

use crate::harness::*;

/// `GET /metrics` with `token`: the status and the body.
async fn scrape(server: &Server, token: Option<&str>) -> (u16, String) {
    let mut req = reqwest::Client::new().get(format!("{}/metrics", server.http));
    if let Some(t) = token {
        req = req.bearer_auth(t);
    }
    let r = req.send().await.expect("U0 answers /metrics");
    (r.status().as_u16(), r.text().await.expect("a body"))
}

/// The value of the sample `series` (a name, with its labels as exposed), if present.
fn sample(text: &str, series: &str) -> Option<f64> {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .find_map(|l| l.strip_prefix(series).and_then(|rest| rest.strip_prefix(' ')))
        .and_then(|v| v.trim().parse().ok())
}

/// Runs `promtool check metrics` on `text`; panics with its findings unless it accepts it.
fn promtool_accepts(text: &str) {
    let mut child = Command::new("promtool")
        .args(["check", "metrics"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("promtool (Debian's prometheus package; tests/setup.sh installs it)");
    child.stdin.take().expect("stdin").write_all(text.as_bytes()).expect("write the scrape");
    let out = child.wait_with_output().expect("promtool ran");
    assert!(
        out.status.success(),
        "promtool check metrics refused the scrape:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn metrics_pass_promtool_mid_mission_and_the_counters_follow_the_mission() {
    let dir = temp_dir("metrics");
    let server = Server::start(&dir, 3000);
    let _w1 = Worker::start(&server, 2, "m1");
    let _w2 = Worker::start(&server, 2, "m2");
    let rest = server.rest();

    let (status, body) = scrape(&server, None).await;
    assert_eq!(status, 401, "/metrics needs a token: {body}");

    let m = submit(&rest, "small", 31, true).await;
    wait_for(&rest, &m.id, Duration::from_secs(120), |m| m.step >= 20 || m.status.is_terminal()).await;
    let (status, mid) = scrape(&server, Some(&server.tokens.viewer)).await;
    assert_eq!(status, 200, "{mid}");
    promtool_accepts(&mid);
    assert_eq!(sample(&mid, "kestrel_missions{status=\"running\"}"), Some(1.0), "{mid}");
    assert!(sample(&mid, "kestrel_workers_connected").unwrap_or(0.0) >= 2.0, "{mid}");
    assert!(sample(&mid, "kestrel_uav_leases").unwrap_or(0.0) >= 1.0, "{mid}");
    let steps_mid = sample(&mid, "kestrel_mission_steps_total").expect("steps counted");
    let detections_mid = sample(&mid, "kestrel_detections_ingested_total").expect("detections counted");
    assert!(steps_mid >= 20.0 && detections_mid > 0.0, "{mid}");

    let done = wait_for(&rest, &m.id, Duration::from_secs(120), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let job = rest
        .post_json(
            "/jobs",
            &serde_json::json!({ "kind": "eval", "spec": { "scenario": "small", "method": "greedy-fine", "episodes": 2, "seed": 60 } }),
        )
        .await
        .unwrap();
    let j = wait_job(&rest, job["id"].as_str().unwrap(), Duration::from_secs(120)).await;
    assert_eq!(j["status"], "succeeded", "{j}");

    let (_, end) = scrape(&server, Some(&server.tokens.operator)).await;
    promtool_accepts(&end);
    let (expected, expected_detections) = in_process(Preset::Small, 31);
    let got = |series: &str| sample(&end, series).unwrap_or_else(|| panic!("{series} missing:\n{end}"));
    // Every counter moved, and by what the mission did (this U0 saw all of it).
    assert!(got("kestrel_mission_steps_total") > steps_mid);
    assert_eq!(got("kestrel_mission_steps_total"), f64::from(expected.steps));
    assert_eq!(got("kestrel_detections_ingested_total"), expected_detections as f64);
    assert_eq!(got("kestrel_detections_ingested_total"), stored_detections(server.db(), &m.id).await as f64);
    assert_eq!(got("kestrel_screening_confidence_count"), expected_detections as f64);
    assert_eq!(got("kestrel_fine_tasks_created_total"), f64::from(expected.fine_tasks));
    assert_eq!(got("kestrel_fine_tasks_completed_total"), f64::from(expected.fine_completed));
    assert_eq!(got("kestrel_fine_tasks_expired_total"), f64::from(expected.fine_expired));
    assert!((got("kestrel_uplink_data_total") - expected.total_bandwidth).abs() < 1e-6 * expected.total_bandwidth);
    assert!((got("kestrel_energy_used_total") - expected.energy_used).abs() < 1e-6 * expected.energy_used);
    assert_eq!(got("kestrel_missions{status=\"running\"}"), 0.0);
    assert_eq!(got("kestrel_missions{status=\"completed\"}"), 1.0);
    assert_eq!(got("kestrel_jobs{status=\"succeeded\"}"), 1.0);
    assert_eq!(got("kestrel_job_episodes_total{kind=\"eval\"}"), 2.0);
    assert!(got("kestrel_job_steps_total{kind=\"eval\"}") > 0.0);
    // Latencies by route template and gRPC method, never by id.
    assert!(
        got("kestrel_http_request_duration_seconds_count{method=\"GET\",route=\"/missions/{id}\",status=\"200\"}")
            > 0.0
    );
    assert!(got("kestrel_grpc_request_duration_seconds_count{method=\"/kestrel.v1.AgentService/Register\"}") > 0.0);
    assert!(!end.contains(&m.id), "a mission id became a label");
}
