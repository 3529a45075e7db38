//! What the end-to-end benches share: a mission made for ingest, an in-process U0 on a fresh
//! database, and a bench worker that streams over a real `AgentService.Session`.

#![allow(dead_code)]

pub(crate) mod load;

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
pub(crate) fn mission(uavs: usize, bands: u32, sectors: u32, horizon: u32) -> kestrel_core::MissionSpec {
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

/// A U0 started in-process on a fresh database in `dir`, on ports the system picks.
pub(crate) struct BenchU0 {
    /// Where it listens.
    pub running: kestrel_server::Running,
    /// A worker token.
    pub worker_token: String,
    /// An operator token.
    pub operator_token: String,
    /// REST as an operator.
    pub rest: reqwest::Client,
}

impl BenchU0 {
    /// The REST base URL.
    pub(crate) fn http(&self) -> String {
        format!("http://{}", self.running.http)
    }

    /// The gRPC URL.
    pub(crate) fn grpc(&self) -> String {
        format!("http://{}", self.running.grpc)
    }

    /// `GET path` as the operator, as JSON.
    pub(crate) async fn get(&self, path: &str) -> serde_json::Value {
        let url = format!("{}{path}", self.http());
        let answer = self.rest.get(url).bearer_auth(&self.operator_token).send().await.expect("GET");
        assert!(answer.status().is_success(), "GET {path}: {}", answer.status());
        answer.json().await.expect("JSON")
    }

    /// The mission `id` as `GET /missions/{id}` shows it.
    pub(crate) async fn mission(&self, id: &str) -> serde_json::Value {
        self.get(&format!("/missions/{id}")).await
    }

    /// Workers with a session open, from `/metrics`.
    pub(crate) async fn workers_connected(&self) -> usize {
        let url = format!("{}/metrics", self.http());
        let text = self.rest.get(url).bearer_auth(&self.operator_token).send().await.expect("GET /metrics");
        let text = text.text().await.expect("metrics");
        text.lines()
            .find_map(|l| l.strip_prefix("kestrel_workers_connected "))
            .and_then(|v| v.trim().parse::<f64>().ok())
            .map_or(0, |v| v as usize)
    }

    /// Cancels the mission `id`.
    pub(crate) async fn cancel(&self, id: &str) {
        let url = format!("{}/missions/{id}", self.http());
        let answer = self.rest.delete(url).bearer_auth(&self.operator_token).send().await.expect("DELETE");
        assert!(answer.status().is_success(), "cancel: {}", answer.status());
    }
}

/// Starts a U0 on a fresh database in `dir` with tokens of its own, as `kestrel serve` would
/// with `--snapshot-every snapshot_every` and no rate limit.
pub(crate) async fn start_u0(dir: &std::path::Path, snapshot_every: u32) -> BenchU0 {
    start_u0_on(dir, snapshot_every, None).await
}

/// [`start_u0`] on `postgres` (a `postgres://` URL, emptied first) instead of SQLite when given.
pub(crate) async fn start_u0_on(dir: &std::path::Path, snapshot_every: u32, postgres: Option<&str>) -> BenchU0 {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).expect("dir");
    let database = match postgres {
        Some(url) => {
            use sqlx::Connection;
            let mut conn = sqlx::PgConnection::connect(url).await.expect("postgres");
            sqlx::query("DROP SCHEMA public CASCADE").execute(&mut conn).await.expect("drop schema");
            sqlx::query("CREATE SCHEMA public").execute(&mut conn).await.expect("create schema");
            kestrel_server::Database::Postgres(url.to_string())
        }
        None => kestrel_server::Database::Sqlite(dir.join("kestrel.db")),
    };
    let tokens = kestrel_server::tokens::Role::Worker;
    let (_, worker_token) = kestrel_server::tokens::create(&database, tokens, "bench").await.expect("token");
    let operator = kestrel_server::tokens::Role::Operator;
    let (_, operator_token) = kestrel_server::tokens::create(&database, operator, "bench").await.expect("token");
    let config = kestrel_server::ServerConfig {
        database,
        http: "127.0.0.1:0".parse().expect("addr"),
        grpc: "127.0.0.1:0".parse().expect("addr"),
        lease_ttl: Duration::from_secs(10),
        snapshot_every,
        limits: kestrel_server::Limits { requests_per_second: 0, ..Default::default() },
        ..Default::default()
    };
    let running = kestrel_server::start(config).await.expect("server");
    BenchU0 { running, worker_token, operator_token, rest: reqwest::Client::new() }
}

/// Creates `spec` as a lockstep mission flown by the bench workers (their hover-and-shoot rule),
/// through `POST /missions`; returns its id.
pub(crate) async fn lockstep_mission(u0: &BenchU0, spec: kestrel_core::MissionSpec) -> String {
    let body = serde_json::json!({ "spec": spec, "seed": 1, "lockstep": true });
    let url = format!("{}/missions", u0.http());
    let answer = u0.rest.post(url).bearer_auth(&u0.operator_token).json(&body).send().await.expect("POST");
    assert_eq!(answer.status(), reqwest::StatusCode::CREATED, "POST /missions");
    let mission: serde_json::Value = answer.json().await.expect("JSON");
    mission["id"].as_str().expect("id").to_string()
}

/// What a bench worker saw.
#[derive(Debug, Default)]
pub(crate) struct WorkerReport {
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
pub(crate) async fn bench_worker(grpc: String, token: String, max_uavs: u32) -> WorkerReport {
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
