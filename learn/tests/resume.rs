//! A run stopped mid-training resumes from its checkpoint: the counters, the networks, the
//! replay buffer and the metric history continue where the checkpoint left them.

mod common;

use std::ops::ControlFlow;

use common::records;
use kestrel_core::policy_name::Learner;
use kestrel_learn::policy::LearnedPolicy;
use kestrel_learn::run::{CRITIC_LOSS, EpisodeRecord};
use kestrel_learn::trainer::{self, RunDir, TrainSpec};

fn spec(episodes: u64) -> TrainSpec {
    TrainSpec {
        algo: Learner::Maddpg,
        scenario: "simple_spread".into(),
        seed: 5,
        episodes: Some(episodes),
        checkpoint_every: 400,
        demo_episodes: 0,
        validate_every: 0,
        residual: false,
    }
}

fn stop_at(episode: u64) -> impl FnMut(&EpisodeRecord) -> ControlFlow<()> {
    move |r| if r.episode + 1 == episode { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
}

#[test]
fn a_stopped_run_resumes_at_its_last_checkpoint_as_if_never_stopped() {
    let root = std::env::temp_dir().join(format!("kestrel-resume-{}", std::process::id()));
    std::fs::remove_dir_all(&root).ok();
    let (whole, split, refilled) = (root.join("whole"), root.join("split"), root.join("refilled"));
    let probe = vec![0.1f32; 3 * 18];
    let uninterrupted = trainer::run(&spec(2000), &whole, &mut |_| ControlFlow::Continue(())).unwrap();
    assert_eq!((uninterrupted.episodes, uninterrupted.finished), (2000, true));

    // Stop after episode 1,500 of 2,000: the checkpoint at 1,200 is the last periodic one, but
    // stopping writes one too, with the replay log (updates began at episode 1,024, once 25,600
    // steps were stored).
    let first = trainer::run(&spec(2000), &split, &mut stop_at(1500)).unwrap();
    assert_eq!((first.episodes, first.finished), (1500, false));
    let files = RunDir { dir: split.clone() };
    assert!(files.replay_log().exists(), "an unfinished run keeps its replay log");
    let stopped = LearnedPolicy::load(&files.policy()).unwrap();
    let mut seen = Vec::new();
    let second = trainer::run(&spec(2000), &split, &mut |r| {
        seen.push(r.episode);
        ControlFlow::Continue(())
    })
    .unwrap();
    assert_eq!(second.resumed_from, Some(1500));
    assert_eq!(seen.first(), Some(&1500), "the resumed run starts after the checkpoint");
    assert_eq!((second.episodes, second.steps, second.finished), (2000, 50_000, true));
    assert!(!files.replay_log().exists(), "a finished run deletes its replay log");
    let resumed = records(&split);
    assert_eq!(resumed.iter().map(|r| r.episode).collect::<Vec<_>>(), (0..2000).collect::<Vec<_>>());
    // Networks, optimizer moments, generator and replay rows came back: every record and the
    // final policy are those of the run that was never stopped.
    assert_eq!(resumed, records(&whole), "the resumed run's records are the uninterrupted run's");
    let done = LearnedPolicy::load(&files.policy()).unwrap();
    let reference = LearnedPolicy::load(&RunDir { dir: whole.clone() }.policy()).unwrap();
    assert_eq!(done.act_features(&probe), reference.act_features(&probe));
    assert_ne!(stopped.act_features(&probe), done.act_features(&probe), "it trained on after resuming");

    // Without its replay log a run still resumes, refilling 25,600 steps (1,024 episodes)
    // before it updates again (an update comes every 100 steps: every fourth episode).
    trainer::run(&spec(2000), &refilled, &mut stop_at(1500)).unwrap();
    std::fs::remove_file(RunDir { dir: refilled.clone() }.replay_log()).unwrap();
    let third = trainer::run(&spec(2000), &refilled, &mut |_| ControlFlow::Continue(())).unwrap();
    assert_eq!((third.resumed_from, third.episodes, third.finished), (Some(1500), 2000, true));
    let updated = |r: &EpisodeRecord| r.get(CRITIC_LOSS).is_some();
    let after = records(&refilled);
    assert_eq!(after[1024..1500].iter().filter(|r| updated(r)).count(), 119, "updates before the stop");
    assert!(!after[1500..2000].iter().any(updated), "no updates while the buffer refills");
    std::fs::remove_dir_all(root).ok();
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
