//! What a hostile client tried (issue 14): each defect found, with the test that failed before
//! its fix.

use std::time::Duration;

use kestrel_client::grpc::{
    AgentMessage, AgentServiceClient, Capabilities, Detection, DetectionBatch, Hello, RegisterRequest, agent_message,
    server_message,
};
use kestrel_core::Preset;
use tokio_stream::StreamExt;
use tokio_stream::wrappers::UnboundedReceiverStream;

use crate::harness::*;

#[tokio::test(flavor = "multi_thread")]
async fn a_detection_batch_from_a_worker_without_the_lease_is_refused_and_shows_nothing() {
    let dir = temp_dir("forged");
    let server = Server::start(&dir, 3000);
    let _worker = Worker::start(&server, 3, "w1");
    let rest = server.rest();
    let m = submit(&rest, "small", 21, true).await;

    // A client that registers to fly nothing, then forges screenings of UAV 0's images.
    let mut client = AgentServiceClient::connect(server.grpc.clone()).await.unwrap();
    let capabilities = Capabilities { policies: vec![], screener: "none".into(), max_uavs: 0, jobs: false };
    let register = RegisterRequest { name: "rogue".into(), capabilities: Some(capabilities) };
    let id = client.register(register).await.unwrap().into_inner().worker_id;
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    let send = |kind| tx.send(AgentMessage { kind: Some(kind) }).unwrap();
    send(agent_message::Kind::Hello(Hello { worker_id: id }));
    let mut inbound = client.session(UnboundedReceiverStream::new(rx)).await.unwrap().into_inner();
    let running = wait_for(&rest, &m.id, Duration::from_secs(60), |m| m.step >= 2 || m.status != "running").await;
    let forged = |seq, step| DetectionBatch {
        seq,
        mission_id: m.id.clone(),
        step,
        uav: 0,
        detections: vec![Detection { task: 0, element: 0, quality: 1.0, scores: vec![0.999; 4] }],
    };
    // One batch for a step already stored, one for the step in flight.
    send(agent_message::Kind::Detections(forged(1, 0)));
    send(agent_message::Kind::Detections(forged(2, running.step as u32)));
    let mut replies = Vec::new();
    while replies.len() < 2 {
        let msg = tokio::time::timeout(Duration::from_secs(30), inbound.next()).await.unwrap().unwrap().unwrap();
        match msg.kind {
            Some(server_message::Kind::Ack(a)) => panic!("forged batch {} acknowledged", a.seq),
            Some(server_message::Kind::Reject(r)) => replies.push(r),
            _ => {}
        }
    }
    for r in &replies {
        assert_eq!(r.field, "uav", "{r:?}");
        assert!(!r.reason.contains("expected task"), "a reject must not say what the image shows: {r:?}");
    }

    // The real worker's screenings are the ones stored: the mission equals the in-process run.
    let done = wait_for(&rest, &m.id, Duration::from_secs(120), |m| m.status != "running").await;
    assert_eq!(done.status, "completed", "{:?}", done.error);
    let (expected, expected_detections) = in_process(Preset::Small, 21);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();
    assert_eq!(got, expected);
    assert_eq!(done.detections, expected_detections);
}
