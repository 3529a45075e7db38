//! Load: 50 worker connections streaming for 60 s while operators poll (issue 14). U0 runs
//! in-process on a fresh database; 50 bench workers each hold one UAV of one lockstep mission of
//! 50 task points, hover, shoot every step and stream their detections; 4 operator loops poll
//! `GET /missions/{id}` and `GET /missions/{id}/tasks` over REST as fast as U0 answers. After 60 s
//! the mission is cancelled. Reports errors (refused batches, non-2xx answers), the acknowledged
//! detections, each batch's ack latency (sent to acknowledged) p50 / p99 / max, the REST latency,
//! and this process's resident memory at the start, its peak, and the end.
//!
//! `cargo bench -p kestrel-server --bench load` (plain main, not criterion: one long run);
//! `KESTREL_LOAD_SECONDS=10` for a shorter one.

mod common;

use std::time::{Duration, Instant};

/// Worker connections, one UAV each.
const WORKERS: usize = 50;
/// Operator loops polling REST.
const OPERATORS: usize = 4;

/// This process's resident set, in MiB (Linux).
fn rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kib: f64 = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    kib / 1024.0
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    if sorted.is_empty() {
        return Duration::ZERO;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let seconds: u64 = std::env::var("KESTREL_LOAD_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(60);
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
    let dir = std::env::temp_dir().join(format!("kestrel-bench-load-{}", std::process::id()));
    rt.block_on(async {
        let rss_start = rss_mib();
        let (running, worker_token) = common::start_u0(&dir, 10).await;
        let store = &running.app.store;
        let (_, operator) =
            kestrel_server::auth::create_token(store, kestrel_server::auth::Role::Operator, "load").await.expect("token");
        running.app.auth.reload().await.expect("tokens");
        let grpc = format!("http://{}", running.grpc);
        let workers: Vec<_> =
            (0..WORKERS).map(|_| tokio::spawn(common::bench_worker(grpc.clone(), worker_token.clone(), 1))).collect();
        // Let every worker connect before the mission leases its UAVs.
        while running.app.registry.connected() < WORKERS {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        let spec = common::mission(WORKERS, 20, 30, 100_000);
        let mission = common::lockstep_mission(&running, spec).await;
        let stop = Instant::now() + Duration::from_secs(seconds);
        let http = format!("http://{}", running.http);
        let operators: Vec<_> = (0..OPERATORS)
            .map(|k| {
                let (http, token, id) = (http.clone(), operator.clone(), mission.id.clone());
                tokio::spawn(async move {
                    let client = reqwest::Client::new();
                    let (mut ok, mut errors, mut latencies) = (0u64, 0u64, Vec::new());
                    while Instant::now() < stop {
                        let path = if k % 2 == 0 { format!("/missions/{id}") } else { format!("/missions/{id}/tasks") };
                        let at = Instant::now();
                        match client.get(format!("{http}{path}")).bearer_auth(&token).send().await {
                            Ok(r) if r.status().is_success() => {
                                let _ = r.bytes().await;
                                ok += 1;
                                latencies.push(at.elapsed());
                            }
                            _ => errors += 1,
                        }
                    }
                    (ok, errors, latencies)
                })
            })
            .collect();
        let mut rss_peak = rss_mib();
        let mut series = Vec::new();
        let begun = Instant::now();
        while Instant::now() < stop {
            tokio::time::sleep(Duration::from_millis(500)).await;
            rss_peak = rss_peak.max(rss_mib());
            if begun.elapsed().as_secs() >= 10 * (series.len() as u64 + 1) {
                series.push(format!("{} s: {:.0} MiB", begun.elapsed().as_secs(), rss_mib()));
            }
        }
        let at_end = running.app.missions.record(&mission.id).await.expect("mission");
        running.app.missions.cancel(&mission.id).await.expect("cancel");
        let mut acked = 0u64;
        let mut rejected = 0u64;
        let mut ack = Vec::new();
        for w in workers {
            let r = w.await.expect("worker");
            acked += r.acked;
            rejected += r.rejected;
            ack.extend(r.ack_latencies);
        }
        let (mut polls, mut poll_errors, mut rest) = (0u64, 0u64, Vec::new());
        for o in operators {
            let (ok, errors, latencies) = o.await.expect("operator");
            polls += ok;
            poll_errors += errors;
            rest.extend(latencies);
        }
        ack.sort();
        rest.sort();
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        println!(
            "load: {WORKERS} workers, {OPERATORS} operators, {seconds} s: {} steps, {acked} detections acknowledged ({:.0}/s), {rejected} batches refused",
            at_end.step,
            acked as f64 / seconds as f64
        );
        println!(
            "ack latency over {} batches: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            ack.len(),
            ms(percentile(&ack, 0.5)),
            ms(percentile(&ack, 0.99)),
            ms(percentile(&ack, 1.0))
        );
        println!(
            "REST polls: {polls} answered ({:.0}/s), {poll_errors} errors; p50 {:.2} ms, p99 {:.2} ms",
            polls as f64 / seconds as f64,
            ms(percentile(&rest, 0.5)),
            ms(percentile(&rest, 0.99))
        );
        println!("resident memory: {rss_start:.0} MiB at start, {rss_peak:.0} MiB peak, {:.0} MiB at the end", rss_mib());
        println!("resident memory every 10 s: {}", series.join(", "));
    });
    let _ = std::fs::remove_dir_all(&dir);
}
