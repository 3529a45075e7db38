//! Kestrel's inspection mission ([`kestrel_core::Environment`]) as a learner sees it: each UAV's
//! 61 local features (section 4.1's local state) in, the composite action out — shoot and coop
//! as discrete heads of 3, move as a velocity in [-1, 1]³ times the UAV's speed limit.

use kestrel_core::allocation::NearestFirst;
use kestrel_core::env::StepOutcome;
use kestrel_core::observation::FEATURES;
use kestrel_core::policy::{GreedyFine, Policy};
use kestrel_core::{Action, Coop, EnvOptions, Environment, MissionSpec, Preset, Shoot, Vec3};

use crate::env::{ActionSpec, MultiAgentEnv, StepEnd};

/// Choices of a_shoot and a_coop.
const HEAD: usize = 3;

/// The composite action's shape: shoot (3), coop (3), move (3).
pub fn action_spec() -> ActionSpec {
    ActionSpec { discrete: vec![HEAD, HEAD], continuous: 3 }
}

/// The action vector (shape [`action_spec`]) of a UAV's [`Action`]: one-hot heads, the move
/// as a fraction of the speed limit, clipped to [-1, 1].
pub fn encode_action(a: &Action, max_speed: f64) -> Vec<f32> {
    let mut v = vec![0.0; action_spec().dim()];
    v[a.shoot as usize] = 1.0;
    v[HEAD + a.coop as usize] = 1.0;
    for k in 0..3 {
        v[2 * HEAD + k] = (a.movement[k] / max_speed.max(1e-9)).clamp(-1.0, 1.0) as f32;
    }
    v
}

/// Index of the largest value.
fn argmax(x: &[f32]) -> usize {
    x.iter().enumerate().fold(0, |best, (k, v)| if *v > x[best] { k } else { best })
}

/// One UAV's [`Action`] from its action vector (shape [`action_spec`]).
pub fn decode_action(a: &[f32], max_speed: f64) -> Action {
    let m = &a[2 * HEAD..2 * HEAD + 3];
    Action {
        shoot: Shoot::from_index(argmax(&a[..HEAD])),
        coop: Coop::from_index(argmax(&a[HEAD..2 * HEAD])),
        movement: Vec3::new(f64::from(m[0]), f64::from(m[1]), f64::from(m[2])) * max_speed,
    }
}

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
    /// The demonstrator.
    greedy: GreedyFine,
}

impl InspectionEnv {
    /// Episodes of `preset`, each mission generated from the episode's seed.
    pub fn new(preset: Preset, options: EnvOptions) -> Self {
        InspectionEnv { preset, options, env: None, actions: Vec::new(), greedy: GreedyFine }
    }

    /// The mission of the current episode.
    pub fn environment(&self) -> Option<&Environment> {
        self.env.as_ref()
    }

    fn spec(&self) -> MissionSpec {
        self.preset.generate(0)
    }

    fn write_obs(env: &Environment, obs: &mut [f32]) {
        let scale = env.scale();
        for (o, chunk) in env.observations().iter().zip(obs.chunks_mut(FEATURES)) {
            o.write_features(scale, chunk);
        }
    }
}

impl MultiAgentEnv for InspectionEnv {
    fn n_agents(&self) -> usize {
        self.env.as_ref().map_or_else(|| self.spec().uavs.len(), Environment::agents)
    }

    fn obs_dim(&self) -> usize {
        FEATURES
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
        Self::write_obs(&env, obs);
        self.env = Some(env);
    }

    fn step(&mut self, actions: &[f32], obs: &mut [f32], rewards: &mut [f32]) -> StepEnd {
        let Some(env) = self.env.as_mut() else {
            panic!("InspectionEnv::step before reset");
        };
        let d = action_spec().dim();
        self.actions.clear();
        for (a, uav) in actions.chunks_exact(d).zip(&env.spec().uavs) {
            self.actions.push(decode_action(a, uav.max_speed));
        }
        let StepOutcome { rewards: r, done, .. } = env.step(&self.actions);
        for (dst, src) in rewards.iter_mut().zip(r) {
            *dst = *src as f32;
        }
        let horizon = env.steps() >= env.spec().horizon;
        Self::write_obs(env, obs);
        StepEnd { terminal: done && !horizon, truncated: horizon }
    }

    fn demonstration(&mut self) -> Option<Vec<f32>> {
        let env = self.env.as_ref()?;
        let mut joint = vec![Action::default(); env.agents()];
        self.greedy.act(env.observations(), &mut joint);
        Some(joint.iter().zip(env.observations()).flat_map(|(a, o)| encode_action(a, o.max_speed)).collect())
    }

    fn episode_metrics(&self) -> Vec<(String, f64)> {
        self.env.as_ref().map_or_else(Vec::new, |env| {
            env.metrics().scalars().into_iter().map(|(k, v)| (format!("mission/{k}"), v)).collect()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_encoded_action_decodes_to_itself() {
        let a = Action { shoot: Shoot::AdjustResolution, coop: Coop::Request, movement: Vec3::new(3.0, -15.0, 0.5) };
        let back = decode_action(&encode_action(&a, 15.0), 15.0);
        assert_eq!((back.shoot, back.coop), (a.shoot, a.coop));
        assert!((back.movement - a.movement).norm() < 1e-5);
    }
}
