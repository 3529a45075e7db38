//! Detection ingest over the gRPC stream into SQLite, end to end, against its ceiling in the same
//! run. U0 runs in-process on a fresh database; a bench worker opens a real `AgentService.Session`,
//! holds every UAV's lease, keeps each UAV hovering in front of its task point and capturing every
//! step, screens each image with the stand-in screener and streams the detections. The figure is
//! detections acknowledged (durable) per second of wall time. The ceiling is raw batched multi-row
//! inserts of as many rows, same schema and settings, one transaction.
//!
//! `cargo bench -p kestrel-server --bench stream_ingest` (plain main, not criterion: one long run).

mod common;

use std::time::Instant;

/// UAVs, each with its own task point.
const UAVS: usize = 8;
/// Steps measured.
const STEPS: u32 = 30;
/// Rounds, each on a fresh U0 and database; the median ratio is the figure (one round lasts
/// about a second, and a shared 2-core machine moves single rounds by ±0.1).
const ROUNDS: usize = 5;

fn main() {
    let mut ratios = Vec::new();
    for round in 1..=ROUNDS {
        // A runtime per round: dropping it stops the round's U0.
        let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
        let dir = std::env::temp_dir().join(format!("kestrel-bench-stream-{}-{round}", std::process::id()));
        let (acked, elapsed, ceiling) = rt.block_on(async {
            let u0 = common::start_u0(&dir, STEPS).await;
            let worker = tokio::spawn(common::bench_worker(u0.grpc(), u0.worker_token.clone(), UAVS as u32));
            let spec = common::mission(UAVS, 60, 100, STEPS);
            common::lockstep_mission(&u0, spec).await;
            let report = worker.await.expect("worker");
            let (acked, elapsed) = (report.acked, report.elapsed);
            let ceiling = ceiling_rows_per_second(&dir, acked as usize).await;
            (acked, elapsed, ceiling)
        });
        drop(rt);
        let _ = std::fs::remove_dir_all(&dir);
        let rate = acked as f64 / elapsed.as_secs_f64();
        println!(
            "round {round}: {acked} detections acknowledged in {:.2} s over {STEPS} steps of {UAVS} UAVs: {rate:.0} detections/s; \
             ceiling (raw batched multi-row inserts, one transaction) {ceiling:.0} rows/s; stream/ceiling = {:.2}",
            elapsed.as_secs_f64(),
            rate / ceiling
        );
        ratios.push(rate / ceiling);
    }
    ratios.sort_by(f64::total_cmp);
    println!(
        "stream/ceiling, median of {ROUNDS} rounds: {:.2} (range {:.2}-{:.2})",
        ratios[ROUNDS / 2],
        ratios[0],
        ratios[ROUNDS - 1]
    );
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
