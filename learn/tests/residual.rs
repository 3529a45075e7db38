//! A residual learner starts exactly at its teacher: before any update, MADDPG-Fine, IQL,
//! Centralized-DDPG and MAPPO on Greedy-Coop's prior fly every mission as Greedy-Coop does, metric for
//! metric, and after updates the correction moves them away from it.

use kestrel_core::eval::{self, Scenario};
use kestrel_core::metrics::EpisodeMetrics;
use kestrel_core::policy::{GreedyCoop, Policy};
use kestrel_core::surrogate::CalibratedSurrogate;
use kestrel_core::{EnvOptions, Preset};
use kestrel_learn::cddpg::Cddpg;
use kestrel_learn::env::MultiAgentEnv;
use kestrel_learn::inspection_env::InspectionEnv;
use kestrel_learn::iql::{Iql, IqlArgs};
use kestrel_learn::maddpg::{self, Maddpg, MaddpgArgs};
use kestrel_learn::mappo::{Mappo, MappoArgs};
use kestrel_learn::policy::{Executor, LearnedPolicy, PolicyInfo};
use kestrel_learn::run::{OffPolicy, RunHooks};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Every mission's metrics of `policy` on `preset`'s seeds 5000..5003, screened as training is.
fn fly(preset: Preset, policy: &mut dyn Policy) -> Vec<EpisodeMetrics> {
    let report = eval::evaluate_policy(
        &Scenario::Preset(preset),
        "residual",
        EnvOptions::default(),
        policy,
        3,
        5000,
        Box::new(CalibratedSurrogate::embedded()),
        (),
    )
    .expect("evaluation");
    report.episodes
}

fn policy(env: &InspectionEnv, algo: &str, executor: Executor) -> LearnedPolicy {
    let spec = env.action_spec();
    let info = PolicyInfo {
        algo: algo.into(),
        scenario: "small".into(),
        seed: 1,
        episodes: 0,
        steps: 0,
        wall_s: 0.0,
        obs_dim: env.obs_dim(),
        n_agents: env.n_agents(),
        discrete: spec.discrete.clone(),
        move_noise_std: 0.0,
        continuous: spec.continuous,
        validation: None,
        validation_times: Vec::new(),
        residual: true,
    };
    LearnedPolicy::new(info, executor).expect("policy")
}

#[test]
fn every_fresh_residual_learner_flies_as_greedy_coop() {
    let preset = Preset::Small;
    let env = InspectionEnv::new(preset, EnvOptions::default()).with_residual(true);
    let (n, od, spec) = (env.n_agents(), env.obs_dim(), env.action_spec());
    let teacher = fly(preset, &mut GreedyCoop);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let residual = MaddpgArgs { residual: true, ..MaddpgArgs::paper(9) };
    let learners: Vec<(&str, Executor)> = vec![
        ("maddpg", Maddpg::new(n, od, spec.clone(), residual.clone(), &mut rng).unwrap().executor()),
        ("cddpg", Cddpg::new(n, od, spec.clone(), residual, &mut rng).unwrap().executor()),
        (
            "iql",
            Iql::new(n, od, spec.clone(), IqlArgs { residual: true, ..IqlArgs::paper(9) }, &mut rng)
                .unwrap()
                .executor(),
        ),
        (
            "mappo",
            Mappo::new(n, od, spec.clone(), MappoArgs::inspection(9).with_residual(), &mut rng).unwrap().executor(),
        ),
    ];
    for (algo, executor) in learners {
        let mut p = policy(&env, algo, executor);
        assert_eq!(fly(preset, &mut p), teacher, "{algo} before any update flies as Greedy-Coop");
    }
}

#[test]
fn updates_move_a_residual_actor_off_its_teacher() {
    let preset = Preset::Small;
    let mut env = InspectionEnv::new(preset, EnvOptions::default()).with_residual(true);
    let args = MaddpgArgs {
        residual: true,
        episodes: 4,
        demo_episodes: 2,
        learning_starts: 256,
        batch_size: 256,
        update_every: 10,
        pretrain_steps: 20,
        ..MaddpgArgs::paper(3)
    };
    let learner = maddpg::train(&mut env, &args, &mut RunHooks::default()).expect("training");
    let moved = learner.actors().iter().any(|a| {
        let zero = vec![0.0f32; env.obs_dim()];
        a.forward(&zero).iter().any(|v| v.abs() > 1e-6)
    });
    assert!(moved, "the correction is no longer zero after updates");
}
