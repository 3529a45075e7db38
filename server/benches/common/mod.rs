//! What the end-to-end benches share: a mission made for ingest, an in-process U0 on a fresh
//! database, and a bench worker that streams over a real `AgentService.Session`.

#![allow(dead_code)]

pub mod load;

use std::time::{Duration, Instant};

use kestrel_core::Preset;
use kestrel_core::screening::{Screener, ScreeningRng};
use kestrel_core::surrogate::CalibratedSurrogate;
use kestrel_proto::convert;
use kestrel_proto::v1::agent_message::Kind as Out;
use kestrel_proto::v1::agent_service_client::AgentServiceClient;
use kestrel_proto::v1::server_message::Kind as In;
use kestrel_proto::v1::{self, AgentMessage};
use tokio_stream::wrappers::UnboundedReceiverStream;

/// A mission made for ingest: `uavs` task points of `bands` × `sectors` elements, each UAV
/// hovering at its task point's coarse standoff, so each image shows about a third of a sphere.
pub fn mission(uavs: usize, bands: u32, sectors: u32, horizon: u32) -> kestrel_core::MissionSpec {
    let mut spec = Preset::Small.generate(1);
    spec.name = "ingest-bench".into();
    spec.space.size = kestrel_core::Vec3::new(150.0 + 230.0 * uavs as f64, 400.0, 200.0);
    spec.horizon = horizon;
    let template = spec.task_points[0].clone();
    spec.task_points = (0..uavs)
        .map(|i| {
            let mut t = template.clone();
            t.center = kestrel_core::Vec3::new(150.0 + 230.0 * i as f64, 200.0, 100.0);
            t.radius = 30.0;
            t.bands = bands;
            t.sectors = sectors;
            t.key = Vec::new();
            t.uninspected = Vec::new();
            t.defects = Vec::new();
            t
        })
        .collect();
    let camera = spec.uavs[0].camera.clone();
    spec.uavs = (0..uavs)
        .map(|i| kestrel_core::mission::UavSpec {
            start: spec.task_points[i].center + kestrel_core::Vec3::new(0.0, -75.0, 0.0),
            energy: 1e9,
            max_speed: 15.0,
            camera: camera.clone(),
        })
        .collect();
    spec
}

/// A U0 on a fresh database in `dir`, and a worker token for it.
pub async fn start_u0(dir: &std::path::Path, snapshot_every: u32) -> (kestrel_server::Running, String) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).expect("dir");
    let config = kestrel_server::ServerConfig {
        database: dir.join("kestrel.db"),
        http: "127.0.0.1:0".parse().expect("addr"),
        grpc: "127.0.0.1:0".parse().expect("addr"),
        lease_ttl: Duration::from_secs(10),
        snapshot_every,
        limits: kestrel_server::config::Limits { requests_per_second: 0, ..Default::default() },
        ..Default::default()
    };
    let running = kestrel_server::start(config).await.expect("server");
    let role = kestrel_server::auth::Role::Worker;
    let (_, token) = kestrel_server::auth::create_token(&running.app.store, role, "bench").await.expect("token");
    running.app.auth.reload().await.expect("tokens");
    (running, token)
}

/// Creates `spec` as a lockstep mission flown by the bench workers (their hover-and-shoot rule).
pub async fn lockstep_mission(
    running: &kestrel_server::Running,
    spec: kestrel_core::MissionSpec,
) -> kestrel_server::store::MissionRecord {
    let create = kestrel_server::missions::CreateMission {
        spec,
        seed: 1,
        policy: Default::default(),
        lockstep: true,
        idempotency_key: None,
        owner: None,
    };
    running.app.missions.create(create).await.expect("mission").0
}

/// What a bench worker saw.
#[derive(Debug, Default)]
pub struct WorkerReport {
    /// Detections acknowledged.
    pub acked: u64,
    /// Batches refused.
    pub rejected: u64,
    /// From each batch sent to its ack.
    pub ack_latencies: Vec<Duration>,
    /// From the first screening request to the session's end.
    pub elapsed: Duration,
}

/// A worker for up to `max_uavs` UAVs: hovers, shoots every step, screens with the surrogate and
/// streams the detections, until its leases are revoked (the mission ended).
pub async fn bench_worker(grpc: String, token: String, max_uavs: u32) -> WorkerReport {
    let channel = tonic::transport::Endpoint::from_shared(grpc).expect("url").connect().await.expect("connect");
    let bearer: tonic::metadata::MetadataValue<_> = format!("Bearer {token}").parse().expect("token");
    let mut client = AgentServiceClient::with_interceptor(channel, move |mut req: tonic::Request<()>| {
        req.metadata_mut().insert("authorization", bearer.clone());
        Ok(req)
    })
    .max_decoding_message_size(64 << 20);
    let capabilities = v1::Capabilities { policies: vec![], screener: "stand-in".into(), max_uavs, jobs: false };
    let register = v1::RegisterRequest { name: "bench".into(), capabilities: Some(capabilities) };
    let id = client.register(register).await.expect("register").into_inner().worker_id;
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    tx.send(AgentMessage { kind: Some(Out::Hello(v1::Hello { worker_id: id })) }).expect("hello");
    let mut inbound = client.session(UnboundedReceiverStream::new(rx)).await.expect("session").into_inner();
    let beat = tx.clone();
    tokio::spawn(async move {
        loop {
            tokio::time::sleep(Duration::from_millis(500)).await;
            if beat.send(AgentMessage { kind: Some(Out::Heartbeat(v1::Heartbeat {})) }).is_err() {
                return;
            }
        }
    });
    let mut sent = std::collections::HashMap::new();
    let mut report = WorkerReport::default();
    let (mut seq, mut start) = (0u64, None);
    while let Ok(Some(msg)) = inbound.message().await {
        match msg.kind {
            Some(In::Observe(req)) => {
                let still = |o: &v1::UavObservation| v1::UavAction {
                    uav: o.uav,
                    shoot: 1,
                    coop: 0,
                    movement: Some(v1::Vec3 { x: 0.0, y: 0.0, z: 0.0 }),
                };
                let actions = req.observations.iter().map(still).collect();
                let batch = v1::ActionBatch { mission_id: req.mission_id, step: req.step, actions };
                let _ = tx.send(AgentMessage { kind: Some(Out::Actions(batch)) });
            }
            Some(In::Screen(req)) => {
                start.get_or_insert_with(Instant::now);
                let frame: Vec<_> =
                    req.elements.iter().map(|e| convert::from_element_view(e, "e").expect("element")).collect();
                let mut scores = Vec::new();
                CalibratedSurrogate::embedded().screen(&frame, &mut ScreeningRng::new(req.seed), &mut scores);
                seq += 1;
                sent.insert(seq, (frame.len() as u64, Instant::now()));
                let detections = convert::detections(&frame, &scores);
                let batch =
                    v1::DetectionBatch { seq, mission_id: req.mission_id, step: req.step, uav: req.uav, detections };
                let _ = tx.send(AgentMessage { kind: Some(Out::Detections(batch)) });
            }
            Some(In::Ack(a)) => {
                if let Some((n, at)) = sent.remove(&a.seq) {
                    report.acked += n;
                    report.ack_latencies.push(at.elapsed());
                }
            }
            Some(In::Reject(_)) => report.rejected += 1,
            Some(In::Revoked(_)) => break,
            _ => {}
        }
    }
    report.elapsed = start.map_or(Duration::ZERO, |s| s.elapsed());
    report
}
