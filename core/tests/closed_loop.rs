//! The closed loop and cooperation, on a hand-made mission: suspects become fine tasks, the
//! request / accept actions build U_coop (eq 18), and the fused views complete the task.

use kestrel_core::action::Action;
use kestrel_core::defect::DefectClass;
use kestrel_core::mission::DefectSpec;
use kestrel_core::policy::{GreedyFine, Policy};
use kestrel_core::{EnvOptions, Environment, Preset, Vec3};

mod common;
use common::Cooperative;

/// One task point with many planted defects, two UAVs close by.
fn mission() -> kestrel_core::MissionSpec {
    let mut spec = Preset::Small.generate(9);
    spec.task_points.truncate(1);
    let t = &mut spec.task_points[0];
    t.center = Vec3::new(250.0, 250.0, 100.0);
    t.defects = t
        .key
        .iter()
        .map(|&element| DefectSpec { element, class: DefectClass::Corrosion, orientation_deg: None })
        .collect();
    spec.uavs.truncate(2);
    // 22 suspects on one sphere for two UAVs: a deadline that does not bind, so the test is
    // about cooperation, not expiry.
    spec.fine.deadline = 400;
    spec.uavs[0].start = Vec3::new(200.0, 250.0, 100.0);
    spec.uavs[1].start = Vec3::new(300.0, 250.0, 100.0);
    spec
}

#[test]
fn suspects_become_fine_tasks_and_helpers_join_them() {
    let mut env = Environment::new(mission(), EnvOptions::default()).unwrap();
    let mut policy = Cooperative;
    let mut actions = vec![Action::default(); env.agents()];
    env.reset(1);
    let mut most_cooperators = 0;
    let mut collab_paid = false;
    while !env.done() {
        policy.act(env.observations(), &mut actions);
        let out = env.step(&actions);
        most_cooperators = most_cooperators.max(out.observations.iter().map(|o| o.cooperators).max().unwrap_or(0));
        collab_paid |= out.rewards.iter().any(|&r| r > 0.1);
    }
    let m = env.metrics();
    assert!(m.completed, "not completed in {} steps", m.steps);
    assert!(m.fine_tasks >= 10, "22 defective key elements should raise many fine tasks, got {}", m.fine_tasks);
    assert!(m.fine_completed > 0);
    assert_eq!(most_cooperators, 2, "the second UAV should have joined U_coop");
    assert!(collab_paid, "a positive reward (quality or collab) should have been paid");
    // Suspected elements had their weight raised by the closed loop.
    assert!(env.weights(0).any(|w| w > 0.8), "weights of suspects rise above ω_major");
}

#[test]
fn without_cooperation_one_uav_takes_every_view() {
    let mut env = Environment::new(mission(), EnvOptions::default()).unwrap();
    let mut actions = vec![Action::default(); env.agents()];
    env.reset(1);
    while !env.done() {
        GreedyFine.act(env.observations(), &mut actions);
        let out = env.step(&actions);
        assert!(out.observations.iter().all(|o| o.cooperators <= 1), "Greedy-Fine never cooperates");
    }
    assert!(env.metrics().fine_completed > 0);
}

/// Flies `spec` with the cooperative policy; returns the environment at the end.
fn fly_cooperative(spec: kestrel_core::MissionSpec) -> Environment {
    let mut env = Environment::new(spec, EnvOptions::default()).unwrap();
    let mut actions = vec![Action::default(); env.agents()];
    env.reset(1);
    while !env.done() {
        Cooperative.act(env.observations(), &mut actions);
        env.step(&actions);
    }
    env
}

#[test]
fn an_offer_is_accepted_within_range_and_refused_out_of_it() {
    for (range, joins) in [(300.0, true), (20.0, false)] {
        let mut spec = mission();
        spec.communication_range = range;
        let env = fly_cooperative(spec);
        let shared = env.fine_task_reports().filter(|f| f.cooperators.len() > 1).count();
        assert_eq!(shared > 0, joins, "range {range}: {shared} tasks shared");
    }
}

#[test]
fn two_uavs_views_complete_one_task() {
    let env = fly_cooperative(mission());
    let together = env
        .fine_task_reports()
        .find(|f| f.status == kestrel_core::env::FineStatus::Done && f.cooperators.len() == 2)
        .expect("some task should be done by both UAVs");
    assert_eq!(together.views_done, 2, "a corrosion suspect needs views_required = 2 views");
}
