//! Limits with a knob and a clear error each: missions and jobs per token, elements
//! per U0, requests per second per token (each refused with 429 / RESOURCE_EXHAUSTED naming it),
//! and the sizes of REST bodies and gRPC messages.

use kestrel_client::grpc;
use kestrel_client::{ClientError, Rest};
use kestrel_core::Preset;

use crate::harness::*;

fn quota_refusal(answer: Result<impl std::fmt::Debug, ClientError>) -> String {
    match answer {
        Err(ClientError::Api { status: 429, code, message, .. }) if code == "quota_exceeded" => message,
        other => panic!("expected 429 quota_exceeded, got {other:?}"),
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn quotas_and_rate_limits_refuse_with_429_and_name_the_limit() {
    let dir = temp_dir("limits");
    let elements: u64 =
        Preset::Small.generate(1).task_points.iter().map(|t| u64::from(t.bands) * u64::from(t.sectors)).sum();
    // Room for three small missions' elements, not four.
    let max_elements = (3 * elements + elements / 2).to_string();
    let server = Server::builder(&dir, 3000)
        .args(&[
            "--max-missions-per-token",
            "2",
            "--max-jobs-per-token",
            "1",
            "--max-running-elements",
            &max_elements,
            "--rate-limit-per-token",
            "5",
            "--max-body-bytes",
            "65536",
            "--max-message-bytes",
            "65536",
        ])
        .start();
    // No workers: missions stay running, jobs stay queued.
    let rest = server.rest();
    for seed in [1, 2] {
        submit(&rest, "small", seed, false).await;
    }
    let body = serde_json::json!({ "preset": { "name": "small", "seed": 3 } });
    let message = quota_refusal(rest.create_mission(&body, None).await);
    assert!(message.contains("--max-missions-per-token"), "{message}");
    let mut missions = grpc::missions(&server.grpc, Some(&server.tokens.operator)).await.unwrap();
    let create = grpc::CreateMissionRequest {
        source: Some(grpc::create_mission_request::Source::Preset(grpc::PresetSource {
            name: "small".into(),
            seed: 3,
        })),
        ..Default::default()
    };
    let status = missions.create_mission(create).await.unwrap_err();
    assert_eq!(status.code(), tonic::Code::ResourceExhausted, "{status:?}");

    // Another token has its own quota, but U0's elements are shared.
    let other = Rest::new(&server.http).with_token(mint(server.db(), "operator", "second"));
    other.create_mission(&body, None).await.unwrap();
    let message = quota_refusal(
        other.create_mission(&serde_json::json!({ "preset": { "name": "small", "seed": 4 } }), None).await,
    );
    assert!(message.contains("--max-running-elements"), "{message}");

    // Sizes: a body or a message over its flag's bytes.
    let big = serde_json::json!({ "spec": { "name": "x".repeat(100_000) } });
    match other.create_mission(&big, None).await {
        Err(ClientError::Api { status: 413, .. }) => {}
        answer => panic!("a 100 kB body over --max-body-bytes 65536: {answer:?}"),
    }
    let big = grpc::CreateMissionRequest {
        source: Some(grpc::create_mission_request::Source::SpecJson("x".repeat(100_000))),
        ..Default::default()
    };
    let status = missions.create_mission(big).await.unwrap_err();
    // tonic's code for a message over the decoding limit, with both sizes in the message.
    assert_eq!(status.code(), tonic::Code::OutOfRange, "{status:?}");
    assert!(status.message().contains("65536"), "{status:?}");

    // Jobs: one queued per token.
    let job = serde_json::json!({ "kind": "eval", "spec": { "scenario": "small", "method": "greedy-fine", "episodes": 2, "seed": 1 } });
    rest.post_json("/jobs", &job).await.unwrap();
    let message = quota_refusal(rest.post_json("/jobs", &job).await);
    assert!(message.contains("--max-jobs-per-token"), "{message}");

    // Requests: 5 a second in bursts of 10; 30 at once from one viewer meet the limit, with
    // Retry-After; another token is not slowed by it.
    let http = reqwest::Client::new();
    let mut limited = None;
    for _ in 0..30 {
        let r = http.get(format!("{}/missions", server.http)).bearer_auth(&server.tokens.viewer).send().await.unwrap();
        if r.status() == 429 {
            limited = Some(r);
            break;
        }
    }
    let limited = limited.expect("30 requests at once were all served");
    assert!(limited.headers().contains_key("retry-after"));
    let body: serde_json::Value = limited.json().await.unwrap();
    assert!(body["error"]["message"].as_str().unwrap().contains("--rate-limit-per-token"), "{body}");
    assert!(other.get_json("/missions").await.is_ok());
}
