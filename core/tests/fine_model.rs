//! The fine-acquisition model on hand-made missions: directional suspects need more
//! views, a fine image holds the UAV still while it is exposed, eq 21 pays only cooperation that
//! finished sooner, and the time, uplink and expiry terms of the reward are charged as written.

use kestrel_core::action::Action;
use kestrel_core::defect::DefectClass;
use kestrel_core::env::FineStatus;
use kestrel_core::eval::Method;
use kestrel_core::mission::{DefectSpec, RewardSpec};
use kestrel_core::observation::AssignmentKind;
use kestrel_core::policy::{GreedyFine, Policy};
use kestrel_core::{EnvOptions, Environment, MissionSpec, Preset, Vec3};

mod common;
use common::Cooperative;

/// One task point at the centre of `small` with every key element defective (class `class`), or
/// only the first one, and two UAVs: UAV 0 next to it, UAV 1 `second_at` metres away.
fn mission(class: DefectClass, all: bool, second_at: f64) -> MissionSpec {
    let mut spec = Preset::Small.generate(9);
    spec.task_points.truncate(1);
    let t = &mut spec.task_points[0];
    t.center = Vec3::new(250.0, 250.0, 100.0);
    let orientation_deg = (class == DefectClass::Crack).then_some(45.0);
    t.defects = t.key.iter().map(|&element| DefectSpec { element, class, orientation_deg }).collect();
    if !all {
        t.defects.truncate(1);
    }
    spec.uavs.truncate(2);
    spec.fine.deadline = 400;
    spec.uavs[0].start = Vec3::new(200.0, 250.0, 100.0);
    let d = second_at * std::f64::consts::FRAC_1_SQRT_2;
    spec.uavs[1].start = Vec3::new(250.0 + d, 250.0 + d, 100.0);
    spec
}

/// Reward weights all zero: a test sets the one term it checks.
fn no_reward() -> RewardSpec {
    RewardSpec { quality: 0.0, collab: 0.0, energy: 0.0, time: 0.0, uplink: 0.0, expiry: 0.0 }
}

/// Flies `spec` with `policy` (seed 1) and returns the environment and each UAV's summed reward.
fn fly(spec: MissionSpec, policy: &mut dyn Policy) -> (Environment, Vec<f64>) {
    let mut env = Environment::new(spec, EnvOptions::default()).unwrap();
    let mut actions = vec![Action::default(); env.agents()];
    let mut sums = vec![0.0; env.agents()];
    env.reset(1);
    while !env.done() {
        policy.act(env.observations(), &mut actions);
        let out = env.step(&actions);
        sums.iter_mut().zip(out.rewards).for_each(|(s, r)| *s += r);
    }
    (env, sums)
}

#[test]
fn a_crack_needs_the_directional_views_and_corrosion_the_usual_ones() {
    for (class, views) in [(DefectClass::Crack, 3), (DefectClass::Corrosion, 2)] {
        let (env, _) = fly(mission(class, true, 100.0), &mut GreedyFine);
        let done: Vec<u32> =
            env.fine_task_reports().filter(|f| f.status == FineStatus::Done).map(|f| f.views_done).collect();
        assert!(done.len() >= 10, "{class:?}: only {} tasks done", done.len());
        // False alarms on clean elements may read as any class; the planted ones dominate.
        let matching = done.iter().filter(|&&v| v == views).count();
        assert!(matching * 10 >= done.len() * 8, "{class:?}: {matching} of {} tasks took {views} views", done.len());
    }
}

#[test]
fn a_fine_image_holds_the_uav_still_until_it_is_taken() {
    let mut spec = mission(DefectClass::Corrosion, false, 200.0);
    spec.fine.hover_steps = 3;
    let mut env = Environment::new(spec, EnvOptions::default()).unwrap();
    let mut actions = vec![Action::default(); env.agents()];
    env.reset(1);
    let mut exposing_steps = 0;
    let mut exposures = 0;
    while !env.done() {
        GreedyFine.act(env.observations(), &mut actions);
        let o = env.observations()[0].clone();
        if o.exposing {
            exposing_steps += 1;
            // Try to fly away and to shoot again: both are ignored while the image is exposed.
            actions[0].movement = Vec3::new(15.0, 0.0, 0.0);
            actions[0].shoot = kestrel_core::action::Shoot::Capture;
        }
        let views_before = o.views_done;
        let before = env.positions().next().unwrap();
        env.step(&actions);
        let after = env.positions().next().unwrap();
        if o.exposing {
            assert_eq!(before, after, "a UAV exposing a fine image holds still");
            if !env.observations()[0].exposing {
                exposures += 1;
            }
        } else if env.observations()[0].assignment == AssignmentKind::Fine {
            assert_eq!(env.observations()[0].views_done, views_before, "no view arrives in the shooting step");
        }
    }
    assert!(exposures >= 2, "the suspect's views should have been exposed, got {exposures}");
    assert_eq!(exposing_steps, 2 * exposures, "hover_steps = 3: the shooting step and two more");
    assert!(env.metrics().fine_completed >= 1);
}

#[test]
fn eq_21_pays_a_helper_only_when_the_task_finished_sooner() {
    let collab_only = RewardSpec { collab: 1.0, ..no_reward() };
    // A helper 40 m off finishes the second view before the detector alone could; one 280 m off
    // (still in range) arrives after the detector would have finished alone.
    for (second_at, paid) in [(40.0, true), (280.0, false)] {
        let mut spec = mission(DefectClass::Corrosion, false, second_at);
        spec.reward = collab_only.clone();
        let (env, sums) = fly(spec, &mut Cooperative);
        let shared = env.fine_task_reports().filter(|f| f.status == FineStatus::Done && f.cooperators.len() == 2);
        assert!(shared.count() >= 1, "helper at {second_at} m: UAV 1 should have joined a task");
        let total: f64 = sums.iter().sum();
        assert_eq!(total > 0.0, paid, "helper at {second_at} m: eq 21 paid {total}");
    }
    // Greedy-Fine never cooperates, so eq 21 never pays it.
    let mut spec = mission(DefectClass::Corrosion, true, 100.0);
    spec.reward = collab_only;
    let (_, sums) = fly(spec, &mut GreedyFine);
    assert_eq!(sums.iter().sum::<f64>(), 0.0);
}

#[test]
fn every_active_step_costs_time_and_every_unit_sent_costs_uplink() {
    let only = |time: f64, uplink: f64| RewardSpec { time, uplink, ..no_reward() };
    let mut spec = mission(DefectClass::Corrosion, true, 100.0);
    spec.reward = only(1.0, 0.0);
    let (env, sums) = fly(spec.clone(), &mut GreedyFine);
    let steps = f64::from(env.metrics().steps);
    for (i, s) in sums.iter().enumerate() {
        assert_eq!(*s, -steps, "UAV {i} pays one unit per step until the mission is complete");
    }
    spec.reward = only(0.0, 1.0);
    let (env, sums) = fly(spec, &mut GreedyFine);
    let sent: f64 = -sums.iter().sum::<f64>();
    assert!(
        (sent - env.metrics().total_bandwidth).abs() < 1e-6,
        "uplink charged {sent}, sent {}",
        env.metrics().total_bandwidth
    );
    assert!(sent > 0.0);
}

#[test]
fn an_expired_fine_task_costs_the_uav_that_kept_it_once() {
    let mut spec = mission(DefectClass::Crack, true, 100.0);
    spec.fine.deadline = 3;
    spec.reward = RewardSpec { expiry: 1.0, ..no_reward() };
    let (env, sums) = fly(spec, &mut GreedyFine);
    let expired = env.metrics().fine_expired;
    assert!(expired > 0, "three steps are too few for three views");
    assert!(!env.metrics().completed, "an expired task fails the mission");
    assert_eq!(sums.iter().sum::<f64>(), -f64::from(expired), "one charge per expired task (nobody cooperates)");
}

#[test]
fn greedy_coop_offers_views_that_neighbours_take() {
    let (env, _) = fly(mission(DefectClass::Crack, true, 60.0), Method::GreedyCoop.policy().as_mut());
    assert!(env.metrics().completed);
    let shared = env.fine_task_reports().filter(|f| f.cooperators.len() > 1).count();
    assert!(shared > 0, "the idle UAV should have taken offered views");
    let (env, _) = fly(mission(DefectClass::Crack, true, 60.0), &mut GreedyFine);
    assert_eq!(env.fine_task_reports().filter(|f| f.cooperators.len() > 1).count(), 0);
}

#[test]
fn a_uav_chooses_which_of_its_own_tasks_to_serve_next_by_where_it_flies() {
    use kestrel_core::policy::steer;
    // UAV 0 detects every key element; once on fine work with a backlog, it heads for the
    // other open slot it keeps (`own_alternative`) instead of its target, once.
    let mut env = Environment::new(mission(DefectClass::Corrosion, true, 150.0), EnvOptions::default()).unwrap();
    let mut actions = vec![Action::default(); env.agents()];
    env.reset(1);
    let (mut chose, mut switched, mut greedy_switches, mut heading) = (None::<Vec3>, false, 0, 0);
    while !env.done() {
        GreedyFine.act(env.observations(), &mut actions);
        let o = &env.observations()[0];
        let target = o.position + o.target_offset;
        if let Some(a) = chose {
            if (target - a).norm() < 1e-6 {
                switched = true;
                chose = None;
            } else {
                // Still nearer to its old target: it keeps flying to the one it chose.
                heading += 1;
                assert!(heading < 30, "flying to {a:?} never made it the target ({target:?})");
                actions[0].movement = steer(o, a - o.position);
            }
        } else if !switched && o.assignment == AssignmentKind::Fine && !o.exposing {
            if let Some(alt) = o.own_alternative.filter(|alt| alt.norm() > o.target_offset.norm() + 20.0) {
                actions[0].movement = steer(o, alt);
                chose = Some(o.position + alt);
            }
        }
        let before = env.observations()[1].position + env.observations()[1].target_offset;
        let fine_before = env.observations()[1].assignment == AssignmentKind::Fine;
        let views_before = env.observations()[1].views_done;
        env.step(&actions);
        // UAV 1 flies Greedy-Fine: its fine target never moves to another task of its own.
        let o1 = &env.observations()[1];
        if fine_before && o1.assignment == AssignmentKind::Fine && o1.views_done == views_before {
            let after = o1.position + o1.target_offset;
            if (after - before).norm() > 1e-6 && !o1.exposing {
                greedy_switches += 1;
            }
        }
    }
    assert!(switched, "UAV 0 never had two own tasks to choose between");
    assert!(env.metrics().completed, "the task it left is still served");
    assert_eq!(greedy_switches, 0, "greedy flight kept its nearest-first order");
}
