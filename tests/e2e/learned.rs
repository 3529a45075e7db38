//! Missions flown by a learned policy: workers load it from their policies folder, pick it for
//! the mission's fleet and act for each leased UAV from its local observation alone; the result
//! equals the same policy run in-process. `kestrel report` and `kestrel eval` read it too.

use std::time::Duration;

use kestrel_core::Preset;
use kestrel_core::eval::{Scenario, evaluate_policy};
use kestrel_core::policy_name::Learner;
use kestrel_learn::policy::LearnedPolicy;

use crate::harness::{Server, Worker, create_mission, kestrel, temp_dir, wait_for, wait_job};

/// Trains MADDPG-Fine on `small` for two episodes and lays its policy and curve out as shipped.
fn train_small(dir: &std::path::Path) -> std::path::PathBuf {
    let run = dir.join("run");
    let out = kestrel()
        .args(["train", "--algo", "maddpg", "--scenario", "small", "--seed", "9", "--episodes", "2", "--quiet"])
        .arg("--out")
        .arg(&run)
        .output()
        .expect("run kestrel train");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let policies = dir.join("policies");
    std::fs::create_dir_all(&policies).unwrap();
    std::fs::copy(run.join("policy.safetensors"), policies.join("maddpg-small.safetensors")).unwrap();
    std::fs::copy(run.join("metrics.jsonl"), policies.join("maddpg-small.metrics.jsonl")).unwrap();
    policies
}

#[tokio::test(flavor = "multi_thread")]
async fn workers_fly_a_learned_policy_decentralised_and_match_in_process() {
    let dir = temp_dir("learned-mission");
    let policies = train_small(&dir);
    let server = Server::start(&dir, 2000);
    // Three UAVs over two workers: each acts only for the UAVs it holds.
    let _a = Worker::start_with_policies(&server, 2, "a", Some(&policies));
    let _b = Worker::start_with_policies(&server, 2, "b", Some(&policies));
    let rest = server.rest();
    let body = serde_json::json!({ "preset": { "name": "small", "seed": 1000 }, "seed": 1000, "policy": "maddpg", "lockstep": true });
    let mission = create_mission(&rest, &body).await.expect("U0 accepts a maddpg mission");
    let done = wait_for(&rest, &mission.id, Duration::from_secs(120), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let remote: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();

    let mut policy = LearnedPolicy::load_for_missions(&policies.join("maddpg-small.safetensors")).unwrap();
    let local = evaluate_policy(
        &Scenario::Preset(Preset::Small),
        "maddpg",
        Learner::Maddpg.env_options(),
        &mut policy,
        1,
        1000,
        Box::new(kestrel_core::surrogate::CalibratedSurrogate::embedded()),
        (),
    )
    .unwrap();
    assert_eq!(remote, local.episodes[0], "lockstep over two workers equals in-process");

    // The same folder feeds `kestrel report`: MADDPG-Fine is evaluated and its curve drawn.
    let report = dir.join("report");
    let out = kestrel()
        .args(["report", "--episodes", "2", "--scenarios", "small", "--quiet"])
        .arg("--policies")
        .arg(&policies)
        .arg("--out")
        .arg(&report)
        .output()
        .expect("run kestrel report");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(report.join("summary.csv")).unwrap();
    assert!(csv.lines().any(|l| l.starts_with("small,maddpg,completion_time,2,")), "{csv}");
    let curves = std::fs::read_to_string(report.join("curves.csv")).unwrap();
    assert_eq!(curves.lines().count(), 1 + 2, "{curves}");
}

#[tokio::test(flavor = "multi_thread")]
async fn unknown_policies_are_refused_by_name() {
    let dir = temp_dir("learned-bad");
    let server = Server::start(&dir, 2000);
    let rest = server.rest();
    let body = serde_json::json!({ "preset": { "name": "small", "seed": 1 }, "policy": "ppo" });
    let err = create_mission(&rest, &body).await.unwrap_err().to_string();
    assert!(err.contains("policy") && err.contains("maddpg"), "{err}");
    // Centralized-DDPG's joint actor cannot be flown UAV by UAV: refused, not left waiting.
    let body = serde_json::json!({ "preset": { "name": "small", "seed": 1 }, "policy": "cddpg" });
    let err = rest.create_mission(&body, None).await.unwrap_err().to_string();
    assert!(err.contains("policy") && err.contains("every UAV"), "{err}");
    // A report over seeds that training uses is refused, naming the field.
    let out = kestrel().args(["report", "--seed", "4294967290", "--quiet"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("seed"));
}

#[tokio::test(flavor = "multi_thread")]
async fn a_report_job_runs_on_a_worker_and_writes_the_figures() {
    let dir = temp_dir("report-job");
    let policies = train_small(&dir);
    let server = Server::start(&dir, 2000);
    let _w = Worker::start_with_policies(&server, 2, "w", Some(&policies));
    let rest = server.rest();
    let err = rest
        .post_json("/jobs", &serde_json::json!({ "kind": "report", "spec": { "scenarios": ["small", "huge"] } }))
        .await
        .unwrap_err();
    assert!(err.to_string().contains("spec.scenarios[1]"), "{err}");
    let spec = serde_json::json!({ "scenarios": ["small"], "episodes": 2, "seed": 1000 });
    let job = rest.post_json("/jobs", &serde_json::json!({ "kind": "report", "spec": spec })).await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    let done = wait_job(&rest, &id, Duration::from_secs(120)).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    let result = &done["result"];
    let files: Vec<&str> = result["files"].as_array().unwrap().iter().filter_map(|f| f.as_str()).collect();
    assert!(files.iter().any(|f| f.ends_with("fig7_completion_time.png")), "{files:?}");
    for f in &files {
        assert!(std::path::Path::new(f).is_file(), "{f} written");
    }
    let cells = result["cells"].as_array().unwrap();
    let maddpg = cells.iter().find(|c| c["method"] == "maddpg").unwrap();
    assert!(maddpg["stats"]["completion_time"]["mean"].is_number(), "{maddpg}");
    let iql = cells.iter().find(|c| c["method"] == "iql").unwrap();
    assert!(iql["missing"].as_str().unwrap().contains("kestrel train --algo iql"), "{iql}");
    // Progress was streamed: one row per episode of the eight evaluations that ran (the planner's
    // reports its clairvoyant plan with it).
    let page = rest.get_json(&format!("/jobs/{id}/metrics")).await.unwrap();
    assert_eq!(page["metrics"].as_array().unwrap().len(), 8 * 2);
}
