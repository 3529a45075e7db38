//! Invariants of the environment over random scenarios and random joint actions: captures never
//! revert, the energy books balance, energy never goes negative, UAVs keep their separation and
//! stay in the space, and the same seed gives the same episode.

use kestrel_core::eval::{self, Method, Scenario, run_episode};
use kestrel_core::policy::GreedyFine;
use kestrel_core::{Action, Coop, EnvOptions, Environment, Preset, Shoot, Vec3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Evaluates with the default (calibrated surrogate) screener, running every episode.
fn run(scenario: &Scenario, method: Method, episodes: u32, seed: u64) -> eval::EvalReport {
    let screener = Box::new(kestrel_core::surrogate::CalibratedSurrogate::embedded());
    eval::evaluate(scenario, method, episodes, seed, screener, ()).unwrap()
}

fn random_action(rng: &mut ChaCha8Rng, speed: f64) -> Action {
    Action {
        shoot: Shoot::from_index(rng.random_range(0..3)),
        coop: Coop::from_index(rng.random_range(0..3)),
        movement: Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
            * speed
            * 1.5,
    }
}

/// Steps `env` with a mix of Greedy-Fine and random actions, checking invariants after each step.
fn check_invariants(env: &mut Environment, seed: u64, steps: u32, random_share: f64) -> Result<(), TestCaseError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut greedy = GreedyFine;
    let mut actions = vec![Action::default(); env.agents()];
    let n_tasks = env.spec().task_points.len();
    let mut captured: Vec<Vec<bool>> = (0..n_tasks).map(|j| env.captured(j).collect()).collect();
    let size = env.spec().space.size;
    let sep = env.spec().min_separation;
    let speed = env.spec().uavs[0].max_speed;
    for _ in 0..steps {
        if env.done() {
            break;
        }
        kestrel_core::policy::Policy::act(&mut greedy, env.observations(), &mut actions);
        for a in actions.iter_mut() {
            if rng.random_bool(random_share) {
                *a = random_action(&mut rng, speed);
            }
        }
        let out = env.step(&actions);
        prop_assert!(out.rewards.iter().all(|r| r.is_finite()));
        for (j, before) in captured.iter_mut().enumerate() {
            let now: Vec<bool> = env.captured(j).collect();
            for (b, n) in before.iter().zip(&now) {
                prop_assert!(!*b || *n, "a captured element reverted");
            }
            *before = now;
            prop_assert!(env.weights(j).all(|w| (0.0..=1.0).contains(&w)));
        }
        for l in env.ledgers() {
            prop_assert!(l.remaining >= 0.0, "negative energy {}", l.remaining);
            let balance = l.start - (l.remaining + l.flight + l.hover + l.shots);
            prop_assert!(balance.abs() <= 1e-9, "energy books off by {}", balance);
        }
        let positions: Vec<Vec3> = env.positions().collect();
        for (i, p) in positions.iter().enumerate() {
            for k in 0..3 {
                prop_assert!(p[k] >= 0.0 && p[k] <= size[k], "UAV {} left the space: {:?}", i, p);
            }
            for q in &positions[..i] {
                prop_assert!((p - q).norm() >= sep - 1e-9, "separation violated");
            }
        }
        let m = env.metrics();
        prop_assert!((0.0..=1.0).contains(&m.image_quality));
        prop_assert!(m.detection_accuracy.iter().flatten().all(|a| (0.0..=1.0).contains(a)));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn invariants_hold_under_random_actions(seed in 0u64..10_000, random_share in 0.0f64..1.0, screening: bool) {
        let mut env = Environment::new(Preset::Small.generate(seed), EnvOptions { screening, ..EnvOptions::default() }).unwrap();
        env.reset(seed);
        check_invariants(&mut env, seed, 250, random_share)?;
    }

    #[test]
    fn invariants_hold_when_batteries_run_out(seed in 0u64..10_000) {
        let mut spec = Preset::Small.generate(seed);
        for u in spec.uavs.iter_mut() {
            u.energy = 40.0;
        }
        let mut env = Environment::new(spec, EnvOptions::default()).unwrap();
        env.reset(seed);
        check_invariants(&mut env, seed, 200, 0.3)?;
        prop_assert!(env.ledgers().any(|l| l.depleted()), "40 units of energy should run out in 200 steps");
    }
}

#[test]
fn same_seed_gives_bit_identical_metrics_and_different_seeds_differ() {
    let scenario = Scenario::Preset(Preset::PaperDefault);
    let a = run(&scenario, Method::GreedyFine, 2, 42);
    let b = run(&scenario, Method::GreedyFine, 2, 42);
    let c = run(&scenario, Method::GreedyFine, 2, 43);
    // Bit-identical: compare the serialised floats, not an approximate equality.
    let json = |m: &[kestrel_core::metrics::EpisodeMetrics]| serde_json::to_string(m).unwrap();
    assert_eq!(json(&a.episodes), json(&b.episodes));
    assert_ne!(json(&a.episodes[..1]), json(&c.episodes[..1]));
    assert_eq!(json(&a.episodes[1..]), json(&c.episodes[..1]), "seed 43 is episode 2 of the run at 42");
}

#[test]
fn a_fixed_mission_differs_only_through_the_episode_seed() {
    let spec = Preset::Small.generate(5);
    let mut env = Environment::new(spec, EnvOptions::default()).unwrap();
    let m1 = run_episode(&mut env, &mut GreedyFine, 1);
    let m1_again = run_episode(&mut env, &mut GreedyFine, 1);
    let m2 = run_episode(&mut env, &mut GreedyFine, 2);
    assert_eq!(m1, m1_again, "reset must restore the whole state");
    assert_ne!(m1, m2, "screening noise should depend on the seed");
}

#[test]
fn greedy_fine_mostly_finishes_paper_default_missions() {
    let scenario = Scenario::Preset(Preset::PaperDefault);
    let report = run(&scenario, Method::GreedyFine, 5, 1000);
    // With the real detector's calibrated scores a few missions run out of horizon with fine
    // work left (its suspects are many); most must finish, and every one must screen nearly all
    // of its key elements and do fine work.
    let finished = report.episodes.iter().filter(|m| m.completed).count();
    assert!(finished >= 3, "only {finished} of 5 missions completed");
    for (seed, m) in report.seeds.iter().zip(&report.episodes) {
        assert!(m.key_coverage >= 0.95, "seed {seed}: key coverage {}", m.key_coverage);
        assert!(m.fine_tasks > 0 && m.fine_completed > 0, "seed {seed}: no fine work");
    }
}

#[test]
fn without_screening_the_same_missions_use_more_bandwidth() {
    let scenario = Scenario::Preset(Preset::PaperDefault);
    let with = run(&scenario, Method::GreedyFine, 5, 1000);
    let without = run(&scenario, Method::NoScreening, 5, 1000);
    for ((seed, a), b) in with.seeds.iter().zip(&with.episodes).zip(&without.episodes) {
        assert!(b.total_bandwidth > a.total_bandwidth, "seed {seed}: {} <= {}", b.total_bandwidth, a.total_bandwidth);
        assert_eq!(b.fine_tasks, 0, "the ablation creates no fine tasks");
    }
}

/// Records what an evaluation reports.
struct Record<'a> {
    steps: &'a mut Vec<(u32, u32, u32)>,
    episodes: &'a mut Vec<u32>,
}

impl eval::EvalProgress for Record<'_> {
    fn episode(&mut self, k: u32, _: &kestrel_core::metrics::EpisodeMetrics) -> bool {
        self.episodes.push(k);
        k == 0
    }
    fn step(&mut self, k: u32, step: u32, horizon: u32) {
        self.steps.push((k, step, horizon));
    }
}

#[test]
fn an_evaluation_reports_every_step_and_every_episode_and_stops_when_told() {
    let (mut steps, mut episodes) = (Vec::new(), Vec::new());
    let screener = Box::new(kestrel_core::surrogate::CalibratedSurrogate::embedded());
    let record = Record { steps: &mut steps, episodes: &mut episodes };
    let report = eval::evaluate(&Scenario::Preset(Preset::Small), Method::GreedyFine, 5, 3, screener, record).unwrap();
    // Told to stop after the second episode.
    assert_eq!(episodes, [0, 1]);
    assert_eq!(report.episodes.len(), 2);
    for (k, m) in report.episodes.iter().enumerate() {
        let mine: Vec<u32> = steps.iter().filter(|s| s.0 == k as u32).map(|s| s.1).collect();
        assert_eq!(mine, (1..=m.steps).collect::<Vec<_>>(), "episode {k}: one report per step, in order");
    }
    let horizon = Preset::Small.generate(3).horizon;
    assert!(steps.iter().all(|s| s.2 == horizon));
}

#[test]
fn every_uav_pays_the_time_the_completion_metric_counts() {
    // Only the time term counts, so each UAV's return is minus the steps it paid for: the
    // mission's completion time when it completes, the whole horizon when it does not, however
    // it ended (flat batteries, surveys flown with elements missed, the horizon). Otherwise
    // ending a mission early and incomplete would be a shortcut for the reward.
    let mut endings = std::collections::BTreeSet::new();
    for (seed, energy, random_share) in [(3, 40.0, 0.0), (4, 1000.0, 0.0), (5, 1000.0, 0.6), (6, 1000.0, 0.95)] {
        let mut spec = Preset::Small.generate(seed);
        spec.reward = kestrel_core::mission::RewardSpec {
            time: 1.0,
            quality: 0.0,
            collab: 0.0,
            energy: 0.0,
            uplink: 0.0,
            expiry: 0.0,
        };
        for u in spec.uavs.iter_mut() {
            u.energy = energy;
        }
        let (horizon, dt) = (spec.horizon, spec.time_step);
        let mut env = Environment::new(spec, EnvOptions::default()).unwrap();
        env.reset(seed);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut greedy = GreedyFine;
        let mut actions = vec![Action::default(); env.agents()];
        let mut paid = vec![0.0; env.agents()];
        while !env.done() {
            kestrel_core::policy::Policy::act(&mut greedy, env.observations(), &mut actions);
            for a in actions.iter_mut() {
                if rng.random_bool(random_share) {
                    *a = random_action(&mut rng, 15.0);
                }
            }
            let out = env.step(&actions);
            paid.iter_mut().zip(out.rewards).for_each(|(p, r)| *p -= r);
        }
        let m = env.metrics();
        endings.insert((m.completed, env.steps() < horizon));
        for p in paid {
            assert_eq!(
                p * dt,
                m.completion_time,
                "seed {seed}: a UAV paid {p} steps, the mission took {}",
                m.completion_time
            );
        }
    }
    assert!(endings.contains(&(false, true)), "one mission ends early and incomplete: {endings:?}");
    assert!(endings.contains(&(true, true)), "one mission completes: {endings:?}");
}

#[test]
fn the_shots_each_step_reports_are_the_shots_the_metrics_count() {
    // Flight-plan export writes one waypoint per reported shot: every image the metrics count is
    // reported once, in the step it was taken, from where the UAV stood, coarse and fine alike.
    let spec = Preset::Small.generate(8);
    let mut env = Environment::new(spec, EnvOptions::default()).unwrap();
    env.reset(8);
    let mut greedy = GreedyFine;
    let mut actions = vec![Action::default(); env.agents()];
    let (mut reported, mut fine, mut seen) = (0u32, 0u32, std::collections::BTreeSet::new());
    while !env.done() {
        kestrel_core::policy::Policy::act(&mut greedy, env.observations(), &mut actions);
        let step = env.steps();
        env.step(&actions);
        let positions: Vec<_> = env.positions().collect();
        for s in env.step_shots() {
            assert_eq!(s.step, step);
            assert_eq!(s.position, positions[s.uav as usize], "{s:?}");
            assert!(seen.insert((s.step, s.uav)), "one shot a UAV a step: {s:?}");
            reported += 1;
            fine += u32::from(s.fine);
        }
    }
    let m = env.metrics();
    assert!(m.shots > 0 && fine > 0, "{m:?}");
    assert_eq!(reported, m.shots);
}
