//! A run stopped mid-training resumes from its checkpoint: the counters, the networks and the
//! metric history continue where the checkpoint left them.

use std::ops::ControlFlow;

use kestrel_learn::policy::LearnedPolicy;
use kestrel_learn::run::EpisodeRecord;
use kestrel_learn::trainer::{self, Algo, RunDir, TrainSpec};

fn spec(episodes: u64) -> TrainSpec {
    TrainSpec {
        algo: Algo::Maddpg,
        scenario: "simple_spread".into(),
        seed: 5,
        episodes: Some(episodes),
        checkpoint_every: 400,
        demo_episodes: 0,
        validate_every: 0,
    }
}

#[test]
fn a_stopped_run_resumes_at_its_last_checkpoint() {
    let dir = std::env::temp_dir().join(format!("kestrel-resume-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    // Stop after episode 1,500 of 3,000: the checkpoint at 1,200 is the last periodic one, but
    // stopping writes one too. The replay buffer is not checkpointed: the resumed run refills
    // 25,600 steps (1,024 episodes) before it updates again, so it runs 1,500 more episodes.
    let first = trainer::run(&spec(3000), &dir, &mut |r| {
        if r.episode + 1 == 1500 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    })
    .unwrap();
    assert_eq!((first.episodes, first.finished), (1500, false));
    let stopped = LearnedPolicy::load(&RunDir { dir: dir.clone() }.policy()).unwrap();
    let mut seen = Vec::new();
    let second = trainer::run(&spec(3000), &dir, &mut |r| {
        seen.push(r.episode);
        ControlFlow::Continue(())
    })
    .unwrap();
    assert_eq!(second.resumed_from, Some(1500));
    assert_eq!(seen.first(), Some(&1500), "the resumed run starts after the checkpoint");
    assert_eq!((second.episodes, second.steps, second.finished), (3000, 75_000, true));
    let lines = std::fs::read_to_string(RunDir { dir: dir.clone() }.metrics()).unwrap();
    let episodes: Vec<u64> = lines.lines().map(|l| serde_json::from_str::<EpisodeRecord>(l).unwrap().episode).collect();
    assert_eq!(episodes, (0..3000).collect::<Vec<_>>(), "one record per episode, none lost or repeated");
    // The resumed networks started from the stopped ones and trained on: not the same weights.
    let done = LearnedPolicy::load(&RunDir { dir: dir.clone() }.policy()).unwrap();
    let probe = vec![0.1f32; 3 * 18];
    assert_ne!(stopped.act_features(&probe), done.act_features(&probe));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn an_unknown_scenario_is_refused_before_anything_is_written() {
    let dir = std::env::temp_dir().join(format!("kestrel-refuse-{}", std::process::id()));
    let mut s = spec(10);
    s.scenario = "huge".into();
    let err = trainer::run(&s, &dir, &mut |_| ControlFlow::Continue(())).unwrap_err().to_string();
    assert!(err.contains("scenario") && err.contains("huge"), "{err}");
    assert!(!dir.exists());
}
