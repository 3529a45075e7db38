//! The networked path: a step split into `begin_step` / external screening / `finish_step`, and
//! snapshots restored mid-episode, give exactly what the in-process `step` gives.

use kestrel_core::env::{EnvSnapshot, StepError};
use kestrel_core::eval::{Method, run_episode};
use kestrel_core::policy::{GreedyFine, Policy};
use kestrel_core::screening::Screener;
use kestrel_core::surrogate::CalibratedSurrogate;
use kestrel_core::{Action, EnvOptions, Environment, Preset};

/// Runs an episode the way a server and its workers do: actions from observations, then each
/// frame screened by a separate screener seeded as the environment says.
fn run_split(env: &mut Environment, seed: u64, snapshot_at: Option<u32>) -> kestrel_core::metrics::EpisodeMetrics {
    run_split_with(env, EnvOptions::default(), seed, snapshot_at)
}

/// [`run_split`] for an environment built with `options` (a restored one is built alike).
fn run_split_with(
    env: &mut Environment,
    options: EnvOptions,
    seed: u64,
    snapshot_at: Option<u32>,
) -> kestrel_core::metrics::EpisodeMetrics {
    env.reset(seed);
    let mut policy = GreedyFine;
    let mut worker_screener = CalibratedSurrogate::embedded();
    let mut actions = vec![Action::default(); env.agents()];
    let mut owned: Option<Environment> = None;
    loop {
        let e = owned.as_mut().unwrap_or(env);
        if e.done() {
            break;
        }
        policy.act(e.observations(), &mut actions);
        e.begin_step(&actions).unwrap();
        let mut screened = vec![Vec::new(); e.agents()];
        let frames: Vec<(usize, u64, Vec<_>)> = e.frames().map(|(i, s, f)| (i, s, f.to_vec())).collect();
        for (i, s, frame) in frames {
            let mut rng = kestrel_core::screening::ScreeningRng::new(s);
            worker_screener.screen(&frame, &mut rng, &mut screened[i]);
        }
        e.finish_step(&screened).unwrap();
        if Some(e.steps()) == snapshot_at {
            // Through JSON, as the server stores it.
            let text = serde_json::to_string(&e.snapshot().unwrap()).unwrap();
            let snap: EnvSnapshot = serde_json::from_str(&text).unwrap();
            assert_eq!(snap.step(), e.steps());
            owned = Some(Environment::restore(e.spec().clone(), options, snap).unwrap());
        }
    }
    owned.as_ref().unwrap_or(env).metrics()
}

#[test]
fn split_steps_equal_in_process_steps() {
    for seed in [3, 4] {
        let mut env = Environment::new(Preset::Medium.generate(seed), EnvOptions::default()).unwrap();
        let whole = run_episode(&mut env, &mut GreedyFine, seed);
        let split = run_split(&mut env, seed, None);
        assert_eq!(whole, split, "seed {seed}");
    }
}

#[test]
fn a_restored_snapshot_continues_exactly() {
    let seed = 8;
    let mut env = Environment::new(Preset::Medium.generate(seed), EnvOptions::default()).unwrap();
    let whole = run_episode(&mut env, &mut GreedyFine, seed);
    for at in [1, 57, 150] {
        assert_eq!(run_split(&mut env, seed, Some(at)), whole, "restored after step {at}");
    }
}

#[test]
fn in_wind_blur_and_occlusion_a_split_and_restored_episode_equals_the_in_process_one() {
    // paper-hard: the gusts live in the UAVs' state, so a restored U0 must carry them on.
    let seed = 1000;
    let mut env = Environment::new(Preset::PaperHard.generate(seed), EnvOptions::default()).unwrap();
    let whole = run_episode(&mut env, &mut GreedyFine, seed);
    assert_eq!(whole, run_split(&mut env, seed, None));
    assert_eq!(whole, run_split(&mut env, seed, Some(40)), "restored after step 40");
}

#[test]
fn the_planner_flies_the_same_mission_split_and_restored() {
    // U0 plans at take-off and re-plans as suspects arrive; a networked mission and a restarted
    // U0 (its routes in the snapshot) must fly it exactly as in-process.
    let options = Method::Planner.options();
    for (preset, seed) in [(Preset::Small, 5), (Preset::Medium, 6)] {
        let mut env = Environment::new(preset.generate(seed), options).unwrap();
        let whole = run_episode(&mut env, &mut GreedyFine, seed);
        assert!(whole.completed, "{preset:?} seed {seed}: {whole:?}");
        assert_eq!(run_split_with(&mut env, options, seed, None), whole, "{preset:?} seed {seed}, split");
        for at in [1, 40, 90] {
            assert_eq!(run_split_with(&mut env, options, seed, Some(at)), whole, "{preset:?} restored after step {at}");
        }
    }
}

#[test]
fn misuse_of_the_split_step_is_an_error_not_a_panic() {
    let mut env = Environment::new(Preset::Small.generate(1), EnvOptions::default()).unwrap();
    assert!(matches!(env.finish_step(&[]), Err(StepError::OutOfOrder(_))));
    assert!(matches!(env.begin_step(&[]), Err(StepError::ActionCount { .. })));
    let actions = vec![Action::default(); env.agents()];
    env.begin_step(&actions).unwrap();
    assert!(env.snapshot().is_err(), "no snapshot mid-step");
    assert!(matches!(env.begin_step(&actions), Err(StepError::OutOfOrder(_))));
    assert!(matches!(env.finish_step(&[]), Err(StepError::ScreeningCount { uav: None, .. })));
    let mut bad = vec![Vec::new(); env.agents()];
    let frame_owner = env.frames().next().map(|(i, _, f)| (i, f.len()));
    if let Some((i, n)) = frame_owner {
        bad[i] = vec![[f64::NAN; 4]; n];
        assert!(matches!(env.finish_step(&bad), Err(StepError::BadScore { .. })));
    }
    let wrong_len: Vec<_> = (0..env.agents()).map(|_| vec![[0.5; 4]; 1000]).collect();
    assert!(matches!(env.finish_step(&wrong_len), Err(StepError::ScreeningCount { uav: Some(_), .. })));
}

#[test]
fn a_snapshot_of_another_mission_is_refused() {
    let env = Environment::new(Preset::Small.generate(1), EnvOptions::default()).unwrap();
    let snap = env.snapshot().unwrap();
    assert!(Environment::restore(Preset::Medium.generate(1), EnvOptions::default(), snap).is_err());
}
