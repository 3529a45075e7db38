//! What a hostile client tries: each defect the hostile review found, with the test that
//! failed before its fix.

use std::time::Duration;

use kestrel_client::grpc::{
    AgentMessage, Capabilities, Detection, DetectionBatch, Hello, RegisterRequest, agent_message, server_message,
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

    // A client that registers to fly nothing, then forges screenings of UAV 0's images (with a
    // worker token of its own: it is an insider).
    let rogue = mint(server.db(), "worker", "rogue");
    let mut client = kestrel_client::grpc::agents(&server.grpc, Some(&rogue)).await.unwrap();
    let capabilities = Capabilities { policies: vec![], screener: "none".into(), max_uavs: 0, jobs: false };
    let register = RegisterRequest { name: "rogue".into(), capabilities: Some(capabilities) };
    let id = client.register(register).await.unwrap().into_inner().worker_id;
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    let send = |kind| tx.send(AgentMessage { kind: Some(kind) }).unwrap();
    send(agent_message::Kind::Hello(Hello { worker_id: id }));
    let mut inbound = client.session(UnboundedReceiverStream::new(rx)).await.unwrap().into_inner();
    let running = wait_for(&rest, &m.id, Duration::from_secs(60), |m| m.step >= 2 || m.status.is_terminal()).await;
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
    let done = wait_for(&rest, &m.id, Duration::from_secs(120), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let (expected, expected_detections) = in_process(Preset::Small, 21);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();
    assert_eq!(got, expected);
    assert_eq!(done.detections, expected_detections);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_worker_that_heartbeats_but_never_screens_loses_its_uavs_and_the_mission_goes_on() {
    use kestrel_core::policy::Policy;
    let dir = temp_dir("hung-screener");
    let server = Server::start(&dir, 3000);
    let rest = server.rest();

    // A worker that flies its UAVs (Greedy-Fine, as a real one would) and heartbeats, but never
    // answers a screening request. Before, it held even a non-lockstep mission at step 0.
    let mut client = kestrel_client::grpc::agents(&server.grpc, Some(&server.tokens.worker)).await.unwrap();
    let capabilities = Capabilities { policies: vec![], screener: "hung".into(), max_uavs: 3, jobs: false };
    let register = RegisterRequest { name: "hung".into(), capabilities: Some(capabilities) };
    let id = client.register(register).await.unwrap().into_inner().worker_id;
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    tx.send(AgentMessage { kind: Some(agent_message::Kind::Hello(Hello { worker_id: id })) }).unwrap();
    let mut inbound = client.session(UnboundedReceiverStream::new(rx)).await.unwrap().into_inner();
    let m = submit(&rest, "small", 25, true).await;
    let (leased_tx, leased) = tokio::sync::oneshot::channel();
    let hung = tokio::spawn(async move {
        let mut leased_tx = Some(leased_tx);
        let mut screen_requests = 0u32;
        let mut policy = kestrel_core::policy::GreedyFine;
        let mut beat = tokio::time::interval(Duration::from_millis(300));
        loop {
            tokio::select! {
                _ = beat.tick() => {
                    let heartbeat = AgentMessage { kind: Some(agent_message::Kind::Heartbeat(Default::default())) };
                    if tx.send(heartbeat).is_err() { return screen_requests; }
                }
                msg = inbound.next() => match msg.and_then(Result::ok).and_then(|m| m.kind) {
                    Some(server_message::Kind::Lease(_)) => { if let Some(t) = leased_tx.take() { let _ = t.send(()); } }
                    Some(server_message::Kind::Screen(_)) => screen_requests += 1,
                    Some(server_message::Kind::Observe(req)) => {
                        let actions = req.observations.iter().map(|o| {
                            let obs = kestrel_proto::convert::from_observation(&o.observation.clone().unwrap_or_default());
                            let mut a = [kestrel_core::Action::default()];
                            policy.act(std::slice::from_ref(&obs), &mut a);
                            kestrel_proto::convert::action(o.uav, &a[0])
                        }).collect();
                        let batch = kestrel_client::grpc::ActionBatch { mission_id: req.mission_id, step: req.step, actions };
                        let _ = tx.send(AgentMessage { kind: Some(agent_message::Kind::Actions(batch)) });
                    }
                    Some(_) => {}
                    None => return screen_requests,
                }
            }
        }
    });
    tokio::time::timeout(Duration::from_secs(30), leased).await.expect("the hung worker got no lease").unwrap();
    // A real worker joins; once the hung one misses its deadline, the UAVs move to it.
    let _worker = Worker::start(&server, 3, "real");
    let done = wait_for(&rest, &m.id, Duration::from_secs(180), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();
    let (expected, expected_detections) = in_process(Preset::Small, 25);
    assert_eq!(got, expected);
    assert_eq!(done.detections, expected_detections);
    hung.abort();
    let log = server.log_text();
    assert!(log.contains("no answer in time; lease moved"), "the lease never moved");
}

/// Reads from `stream` until U0 closes it (returns what came), or panics after `limit`.
fn read_until_closed(stream: &mut std::net::TcpStream, limit: Duration) -> String {
    use std::io::Read;
    stream.set_read_timeout(Some(limit)).unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        match stream.read(&mut buf) {
            Ok(0) => return String::from_utf8_lossy(&got).into_owned(),
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => {
                return String::from_utf8_lossy(&got).into_owned();
            }
            Err(e) => panic!("U0 kept the connection open ({e}); got so far: {}", String::from_utf8_lossy(&got)),
        }
    }
}

#[test]
fn slow_headers_slow_bodies_and_idle_connections_are_cut_off() {
    use std::io::Write;
    let dir = temp_dir("http-timeouts");
    let server = Server::builder(&dir, 3000)
        .args(&["--http-header-timeout-ms", "1000", "--http-request-timeout-ms", "2000"])
        .start();
    let addr = server.http.trim_start_matches("http://").to_string();
    let limit = Duration::from_secs(20);
    // Without the timeouts, each of these would hold its connection for as long as the client liked.
    // Connects and sends nothing.
    let mut silent = std::net::TcpStream::connect(&addr).unwrap();
    assert_eq!(read_until_closed(&mut silent, limit), "");
    // Sends half a header, then stalls.
    let mut slow = std::net::TcpStream::connect(&addr).unwrap();
    slow.write_all(b"GET /missions HTTP/1.1\r\nHost: x\r\n").unwrap();
    assert_eq!(read_until_closed(&mut slow, limit), "");
    // Sends its headers and a tenth of the body it announced: 408 with the JSON error.
    let mut body = std::net::TcpStream::connect(&addr).unwrap();
    let head = format!(
        "POST /missions HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {}\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{{\"preset\":",
        server.tokens.operator
    );
    body.write_all(head.as_bytes()).unwrap();
    let answer = read_until_closed(&mut body, limit);
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains("\"deadline_exceeded\""), "{answer}");
    // A complete request answered, then the keep-alive connection left idle: closed.
    let mut idle = std::net::TcpStream::connect(&addr).unwrap();
    idle.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    let answer = read_until_closed(&mut idle, limit);
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
}
