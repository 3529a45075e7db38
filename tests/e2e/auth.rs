//! Who may call U0: bearer tokens and roles on both APIs, revocation, and a worker's
//! identity bound to its token so nobody else can take over its session.

use std::time::{Duration, Instant};

use kestrel_client::grpc::{self, AgentMessage, Capabilities, Hello, RegisterRequest, agent_message};
use kestrel_client::{ClientError, Rest};
use kestrel_core::Preset;
use tokio_stream::StreamExt;
use tokio_stream::wrappers::UnboundedReceiverStream;

use crate::harness::*;

/// The code of a call that must fail.
fn grpc_code<T>(answer: Result<tonic::Response<T>, tonic::Status>) -> tonic::Code {
    answer.map(|_| ()).unwrap_err().code()
}

fn refused(answer: Result<serde_json::Value, ClientError>) -> (u16, String, Option<String>) {
    match answer {
        Err(ClientError::Api { status, code, field, .. }) => (status, code, field),
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn every_route_but_health_needs_a_token_of_the_right_role() {
    let dir = temp_dir("auth-roles");
    let server = Server::start(&dir, 3000);
    let anonymous = Rest::new(&server.http);
    let viewer = Rest::new(&server.http).with_token(&server.tokens.viewer);
    let body = serde_json::json!({ "preset": { "name": "small", "seed": 3 } });

    // REST: health is open; no token or a wrong one is 401 naming the header, the wrong role 403.
    let health = reqwest::get(format!("{}/healthz", server.http)).await.unwrap();
    assert_eq!(health.status(), 200);
    for rest in [
        anonymous.clone(),
        Rest::new(&server.http).with_token("kst_000000000000_nope"),
        Rest::new(&server.http).with_token("garbage"),
    ] {
        let (status, code, field) = refused(rest.get_json("/missions").await);
        assert_eq!((status, code.as_str(), field.as_deref()), (401, "unauthenticated", Some("Authorization")));
    }
    let (status, code, _) = refused(anonymous.get_json("/openapi.json").await);
    assert_eq!((status, code.as_str()), (401, "unauthenticated"));
    assert!(viewer.get_json("/missions").await.is_ok());
    let (status, code, _) = refused(viewer.post_json("/missions", &body).await);
    assert_eq!((status, code.as_str()), (403, "permission_denied"));
    let as_worker = Rest::new(&server.http).with_token(&server.tokens.worker);
    assert_eq!(refused(as_worker.get_json("/missions").await).0, 403);
    let created = server.rest().post_json("/missions", &body).await.unwrap();
    assert_eq!(
        viewer.get_json(&format!("/missions/{}", created["id"].as_str().unwrap())).await.unwrap()["id"],
        created["id"]
    );

    // gRPC: the same rules through the interceptor of the SDK.
    let mut none = grpc::missions(&server.grpc, None).await.unwrap();
    assert_eq!(grpc_code(none.list_missions(grpc::ListMissionsRequest::default()).await), tonic::Code::Unauthenticated);
    let mut as_viewer = grpc::missions(&server.grpc, Some(&server.tokens.viewer)).await.unwrap();
    assert!(as_viewer.list_missions(grpc::ListMissionsRequest::default()).await.is_ok());
    let create = grpc::CreateMissionRequest {
        source: Some(grpc::create_mission_request::Source::Preset(grpc::PresetSource {
            name: "small".into(),
            seed: 3,
        })),
        ..Default::default()
    };
    assert_eq!(grpc_code(as_viewer.create_mission(create).await), tonic::Code::PermissionDenied);
    let mut jobs = grpc::jobs(&server.grpc, Some(&server.tokens.viewer)).await.unwrap();
    assert_eq!(
        grpc_code(jobs.cancel_job(grpc::CancelJobRequest { id: "x".into() }).await),
        tonic::Code::PermissionDenied
    );
    let register =
        || RegisterRequest { name: "w".into(), capabilities: Some(Capabilities { max_uavs: 1, ..Default::default() }) };
    let mut agents = grpc::agents(&server.grpc, Some(&server.tokens.operator)).await.unwrap();
    assert_eq!(grpc_code(agents.register(register()).await), tonic::Code::PermissionDenied);
    let mut agents = grpc::agents(&server.grpc, Some(&server.tokens.worker)).await.unwrap();
    assert!(agents.register(register()).await.is_ok());

    // A revoked token stops working without a restart (U0 reloads its tokens every second).
    revoke(server.db(), &server.tokens.viewer);
    let start = Instant::now();
    loop {
        match viewer.get_json("/missions").await {
            Err(ClientError::Api { status: 401, .. }) => break,
            _ => assert!(start.elapsed() < Duration::from_secs(20), "a revoked token is still accepted"),
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert_eq!(
        grpc_code(as_viewer.list_missions(grpc::ListMissionsRequest::default()).await),
        tonic::Code::Unauthenticated
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn a_worker_session_cannot_be_taken_over_and_a_revoked_worker_stops() {
    let dir = temp_dir("auth-hijack");
    let server = Server::start(&dir, 3000);
    let _victim = Worker::start(&server, 3, "victim");
    let rest = server.rest();
    let m = submit(&rest, "small", 23, true).await;
    wait_for(&rest, &m.id, Duration::from_secs(60), |m| m.step >= 2 || m.status.is_terminal()).await;

    // Worker ids are no secret (jobs and the database show them); the victim's is in the store.
    let victim_id = first_text(server.db(), "SELECT id FROM workers").await;
    // A Hello with the victim's id must not take over its leases (the lockstep mission would stall).
    let thief = mint(server.db(), "worker", "thief");
    let mut client = grpc::agents(&server.grpc, Some(&thief)).await.unwrap();
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    tx.send(AgentMessage { kind: Some(agent_message::Kind::Hello(Hello { worker_id: victim_id.clone() })) }).unwrap();
    let status = client.session(UnboundedReceiverStream::new(rx)).await.map(|_| ()).unwrap_err();
    assert_eq!(status.code(), tonic::Code::PermissionDenied, "{status:?}");
    assert!(status.message().contains("another token"), "{status:?}");

    // With the victim's own token, a second session takes over, and the first learns it at
    // once (ABORTED) instead of staying open with nothing sent to it: the victim reconnects and
    // the newer session is the one told to stop.
    let mut client = grpc::agents(&server.grpc, Some(&server.tokens.worker)).await.unwrap();
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    tx.send(AgentMessage { kind: Some(agent_message::Kind::Hello(Hello { worker_id: victim_id })) }).unwrap();
    let mut twin = client.session(UnboundedReceiverStream::new(rx)).await.unwrap().into_inner();
    let ended = loop {
        match tokio::time::timeout(Duration::from_secs(30), twin.next())
            .await
            .expect("the twin session was never closed")
        {
            Some(Ok(_)) => continue,
            Some(Err(status)) => break status,
            None => panic!("the twin session ended without a status"),
        }
    };
    assert_eq!(ended.code(), tonic::Code::Aborted, "{ended:?}");

    // The mission is undisturbed: it completes with the in-process metrics.
    let done = wait_for(&rest, &m.id, Duration::from_secs(180), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();
    assert_eq!(got, in_process(Preset::Small, 23).0);

    // A worker whose token is revoked has its session closed and exits with an error.
    let own = mint(server.db(), "worker", "short-lived");
    let mut short_lived = Worker::start_with_token(&server, 1, "short-lived", &own);
    tokio::time::sleep(Duration::from_millis(500)).await;
    revoke(server.db(), &own);
    let status = short_lived.wait_exit(Duration::from_secs(30)).expect("a revoked worker kept running");
    assert!(!status.success());
}

#[tokio::test(flavor = "multi_thread")]
async fn readiness_and_liveness_are_open_and_say_what_they_checked() {
    let dir = temp_dir("readyz");
    let server = Server::start(&dir, 3000);
    let ready = reqwest::get(format!("{}/readyz", server.http)).await.unwrap();
    assert_eq!(ready.status(), 200);
    let body: serde_json::Value = ready.json().await.unwrap();
    assert_eq!(body["ready"], true, "{body}");
    assert_eq!(body["database_writable"], true, "{body}");
    assert_eq!(body["migrations_applied"], body["migrations_known"], "{body}");
    assert!(body["migrations_known"].as_u64().unwrap() >= 1, "{body}");

    // Another process holds the database's write lock: U0 cannot write, and says so (after its
    // 10 s busy timeout) with 503.
    let holder = hold_write_lock(server.db()).await;
    let blocked = reqwest::get(format!("{}/readyz", server.http)).await.unwrap();
    assert_eq!(blocked.status(), 503);
    let body: serde_json::Value = blocked.json().await.unwrap();
    assert_eq!((body["ready"].clone(), body["database_writable"].clone()), (false.into(), false.into()), "{body}");
    assert!(body["problems"][0].as_str().unwrap().contains("not writable"), "{body}");
    // Liveness does not touch the database: alive while the lock is held, and says what it checked.
    let live = reqwest::get(format!("{}/healthz", server.http)).await.unwrap();
    assert_eq!(live.status(), 200);
    let body: serde_json::Value = live.json().await.unwrap();
    assert_eq!(body["alive"], true, "{body}");
    assert!(body["checked"].as_array().unwrap().iter().any(|c| c.as_str().unwrap().contains("registry")), "{body}");
    assert_eq!((body["missions_hosted"].as_u64(), body["workers_connected"].as_u64()), (Some(0), Some(0)), "{body}");
    assert!(body["uptime_s"].as_f64().unwrap() > 0.0, "{body}");
    holder.release().await;
}
