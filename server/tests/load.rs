//! Load as a test: 50 worker connections stream for 60 s while 4 operators poll REST,
//! on an in-process U0. Asserted: no batch refused, no REST error, every acknowledged detection
//! stored and none twice, and memory that levels off (the second half of the run may grow it by
//! at most [`GROWTH_MIB`]; an uncached-statement leak once grew it 100 MiB in 30 s). Latencies are
//! figures, not assertions: `cargo bench -p kestrel-server --bench load` prints them.

#[path = "../benches/common/mod.rs"]
mod common;

/// Seconds of load (`KESTREL_LOAD_SECONDS` overrides).
const SECONDS: u64 = 60;
/// Most the resident set may grow from the run's middle to its end, in MiB.
const GROWTH_MIB: f64 = 48.0;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fifty_streaming_workers_and_polling_operators_lose_nothing_and_memory_levels_off() {
    let seconds = std::env::var("KESTREL_LOAD_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(SECONDS);
    let dir = std::env::temp_dir().join(format!("kestrel-test-load-{}", std::process::id()));
    let r = common::load::run(&dir, seconds, None).await;
    println!(
        "{} steps, {} detections acked, {} stored, {} batches refused, {} polls ({} failed); memory {:.0} MiB at start, {:?} (s, MiB), {:.0} at the end",
        r.steps, r.acked, r.stored, r.rejected, r.polls, r.poll_errors, r.rss_start, r.rss_series, r.rss_end
    );
    assert!(r.steps > 0 && r.acked > 0, "the mission must make progress: {} steps, {} acked", r.steps, r.acked);
    assert_eq!(r.rejected, 0, "no batch of a lease holder may be refused");
    assert!(r.polls > 0, "operators must be answered");
    assert_eq!(r.poll_errors, 0, "no REST poll may fail");
    assert!(r.stored >= r.acked, "every acknowledged detection is stored: {} stored, {} acked", r.stored, r.acked);
    let options = sqlx::sqlite::SqliteConnectOptions::new().filename(dir.join("kestrel.db"));
    let pool = sqlx::SqlitePool::connect_with(options).await.unwrap();
    let (rows, twice): (i64, i64) = sqlx::query_as(
        "SELECT (SELECT COUNT(*) FROM detections),
                (SELECT COUNT(*) FROM (SELECT 1 FROM detections GROUP BY mission, step, uav, task, element HAVING COUNT(*) > 1))",
    )
    .fetch_one(&pool)
    .await
    .unwrap();
    assert_eq!(rows as u64, r.stored, "the mission's count is the table's");
    assert_eq!(twice, 0, "no detection is stored twice");
    let middle = r.rss_series.iter().find(|(s, _)| *s >= seconds / 2).map(|(_, m)| *m).unwrap_or(r.rss_peak);
    assert!(
        r.rss_end - middle <= GROWTH_MIB,
        "memory must level off: {middle:.0} MiB at the middle, {:.0} MiB at the end (series {:?})",
        r.rss_end,
        r.rss_series
    );
    pool.close().await;
    let _ = std::fs::remove_dir_all(&dir);
}
