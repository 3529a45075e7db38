//! Several U0 replicas on one PostgreSQL database, on either run of the suite: two
//! `kestrel serve` processes, three workers that keep a session with each, and a paper-default
//! lockstep mission flown by whichever replica holds its lease.
//!
//! - Failover: the owner is SIGKILLed mid-mission; the other replica takes the mission over from
//!   its last committed step and it completes with exactly `kestrel eval`'s metrics, every
//!   acknowledged detection stored once.
//! - Split brain: the owner is paused (SIGSTOP) past its lease, the other takes over, then the
//!   paused one is resumed (SIGCONT): it commits nothing more, and the mission still ends exactly
//!   as an undisturbed one.

use std::time::{Duration, Instant};

use kestrel_core::Preset;

use crate::harness::*;

/// The mission: paper-default, lockstep, this seed.
const SEED: u64 = 16;
/// Mission leases of the replicas, in ms: a dead owner's missions move within about this long.
const LEASE_MS: &str = "1000";

/// Replicas `a` and `b`, three workers told only of `a` (they find `b` through their
/// registration), and the mission, created on `a` (so `a` flies it) and followed on `b` until
/// it has passed step 25.
struct MidMission {
    a: Server,
    b: Server,
    /// The three workers, killed on drop.
    workers: Vec<Worker>,
    /// The mission as `b` served it at step 25 or later.
    before: kestrel_client::Mission,
}

async fn mid_mission(name: &str) -> MidMission {
    let dir = temp_dir(name);
    let a =
        Server::builder(&dir, 3000).args(&["--replica-id", "a", "--mission-lease-ms", LEASE_MS]).own_postgres().start();
    let b = a.replica("b", &["--mission-lease-ms", LEASE_MS]);
    let workers = (0..3).map(|k| Worker::start(&a, 4, &format!("w{k}"))).collect();
    let m = submit(&a.rest(), "paper-default", SEED, true).await;
    // Any replica answers: follow the mission on b, which does not fly it.
    let before = wait_for(&b.rest(), &m.id, Duration::from_secs(120), |m| m.step >= 25).await;
    assert_eq!(
        before.status,
        kestrel_client::MissionStatus::Running,
        "the mission ended before the fault; make it longer"
    );
    MidMission { a, b, workers, before }
}

/// The value of the counter `name` on `server`'s `/metrics` (0 when absent).
async fn counter(server: &Server, name: &str) -> f64 {
    let text = reqwest::Client::new()
        .get(format!("{}/metrics", server.http))
        .bearer_auth(&server.tokens.viewer)
        .send()
        .await
        .expect("/metrics")
        .text()
        .await
        .expect("body");
    text.lines()
        .filter(|l| l.starts_with(name) && !l.starts_with('#'))
        .filter_map(|l| l.rsplit(' ').next()?.parse::<f64>().ok())
        .sum()
}

/// Waits until replica `owner` holds mission `id`'s lease in the database, or panics after `limit`.
async fn wait_owner(db: &str, id: &str, owner: &'static str, limit: Duration) {
    let sql: &'static str = match owner {
        "a" => "SELECT COUNT(*) FROM mission_leases WHERE mission_id = ? AND owner = 'a'",
        _ => "SELECT COUNT(*) FROM mission_leases WHERE mission_id = ? AND owner = 'b'",
    };
    let start = Instant::now();
    while count(db, sql, id).await != 1 {
        assert!(start.elapsed() < limit, "replica {owner} never took mission {id}'s lease");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The step the takeover resumed from, from `b`'s log line "mission resumed ... step=N".
fn resumed_step(b: &Server) -> u32 {
    let log = b.log_text();
    let line = log.lines().find(|l| l.contains("mission resumed")).expect("replica b resumed the mission");
    line.split("step=").nth(1).and_then(|s| s.split_whitespace().next()).and_then(|s| s.parse().ok()).expect("step")
}

#[tokio::test(flavor = "multi_thread")]
async fn a_killed_replicas_mission_is_taken_over_and_completes_exactly() {
    let MidMission { a, b, before, workers: _alive } = mid_mission("replica-kill").await;
    a.signal("KILL");
    let done = wait_for(&b.rest(), &before.id, Duration::from_secs(300), |m| m.status.is_terminal()).await;
    assert_ended_as_in_process(b.db(), &done, Preset::PaperDefault, SEED).await;
    let from = resumed_step(&b);
    assert!(u64::from(from) >= before.step, "b resumed from the last step a committed ({from} < {})", before.step);
    assert!(b.log_text().contains("took missions over"), "b says it took the mission over");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_paused_owner_commits_nothing_after_another_replica_took_over() {
    let MidMission { a, b, before, workers: _alive } = mid_mission("replica-pause").await;
    a.signal("STOP");
    wait_owner(b.db(), &before.id, "b", Duration::from_secs(30)).await;
    let from = resumed_step_when_logged(&b, Duration::from_secs(30)).await;
    a.signal("CONT");
    let done = wait_for(&b.rest(), &before.id, Duration::from_secs(300), |m| m.status.is_terminal()).await;
    assert_ended_as_in_process(b.db(), &done, Preset::PaperDefault, SEED).await;
    // a committed steps 1..=from before the pause (b resumed from a's last commit) and none after.
    assert_eq!(
        counter(&a, "kestrel_mission_steps_total").await,
        f64::from(from),
        "a committed a step after b took over"
    );
    let log = a.log_text();
    assert!(log.contains("lease lost") || log.contains("the mission's lease is no longer ours"), "a noticed: {log}");
    assert!(!log.contains("mission ended"), "a recorded no end of a mission it no longer flew");
}

/// [`resumed_step`] once b has logged it (it takes the lease, then resumes).
async fn resumed_step_when_logged(b: &Server, limit: Duration) -> u32 {
    let start = Instant::now();
    while !b.log_text().contains("mission resumed") {
        assert!(start.elapsed() < limit, "b took the lease but never resumed the mission");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    resumed_step(b)
}
