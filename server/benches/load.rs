//! Load: 50 worker connections streaming for 60 s while operators poll. U0 runs
//! in-process on a fresh database; 50 bench workers each hold one UAV of one lockstep mission of
//! 50 task points, hover, shoot every step and stream their detections; 4 operator loops poll
//! `GET /missions/{id}` and `GET /missions/{id}/tasks` over REST as fast as U0 answers. After 60 s
//! the mission is cancelled. Reports errors (refused batches, non-2xx answers), the acknowledged
//! detections, each batch's ack latency (sent to acknowledged) p50 / p99 / max, the REST latency,
//! and this process's resident memory at the start, its peak, and the end.
//!
//! `cargo bench -p kestrel-server --bench load` (plain main, not criterion: one long run);
//! `KESTREL_LOAD_SECONDS=10` for a shorter one; `KESTREL_BENCH_POSTGRES=postgres://...` runs it
//! on PostgreSQL too, after SQLite. The run itself is `common::load`, which the
//! `load` test asserts on.

mod common;

use std::time::Duration;

use common::load::{OPERATORS, WORKERS, percentile};

fn main() {
    let seconds: u64 = std::env::var("KESTREL_LOAD_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(60);
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
    let dir = std::env::temp_dir().join(format!("kestrel-bench-load-{}", std::process::id()));
    // SQLite, then PostgreSQL when `KESTREL_BENCH_POSTGRES` names a database (emptied first),
    // one after the other in this run.
    let mut engines = vec![("sqlite", None)];
    if let Ok(url) = std::env::var("KESTREL_BENCH_POSTGRES") {
        engines.push(("postgres", Some(url)));
    }
    for (engine, postgres) in engines {
        let r = rt.block_on(common::load::run(&dir, seconds, postgres.as_deref()));
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        println!(
            "load on {engine}: {WORKERS} workers, {OPERATORS} operators, {seconds} s: {} steps, {} detections acknowledged ({:.0}/s), {} stored, {} batches refused",
            r.steps,
            r.acked,
            r.acked as f64 / seconds as f64,
            r.stored,
            r.rejected
        );
        println!(
            "ack latency over {} batches: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            r.ack.len(),
            ms(percentile(&r.ack, 0.5)),
            ms(percentile(&r.ack, 0.99)),
            ms(percentile(&r.ack, 1.0))
        );
        println!(
            "REST polls: {} answered ({:.0}/s), {} errors; p50 {:.2} ms, p99 {:.2} ms",
            r.polls,
            r.polls as f64 / seconds as f64,
            r.poll_errors,
            ms(percentile(&r.rest, 0.5)),
            ms(percentile(&r.rest, 0.99))
        );
        println!(
            "resident memory: {:.0} MiB at start, {:.0} MiB peak, {:.0} MiB at the end",
            r.rss_start, r.rss_peak, r.rss_end
        );
        let series: Vec<String> = r.rss_series.iter().map(|(s, m)| format!("{s} s: {m:.0} MiB")).collect();
        println!("resident memory every 10 s: {}", series.join(", "));
    }
    let _ = std::fs::remove_dir_all(&dir);
}
