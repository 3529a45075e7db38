//! Faults as a suite: a seeded schedule of worker SIGKILLs, workers stalled past their
//! lease (SIGSTOP, then SIGCONT) and U0 SIGKILL-and-restarts during one lockstep paper-hard
//! mission (in wind, so each UAV's gust must survive every restart of U0), at two snapshot
//! cadences. After all of it the mission completes with exactly the in-process metrics and every
//! detection stored once: no acknowledged detection lost, none twice.

use std::time::Duration;

use kestrel_core::Preset;
use rand::{Rng, SeedableRng};

use crate::harness::*;

/// What the schedule does at one of its points.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Fault {
    /// SIGKILL one worker and start a fresh one in its place.
    KillWorker,
    /// SIGSTOP one worker past its lease, then SIGCONT it.
    StallWorker,
    /// SIGKILL U0 and start it again on the same database.
    RestartU0,
}

/// Counts of what was injected.
#[derive(Debug, Default)]
struct Injected {
    worker_kills: u32,
    stalls: u32,
    u0_restarts: u32,
}

async fn survive_faults(name: &str, snapshot_every: u32, seed: u64) {
    const SEED: u64 = 1000;
    const LEASE_MS: u64 = 600;
    let dir = temp_dir(name);
    // Paced at 40 ms a step (about 13 s of flight), so that the 32 faults, whose injection takes
    // about as long (six 1.2 s stalls, six restarts), all land before the mission ends on either
    // store; unpaced, a fast run could end with some still to come.
    let mut server =
        Server::builder(&dir, LEASE_MS).snapshot_every(snapshot_every).args(&["--step-interval-ms", "40"]).start();
    let mut workers: Vec<Worker> = (0..3).map(|k| Worker::start(&server, 3, &format!("w{k}"))).collect();
    let m = submit(&server.rest(), "paper-hard", SEED, true).await;

    // The schedule: 32 points, one every 8 steps from step 8 (the mission ends at step 320);
    // 6 restart U0, 6 stall a worker, 20 kill one. The order and the victims come from the seed.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut faults = vec![Fault::RestartU0; 6];
    faults.extend([Fault::StallWorker; 6]);
    faults.extend([Fault::KillWorker; 20]);
    for k in (1..faults.len()).rev() {
        faults.swap(k, rng.random_range(0..=k));
    }
    let mut injected = Injected::default();
    let mut spawned = workers.len();
    for (k, fault) in faults.iter().enumerate() {
        let at = 8 + 8 * k as u64;
        let now =
            wait_for(&server.rest(), &m.id, Duration::from_secs(120), |m| m.step >= at || m.status.is_terminal()).await;
        if now.status.is_terminal() {
            break;
        }
        let victim = rng.random_range(0..workers.len());
        match fault {
            Fault::KillWorker => {
                workers[victim].kill();
                workers[victim] = Worker::start(&server, 3, &format!("w{spawned}"));
                spawned += 1;
                injected.worker_kills += 1;
            }
            Fault::StallWorker => {
                workers[victim].signal("STOP");
                tokio::time::sleep(Duration::from_millis(2 * LEASE_MS)).await;
                workers[victim].signal("CONT");
                injected.stalls += 1;
            }
            Fault::RestartU0 => {
                server.kill_and_restart();
                injected.u0_restarts += 1;
            }
        }
    }
    let done = wait_for(&server.rest(), &m.id, Duration::from_secs(300), |m| m.status.is_terminal()).await;
    eprintln!("{name}: seed {seed}, snapshot every {snapshot_every}: {injected:?}, ended at step {}", done.step);
    assert!(injected.worker_kills >= 20 && injected.u0_restarts >= 5, "too few faults reached: {injected:?}");
    assert_ended_as_in_process(server.db(), &done, Preset::PaperHard, SEED).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn thirty_two_faults_with_a_snapshot_every_step_change_nothing() {
    survive_faults("faults-every-step", 1, 14).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn thirty_two_faults_with_a_snapshot_every_seventh_step_change_nothing() {
    survive_faults("faults-every-7", 7, 15).await;
}
