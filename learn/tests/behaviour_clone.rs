//! The behaviour clone of Greedy-Fine (`--demo-episodes`) must act like Greedy-Fine: on the
//! demonstrator's own trajectory it picks the same shoot choice on nearly every step, shoots
//! where Greedy-Fine shoots, and flown by itself it surveys.

use kestrel_core::{EnvOptions, Preset};
use kestrel_learn::env::MultiAgentEnv;
use kestrel_learn::inspection_env::InspectionEnv;
use kestrel_learn::maddpg::{self, MaddpgArgs};
use kestrel_learn::run::RunHooks;

#[test]
fn the_clone_shoots_where_greedy_fine_shoots_and_surveys_alone() {
    let mut env = InspectionEnv::new(Preset::Small, EnvOptions::default());
    let args = MaddpgArgs { episodes: 11, demo_episodes: 10, learning_starts: u64::MAX, ..MaddpgArgs::paper(7) };
    let mut hooks = RunHooks::default();
    let learner = maddpg::train(&mut env, &args, &mut hooks).expect("training");
    let (n, od) = (env.n_agents(), env.obs_dim());
    let d = env.action_spec().dim();
    let mut obs = vec![0.0f32; n * od];
    let mut next = obs.clone();
    let mut rewards = vec![0.0f32; n];
    env.reset(5000, &mut obs);
    let (mut steps, mut same, mut demo_shots, mut clone_shots_there) = (0, 0, 0, 0);
    loop {
        let demo = env.demonstration().expect("Greedy-Fine demonstrates");
        let clone = learner.act(&obs, None);
        for (a, b) in demo.chunks_exact(d).zip(clone.chunks_exact(d)) {
            let pick = |x: &[f32]| (0..3).fold(0, |best, k| if x[k] > x[best] { k } else { best });
            steps += 1;
            same += usize::from(pick(a) == pick(b));
            if pick(a) != 0 {
                demo_shots += 1;
                clone_shots_there += usize::from(pick(b) == pick(a));
            }
        }
        let end = env.step(&demo, &mut next, &mut rewards);
        std::mem::swap(&mut obs, &mut next);
        if end.terminal || end.truncated {
            break;
        }
    }
    // Flown by itself, on another mission.
    env.reset(5001, &mut obs);
    loop {
        let end = env.step(&learner.act(&obs, None), &mut next, &mut rewards);
        std::mem::swap(&mut obs, &mut next);
        if end.terminal || end.truncated {
            break;
        }
    }
    let metric = |name: &str| env.episode_metrics().into_iter().find(|(k, _)| k == name).map(|(_, v)| v);
    let coverage = metric("mission/coverage").expect("coverage");
    let agree = same as f64 / steps as f64;
    let recall = clone_shots_there as f64 / demo_shots.max(1) as f64;
    assert!(agree > 0.95, "the clone's shoot choice agrees on {agree:.3} of {steps} steps");
    assert!(recall > 0.8, "the clone takes {clone_shots_there} of Greedy-Fine's {demo_shots} shots");
    assert!(coverage > 0.9, "the clone alone covers {coverage:.3} of the elements");
}
