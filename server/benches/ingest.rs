//! Detection ingest: the store's two paths (one transaction per image, and a step's images grouped
//! in the step's commit, which the runner uses) on SQLite and, with `KESTREL_BENCH_POSTGRES`, on
//! PostgreSQL, against the ceiling, raw batched multi-row inserts of the same rows into SQLite in
//! one transaction.
//! `KESTREL_BENCH_POSTGRES=postgres://... cargo bench -p kestrel-server --bench ingest --features bench-store`.

use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kestrel_server::store::{Database, DetectionRow, Store};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};

/// Detections in one image (a coarse frame shows about 15 elements on paper-default).
const PER_IMAGE: usize = 16;
/// Images per measured iteration.
const IMAGES: usize = 64;

fn rows(step: u32) -> Vec<DetectionRow> {
    (0..PER_IMAGE as u32)
        .map(|element| DetectionRow { task: step % 40, element, quality: 0.5, scores: [0.1, 0.2, 0.3, 0.4] })
        .collect()
}

fn ingest(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("runtime");
    let dir = std::env::temp_dir().join(format!("kestrel-bench-ingest-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let mut group = c.benchmark_group("ingest");
    group.throughput(Throughput::Elements((PER_IMAGE * IMAGES) as u64));
    group.measurement_time(Duration::from_secs(8));

    // Ours on each engine: SQLite, and PostgreSQL when `KESTREL_BENCH_POSTGRES` names a database
    // (emptied first; start a durable cluster with `KESTREL_PG_DURABLE=1 tests/postgres.sh start`).
    let mut engines = vec![("sqlite", Database::Sqlite(dir.join("store.db")))];
    if let Ok(url) = std::env::var("KESTREL_BENCH_POSTGRES") {
        rt.block_on(empty_postgres(&url));
        engines.push(("postgres", Database::Postgres(url)));
    }
    for (engine, database) in engines {
        let store = rt.block_on(Store::open(&database, Duration::from_secs(3))).expect("store");
        let spec = kestrel_core::Preset::Small.generate(1);
        let env = kestrel_core::Environment::new(spec.clone(), Default::default()).expect("env");
        let elements: Vec<_> = env.element_reports().collect();
        let uavs: Vec<_> = env.uav_reports().collect();
        let new = kestrel_server::store::NewMission {
            id: "bench",
            name: "bench",
            spec_json: "{}",
            seed: 1,
            policy: kestrel_core::policy_name::PolicyName::default(),
            lockstep: true,
            horizon: 1,
            metrics_json: "{}",
            idempotency_key: None,
            owner: None,
        };
        let fence =
            rt.block_on(store.insert_mission(&new, &spec, &elements, &uavs, "bench")).expect("mission").expect("new");

        // One transaction per image, as the runner once stored each batch before acknowledging it.
        let mut step = 0u32;
        group.bench_function(format!("{engine}/store_per_image_transaction"), |b| {
            b.iter(|| {
                rt.block_on(async {
                    for uav in 0..IMAGES as u32 {
                        store.insert_detections("bench", step, uav, &rows(step)).await.expect("insert");
                    }
                });
                step += 1;
            })
        });

        // Grouped: a step's images in the step's one transaction, under the mission's lease (what
        // the runner does).
        let mut step = 1_000_000u32;
        group.bench_function(format!("{engine}/store_step_group_commit"), |b| {
            b.iter(|| {
                let images: Vec<(u32, u32, Vec<DetectionRow>)> =
                    (0..IMAGES as u32).map(|uav| (step, uav, rows(step))).collect();
                let images: Vec<(u32, u32, &[DetectionRow])> =
                    images.iter().map(|(s, u, r)| (*s, *u, r.as_slice())).collect();
                rt.block_on(store.commit_step(&fence, "bench", 1, "{}", Some("{}"), &images, &[], &[], &[], &[]))
                    .expect("commit");
                step += 1;
            })
        });
    }

    // Ceiling: the same rows into the same schema, one multi-row statement per 90 rows, one
    // transaction, nothing else.
    let options = SqliteConnectOptions::new()
        .filename(dir.join("raw.db"))
        .create_if_missing(true)
        .journal_mode(SqliteJournalMode::Wal)
        .synchronous(SqliteSynchronous::Full);
    let pool = rt.block_on(SqlitePoolOptions::new().max_connections(1).connect_with(options)).expect("raw db");
    rt.block_on(
        sqlx::query(
            "CREATE TABLE detections (id INTEGER PRIMARY KEY, mission INTEGER, step INTEGER, uav INTEGER, task INTEGER,
             element INTEGER, quality REAL, crack REAL, corrosion REAL, loosening REAL, deformation REAL, c_coarse REAL);
             CREATE INDEX detections_by_mission ON detections (mission, id)",
        )
        .execute(&pool),
    )
    .expect("table");
    let mut step = 0u32;
    group.bench_function("raw_batched_inserts_one_transaction", |b| {
        b.iter(|| {
            rt.block_on(async {
                let all: Vec<(u32, DetectionRow)> = (0..IMAGES as u32).flat_map(|uav| rows(step).into_iter().map(move |r| (uav, r))).collect();
                let mut tx = pool.begin().await.expect("tx");
                for chunk in all.chunks(2_900) {
                    let mut qb = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                        "INSERT INTO detections (mission, step, uav, task, element, quality, crack, corrosion, loosening, deformation, c_coarse) ",
                    );
                    qb.push_values(chunk, |mut b, (uav, r)| {
                        let s = r.scores;
                        b.push_bind(1i64).push_bind(step).push_bind(*uav).push_bind(r.task).push_bind(r.element).push_bind(r.quality)
                            .push_bind(s[0]).push_bind(s[1]).push_bind(s[2]).push_bind(s[3]).push_bind(s[3]);
                    });
                    qb.build().execute(&mut *tx).await.expect("insert");
                }
                tx.commit().await.expect("commit");
            });
            step += 1;
        })
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

/// Drops every table of the database at `url`, so the store migrates a fresh schema.
async fn empty_postgres(url: &str) {
    use sqlx::Connection;
    let mut conn = sqlx::PgConnection::connect(url).await.expect("KESTREL_BENCH_POSTGRES");
    sqlx::query("DROP SCHEMA public CASCADE").execute(&mut conn).await.expect("drop schema");
    sqlx::query("CREATE SCHEMA public").execute(&mut conn).await.expect("create schema");
}

criterion_group!(benches, ingest);
criterion_main!(benches);
