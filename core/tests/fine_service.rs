//! Who serves a fine task, and when a mission counts as complete: the paper's Greedy-Fine keeps
//! its own suspects, U0's queue hands them to others, the auction plans every open view slot, a
//! view short of Q_th is retaken closer, and an expired fine task is a failure.

use kestrel_core::env::FineStatus;
use kestrel_core::eval::{Method, run_episode};
use kestrel_core::policy::GreedyFine;
use kestrel_core::{EnvOptions, Environment, MissionSpec, Preset};

/// Flies `spec` with the greedy flight rule under `method`'s options; returns the environment
/// at the end of the episode.
fn fly(spec: MissionSpec, method: Method, seed: u64) -> Environment {
    let mut env = Environment::new(spec, method.options()).unwrap();
    run_episode(&mut env, &mut GreedyFine, seed);
    env
}

#[test]
fn greedy_fine_serves_only_the_suspects_it_detected() {
    for seed in [1, 2, 3] {
        let env = fly(Preset::Medium.generate(seed), Method::GreedyFine, seed);
        let served: Vec<_> = env.fine_task_reports().filter(|f| !f.cooperators.is_empty()).collect();
        assert!(served.len() > 10, "seed {seed}: only {} fine tasks served", served.len());
        for f in served {
            assert_eq!(f.cooperators, vec![f.detector], "seed {seed}: task {} served by others", f.id);
        }
        assert!(env.metrics().completed, "seed {seed}");
    }
}

#[test]
fn on_u0s_queue_other_uavs_serve_what_one_detected() {
    let env = fly(Preset::Medium.generate(1), Method::GreedyU0, 1);
    let by_others = env.fine_task_reports().filter(|f| f.cooperators.iter().any(|&u| u != f.detector)).count();
    assert!(by_others > 0, "U0's queue hands queued suspects to whichever UAV is idle");
}

#[test]
fn the_auction_serves_every_suspect_and_splits_some_across_uavs() {
    let mut split = 0;
    for seed in [1, 2, 3] {
        let env = fly(Preset::PaperDefault.generate(seed), Method::Auction, seed);
        let m = env.metrics();
        assert!(m.completed, "seed {seed}: {m:?}");
        assert_eq!(m.fine_completed, m.fine_tasks, "seed {seed}");
        split += env.fine_task_reports().filter(|f| f.cooperators.iter().any(|&u| u != f.detector)).count();
    }
    assert!(split > 0, "some slots should be won by a UAV other than the detector");
}

#[test]
fn a_view_short_of_q_th_is_retaken_closer_and_then_accepted() {
    // A thin uplink: a fine image shot from its slot arrives at Q_eff below Q_th (0.8 · 0.85);
    // shot 15% closer it passes (a two-view slot, tilted 32.5°, reaches Q_shot cos 32.5° = 0.84
    // head-on-equivalent at the closer distance: 0.84 · 0.85 > 0.7).
    let mut spec = Preset::Small.generate(4);
    spec.bandwidth.total = 18.0;
    let env = fly(spec, Method::GreedyFine, 4);
    let m = env.metrics();
    assert!(m.fine_retakes > 0, "no view was rejected: {m:?}");
    assert!(m.fine_completed > 0, "retaken views should pass: {m:?}");
    // With the full uplink the same mission needs no retake.
    let env = fly(Preset::Small.generate(4), Method::GreedyFine, 4);
    assert!(env.metrics().fine_retakes < m.fine_retakes);
}

#[test]
fn an_expired_fine_task_makes_the_mission_a_failure_at_the_horizon() {
    let mut spec = Preset::Small.generate(5);
    spec.fine.deadline = 2;
    let horizon = f64::from(spec.horizon) * spec.time_step;
    let env = fly(spec, Method::GreedyFine, 5);
    let m = env.metrics();
    assert!(m.fine_expired > 0, "{m:?}");
    assert!(!m.completed);
    assert_eq!(m.completion_time, horizon, "a failed mission counts the whole horizon");
    assert!(m.steps < 400, "the mission still ends when nothing is left to do");
}

#[test]
fn no_feedback_cannot_complete_by_letting_its_tasks_expire() {
    let spec = Preset::Small.generate(6);
    let horizon = f64::from(spec.horizon) * spec.time_step;
    let env = fly(spec, Method::NoFeedback, 6);
    let m = env.metrics();
    assert!(m.fine_expired > 0 && !m.completed && m.completion_time == horizon, "{m:?}");
}

/// A `medium` mission (seed 8) flown by Greedy-Fine under `options`: its metrics flown whole, and
/// the environment 90 steps in, with an action buffer for the rest.
fn ninety_steps_into(
    options: EnvOptions,
) -> (MissionSpec, Environment, kestrel_core::metrics::EpisodeMetrics, Vec<kestrel_core::Action>) {
    let seed = 8;
    let spec = Preset::Medium.generate(seed);
    let mut env = Environment::new(spec.clone(), options).unwrap();
    let whole = run_episode(&mut env, &mut GreedyFine, seed);
    env.reset(seed);
    let mut actions = vec![kestrel_core::Action::default(); env.agents()];
    for _ in 0..90 {
        kestrel_core::policy::Policy::act(&mut GreedyFine, env.observations(), &mut actions);
        env.step(&actions);
    }
    (spec, env, whole, actions)
}

#[test]
fn every_service_restores_from_a_snapshot_exactly() {
    for method in [Method::GreedyFine, Method::Auction] {
        let (spec, env, whole, mut actions) = ninety_steps_into(method.options());
        let text = serde_json::to_string(&env.snapshot().unwrap()).unwrap();
        let mut restored = Environment::restore(spec, method.options(), serde_json::from_str(&text).unwrap()).unwrap();
        while !restored.done() {
            kestrel_core::policy::Policy::act(&mut GreedyFine, restored.observations(), &mut actions);
            restored.step(&actions);
        }
        assert_eq!(restored.metrics(), whole, "{}", method.name());
    }
}

#[test]
fn options_default_to_the_decentralised_service_where_u0_assigns_nothing() {
    assert_eq!(EnvOptions::default(), Method::GreedyFine.options());
    assert_eq!(EnvOptions::default(), Method::GreedyCoop.options());
}

#[test]
fn a_grounded_detectors_suspects_are_served_by_another_uav() {
    // UAV 0's battery runs out mid-mission: U0 hands what it kept to the nearest active UAV,
    // which serves it as its own. (A grounded UAV hovering on a viewpoint can block it: seed 1
    // loses three tasks that way, docs/model.md "Running out".)
    let mut handed_over = 0;
    let mut completed = 0;
    for seed in [1, 2, 3, 4, 5, 6] {
        let mut spec = Preset::Small.generate(seed);
        spec.uavs[0].energy = 500.0;
        // About handing work over, not deadlines: one that does not bind.
        spec.fine.deadline = 150;
        let env = fly(spec, Method::GreedyFine, seed);
        assert!(env.ledgers().next().unwrap().depleted(), "seed {seed}: UAV 0 should run out");
        completed += usize::from(env.metrics().completed);
        handed_over +=
            env.fine_task_reports().filter(|f| f.detector == 0 && f.cooperators.iter().any(|&u| u != 0)).count();
        let open = env.fine_task_reports().filter(|f| matches!(f.status, FineStatus::Queued | FineStatus::Active));
        assert_eq!(open.count(), 0, "seed {seed}: every task ends done or expired");
    }
    assert!(handed_over > 0, "some of UAV 0's suspects should have gone to another UAV");
    // Seeds 4 and 6 each lose one task (a grounded UAV hovering on a viewpoint blocks it).
    assert!(completed >= 4, "only {completed} of 6 missions completed");
}

#[test]
fn a_running_mission_reports_the_time_so_far() {
    let spec = Preset::Small.generate(2);
    let dt = spec.time_step;
    let mut env = Environment::new(spec, Method::GreedyFine.options()).unwrap();
    env.reset(2);
    let mut actions = vec![kestrel_core::Action::default(); env.agents()];
    for _ in 0..30 {
        kestrel_core::policy::Policy::act(&mut GreedyFine, env.observations(), &mut actions);
        env.step(&actions);
    }
    assert_eq!(env.metrics().completion_time, 30.0 * dt);
}

#[test]
fn a_snapshot_written_with_every_element_field_still_restores_exactly() {
    let (spec, env, whole, mut actions) = ninety_steps_into(EnvOptions::default());
    let mut snapshot = serde_json::to_value(env.snapshot().unwrap()).unwrap();
    let elements = snapshot["elements"].as_array_mut().unwrap();
    // Snapshots leave out fields at their starting values; older ones wrote every field.
    assert!(elements.iter().any(|e| e.get("captured").is_none()), "starting values are left out");
    let starting = serde_json::json!({"captured": false, "c_coarse": 0.0, "defect": null, "identified": null,
        "delivered_quality": 0.0, "suspected": false, "fine_task": null});
    for e in elements.iter_mut() {
        for (k, v) in starting.as_object().unwrap() {
            e.as_object_mut().unwrap().entry(k.clone()).or_insert(v.clone());
        }
    }
    let mut restored =
        Environment::restore(spec, EnvOptions::default(), serde_json::from_value(snapshot).unwrap()).unwrap();
    while !restored.done() {
        kestrel_core::policy::Policy::act(&mut GreedyFine, restored.observations(), &mut actions);
        restored.step(&actions);
    }
    assert_eq!(restored.metrics(), whole);
}
