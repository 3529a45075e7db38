//! MADDPG learns the peer environment: a short run of the reference setting on simple_spread
//! must beat uniform-random play by a wide margin on held-out seeds. (The full 750,000-step
//! result against the reference PyTorch MADDPG is measured by `kestrel train --scenario
//! simple_spread`, docs/benchmarks.md.)

use std::ops::ControlFlow;

use kestrel_core::policy_name::Learner;
use kestrel_learn::simple_spread::{SpreadConfig, mean_team_return, random_action};
use kestrel_learn::trainer::{self, TrainSpec};

#[test]
fn maddpg_beats_random_play_after_a_short_run() {
    let dir = std::env::temp_dir().join(format!("kestrel-spread-{}", std::process::id()));
    let spec = TrainSpec {
        algo: Learner::Maddpg,
        scenario: "simple_spread".into(),
        seed: 3,
        episodes: Some(4000),
        checkpoint_every: 1000,
        demo_episodes: 0,
        validate_every: 0,
        residual: false,
    };
    let summary = trainer::run(&spec, &dir, &mut |_| ControlFlow::Continue(())).unwrap();
    let trained = summary.eval_return.unwrap();
    let random = mean_team_return(SpreadConfig::default(), 100, 1000, |_, _, rng| random_action(rng));
    eprintln!("after 4000 episodes (100k steps): trained {trained:.2}, random {random:.2}");
    assert!(trained > random + 8.0, "trained {trained} vs random {random}");
    std::fs::remove_dir_all(dir).ok();
}
