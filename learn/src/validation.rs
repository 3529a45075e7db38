//! Model selection on validation missions. Every `validate_every` episodes a run flies its
//! current policy, as it would be deployed (no exploration), on core's
//! [`VALIDATION_SEEDS`] and keeps it when it beats the
//! policy kept so far beyond the missions' noise ([`beats`]): an actor-critic's return can fall
//! late in training (docs/model.md, "Validation"), the last policy need not be the best one, and
//! the best of forty validations on twenty missions is partly luck. Those seeds are neither
//! training missions nor ones a report measures on, so nothing a report shows was chosen on its
//! own missions.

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

/// A policy's validation: its score and each mission's completion time (validation seed order),
/// which [`beats`] pairs.
#[derive(Clone, Debug, PartialEq)]
pub struct Flown {
    /// The means.
    pub score: Score,
    /// Completion time of each validation mission, steps (the horizon where not completed).
    pub completion_times: Vec<f64>,
}

/// True when `challenger` beats `incumbent` on the same missions beyond their noise (the gate a
/// new checkpoint passes to replace the kept policy, as AlphaGo Zero's evaluator gates a new
/// network): the mean of the paired differences in completion time is positive and outside its
/// 95% interval (Student's t). [`Score::better_than`] decides where the times cannot: with
/// missing times (a policy file from before they were recorded) and where every mission took
/// exactly as long (both at the horizon, say), so coverage still ranks runs that complete nothing.
pub fn beats(challenger: &Flown, incumbent: &Flown) -> bool {
    let (c, i) = (&challenger.completion_times, &incumbent.completion_times);
    if c.is_empty() || c.len() != i.len() || c == i {
        return challenger.score.better_than(&incumbent.score);
    }
    let gains: Vec<f64> = i.iter().zip(c).map(|(a, b)| a - b).collect();
    let Some(s) = kestrel_core::stats::summarize(&gains) else { return false };
    s.mean > 1e-9 && s.mean > s.ci95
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

    /// Flies `policy` on every validation mission: its [`Score`].
    pub fn score(&self, policy: &mut dyn kestrel_core::policy::Policy) -> Result<Score> {
        Ok(self.fly(policy)?.score)
    }

    /// Flies `policy` on every validation mission, screened by the calibrated surrogate as
    /// training is: its score and each mission's completion time.
    pub fn fly(&self, policy: &mut dyn kestrel_core::policy::Policy) -> Result<Flown> {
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
        let score = Score {
            completion_time: mean(|m| m.completion_time),
            completed: mean(|m| if m.completed { 1.0 } else { 0.0 }),
            coverage: mean(|m| m.coverage),
        };
        Ok(Flown { score, completion_times: report.episodes.iter().map(|m| m.completion_time).collect() })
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

    fn flown(times: &[f64]) -> Flown {
        let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
        Flown { score: score(mean, 1.0), completion_times: times.to_vec() }
    }

    #[test]
    fn a_challenger_must_win_beyond_the_noise_of_the_missions() {
        let incumbent = flown(&[300.0, 320.0, 500.0, 310.0, 305.0]);
        // One mission saved, the rest a step slower: a better mean, not a reliable gain.
        let lucky = flown(&[301.0, 321.0, 340.0, 311.0, 306.0]);
        assert!(lucky.score.better_than(&incumbent.score));
        assert!(!beats(&lucky, &incumbent));
        // Faster on every mission by about the same: a gain.
        let steady = flown(&[290.0, 309.0, 488.0, 301.0, 294.0]);
        assert!(beats(&steady, &incumbent));
        assert!(!beats(&incumbent, &steady) && !beats(&incumbent, &incumbent));
        let no_times = |f: &Flown| Flown { completion_times: Vec::new(), ..f.clone() };
        assert!(beats(&no_times(&lucky), &no_times(&incumbent)), "without per-mission times the means decide");
        // Nothing completed by either: the same times, and coverage decides.
        let horizon = |coverage| Flown { score: score(500.0, coverage), completion_times: vec![500.0; 5] };
        assert!(beats(&horizon(0.6), &horizon(0.5)) && !beats(&horizon(0.5), &horizon(0.5)));
    }
}
