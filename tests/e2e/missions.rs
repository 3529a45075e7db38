//! Missions over the network: completion, storage, lockstep determinism, bad input, jobs.

use std::time::Duration;

use kestrel_client::Rest;
use kestrel_core::Preset;

use crate::harness::*;

#[tokio::test(flavor = "multi_thread")]
async fn a_rest_mission_completes_stores_its_data_and_equals_the_in_process_run() {
    let dir = temp_dir("complete");
    let server = Server::start(&dir, 3000);
    let _w1 = Worker::start(&server, 2, "w1");
    let _w2 = Worker::start(&server, 2, "w2");
    let rest = server.rest();
    let m = submit(&rest, "small", 21, true).await;
    let done = wait_for(&rest, &m.id, Duration::from_secs(120), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);

    let (expected, expected_detections) = in_process(Preset::Small, 21);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();
    assert_eq!(got, expected, "lockstep metrics must equal kestrel eval's");
    assert!(expected.completed);

    // In SQLite: every detection once, elements and fine tasks as U0 ended them.
    let db = server.db();
    assert_eq!(stored_detections(db, &m.id).await as u64, expected_detections);
    assert_eq!(done.detections, expected_detections);
    let captured =
        count(db, "SELECT COUNT(*) FROM elements WHERE mission_id = ? AND captured AND class != 'uninspected'", &m.id)
            .await;
    let inspected =
        count(db, "SELECT COUNT(*) FROM elements WHERE mission_id = ? AND class != 'uninspected'", &m.id).await;
    assert_eq!(captured, inspected, "coverage 1 means every inspected element is captured");
    let done_tasks = count(db, "SELECT COUNT(*) FROM fine_tasks WHERE mission_id = ? AND status = 'done'", &m.id).await;
    assert_eq!(done_tasks as u32, expected.fine_completed);

    // The REST views agree with the store.
    let elements = rest.get_json(&format!("/missions/{}/elements", m.id)).await.unwrap();
    assert_eq!(
        elements["elements"].as_array().unwrap().len() as i64,
        count(db, "SELECT COUNT(*) FROM elements WHERE mission_id = ?", &m.id).await
    );
    let tasks = rest.get_json(&format!("/missions/{}/tasks", m.id)).await.unwrap();
    assert_eq!(tasks["tasks"].as_array().unwrap().len() as u32, expected.fine_tasks);
    // Cursor pagination walks every detection exactly once.
    let mut seen = 0u64;
    let mut cursor = 0i64;
    loop {
        let page = rest.get_json(&format!("/missions/{}/detections?cursor={cursor}&limit=500", m.id)).await.unwrap();
        seen += page["detections"].as_array().unwrap().len() as u64;
        match page["next_cursor"].as_i64() {
            Some(c) => cursor = c,
            None => break,
        }
    }
    assert_eq!(seen, expected_detections);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_planner_mission_is_planned_at_u0_flown_by_workers_and_equals_the_in_process_run() {
    // U0 solves the survey routes at take-off and re-plans as suspects arrive; the workers fly the
    // greedy flight to whatever U0 assigns. Lockstep, the mission is the in-process one exactly.
    let dir = temp_dir("planner");
    let server = Server::start(&dir, 3000);
    let _w1 = Worker::start(&server, 2, "w1");
    let _w2 = Worker::start(&server, 2, "w2");
    let rest = server.rest();
    let body = serde_json::json!({ "preset": { "name": "small", "seed": 22 }, "lockstep": true, "policy": "planner" });
    let m = create_mission(&rest, &body).await.unwrap();
    let done = wait_for(&rest, &m.id, Duration::from_secs(120), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let (expected, expected_detections) = in_process_with(Preset::Small, 22, kestrel_core::eval::Method::Planner);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();
    assert_eq!(got, expected, "lockstep planner metrics must equal kestrel eval's");
    assert!(expected.completed && expected.lower_bound > 0.0);
    assert_eq!(stored_detections(server.db(), &m.id).await as u64, expected_detections);
}

#[tokio::test(flavor = "multi_thread")]
async fn bad_requests_get_4xx_json_naming_the_field() {
    let dir = temp_dir("bad");
    let server = Server::start(&dir, 3000);
    // No connection reuse: a server that refuses an oversized body early closes that connection.
    let http = server.http_client(reqwest::Client::builder().pool_max_idle_per_host(0));
    let post = |body: String| {
        http.post(format!("{}/missions", server.http)).header("content-type", "application/json").body(body).send()
    };

    let mut spec = serde_json::to_value(Preset::Small.generate(1)).unwrap();
    spec["task_points"][0]["radius"] = serde_json::json!(-1.0);
    let mut named = serde_json::to_value(Preset::Small.generate(1)).unwrap();
    named["name"] = serde_json::json!("a\n2026-12-17T00:00:00Z  INFO forged log line");
    let cases: Vec<(String, u16, Option<&str>)> = vec![
        (serde_json::json!({ "spec": spec }).to_string(), 400, Some("spec.task_points[0].radius")),
        (serde_json::json!({ "spec": named }).to_string(), 400, Some("spec.name")),
        (serde_json::json!({ "preset": { "name": "huge", "seed": 1 } }).to_string(), 400, Some("preset.name")),
        (
            serde_json::json!({ "preset": { "name": "small", "seed": 1 }, "policy": "ppo" }).to_string(),
            400,
            Some("policy"),
        ),
        (serde_json::json!({ "preset": { "name": "small", "seed": -1 } }).to_string(), 400, Some("preset.seed")),
        (serde_json::json!({ "bogus": 1 }).to_string(), 400, Some("bogus")),
        (serde_json::json!({}).to_string(), 400, Some("spec")),
        ("{ not json".to_string(), 400, None),
        ("x".repeat(5 * 1024 * 1024), 413, None),
    ];
    for (body, status, field) in cases {
        let r = post(body).await.unwrap();
        assert_eq!(r.status().as_u16(), status);
        let err: serde_json::Value = r.json().await.expect("error bodies are JSON");
        assert!(err["error"]["code"].is_string() && err["error"]["message"].is_string(), "{err}");
        if let Some(f) = field {
            assert!(err["error"]["field"].as_str().unwrap_or_default().starts_with(f), "expected field {f}: {err}");
        }
    }
    for path in
        ["/missions/nope", "/missions/nope/elements", "/missions/nope/detections", "/jobs/nope", "/no/such/route"]
    {
        let r = http.get(format!("{}{path}", server.http)).send().await.unwrap();
        assert_eq!(r.status().as_u16(), 404, "{path}");
        let err: serde_json::Value = r.json().await.unwrap();
        assert_eq!(err["error"]["code"], "not_found");
    }
    let r = http.delete(format!("{}/missions/nope", server.http)).send().await.unwrap();
    assert_eq!(r.status().as_u16(), 404);
    let m = submit(&server.rest(), "small", 3, false).await;
    for (q, field) in
        [("limit=0", "limit"), ("cursor=-1", "cursor"), ("cursor=abc", "(query)"), ("limit=5&x=1", "(query)")]
    {
        let r = http.get(format!("{}/missions/{}/detections?{q}", server.http, m.id)).send().await.unwrap();
        assert_eq!(r.status().as_u16(), 400, "{q}");
        let err: serde_json::Value = r.json().await.unwrap();
        assert_eq!(err["error"]["field"], field, "{q}: {err}");
    }
    let r = http
        .post(format!("{}/jobs", server.http))
        .json(&serde_json::json!({ "kind": "dance", "spec": {} }))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 400);
    let r = http.post(format!("{}/jobs", server.http)).json(&serde_json::json!({ "kind": "eval", "spec": { "scenario": "small", "method": "greedy-fine", "episodes": 0, "seed": 1 } })).send().await.unwrap();
    let err: serde_json::Value = r.json().await.unwrap();
    assert_eq!(err["error"]["field"], "spec.episodes");
    // Nothing above was a 500.
    let openapi: serde_json::Value =
        http.get(format!("{}/openapi.json", server.http)).send().await.unwrap().json().await.unwrap();
    assert!(openapi["paths"]["/missions/{id}/detections"].is_object());
}

#[tokio::test(flavor = "multi_thread")]
async fn an_idempotency_key_makes_a_retry_return_the_first_mission() {
    let dir = temp_dir("idem");
    let server = Server::start(&dir, 3000);
    let http = server.http_client(reqwest::Client::builder());
    let body = serde_json::json!({ "preset": { "name": "small", "seed": 4 } });
    let first = http
        .post(format!("{}/missions", server.http))
        .header("Idempotency-Key", "k-1")
        .json(&body)
        .send()
        .await
        .unwrap();
    assert_eq!(first.status().as_u16(), 201);
    let first: serde_json::Value = first.json().await.unwrap();
    let again = http
        .post(format!("{}/missions", server.http))
        .header("Idempotency-Key", "k-1")
        .json(&body)
        .send()
        .await
        .unwrap();
    assert_eq!(again.status().as_u16(), 200);
    let again: serde_json::Value = again.json().await.unwrap();
    assert_eq!(first["id"], again["id"]);
    // The same key with another request is a conflict, not the first mission.
    let other = serde_json::json!({ "preset": { "name": "small", "seed": 5 } });
    let clash = http
        .post(format!("{}/missions", server.http))
        .header("Idempotency-Key", "k-1")
        .json(&other)
        .send()
        .await
        .unwrap();
    assert_eq!(clash.status().as_u16(), 409);
    let clash: serde_json::Value = clash.json().await.unwrap();
    assert_eq!(clash["error"]["field"], "Idempotency-Key", "{clash}");
    assert_eq!(server.rest().missions().await.unwrap().len(), 1);
    // A key is its token's own: another operator using it (with the same body, even) asks for a
    // mission of its own, and learns nothing of the first.
    let second = Rest::new(&server.http).with_token(mint(server.db(), "operator", "second"));
    let theirs = second.create_mission(&body, Some("k-1")).await.unwrap();
    assert_ne!(theirs.id, first["id"].as_str().unwrap());
    assert_eq!(second.create_mission(&body, Some("k-1")).await.unwrap().id, theirs.id);
    // Each operator lists its own one.
    assert_eq!(server.rest().missions().await.unwrap().len(), 1);
    assert_eq!(second.missions().await.unwrap().len(), 1);
    // Cancelling works and is reported.
    let c = server.rest().cancel_mission(first["id"].as_str().unwrap()).await.unwrap();
    assert_eq!(c.status, kestrel_client::MissionStatus::Cancelled);
}

#[tokio::test(flavor = "multi_thread")]
async fn an_idempotency_key_makes_a_retried_job_submission_return_the_first_job() {
    let dir = temp_dir("idem-job");
    let server = Server::start(&dir, 3000);
    let http = server.http_client(reqwest::Client::builder());
    let submit = |key: &'static str, seed: u64| {
        let body = serde_json::json!({ "kind": "eval", "spec": { "scenario": "small", "method": "greedy-fine", "episodes": 1, "seed": seed } });
        http.post(format!("{}/jobs", server.http)).header("Idempotency-Key", key).json(&body).send()
    };
    let first = submit("j-1", 50).await.unwrap();
    assert_eq!(first.status().as_u16(), 201);
    let first: serde_json::Value = first.json().await.unwrap();
    let again = submit("j-1", 50).await.unwrap();
    assert_eq!(again.status().as_u16(), 200);
    let again: serde_json::Value = again.json().await.unwrap();
    assert_eq!(first["id"], again["id"]);
    let clash = submit("j-1", 51).await.unwrap();
    assert_eq!(clash.status().as_u16(), 409);
    let clash: serde_json::Value = clash.json().await.unwrap();
    assert_eq!(clash["error"]["field"], "Idempotency-Key", "{clash}");
    let too_long = "k".repeat(201);
    let long = http
        .post(format!("{}/jobs", server.http))
        .header("Idempotency-Key", too_long)
        .json(&serde_json::json!({ "kind": "eval", "spec": { "scenario": "small", "method": "greedy-fine" } }))
        .send()
        .await
        .unwrap();
    assert_eq!(long.status().as_u16(), 400);
    let jobs_stored = || first_text(server.db(), "SELECT CAST(COUNT(*) AS TEXT) FROM jobs");
    assert_eq!(jobs_stored().await, "1");
    // Another operator's use of the key queues its own job.
    let second = mint(server.db(), "operator", "second");
    let mut jobs = kestrel_client::grpc::jobs(&server.grpc, Some(&second)).await.unwrap();
    let request = || kestrel_client::grpc::SubmitJobRequest {
        kind: "eval".into(),
        spec_json: r#"{"scenario": "small", "method": "greedy-fine", "episodes": 1, "seed": 50}"#.into(),
        idempotency_key: "j-1".into(),
    };
    let theirs = jobs.submit_job(request()).await.unwrap().into_inner();
    assert_ne!(theirs.id, first["id"].as_str().unwrap());
    assert_eq!(jobs.submit_job(request()).await.unwrap().into_inner().id, theirs.id);
    assert_eq!(jobs_stored().await, "2");
}

#[tokio::test(flavor = "multi_thread")]
async fn an_evaluation_job_runs_on_a_worker_and_its_metrics_can_be_polled() {
    let dir = temp_dir("job");
    let server = Server::start(&dir, 3000);
    let _w = Worker::start(&server, 1, "jobs");
    let rest = server.rest();
    let job = rest
        .post_json("/jobs", &serde_json::json!({ "kind": "eval", "spec": { "scenario": "small", "method": "greedy-fine", "episodes": 3, "seed": 50 } }))
        .await
        .unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    let start = std::time::Instant::now();
    let done = loop {
        let j = rest.get_json(&format!("/jobs/{id}")).await.unwrap();
        if j["status"] == "succeeded" || j["status"] == "failed" {
            break j;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "job stuck: {j}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    assert_eq!(done["status"], "succeeded", "{done}");
    let all = rest.get_json(&format!("/jobs/{id}/metrics")).await.unwrap();
    let later = rest.get_json(&format!("/jobs/{id}/metrics?after=0")).await.unwrap();
    let steps = |v: &serde_json::Value| {
        v["metrics"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["step"].as_i64().unwrap())
            .collect::<std::collections::BTreeSet<_>>()
    };
    assert_eq!(steps(&all), [0, 1, 2].into_iter().collect());
    assert_eq!(steps(&later), [1, 2].into_iter().collect());
    // The job's numbers are kestrel eval's.
    let local = kestrel_core::eval::evaluate(
        &kestrel_core::eval::Scenario::Preset(Preset::Small),
        kestrel_core::eval::Method::GreedyFine,
        3,
        50,
        Box::new(kestrel_core::surrogate::CalibratedSurrogate::embedded()),
        (),
    )
    .unwrap();
    let ct = all["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["step"] == 2 && m["name"] == "eval/completion_time")
        .unwrap();
    assert_eq!(ct["value"].as_f64().unwrap(), local.episodes[2].completion_time);
}

#[tokio::test(flavor = "multi_thread")]
async fn lists_page_newest_first_on_rest_and_grpc_and_a_created_resource_says_where_it_is() {
    let dir = temp_dir("paging");
    let server = Server::start(&dir, 3000);
    let http = server.http_client(reqwest::Client::builder());
    let mut ids = Vec::new();
    for seed in 1..=3 {
        let body = serde_json::json!({ "preset": { "name": "small", "seed": seed } });
        let r = http.post(format!("{}/missions", server.http)).json(&body).send().await.unwrap();
        assert_eq!(r.status().as_u16(), 201);
        let location = r.headers()["location"].to_str().unwrap().to_string();
        let m: serde_json::Value = r.json().await.unwrap();
        assert_eq!(location, format!("/missions/{}", m["id"].as_str().unwrap()), "Location names the mission");
        ids.push(m["id"].as_str().unwrap().to_string());
    }
    let job = serde_json::json!({ "kind": "eval", "spec": { "scenario": "small", "method": "greedy-fine", "episodes": 1, "seed": 1 } });
    let r = http.post(format!("{}/jobs", server.http)).json(&job).send().await.unwrap();
    assert_eq!(r.status().as_u16(), 201);
    let job_location = r.headers()["location"].to_str().unwrap().to_string();
    let job: serde_json::Value = r.json().await.unwrap();
    assert_eq!(job_location, format!("/jobs/{}", job["id"].as_str().unwrap()));

    let get = |path: String| {
        let http = http.clone();
        async move { http.get(path).send().await.unwrap().json::<serde_json::Value>().await.unwrap() }
    };
    let first = get(format!("{}/missions?limit=2", server.http)).await;
    let names: Vec<&str> = first["missions"].as_array().unwrap().iter().map(|m| m["id"].as_str().unwrap()).collect();
    assert_eq!(names, [ids[2].as_str(), ids[1].as_str()], "newest first");
    let cursor = first["next_cursor"].as_i64().expect("a next page");
    let second = get(format!("{}/missions?limit=2&cursor={cursor}", server.http)).await;
    assert_eq!(second["missions"][0]["id"], ids[0].as_str());
    assert_eq!(second["missions"].as_array().unwrap().len(), 1);
    assert!(second.get("next_cursor").is_none(), "the last page has no next_cursor, not null: {second}");
    let jobs = get(format!("{}/jobs", server.http)).await;
    assert_eq!(jobs["jobs"][0]["id"], job["id"]);
    assert!(jobs.get("next_cursor").is_none());
    let bad = http.get(format!("{}/jobs?limit=0", server.http)).send().await.unwrap();
    assert_eq!(bad.status().as_u16(), 400);
    assert_eq!(bad.json::<serde_json::Value>().await.unwrap()["error"]["field"], "limit");

    let mut grpc = kestrel_client::grpc::missions(&server.grpc, Some(&server.tokens.operator)).await.unwrap();
    let page = |token: &str| kestrel_client::grpc::ListMissionsRequest { page_size: 2, page_token: token.into() };
    let one = grpc.list_missions(page("")).await.unwrap().into_inner();
    assert_eq!(one.missions.len(), 2);
    assert!(!one.next_page_token.is_empty());
    let two = grpc.list_missions(page(&one.next_page_token)).await.unwrap().into_inner();
    assert_eq!((two.missions.len(), two.next_page_token.as_str()), (1, ""));
    let status = grpc.list_missions(page("nonsense")).await.unwrap_err();
    assert_eq!(status.code(), tonic::Code::InvalidArgument);
    assert!(status.message().contains("page_token"), "{}", status.message());

    // A known route asked with another method: 405 with the JSON error, not an empty body.
    let r = http.put(format!("{}/missions", server.http)).send().await.unwrap();
    assert_eq!(r.status().as_u16(), 405);
    assert_eq!(r.json::<serde_json::Value>().await.unwrap()["error"]["code"], "method_not_allowed");
}
