//! A training run as a job asks for it (the JSON of a `train` job): what `kestrel train` takes.
//! It lives here, not with the learners, so U0 can check a submission without the network
//! library; kestrel-learn turns it into a run.

use serde::{Deserialize, Serialize};

use crate::preset::Preset;
use crate::spec_error::SpecError;

/// The peer benchmark's scenario, besides the inspection presets.
pub const SIMPLE_SPREAD: &str = "simple_spread";
/// Most episodes one training request may ask for (the paper trains 2,000).
pub const MAX_EPISODES: u64 = 100_000;

fn default_seed() -> u64 {
    1
}

fn default_checkpoint_every() -> u64 {
    50
}

/// Episodes between validations of a training run unless it asks otherwise.
pub const DEFAULT_VALIDATE_EVERY: u64 = 50;

fn default_validate_every() -> u64 {
    DEFAULT_VALIDATE_EVERY
}

/// What to train.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainRequest {
    /// `maddpg`, `iql` or `cddpg`.
    pub algo: String,
    /// `simple_spread`, `small`, `medium` or `paper-default`.
    pub scenario: String,
    /// Seed of networks, exploration, replay and training missions.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Episodes (default: the algorithm's setting for the scenario).
    #[serde(default)]
    pub episodes: Option<u64>,
    /// Episodes between checkpoints.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: u64,
    /// Episodes played by the demonstrator (Greedy-Fine) first; 0 for none (the paper).
    #[serde(default)]
    pub demo_episodes: u64,
    /// Episodes between validations on the validation missions, which pick the run's policy
    /// (default 50; 0: the last policy is the run's).
    #[serde(default = "default_validate_every")]
    pub validate_every: u64,
    /// Learn a residual on Greedy-Coop: the learner's output corrects the rule's action and
    /// starts at zero (inspection scenarios only; default false, the paper's learners).
    #[serde(default)]
    pub residual: bool,
}

impl TrainRequest {
    /// Parses and checks the JSON of a request; errors name the field.
    pub fn from_json(text: &str) -> Result<Self, SpecError> {
        let req: TrainRequest = crate::spec_error::parse_json(text)?;
        req.validate()?;
        Ok(req)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), SpecError> {
        if crate::policy_name::Learner::from_name(&self.algo).is_none() {
            let names: Vec<&str> = crate::policy_name::Learner::ALL.iter().map(|l| l.name()).collect();
            return Err(SpecError::new(
                "algo",
                format!("unknown algorithm '{}'; choose one of {}", self.algo, names.join(", ")),
            ));
        }
        if self.scenario != SIMPLE_SPREAD && Preset::from_name(&self.scenario).is_none() {
            let mut names: Vec<&str> = vec![SIMPLE_SPREAD];
            names.extend(Preset::ALL.iter().map(|p| p.name()));
            return Err(SpecError::new(
                "scenario",
                format!("unknown scenario '{}'; choose one of {}", self.scenario, names.join(", ")),
            ));
        }
        if let Some(e) = self.episodes {
            if e == 0 || e > MAX_EPISODES {
                return Err(SpecError::new("episodes", format!("must be in 1..={MAX_EPISODES}, got {e}")));
            }
        }
        if self.checkpoint_every == 0 {
            return Err(SpecError::new("checkpoint_every", "must be at least 1"));
        }
        if let Some(learner) = crate::policy_name::Learner::from_name(&self.algo) {
            check_combination(learner, &self.scenario, self.residual, self.demo_episodes)?;
        }
        if self.demo_episodes > MAX_EPISODES {
            return Err(SpecError::new("demo_episodes", format!("must be at most {MAX_EPISODES}")));
        }
        Ok(())
    }
}

/// The settings no run can train together, for a job and for `kestrel train` alike: a
/// residual on simple_spread, which has no rule, and demonstrations for MAPPO, which learns
/// on-policy from its own episodes.
pub fn check_combination(
    learner: crate::policy_name::Learner,
    scenario: &str,
    residual: bool,
    demo_episodes: u64,
) -> Result<(), SpecError> {
    if residual && scenario == SIMPLE_SPREAD {
        return Err(SpecError::new(
            "residual",
            "simple_spread has no rule to learn a residual on; residual runs train on the inspection scenarios",
        ));
    }
    if learner == crate::policy_name::Learner::Mappo && demo_episodes > 0 {
        return Err(SpecError::new(
            "demo_episodes",
            "mappo learns on-policy from its own episodes and takes no demonstrations; residual starts it at its teacher",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_takes_defaults_and_names_the_bad_field() {
        let r = TrainRequest::from_json(r#"{"algo": "maddpg", "scenario": "small"}"#).unwrap();
        assert_eq!((r.seed, r.episodes, r.checkpoint_every, r.demo_episodes, r.validate_every), (1, None, 50, 0, 50));
        for (json, field) in [
            (r#"{"algo": "ppo", "scenario": "small"}"#, "algo"),
            (r#"{"algo": "iql", "scenario": "huge"}"#, "scenario"),
            (r#"{"algo": "iql", "scenario": "small", "episodes": 0}"#, "episodes"),
            (r#"{"algo": "iql", "scenario": "small", "checkpoint_every": 0}"#, "checkpoint_every"),
            (r#"{"algo": "iql", "scenario": "small", "seed": -1}"#, "seed"),
            (r#"{"algo": "iql", "scenario": "small", "lr": 1}"#, "lr"),
            (r#"{"algo": "maddpg", "scenario": "simple_spread", "residual": true}"#, "residual"),
            (r#"{"algo": "mappo", "scenario": "small", "demo_episodes": 50}"#, "demo_episodes"),
        ] {
            let e = TrainRequest::from_json(json).unwrap_err();
            assert_eq!(e.field, field, "{json}: {e}");
        }
    }
}
