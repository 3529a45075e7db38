//! A run keeps the policy that flew the validation missions best, records every validation
//! in its metrics, and a resumed run goes on comparing against the policy it kept.

use std::ops::ControlFlow;

use kestrel_core::Preset;
use kestrel_core::policy_name::Learner;
use kestrel_learn::policy::LearnedPolicy;
use kestrel_learn::run::EpisodeRecord;
use kestrel_learn::trainer::{self, RunDir, TrainSpec};
use kestrel_learn::validation::{self, Score, Validation};

fn spec() -> TrainSpec {
    TrainSpec {
        algo: Learner::Maddpg,
        scenario: "small".into(),
        seed: 2,
        episodes: Some(4),
        checkpoint_every: 1,
        demo_episodes: 0,
        validate_every: 2,
        residual: false,
    }
}

/// The validations a run's metrics recorded, as (episodes done, score).
fn validations(dir: &RunDir) -> Vec<(u64, Score)> {
    let text = std::fs::read_to_string(dir.metrics()).unwrap();
    text.lines()
        .map(|l| serde_json::from_str::<EpisodeRecord>(l).unwrap())
        .filter_map(|r| {
            Some((
                r.episode + 1,
                Score {
                    completion_time: r.get(validation::COMPLETION_TIME)?,
                    completed: r.get(validation::COMPLETED)?,
                    coverage: r.get(validation::COVERAGE)?,
                },
            ))
        })
        .collect()
}

#[test]
fn a_run_keeps_its_best_validated_policy_across_a_resume() {
    let dir = std::env::temp_dir().join(format!("kestrel-validation-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let files = RunDir { dir: dir.clone() };
    // Stop after episode 3: validated once (after 2), checkpointed after 3.
    let first = trainer::run(&spec(), &dir, &mut |r| {
        if r.episode + 1 == 3 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    })
    .unwrap();
    assert_eq!(first.selected_episode, Some(2));
    let second = trainer::run(&spec(), &dir, &mut |_| ControlFlow::Continue(())).unwrap();
    assert_eq!(second.resumed_from, Some(3));

    // Validated after episodes 2 and 4; the later one is kept only if it is the better (and
    // beats the earlier beyond the missions' noise, which the metrics do not show).
    let seen = validations(&files);
    assert_eq!(seen.iter().map(|(e, _)| *e).collect::<Vec<_>>(), vec![2, 4]);
    let kept = second.selected_episode.expect("a kept policy");
    let (best_episode, best) = if kept == 4 { seen[1] } else { seen[0] };
    assert_eq!(best_episode, kept);
    assert!(kept == 2 || seen[1].1.better_than(&seen[0].1), "{seen:?}");
    assert_eq!(second.validation, Some(best));

    // The policy file is that policy, with each mission's time, and it flies the validation
    // missions to the same score.
    let mut policy = LearnedPolicy::load(&files.policy()).unwrap();
    assert_eq!(policy.info().episodes, best_episode);
    assert_eq!(policy.info().validation, Some(best));
    let times = &policy.info().validation_times;
    assert_eq!(times.len(), 20);
    assert!((times.iter().sum::<f64>() / 20.0 - best.completion_time).abs() < 1e-9);
    let again = Validation::new(Preset::Small, Learner::Maddpg.env_options()).score(&mut policy).unwrap();
    assert_eq!(again, best);
    assert!((0.0..=1.0).contains(&best.coverage) && best.completion_time > 0.0, "{best:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_residual_run_is_first_validated_as_its_teacher_when_the_demonstrations_end() {
    let dir = std::env::temp_dir().join(format!("kestrel-validation-residual-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let files = RunDir { dir: dir.clone() };
    let spec = TrainSpec { demo_episodes: 2, episodes: Some(3), validate_every: 50, residual: true, ..spec() };
    let summary = trainer::run(&spec, &dir, &mut |_| ControlFlow::Continue(())).unwrap();
    let seen = validations(&files);
    assert_eq!(seen.iter().map(|(e, _)| *e).collect::<Vec<_>>(), vec![2, 3], "when the demonstrations end, and last");
    let teacher = Validation::new(Preset::Small, Learner::Maddpg.env_options())
        .score(&mut kestrel_core::policy::GreedyCoop)
        .unwrap();
    assert_eq!(seen[0].1, teacher, "before any update the residual policy is Greedy-Coop");
    assert!(summary.validation.is_some_and(|s| !teacher.better_than(&s)), "the run keeps nothing worse than it");
    let policy = LearnedPolicy::load_for_missions(&files.policy()).unwrap();
    assert!(policy.info().residual);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simple_spread_refuses_a_residual_run() {
    let dir = std::env::temp_dir().join(format!("kestrel-validation-spread-{}", std::process::id()));
    let spec = TrainSpec { scenario: "simple_spread".into(), residual: true, ..spec() };
    let err = trainer::run(&spec, &dir, &mut |_| ControlFlow::Continue(())).unwrap_err();
    assert!(err.to_string().contains("residual"), "{err}");
    assert!(!dir.exists(), "nothing is written");
}
