//! The planner and the ceiling: U0's planned routes complete missions, the clairvoyant plan
//! serves exactly the fine tasks it was told of, and no episode finishes below its lower bound.

use kestrel_core::eval::{self, Method, Scenario, run_episode};
use kestrel_core::plan::{self, FineWork};
use kestrel_core::surrogate::CalibratedSurrogate;
use kestrel_core::{Environment, Preset};

#[test]
fn the_planner_completes_missions_and_repeats_exactly() {
    for (preset, seed) in [(Preset::Small, 7000), (Preset::PaperDefault, 7001)] {
        let options = Method::Planner.options();
        let mut env = Environment::new(preset.generate(seed), options).unwrap();
        let first = run_episode(&mut env, Method::Planner.policy().as_mut(), seed);
        assert!(first.completed && first.fine_expired == 0, "{preset:?}: {first:?}");
        assert!(first.fine_tasks > 0, "nothing to plan for");
        // A fresh environment (so a fresh take-off plan) flies the same mission again.
        let mut again = Environment::new(preset.generate(seed), options).unwrap();
        assert_eq!(run_episode(&mut again, Method::Planner.policy().as_mut(), seed), first);
    }
}

#[test]
fn the_clairvoyant_plan_serves_exactly_the_fine_tasks_it_knows() {
    let seed = 7002;
    let spec = Preset::Small.generate(seed);
    let options = Method::Planner.options();
    let mut online = Environment::new(spec.clone(), options).unwrap();
    let m = run_episode(&mut online, Method::Planner.policy().as_mut(), seed);
    let known = online.fine_work();
    assert_eq!(known.len() as u32, m.fine_tasks);
    let mut env = Environment::new(spec.clone(), options).unwrap().with_foresight(known.clone());
    let c = run_episode(&mut env, Method::Planner.policy().as_mut(), seed);
    assert!(c.completed, "{c:?}");
    assert_eq!(env.fine_work(), known, "no fine task is created on the way, none lost");
    assert_eq!(c.fine_completed, c.fine_tasks);
    // Told of nothing, it surveys and serves no fine task.
    let mut blind = Environment::new(spec, options).unwrap().with_foresight(Vec::new());
    let b = run_episode(&mut blind, Method::Planner.policy().as_mut(), seed);
    assert!(b.completed && b.fine_tasks == 0, "{b:?}");
}

#[test]
fn no_episode_ends_below_its_lower_bound() {
    // The test set: every rule-based method, the planner and the clairvoyant plan on five seeds
    // of the small scale and two of paper-default (the learners are checked in kestrel-report).
    for (preset, seeds) in [(Preset::Small, 7000..7005), (Preset::PaperDefault, 7000..7002)] {
        let scenario = Scenario::Preset(preset);
        let n = (seeds.end - seeds.start) as u32;
        let mut reports = Vec::new();
        for method in Method::ALL {
            reports.push(
                eval::evaluate(&scenario, method, n, seeds.start, Box::new(CalibratedSurrogate::embedded()), ())
                    .unwrap(),
            );
        }
        let (planner, clairvoyant) =
            eval::evaluate_clairvoyant(&scenario, n, seeds.start, Box::new(CalibratedSurrogate::embedded()), ())
                .unwrap();
        reports.extend([planner, clairvoyant]);
        for report in &reports {
            for (seed, m) in report.seeds.iter().zip(&report.episodes) {
                let spec = preset.generate(*seed);
                let any = plan::lower_bound(&spec, &[]).time(&spec);
                assert!(
                    m.lower_bound > 0.0 && any <= m.lower_bound,
                    "{} seed {seed}: {any} vs {}",
                    report.method,
                    m.lower_bound
                );
                assert!(
                    m.lower_bound <= m.completion_time,
                    "{} on {} seed {seed}: bound {} above completion time {}",
                    report.method,
                    preset.name(),
                    m.lower_bound,
                    m.completion_time
                );
            }
        }
    }
}

#[test]
fn the_bound_counts_the_fine_work_it_is_given() {
    let spec = Preset::Small.generate(7003);
    let none = plan::lower_bound(&spec, &[]);
    let views: Vec<FineWork> =
        (0..spec.task_points.len() as u32).map(|task| FineWork { task, element: 30, views: 3 }).collect();
    let b = plan::lower_bound(&spec, &views);
    assert_eq!(b.views, 3 * spec.task_points.len() as u32);
    // Each view is a shot and a hold: the fleet's steps cannot be fewer than that, shared.
    let floor = (2 * b.views + 1).div_ceil(spec.uavs.len() as u32);
    assert!(b.steps >= floor && b.steps > none.steps, "{b:?} {none:?}");
}

#[test]
fn the_take_off_plan_is_the_survey_tours_the_fleet_then_flies() {
    // Told of no fine task, the planner's fleet flies its surveys and nothing else: every task
    // point is in one UAV's plan, and the survey each UAV begins at take-off is flown as planned,
    // from its first viewpoint in its order. A later survey is laid out again when the UAV begins it, from where it stands
    // then and with what others captured meanwhile, and U0 may hand it to another UAV: the plan
    // beyond the first survey is the take-off plan, not a promise.
    let seed = 7003;
    let spec = Preset::Small.generate(seed);
    let mut env = Environment::new(spec.clone(), Method::Planner.options()).unwrap().with_foresight(Vec::new());
    env.reset(seed);
    let plan = env.planned_surveys();
    assert_eq!(plan.len(), spec.uavs.len());
    let mut owners = vec![Vec::new(); spec.task_points.len()];
    for (i, tour) in plan.iter().enumerate() {
        for s in tour {
            if !owners[s.task as usize].contains(&i) {
                owners[s.task as usize].push(i);
            }
        }
    }
    assert!(owners.iter().all(|o| o.len() == 1), "each task point in one plan: {owners:?}");
    let mut flown: Vec<Vec<kestrel_core::Vec3>> = vec![Vec::new(); spec.uavs.len()];
    let mut policy = Method::Planner.policy();
    let mut actions = vec![kestrel_core::Action::default(); env.agents()];
    while !env.done() {
        policy.act(env.observations(), &mut actions);
        env.step(&actions);
        for s in env.step_shots() {
            flown[s.uav as usize].push(s.position);
        }
    }
    assert!(env.metrics().completed);
    let tolerance = kestrel_core::observation::ARRIVAL_TOLERANCE + 1e-9;
    for (i, (tour, shots)) in plan.iter().zip(&flown).enumerate() {
        let first = tour[0].task;
        let planned_first: Vec<_> = tour.iter().take_while(|s| s.task == first).collect();
        // Its shots on that survey: the plan's viewpoints in the plan's order, the first one
        // first, skipping any that another image made unneeded on the way.
        let mut planned = planned_first.iter();
        let followed = shots.iter().take_while(|p| planned.any(|s| (*p - s.position).norm() <= tolerance)).count();
        assert!((shots[0] - planned_first[0].position).norm() <= tolerance, "UAV {i} began elsewhere");
        assert!(2 * followed >= planned_first.len(), "UAV {i} followed {followed} of {} planned", planned_first.len());
    }
    // The same mission plans the same take-off.
    let mut again = Environment::new(spec, Method::Planner.options()).unwrap().with_foresight(Vec::new());
    again.reset(seed);
    assert_eq!(again.planned_surveys(), plan);
}
