//! Kestrel's inspection mission ([`kestrel_core::Environment`]) as a learner sees it: each UAV's
//! 71 local features (section 4.1's local state) in, the composite action out, as
//! `crate::action_codec` encodes it.

use kestrel_core::allocation::NearestFirst;
use kestrel_core::env::StepOutcome;
use kestrel_core::observation::FEATURES;
use kestrel_core::policy::{GreedyCoop, Policy};
use kestrel_core::{Action, EnvOptions, Environment, MissionSpec, Preset};

pub use crate::action_codec::MoveFrame;
use crate::action_codec::{action_spec, decode_action, encode_action};
use crate::env::{ActionSpec, MultiAgentEnv, StepEnd};
use crate::residual;

/// Where missions come from: a preset drawn anew from each episode's seed.
pub struct InspectionEnv {
    /// The scenario family.
    preset: Preset,
    /// Ablation switches.
    options: EnvOptions,
    /// The current mission (None before the first reset).
    env: Option<Environment>,
    /// Decoded joint action, reused.
    actions: Vec<Action>,
    /// The demonstrator: Greedy-Coop, the strongest rule that runs decentralised (the auction
    /// needs U0 to plan).
    greedy: GreedyCoop,
    /// Each observation carries Greedy-Coop's prior after its features, for a residual learner
    /// ([`crate::residual`]).
    residual: bool,
}

impl InspectionEnv {
    /// Episodes of `preset`, each mission generated from the episode's seed.
    pub fn new(preset: Preset, options: EnvOptions) -> Self {
        InspectionEnv { preset, options, env: None, actions: Vec::new(), greedy: GreedyCoop, residual: false }
    }

    /// The same episodes with Greedy-Coop's prior appended to every observation
    /// (`residual::WIDTH` values after the local features), for residual learners.
    pub fn with_residual(mut self, residual: bool) -> Self {
        self.residual = residual;
        self
    }

    /// The mission of the current episode.
    pub fn environment(&self) -> Option<&Environment> {
        self.env.as_ref()
    }

    fn spec(&self) -> MissionSpec {
        self.preset.generate(0)
    }

    fn write_obs(env: &Environment, obs: &mut [f32], residual: bool) {
        let scale = env.scale();
        let width = residual::observation_width(residual);
        for (o, chunk) in env.observations().iter().zip(obs.chunks_mut(width)) {
            o.write_features(scale, chunk);
            if residual {
                residual::write_rule_prior(o, &mut chunk[FEATURES..]);
            }
        }
    }
}

impl MultiAgentEnv for InspectionEnv {
    fn n_agents(&self) -> usize {
        self.env.as_ref().map_or_else(|| self.spec().uavs.len(), Environment::agents)
    }

    fn obs_dim(&self) -> usize {
        residual::observation_width(self.residual)
    }

    fn action_spec(&self) -> ActionSpec {
        action_spec()
    }

    fn reset(&mut self, seed: u64, obs: &mut [f32]) {
        let spec = self.preset.generate(seed);
        // Presets generate valid specs by construction; the screener goes from one mission to the next.
        let env = match self.env.take() {
            Some(old) => Environment::with_parts(spec, self.options, old.into_screener(), Box::new(NearestFirst)),
            None => Environment::new(spec, self.options),
        };
        let mut env = env.unwrap_or_else(|e| panic!("preset {} generated an invalid mission: {e}", self.preset.name()));
        env.reset(seed);
        Self::write_obs(&env, obs, self.residual);
        self.env = Some(env);
    }

    fn step(&mut self, actions: &[f32], obs: &mut [f32], rewards: &mut [f32]) -> StepEnd {
        let Some(env) = self.env.as_mut() else {
            panic!("InspectionEnv::step before reset");
        };
        let d = action_spec().dim();
        self.actions.clear();
        for (a, o) in actions.chunks_exact(d).zip(env.observations()) {
            self.actions.push(if self.residual { residual::decode(a, o) } else { decode_action(a, o) });
        }
        let StepOutcome { rewards: r, done, .. } = env.step(&self.actions);
        for (dst, src) in rewards.iter_mut().zip(r) {
            *dst = *src as f32;
        }
        let horizon = env.steps() >= env.spec().horizon;
        Self::write_obs(env, obs, self.residual);
        StepEnd { terminal: done && !horizon, truncated: horizon }
    }

    fn demonstration(&mut self) -> Option<Vec<f32>> {
        let env = self.env.as_ref()?;
        if self.residual {
            return Some(env.observations().iter().flat_map(residual::rule_action).collect());
        }
        let mut joint = vec![Action::default(); env.agents()];
        self.greedy.act(env.observations(), &mut joint);
        Some(joint.iter().zip(env.observations()).flat_map(|(a, o)| encode_action(a, o)).collect())
    }

    fn episode_metrics(&self) -> Vec<(String, f64)> {
        self.env.as_ref().map_or_else(Vec::new, |env| {
            env.metrics().scalars().into_iter().map(|(k, v)| (format!("mission/{k}"), v)).collect()
        })
    }
}
