//! Detection ingest over the gRPC stream into SQLite, end to end, against its ceiling in the same
//! run. U0 runs in-process on a fresh database; a bench worker opens a real `AgentService.Session`,
//! holds every UAV's lease, keeps each UAV hovering in front of its task point and capturing every
//! step, screens each image with the stand-in screener and streams the detections. The figure is
//! detections acknowledged (durable) per second of wall time. The ceiling is raw batched multi-row
//! inserts of as many rows, same schema and settings, one transaction.
//!
//! `cargo bench -p kestrel-server --bench stream_ingest` (plain main, not criterion: one long run).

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

/// UAVs, each with its own task point.
const UAVS: usize = 8;
/// Steps measured.
const STEPS: u32 = 30;

/// A mission made for ingest: big grids (6,000 elements a task point), every UAV hovering at its
/// task point's coarse standoff, so each image shows about a third of a sphere.
fn mission() -> kestrel_core::MissionSpec {
    let mut spec = Preset::Small.generate(1);
    spec.name = "stream-ingest".into();
    spec.space.size = kestrel_core::Vec3::new(2000.0, 400.0, 200.0);
    spec.horizon = STEPS;
    let template = spec.task_points[0].clone();
    spec.task_points = (0..UAVS)
        .map(|i| {
            let mut t = template.clone();
            t.center = kestrel_core::Vec3::new(150.0 + 230.0 * i as f64, 200.0, 100.0);
            t.radius = 30.0;
            t.bands = 60;
            t.sectors = 100;
            t.key = Vec::new();
            t.uninspected = Vec::new();
            t.defects = Vec::new();
            t
        })
        .collect();
    let camera = spec.uavs[0].camera.clone();
    spec.uavs = (0..UAVS)
        .map(|i| kestrel_core::mission::UavSpec {
            start: spec.task_points[i].center + kestrel_core::Vec3::new(0.0, -75.0, 0.0),
            energy: 1e6,
            max_speed: 15.0,
            camera: camera.clone(),
        })
        .collect();
    spec
}

async fn bench_worker(grpc: String, token: String) -> (u64, Duration) {
    let channel = tonic::transport::Endpoint::from_shared(grpc).expect("url").connect().await.expect("connect");
    let bearer: tonic::metadata::MetadataValue<_> = format!("Bearer {token}").parse().expect("token");
    let mut client = AgentServiceClient::with_interceptor(channel, move |mut req: tonic::Request<()>| {
        req.metadata_mut().insert("authorization", bearer.clone());
        Ok(req)
    })
    .max_decoding_message_size(64 << 20);
    let id = client
        .register(v1::RegisterRequest {
            name: "bench".into(),
            capabilities: Some(v1::Capabilities {
                policies: vec![],
                screener: "stand-in".into(),
                max_uavs: UAVS as u32,
                jobs: false,
            }),
        })
        .await
        .expect("register")
        .into_inner()
        .worker_id;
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
    let mut sizes = std::collections::HashMap::new();
    let (mut acked, mut seq, mut start) = (0u64, 0u64, None);
    while let Ok(Some(msg)) = inbound.message().await {
        match msg.kind {
            Some(In::Observe(req)) => {
                let actions = req
                    .observations
                    .iter()
                    .map(|o| v1::UavAction {
                        uav: o.uav,
                        shoot: 1,
                        coop: 0,
                        movement: Some(v1::Vec3 { x: 0.0, y: 0.0, z: 0.0 }),
                    })
                    .collect();
                let _ = tx.send(AgentMessage {
                    kind: Some(Out::Actions(v1::ActionBatch { mission_id: req.mission_id, step: req.step, actions })),
                });
            }
            Some(In::Screen(req)) => {
                start.get_or_insert_with(Instant::now);
                let frame: Vec<_> =
                    req.elements.iter().map(|e| convert::from_element_view(e, "e").expect("element")).collect();
                let mut scores = Vec::new();
                CalibratedSurrogate::embedded().screen(&frame, &mut ScreeningRng::new(req.seed), &mut scores);
                seq += 1;
                sizes.insert(seq, frame.len() as u64);
                let detections = convert::detections(&frame, &scores);
                let batch =
                    v1::DetectionBatch { seq, mission_id: req.mission_id, step: req.step, uav: req.uav, detections };
                let _ = tx.send(AgentMessage { kind: Some(Out::Detections(batch)) });
            }
            Some(In::Ack(a)) => acked += sizes.remove(&a.seq).unwrap_or(0),
            Some(In::Revoked(_)) => break,
            _ => {}
        }
    }
    (acked, start.map_or(Duration::ZERO, |s| s.elapsed()))
}

fn main() {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
    let dir = std::env::temp_dir().join(format!("kestrel-bench-stream-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let (acked, elapsed, ceiling) = rt.block_on(async {
        let config = kestrel_server::ServerConfig {
            database: dir.join("kestrel.db"),
            http: "127.0.0.1:0".parse().expect("addr"),
            grpc: "127.0.0.1:0".parse().expect("addr"),
            lease_ttl: Duration::from_secs(10),
            snapshot_every: STEPS,
            ..Default::default()
        };
        let running = kestrel_server::start(config).await.expect("server");
        let role = kestrel_server::auth::Role::Worker;
        let (_, token) = kestrel_server::auth::create_token(&running.app.store, role, "bench").await.expect("token");
        running.app.auth.reload().await.expect("tokens");
        let worker = tokio::spawn(bench_worker(format!("http://{}", running.grpc), token));
        let spec = mission();
        running
            .app
            .missions
            .create(kestrel_server::missions::CreateMission {
                spec,
                seed: 1,
                policy: "greedy-fine".into(),
                lockstep: true,
                idempotency_key: None,
                owner: None,
            })
            .await
            .expect("mission");
        let (acked, elapsed) = worker.await.expect("worker");
        let ceiling = ceiling_rows_per_second(&dir, acked as usize).await;
        (acked, elapsed, ceiling)
    });
    let rate = acked as f64 / elapsed.as_secs_f64();
    println!(
        "stream ingest: {acked} detections acknowledged in {:.2} s over {STEPS} steps of {UAVS} UAVs: {rate:.0} detections/s",
        elapsed.as_secs_f64()
    );
    println!(
        "ceiling (raw batched multi-row inserts, one transaction): {ceiling:.0} rows/s; stream/ceiling = {:.2}",
        rate / ceiling
    );
    let _ = std::fs::remove_dir_all(&dir);
}

async fn ceiling_rows_per_second(dir: &std::path::Path, rows: usize) -> f64 {
    use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
    let options = SqliteConnectOptions::new()
        .filename(dir.join("raw.db"))
        .create_if_missing(true)
        .journal_mode(SqliteJournalMode::Wal)
        .synchronous(SqliteSynchronous::Full);
    let pool = SqlitePoolOptions::new().max_connections(1).connect_with(options).await.expect("raw db");
    sqlx::query(
        "CREATE TABLE detections (id INTEGER PRIMARY KEY, mission INTEGER, step INTEGER, uav INTEGER, task INTEGER,
         element INTEGER, quality REAL, crack REAL, corrosion REAL, loosening REAL, deformation REAL, c_coarse REAL);
         CREATE INDEX detections_by_mission ON detections (mission, id)",
    )
    .execute(&pool)
    .await
    .expect("table");
    let all: Vec<u32> = (0..rows as u32).collect();
    let start = Instant::now();
    let mut tx = pool.begin().await.expect("tx");
    for chunk in all.chunks(2_900) {
        let mut qb = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
            "INSERT INTO detections (mission, step, uav, task, element, quality, crack, corrosion, loosening, deformation, c_coarse) ",
        );
        qb.push_values(chunk, |mut b, i| {
            b.push_bind("bench")
                .push_bind(i / 10_000)
                .push_bind(0)
                .push_bind(0)
                .push_bind(i % 10_000)
                .push_bind(0.5)
                .push_bind(0.1)
                .push_bind(0.2)
                .push_bind(0.3)
                .push_bind(0.4)
                .push_bind(0.4);
        });
        qb.build().execute(&mut *tx).await.expect("insert");
    }
    tx.commit().await.expect("commit");
    rows as f64 / start.elapsed().as_secs_f64()
}
