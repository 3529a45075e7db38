//! Train jobs over the service: submitted with `POST /jobs`, run by a worker, metrics polled
//! from `GET /jobs/{id}/metrics`, resumed from the checkpoint when the worker dies, cancelled
//! over gRPC.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use kestrel_client::Rest;
use kestrel_client::grpc;

use crate::harness::{Server, Worker, temp_dir, wait_job};

/// The job's metric rows (one page holds up to 100,000: every row of these jobs).
async fn metrics(rest: &Rest, id: &str) -> Vec<serde_json::Value> {
    let page = rest.get_json(&format!("/jobs/{id}/metrics")).await.unwrap();
    page["metrics"].as_array().cloned().unwrap_or_default()
}

/// Highest episode reported so far.
async fn last_episode(rest: &Rest, id: &str) -> Option<i64> {
    metrics(rest, id).await.iter().filter_map(|m| m["step"].as_i64()).max()
}

#[tokio::test(flavor = "multi_thread")]
async fn a_train_job_survives_its_worker_dying_and_resumes_from_the_checkpoint() {
    let dir = temp_dir("train-kill");
    let server = Server::start(&dir, 600);
    let mut doomed = Worker::start(&server, 1, "doomed");
    let rest = server.rest();
    let spec = serde_json::json!({ "algo": "maddpg", "scenario": "simple_spread", "seed": 4, "episodes": 3000, "checkpoint_every": 200 });
    let job = rest.post_json("/jobs", &serde_json::json!({ "kind": "train", "spec": spec })).await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    let start = Instant::now();
    while last_episode(&rest, &id).await.unwrap_or(-1) < 1300 {
        assert!(start.elapsed() < Duration::from_secs(120), "the job never got past episode 1300");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    doomed.kill();
    let _rescuer = Worker::start(&server, 1, "rescuer");
    let done = wait_job(&rest, &id, Duration::from_secs(240)).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    let result = &done["result"];
    let resumed = result["summary"]["resumed_from"].as_u64().expect("the rescuer resumed from a checkpoint");
    assert!(resumed >= 1200 && resumed % 200 == 0, "resumed at {resumed}");
    assert_eq!(result["summary"]["episodes"], 3000);
    let rows = metrics(&rest, &id).await;
    let steps: BTreeSet<i64> = rows.iter().filter_map(|m| m["step"].as_i64()).collect();
    assert_eq!(steps, (0..3000).collect(), "every episode's metrics are stored");
    let names: BTreeSet<&str> = rows.iter().filter_map(|m| m["name"].as_str()).collect();
    for name in ["charts/episodic_return", "losses/actor_loss", "losses/critic_loss", "charts/SPS"] {
        assert!(names.contains(name), "{name} missing from {names:?}");
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn a_cancelled_train_job_stops_and_bad_specs_are_refused() {
    let dir = temp_dir("train-cancel");
    let server = Server::start(&dir, 2000);
    let _worker = Worker::start(&server, 1, "w");
    let rest = server.rest();
    for (spec, field) in [
        (serde_json::json!({ "algo": "ppo", "scenario": "small" }), "spec.algo"),
        (serde_json::json!({ "algo": "maddpg", "scenario": "huge" }), "spec.scenario"),
        (serde_json::json!({ "algo": "maddpg", "scenario": "small", "episodes": 0 }), "spec.episodes"),
        (serde_json::json!({ "algo": "maddpg", "scenario": "simple_spread", "residual": true }), "spec.residual"),
    ] {
        let err = rest.post_json("/jobs", &serde_json::json!({ "kind": "train", "spec": spec })).await.unwrap_err();
        assert!(err.to_string().contains(field), "{err}");
    }
    let spec = serde_json::json!({ "algo": "maddpg", "scenario": "paper-default", "episodes": 2000 });
    let job = rest.post_json("/jobs", &serde_json::json!({ "kind": "train", "spec": spec })).await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    let start = Instant::now();
    while last_episode(&rest, &id).await.is_none() {
        assert!(start.elapsed() < Duration::from_secs(120), "the job never reported");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let mut jobs = grpc::jobs(&server.grpc, Some(&server.tokens.operator)).await.unwrap();
    let cancelled = jobs.cancel_job(grpc::CancelJobRequest { id: id.clone() }).await.unwrap().into_inner();
    assert_eq!(cancelled.status, grpc::JobStatus::Cancelled as i32);
    // The worker stops at its next episode: no metrics arrive after a short while.
    tokio::time::sleep(Duration::from_secs(3)).await;
    let before = last_episode(&rest, &id).await;
    tokio::time::sleep(Duration::from_secs(3)).await;
    assert_eq!(last_episode(&rest, &id).await, before, "metrics still arriving after the cancel");
    assert_eq!(rest.get_json(&format!("/jobs/{id}")).await.unwrap()["status"], "cancelled");
    assert!(last_episode(&rest, &id).await.unwrap() < 1999, "it stopped well before the end");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_residual_train_job_starts_at_its_teacher_and_reports_the_kept_policy() {
    let dir = temp_dir("train-residual");
    let server = Server::start(&dir, 600);
    let _worker = Worker::start(&server, 1, "w");
    let rest = server.rest();
    let spec = serde_json::json!({ "algo": "iql", "scenario": "small", "seed": 3, "episodes": 3,
        "demo_episodes": 2, "validate_every": 50, "residual": true });
    let job = rest.post_json("/jobs", &serde_json::json!({ "kind": "train", "spec": spec })).await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    // A hang detector, not a timing: on a 2-core machine (2026-12-21) the debug build's residual
    // IQL run with its validation passed within 240 s once and ran past it twice.
    let done = wait_job(&rest, &id, Duration::from_secs(900)).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    let summary = &done["result"]["summary"];
    assert_eq!(summary["spec"]["residual"], true, "{summary}");
    // Validated when the demonstrations end (the teacher) and at the last episode.
    let rows = metrics(&rest, &id).await;
    let validated: BTreeSet<i64> =
        rows.iter().filter(|m| m["name"] == "validation/completion_time").filter_map(|m| m["step"].as_i64()).collect();
    assert_eq!(validated, BTreeSet::from([1, 2]), "{rows:?}");
    let kept = summary["selected_episode"].as_u64().expect("a kept policy");
    assert!(kept == 2 || kept == 3, "{summary}");
    assert!(summary["validation"]["completed"].as_f64().is_some_and(|c| c > 0.5), "{summary}");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_mappo_train_job_submitted_over_grpc_runs_on_a_worker_and_bad_ones_are_refused() {
    let dir = temp_dir("train-mappo");
    let server = Server::start(&dir, 600);
    let _worker = Worker::start(&server, 1, "w");
    let rest = server.rest();
    let mut jobs = grpc::jobs(&server.grpc, Some(&server.tokens.operator)).await.unwrap();
    let submit =
        |spec: &str| grpc::SubmitJobRequest { kind: "train".into(), spec_json: spec.into(), ..Default::default() };
    let refused =
        jobs.submit_job(submit(r#"{"algo": "mappo", "scenario": "small", "demo_episodes": 50}"#)).await.unwrap_err();
    assert_eq!(refused.code(), tonic::Code::InvalidArgument, "{refused}");
    assert!(refused.message().contains("demo_episodes") && refused.message().contains("on-policy"), "{refused}");
    let job = jobs
        .submit_job(submit(r#"{"algo": "mappo", "scenario": "simple_spread", "seed": 2, "episodes": 256}"#))
        .await
        .unwrap()
        .into_inner();
    let done = wait_job(&rest, &job.id, Duration::from_secs(240)).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["result"]["summary"]["episodes"], 256);
    assert!(done["result"]["summary"]["eval_return"].as_f64().is_some(), "{done}");
    let rows = metrics(&rest, &job.id).await;
    let names: BTreeSet<&str> = rows.iter().filter_map(|m| m["name"].as_str()).collect();
    for name in
        ["charts/episodic_return", "losses/actor_loss", "losses/critic_loss", "losses/entropy", "losses/approx_kl"]
    {
        assert!(names.contains(name), "{name} missing from {names:?}");
    }
    // One update per batch of 128 episodes: its losses ride on the batch's last episode.
    let updated: BTreeSet<i64> =
        rows.iter().filter(|m| m["name"] == "losses/entropy").filter_map(|m| m["step"].as_i64()).collect();
    assert_eq!(updated, BTreeSet::from([127, 255]));
}
