//! Model selection on validation missions. Every `validate_every` episodes a run flies its
//! current policy, as it would be deployed (no exploration), on core's
//! [`VALIDATION_SEEDS`](kestrel_core::eval::VALIDATION_SEEDS) and keeps the best so far as its
//! policy: an actor-critic's return can fall late in training (docs/model.md, "Validation"),
//! and the last policy need not be the best one. Those seeds are neither training missions
//! nor ones a report measures on, so nothing a report shows was chosen on its own missions.

use kestrel_core::eval::{self, Scenario, VALIDATION_SEEDS};
use kestrel_core::surrogate::CalibratedSurrogate;
use kestrel_core::{EnvOptions, Preset};
use serde::{Deserialize, Serialize};

use crate::error::{LearnError, Result};

/// Metric name of the mean completion time over the validation missions (the horizon where
/// a mission did not complete).
pub const COMPLETION_TIME: &str = "validation/completion_time";
/// Metric name of the fraction of validation missions completed.
pub const COMPLETED: &str = "validation/completed";
/// Metric name of the mean fraction of elements captured.
pub const COVERAGE: &str = "validation/coverage";

/// A policy's result on the validation missions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Mean completion time, steps (the horizon for a mission not completed).
    pub completion_time: f64,
    /// Fraction of the missions completed.
    pub completed: f64,
    /// Mean fraction of elements captured.
    pub coverage: f64,
}

impl Score {
    /// Better than `other`: a shorter mean completion time (the paper's headline metric), or,
    /// as long, a higher coverage (so runs that complete nothing still rank by progress).
    pub fn better_than(&self, other: &Score) -> bool {
        const SAME: f64 = 1e-9;
        self.completion_time < other.completion_time - SAME
            || ((self.completion_time - other.completion_time).abs() <= SAME && self.coverage > other.coverage + SAME)
    }

    /// The score under its metric names.
    pub fn metrics(&self) -> Vec<(String, f64)> {
        vec![
            (COMPLETION_TIME.to_string(), self.completion_time),
            (COMPLETED.to_string(), self.completed),
            (COVERAGE.to_string(), self.coverage),
        ]
    }
}

/// The validation missions of one preset, flown under a learner's environment switches.
pub struct Validation {
    /// The scale trained on.
    preset: Preset,
    /// The switches the learner runs under (Centralized-DDPG pays for its state uplink).
    options: EnvOptions,
}

impl Validation {
    /// Validation on `preset`'s missions under `options`.
    pub fn new(preset: Preset, options: EnvOptions) -> Self {
        Validation { preset, options }
    }

    /// Flies `policy` on every validation mission, screened by the calibrated surrogate as
    /// training is.
    pub fn score(&self, policy: &mut dyn kestrel_core::policy::Policy) -> Result<Score> {
        let episodes = (VALIDATION_SEEDS.end - VALIDATION_SEEDS.start) as u32;
        let report = eval::evaluate_policy(
            &Scenario::Preset(self.preset),
            "validation",
            self.options,
            policy,
            episodes,
            VALIDATION_SEEDS.start,
            Box::new(CalibratedSurrogate::embedded()),
            (),
        )
        .map_err(|e| LearnError::Mismatch { field: "validation", reason: e.to_string() })?;
        let mean = |f: fn(&kestrel_core::metrics::EpisodeMetrics) -> f64| {
            report.episodes.iter().map(f).sum::<f64>() / report.episodes.len().max(1) as f64
        };
        Ok(Score {
            completion_time: mean(|m| m.completion_time),
            completed: mean(|m| if m.completed { 1.0 } else { 0.0 }),
            coverage: mean(|m| m.coverage),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score(completion_time: f64, coverage: f64) -> Score {
        Score { completion_time, completed: 0.0, coverage }
    }

    #[test]
    fn shorter_missions_rank_first_then_coverage() {
        assert!(score(300.0, 0.5).better_than(&score(301.0, 1.0)));
        assert!(score(500.0, 0.6).better_than(&score(500.0, 0.5)));
        assert!(!score(500.0, 0.5).better_than(&score(500.0, 0.5)));
        assert!(!score(400.0, 1.0).better_than(&score(399.0, 0.1)));
    }
}
