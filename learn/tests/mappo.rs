//! MAPPO learns the peer environment, resumes exactly, and refuses what it cannot use. (The
//! 1,000,000-step result against the reference PyTorch MAPPO is measured by
//! `bench/mappo_spread.sh`, docs/benchmarks.md.)

mod common;

use std::ops::ControlFlow;
use std::path::PathBuf;

use common::records;
use kestrel_core::policy_name::Learner;
use kestrel_learn::policy::{Executor, LearnedPolicy};
use kestrel_learn::simple_spread::{SpreadConfig, mean_team_return, random_action};
use kestrel_learn::trainer::{self, RunDir, TrainSpec};

fn spec(episodes: u64) -> TrainSpec {
    TrainSpec {
        algo: Learner::Mappo,
        scenario: "simple_spread".into(),
        seed: 3,
        episodes: Some(episodes),
        checkpoint_every: 256,
        demo_episodes: 0,
        validate_every: 0,
        residual: false,
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kestrel-mappo-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

/// The shared actor's raw output for one agent's observation.
fn logits(policy: &LearnedPolicy, probe: &[f32]) -> Vec<f32> {
    match policy.executor() {
        Executor::Shared(actor) => actor.forward(&probe[..18]),
        other => panic!("a MAPPO policy has one shared actor, not {other:?}"),
    }
}

#[test]
fn mappo_beats_random_play_after_a_short_run() {
    let dir = scratch("learns");
    let summary = trainer::run(&spec(3200), &dir, &mut |_| ControlFlow::Continue(())).unwrap();
    let trained = summary.eval_return.unwrap();
    let random = mean_team_return(SpreadConfig::default(), 100, 1000, |_, _, rng| random_action(rng));
    eprintln!("after 3200 episodes (80k steps): trained {trained:.2}, random {random:.2}");
    assert!(trained > random + 8.0, "trained {trained} vs random {random}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_stopped_mappo_run_resumes_at_its_batch_as_if_never_stopped() {
    let (whole, split) = (scratch("whole"), scratch("split"));
    let probe = vec![0.1f32; 3 * 18];
    trainer::run(&spec(1280), &whole, &mut |_| ControlFlow::Continue(())).unwrap();
    // A stop asked for at episode 600 takes effect when its batch of 128 is learned from, at 640.
    let first = trainer::run(&spec(1280), &split, &mut |r| {
        if r.episode + 1 == 600 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    })
    .unwrap();
    assert_eq!((first.episodes, first.finished), (640, false));
    let stopped = LearnedPolicy::load(&RunDir { dir: split.clone() }.policy()).unwrap();
    let second = trainer::run(&spec(1280), &split, &mut |_| ControlFlow::Continue(())).unwrap();
    assert_eq!((second.resumed_from, second.episodes, second.finished), (Some(640), 1280, true));
    assert_eq!(records(&split), records(&whole), "the resumed run's records are the uninterrupted run's");
    let done = LearnedPolicy::load(&RunDir { dir: split.clone() }.policy()).unwrap();
    let reference = LearnedPolicy::load(&RunDir { dir: whole.clone() }.policy()).unwrap();
    assert_eq!(done.act_features(&probe), reference.act_features(&probe));
    assert_ne!(logits(&stopped, &probe), logits(&done, &probe), "it trained on after resuming");
    // The shared actor executes its mode: one-hot actions, the same for the same observation.
    let a = done.act_features(&probe);
    assert!(a.chunks_exact(5).all(|one| one.iter().sum::<f32>() == 1.0 && one.iter().all(|v| *v == 0.0 || *v == 1.0)));
    std::fs::remove_dir_all(whole).ok();
    std::fs::remove_dir_all(split).ok();
}

#[test]
fn mappo_refuses_demonstrations_and_names_the_field() {
    let dir = scratch("demos");
    let s = TrainSpec { scenario: "small".into(), demo_episodes: 5, ..spec(10) };
    let err = trainer::run(&s, &dir, &mut |_| ControlFlow::Continue(())).unwrap_err().to_string();
    assert!(err.contains("demo_episodes") && err.contains("on-policy"), "{err}");
    assert!(!dir.exists());
}
