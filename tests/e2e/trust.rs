//! What a hostile client and a chaos engineer found the second time round: idle connections,
//! log injection, worker flooding, global idempotency keys, a too-talkative agent service, no
//! tenants, an orphaning demo and workers without certificates. Each test failed before its fix.

use std::time::Duration;

use kestrel_client::grpc::{
    AgentMessage, Capabilities, Hello, JobMetric, JobUpdate, RegisterRequest, agent_message, server_message,
};
use tokio_stream::StreamExt;
use tokio_stream::wrappers::UnboundedReceiverStream;

use crate::harness::*;

/// A raw worker session with `token`: its id, a sender of messages and the server's replies.
async fn raw_session(
    server: &Server,
    token: &str,
    jobs: bool,
) -> (String, tokio::sync::mpsc::UnboundedSender<AgentMessage>, tonic::Streaming<kestrel_client::grpc::ServerMessage>) {
    let mut client = kestrel_client::grpc::agents(&server.grpc, Some(token)).await.unwrap();
    let capabilities =
        Capabilities { policies: vec!["greedy-fine".into()], screener: "none".into(), max_uavs: 0, jobs };
    let register = RegisterRequest { name: "raw".into(), capabilities: Some(capabilities) };
    let id = client.register(register).await.unwrap().into_inner().worker_id;
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    tx.send(AgentMessage { kind: Some(agent_message::Kind::Hello(Hello { worker_id: id.clone() })) }).unwrap();
    let inbound = client.session(UnboundedReceiverStream::new(rx)).await.unwrap().into_inner();
    (id, tx, inbound)
}

#[tokio::test(flavor = "multi_thread")]
async fn names_and_ids_a_client_sends_cannot_forge_log_lines_or_reach_people_raw() {
    let dir = temp_dir("trust-names");
    let server = Server::start(&dir, 3000);
    let rest = server.rest();
    let token = mint(server.db(), "worker", "insider");
    let forged = "2026-12-20T00:00:00.000000Z ERROR kestrel_server: forged";

    // A worker name with a newline, an escape or a bidi override is refused, naming the field.
    let mut client = kestrel_client::grpc::agents(&server.grpc, Some(&token)).await.unwrap();
    for name in [format!("w\n{forged}"), "w\u{1b}[31mred".to_string(), "w\u{202E}gnp.exe".to_string()] {
        let register = RegisterRequest { name, capabilities: Some(Capabilities::default()) };
        let e = client.register(register).await.unwrap_err();
        assert_eq!(e.code(), tonic::Code::InvalidArgument, "{e:?}");
        assert!(e.message().starts_with("name:"), "{e:?}");
    }
    // A mission name with a bidi override is refused like one with a newline.
    let scenario = kestrel().args(["scenario", "--preset", "small"]).output().unwrap();
    let mut spec: serde_json::Value = serde_json::from_slice(&scenario.stdout).unwrap();
    spec["name"] = serde_json::json!("site \u{202E}1 tsil");
    match rest.post_json("/missions", &serde_json::json!({ "spec": spec })).await {
        Err(kestrel_client::ClientError::Api { status, field, message, .. }) => {
            assert_eq!((status, field.as_deref()), (400, Some("spec.name")), "{message}");
            assert!(message.contains("bidirectional"), "{message}");
        }
        other => panic!("a bidi override in a mission name was not refused: {other:?}"),
    }

    // A job id with a forged log line in it: the refusal U0 logs shows it escaped.
    let (_, tx, mut inbound) = raw_session(&server, &token, true).await;
    let update =
        JobUpdate { job_id: format!("x\n{forged}"), metrics: vec![], result_json: None, error: None, done: false };
    tx.send(AgentMessage { kind: Some(agent_message::Kind::JobUpdate(update)) }).unwrap();
    let log = loop {
        let log = server.log_text();
        if log.contains("job update refused") {
            break log;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert!(!log.lines().any(|l| l.starts_with(forged)), "a forged line reached U0's log:\n{log}");
    assert!(log.contains("x\\n2026-12-20"), "the id is logged escaped:\n{log}");

    // A job a worker fails with hostile text: kept, but what REST (and so the dashboard, which
    // shows only what REST gives it) shows is clean; a metric name with a bidi override is refused.
    let spec = serde_json::json!({ "scenario": "small", "method": "greedy-fine", "episodes": 1, "seed": 1 });
    let job = rest.post_json("/jobs", &serde_json::json!({ "kind": "eval", "spec": spec })).await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    loop {
        let msg = tokio::time::timeout(Duration::from_secs(30), inbound.next()).await.unwrap().unwrap().unwrap();
        if let Some(server_message::Kind::Job(j)) = msg.kind {
            assert_eq!(j.job_id, id);
            break;
        }
    }
    let metric = JobMetric { step: 1, name: "eval/\u{202E}ssol".into(), value: 1.0 };
    let bad = JobUpdate { job_id: id.clone(), metrics: vec![metric], result_json: None, error: None, done: false };
    tx.send(AgentMessage { kind: Some(agent_message::Kind::JobUpdate(bad)) }).unwrap();
    let failed = JobUpdate {
        job_id: id.clone(),
        metrics: vec![],
        result_json: None,
        error: Some(format!("boom\n{forged}\u{202E}")),
        done: true,
    };
    tx.send(AgentMessage { kind: Some(agent_message::Kind::JobUpdate(failed)) }).unwrap();
    let done = wait_job(&rest, &id, Duration::from_secs(30)).await;
    assert_eq!(done["status"], "failed", "{done}");
    let error = done["error"].as_str().unwrap();
    assert!(error.starts_with("boom") && error.contains("forged"), "{error}");
    assert!(!error.chars().any(|c| c.is_control() || c == '\u{202E}'), "{error:?}");
    let metrics = rest.get_json(&format!("/jobs/{id}/metrics")).await.unwrap();
    assert!(metrics["metrics"].as_array().unwrap().is_empty(), "the bidi metric was refused: {metrics}");
}

#[tokio::test(flavor = "multi_thread")]
async fn the_agent_service_tells_a_worker_only_of_its_own_uavs_and_echoes_nothing_long() {
    use kestrel_client::grpc::{DetectionBatch, NeighboursRequest};
    let dir = temp_dir("trust-agent");
    let server = Server::builder(&dir, 3000).args(&["--step-interval-ms", "50"]).start();
    let _worker = Worker::start(&server, 3, "w1");
    let rest = server.rest();
    let m = submit(&rest, "small", 21, true).await;
    wait_for(&rest, &m.id, Duration::from_secs(60), |m| m.step >= 2 || m.status.is_terminal()).await;

    // Another worker token asks where the fleet is: refused, as for a mission that does not run.
    let rogue = mint(server.db(), "worker", "rogue");
    let mut theirs = kestrel_client::grpc::agents(&server.grpc, Some(&rogue)).await.unwrap();
    let ask = |mission: &str| NeighboursRequest { mission_id: mission.to_string(), uav: 0 };
    let e = theirs.neighbours(ask(&m.id)).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::PermissionDenied, "{e:?}");
    let absent = theirs.neighbours(ask("no-such-mission")).await.unwrap_err();
    assert_eq!((absent.code(), absent.message()), (e.code(), e.message().replace(&m.id, "no-such-mission").as_str()));
    // The holder's own token gets an answer.
    let mut own = kestrel_client::grpc::agents(&server.grpc, Some(&server.tokens.worker)).await.unwrap();
    own.neighbours(ask(&m.id)).await.unwrap();
    // A 4 MB id is not echoed back.
    let long = theirs.neighbours(ask(&"x".repeat(4 << 20))).await.unwrap_err();
    assert!(long.message().len() < 600, "{} bytes of message", long.message().len());

    // After the end, a batch from a worker that did not hold the UAV is refused, not acknowledged.
    let done = wait_for(&rest, &m.id, Duration::from_secs(120), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let (_, tx, mut inbound) = raw_session(&server, &rogue, false).await;
    let batch = DetectionBatch { seq: 7, mission_id: m.id.clone(), step: 0, uav: 0, detections: vec![] };
    tx.send(AgentMessage { kind: Some(agent_message::Kind::Detections(batch)) }).unwrap();
    loop {
        let msg = tokio::time::timeout(Duration::from_secs(30), inbound.next()).await.unwrap().unwrap().unwrap();
        match msg.kind {
            Some(server_message::Kind::Ack(a)) => {
                panic!("a stranger's batch for an ended mission was acknowledged: {a:?}")
            }
            Some(server_message::Kind::Reject(r)) => {
                assert_eq!(r.seq, 7);
                assert!(r.reason.contains("ended"), "{r:?}");
                break;
            }
            _ => {}
        }
    }
}
