//! The load run: 50 worker connections streaming while operators poll, shared by the
//! `load` bench (60 s, figures printed) and the `load` test (asserted: no errors, every
//! acknowledged detection stored once, memory that levels off).
//!
//! U0 runs in-process on a fresh database; each bench worker holds one UAV of one lockstep mission
//! of 50 task points, hovers, shoots every step and streams its detections; operator loops poll
//! `GET /missions/{id}` and `GET /missions/{id}/tasks` over REST as fast as U0 answers. At the end
//! the mission is cancelled.

use std::time::{Duration, Instant};

/// Worker connections, one UAV each.
pub(crate) const WORKERS: usize = 50;
/// Operator loops polling REST.
pub(crate) const OPERATORS: usize = 4;

/// What a load run saw.
#[derive(Debug)]
pub(crate) struct LoadReport {
    /// Steps the mission made.
    pub steps: i64,
    /// Detections acknowledged to the workers.
    pub acked: u64,
    /// Detections in the store at the end.
    pub stored: u64,
    /// Batches refused.
    pub rejected: u64,
    /// Each batch's time from sent to acknowledged, sorted.
    pub ack: Vec<Duration>,
    /// REST polls answered with 2xx.
    pub polls: u64,
    /// REST polls that failed or answered otherwise.
    pub poll_errors: u64,
    /// Each answered poll's latency, sorted.
    pub rest: Vec<Duration>,
    /// This process's resident set at the start, in MiB.
    pub rss_start: f64,
    /// Its peak, in MiB.
    pub rss_peak: f64,
    /// Its size every 10 s: (seconds since the mission began, MiB).
    pub rss_series: Vec<(u64, f64)>,
    /// Its size at the end, in MiB.
    pub rss_end: f64,
}

/// This process's resident set, in MiB (Linux).
pub(crate) fn rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kib: f64 = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    kib / 1024.0
}

/// The `p` quantile of sorted durations.
pub(crate) fn percentile(sorted: &[Duration], p: f64) -> Duration {
    if sorted.is_empty() {
        return Duration::ZERO;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// Runs the load for `seconds` on a fresh U0 in `dir` (on SQLite, or the PostgreSQL database
/// `postgres` names, emptied first).
pub(crate) async fn run(dir: &std::path::Path, seconds: u64, postgres: Option<&str>) -> LoadReport {
    let rss_start = rss_mib();
    let u0 = super::start_u0_on(dir, 10, postgres).await;
    let workers: Vec<_> =
        (0..WORKERS).map(|_| tokio::spawn(super::bench_worker(u0.grpc(), u0.worker_token.clone(), 1))).collect();
    // Let every worker connect before the mission leases its UAVs.
    while u0.workers_connected().await < WORKERS {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let spec = super::mission(WORKERS, 20, 30, 100_000);
    let mission = super::lockstep_mission(&u0, spec).await;
    let stop = Instant::now() + Duration::from_secs(seconds);
    let http = u0.http();
    let operators: Vec<_> = (0..OPERATORS)
        .map(|k| {
            let (http, token, id) = (http.clone(), u0.operator_token.clone(), mission.clone());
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
            series.push((begun.elapsed().as_secs(), rss_mib()));
        }
    }
    let at_end = u0.mission(&mission).await;
    u0.cancel(&mission).await;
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
    let stored = u0.mission(&mission).await["detections"].as_u64().expect("detections");
    ack.sort();
    rest.sort();
    LoadReport {
        steps: at_end["step"].as_i64().expect("step"),
        acked,
        stored,
        rejected,
        ack,
        polls,
        poll_errors,
        rest,
        rss_start,
        rss_peak,
        rss_series: series,
        rss_end: rss_mib(),
    }
}
