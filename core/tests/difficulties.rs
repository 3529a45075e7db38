//! The field's difficulties do what docs/model.md says: gusts push a UAV about its point, the mean
//! wind charges flight against it, motion blur takes a moving shot's detail, and another task
//! object hides what lies behind it. `paper-hard` is `paper-default` with all three.

use kestrel_core::eval::Method;
use kestrel_core::mission::MissionSpec;
use kestrel_core::policy::{GreedyFine, Policy};
use kestrel_core::screening::{Screener, ScreeningRng};
use kestrel_core::sphere::SphereGrid;
use kestrel_core::surrogate::CalibratedSurrogate;
use kestrel_core::{Action, EnvOptions, Environment, Preset, Vec3};

#[test]
fn paper_hard_is_paper_default_seed_for_seed_in_wind_with_blur_and_occlusion() {
    for seed in [1000, 1001] {
        let hard = Preset::PaperHard.generate(seed);
        let calm = Preset::PaperDefault.generate(seed);
        assert_eq!(hard.task_points, calm.task_points, "seed {seed}: the same sites");
        let starts = |s: &MissionSpec| s.uavs.iter().map(|u| u.start).collect::<Vec<_>>();
        assert_eq!(starts(&hard), starts(&calm), "seed {seed}: the same fleet");
        assert!(hard.wind.is_some() && hard.occlusion && hard.uavs.iter().all(|u| u.camera.blur.is_some()));
        assert!(calm.wind.is_none() && !calm.occlusion && calm.uavs.iter().all(|u| u.camera.blur.is_none()));
        hard.validate().expect("paper-hard is valid");
    }
    assert_eq!(Preset::from_name("paper-hard"), Some(Preset::PaperHard));
}

/// One UAV of `spec` holding still (no move, no shot) for `steps` steps: its positions and its
/// flight energy.
fn hover(mut spec: MissionSpec, seed: u64, steps: u32) -> (Vec<Vec3>, f64) {
    spec.uavs.truncate(1);
    let mut env = Environment::new(spec, EnvOptions::default()).expect("valid mission");
    env.reset(seed);
    let mut positions = Vec::new();
    for _ in 0..steps {
        env.step(&[Action::default()]);
        positions.push(env.positions().next().expect("one UAV"));
    }
    let flight = env.ledgers().next().expect("one UAV").flight;
    (positions, flight)
}

#[test]
fn gusts_push_a_hovering_uav_about_its_point_reproducibly_and_calm_air_leaves_it_still() {
    let hard = Preset::PaperHard.generate(1000);
    let start = hard.uavs[0].start;
    let (calm, calm_flight) = hover(Preset::PaperDefault.generate(1000), 3, 200);
    assert!(calm.iter().all(|p| *p == start), "calm air moves nothing");
    assert_eq!(calm_flight, 0.0);

    let (windy, flight) = hover(hard.clone(), 3, 200);
    let offsets: Vec<f64> = windy.iter().map(|p| (p - start).norm()).collect();
    let farthest = offsets.iter().copied().fold(0.0, f64::max);
    assert!(farthest > 0.05, "the gusts moved the UAV only {farthest} m");
    // position_lag 1 s and σ_u below 1 m/s at W20 = 3 m/s: a few metres at most, never a drift.
    assert!(farthest < 5.0, "the UAV drifted {farthest} m from its point");
    assert!(flight > 0.0, "holding station against the mean wind costs flight energy");
    assert_eq!(hover(hard.clone(), 3, 200).0, windy, "the same seed, the same gusts");
    assert_ne!(hover(hard, 4, 200).0, windy, "another seed, other gusts");
}

#[test]
fn flying_into_the_wind_costs_more_than_flying_with_it() {
    let mut spec = Preset::PaperHard.generate(1000);
    spec.uavs.truncate(1);
    let wind = spec.wind.as_mut().expect("paper-hard has wind");
    wind.position_lag = 0.0; // no pushes: only the mean wind acts
    let a = wind.direction_deg.to_radians();
    let downwind = Vec3::new(a.cos(), a.sin(), 0.0);
    let flight = |direction: Vec3, spec: &MissionSpec| {
        let mut env = Environment::new(spec.clone(), EnvOptions::default()).expect("valid mission");
        env.reset(1);
        let action = Action { movement: direction * 5.0, ..Action::default() };
        for _ in 0..4 {
            env.step(&[action]);
        }
        env.ledgers().next().expect("one UAV").flight
    };
    let mut calm = spec.clone();
    calm.wind = None;
    let (up, down, still) = (flight(-downwind, &spec), flight(downwind, &spec), flight(downwind, &calm));
    assert!(up > still && still > down, "upwind {up}, calm {still}, downwind {down}");
}

#[test]
fn with_occlusion_no_frame_shows_an_element_behind_another_sphere_and_without_it_some_do() {
    // Greedy-Fine over paper-hard's first 150 steps, each frame checked against every sphere.
    let blocked_in_frames = |occlusion: bool| {
        let mut spec = Preset::PaperHard.generate(1000);
        spec.occlusion = occlusion;
        let grids: Vec<SphereGrid> = spec.task_points.iter().map(SphereGrid::new).collect();
        let spheres: Vec<(Vec3, f64)> = spec.task_points.iter().map(|t| (t.center, t.radius)).collect();
        let mut env = Environment::new(spec, Method::GreedyFine.options()).expect("valid mission");
        env.reset(1000);
        let mut screener = CalibratedSurrogate::embedded();
        let mut actions = vec![Action::default(); env.agents()];
        let (mut blocked, mut seen) = (0, 0);
        for _ in 0..150 {
            GreedyFine.act(env.observations(), &mut actions);
            env.begin_step(&actions).expect("in order");
            let eyes: Vec<Vec3> = env.positions().collect();
            let mut screened = vec![Vec::new(); env.agents()];
            for (i, seed, frame) in env.frames() {
                for e in frame {
                    let target = grids[e.task as usize].point(e.element as usize);
                    let hidden = spheres
                        .iter()
                        .enumerate()
                        .any(|(k, &(c, r))| k != e.task as usize && segment_meets_sphere(eyes[i], target, c, r));
                    blocked += usize::from(hidden);
                    seen += 1;
                }
                screener.screen(frame, &mut ScreeningRng::new(seed), &mut screened[i]);
            }
            env.finish_step(&screened).expect("one result per element");
        }
        (blocked, seen)
    };
    let (blocked, seen) = blocked_in_frames(true);
    assert!(seen > 1000, "only {seen} elements seen");
    assert_eq!(blocked, 0, "{blocked} of {seen} elements seen through another sphere");
    let (blocked, _) = blocked_in_frames(false);
    assert!(blocked > 0, "without occlusion some far element is seen through a sphere");
}

fn segment_meets_sphere(a: Vec3, b: Vec3, c: Vec3, r: f64) -> bool {
    let ab = b - a;
    let t = ((c - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (a + ab * t - c).norm() < r
}
