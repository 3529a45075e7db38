//! A worker token that floods: a session that never reads its replies is slowed, then cut off,
//! with U0's memory bounded; registrations are rate limited and cannot grow the workers table.

use std::time::Duration;

use kestrel_client::grpc::{AgentMessage, Capabilities, DetectionBatch, Hello, RegisterRequest, agent_message};

use crate::harness::*;

fn capabilities() -> Capabilities {
    Capabilities { policies: vec![], screener: "none".into(), max_uavs: 0, jobs: false }
}

#[tokio::test(flavor = "multi_thread")]
async fn a_session_that_never_reads_its_replies_is_cut_off_and_memory_stays_bounded() {
    let dir = temp_dir("unread-session");
    // A worker an answer timeout behind on its acks is cut off: one second here.
    let server = Server::builder(&dir, 3000).args(&["--answer-timeout-ms", "1000"]).start();
    let flooder = mint(server.db(), "worker", "flooder");
    let mut client = kestrel_client::grpc::agents(&server.grpc, Some(&flooder)).await.unwrap();
    let register = RegisterRequest { name: "flooder".into(), capabilities: Some(capabilities()) };
    let id = client.register(register).await.unwrap().into_inner().worker_id;
    let (tx, rx) = tokio::sync::mpsc::channel(1024);
    tx.send(AgentMessage { kind: Some(agent_message::Kind::Hello(Hello { worker_id: id })) }).await.unwrap();
    // The replies are never read: the stream is held and never polled.
    let _replies = client.session(tokio_stream::wrappers::ReceiverStream::new(rx)).await.unwrap();
    let before = server.rss_mib();
    // The finding sent 300,000 batches (each answered with a reject) and U0 grew by 130 MB.
    let mut sent = 0u64;
    for seq in 0..300_000u64 {
        let batch = DetectionBatch { seq, mission_id: "none".into(), step: 0, uav: 0, detections: vec![] };
        let message = AgentMessage { kind: Some(agent_message::Kind::Detections(batch)) };
        match tokio::time::timeout(Duration::from_secs(10), tx.send(message)).await {
            Ok(Ok(())) => sent += 1,
            // U0 stopped reading (slowed), or the session is gone (cut off).
            _ => break,
        }
    }
    let mut log = server.log_text();
    for _ in 0..100 {
        if log.contains("session closed") {
            break;
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
        log = server.log_text();
    }
    let after = server.rss_mib();
    eprintln!("{sent} batches sent before U0 pushed back; memory {before:.0} MiB before, {after:.0} MiB after");
    assert!(sent < 300_000, "U0 read all 300,000 batches of a worker that reads none of its replies");
    // U0 ended the session itself, while the client still held it open.
    assert!(log.contains("the worker's reply stream is cut or gone; session closed"), "the session was never cut");
    assert!(log.contains("worker disconnected"), "the session was never cut");
    assert!(after - before < 40.0, "U0 grew from {before:.0} MiB to {after:.0} MiB");
    // U0 goes on serving others.
    assert!(server.rest().missions().await.is_ok());
}

#[tokio::test(flavor = "multi_thread")]
async fn registrations_are_rate_limited_and_a_token_keeps_at_most_its_cap_of_workers() {
    let dir = temp_dir("register-flood");
    let server =
        Server::builder(&dir, 3000).args(&["--max-workers-per-token", "10", "--rate-limit-per-token", "20"]).start();
    let flooder = mint(server.db(), "worker", "flooder");
    let mut client = kestrel_client::grpc::agents(&server.grpc, Some(&flooder)).await.unwrap();
    let (mut registered, mut limited) = (0, 0);
    let mut last = String::new();
    for i in 0..300 {
        let register = RegisterRequest { name: format!("w{i}"), capabilities: Some(capabilities()) };
        match client.register(register).await {
            Ok(r) => {
                registered += 1;
                last = r.into_inner().worker_id;
            }
            Err(s) if s.code() == tonic::Code::ResourceExhausted => limited += 1,
            Err(s) => panic!("register {i}: {s:?}"),
        }
    }
    // Bursts of twice the rate pass, then about the rate a second.
    assert!(limited > 0, "300 registrations in a row were never rate limited");
    assert!(registered >= 10, "{registered} registered");
    let rows = count(server.db(), "SELECT COUNT(*) FROM workers WHERE token_id = ?", token_id(&flooder)).await;
    assert_eq!(rows, 10, "{registered} registered, {limited} limited");
    // The newest registration is among those kept, and it can open its session.
    let newest = count(server.db(), "SELECT COUNT(*) FROM workers WHERE id = ?", &last).await;
    assert_eq!(newest, 1);
}
