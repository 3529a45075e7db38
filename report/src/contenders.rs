//! The methods a sweep flies, by name, and one method flown at one setting of a sweep: shared by
//! the sensitivity sweep ([`crate::sensitivity`]) and the wind sweep ([`crate::wind_sweep`]).

use std::path::PathBuf;

use kestrel_core::eval::{self, Scenario};
use kestrel_core::policy_name::PolicyName;
use kestrel_core::screening::Screener;
use kestrel_learn::policy::PolicyLibrary;

use crate::{ReportConfig, ReportError};

/// The methods a sweep flies, by name: a rule-based method, or the learner a policy library
/// holds for the fleet size flown.
pub(crate) struct Contenders {
    /// The learned policies, from the report's policy folder.
    library: PolicyLibrary,
    /// Where they were looked for, for the reason one is missing.
    policies: PathBuf,
    /// Seed of the first held-out episode.
    seed: u64,
    /// Episodes per method and setting.
    episodes: u32,
}

/// What flying one method at one setting gave.
enum Flown {
    /// The evaluation, and the policy file a learner flew.
    Done(Option<PathBuf>, kestrel_core::eval::EvalReport),
    /// No policy for it: why.
    Missing(String),
}

impl Contenders {
    /// The contenders of a report with `config`, each flying `episodes` episodes a setting.
    pub(crate) fn new(config: &ReportConfig, episodes: u32) -> Self {
        Contenders {
            library: PolicyLibrary::load(&config.policies),
            policies: config.policies.clone(),
            seed: config.seed,
            episodes,
        }
    }

    /// `method` over `scenario` (a fleet of `uavs`), screening with `screener`; `on_episode` as
    /// in [`eval::evaluate`].
    fn fly(
        &self,
        method: PolicyName,
        uavs: usize,
        scenario: &Scenario,
        screener: Box<dyn Screener>,
        on_episode: impl eval::EvalProgress,
    ) -> Result<Flown, ReportError> {
        let fail = |e: kestrel_core::validation::SpecError| ReportError::Eval {
            method: method.name().into(),
            scenario: scenario.name(),
            reason: e.to_string(),
        };
        let learner = match method {
            PolicyName::Rule(rule) => {
                let report =
                    eval::evaluate(scenario, rule, self.episodes, self.seed, screener, on_episode).map_err(fail)?;
                return Ok(Flown::Done(None, report));
            }
            PolicyName::Learned(learner) => learner,
        };
        let Some((path, learned)) = self.library.pick(learner, uavs) else {
            return Ok(Flown::Missing(format!("{method}: no policy in {}", self.policies.display())));
        };
        let mut learned = learned.clone();
        let options = method.options();
        let name = learned.info().algo.clone();
        let report = eval::evaluate_policy(
            scenario,
            &name,
            options,
            &mut learned,
            self.episodes,
            self.seed,
            screener,
            on_episode,
        )
        .map_err(fail)?;
        Ok(Flown::Done(Some(path.to_path_buf()), report))
    }

    /// [`Contenders::fly`] as a sweep runs it: a fresh screener, `progress(setting, method,
    /// episode)` after each episode, a missing policy's reason added once to `missing`. Gives the
    /// summary (None when it was missing) and whether `progress` asked to stop.
    pub(crate) fn fly_point(
        &self,
        method: PolicyName,
        uavs: usize,
        scenario: &Scenario,
        screener: &mut dyn FnMut() -> Result<Box<dyn Screener>, String>,
        progress: &mut dyn FnMut(&str, &str, u32) -> bool,
        missing: &mut Vec<String>,
    ) -> Result<(Option<Summary>, bool), ReportError> {
        let setting = scenario.name();
        let mut stopped = false;
        let on_episode = |k: u32, _: &kestrel_core::metrics::EpisodeMetrics| {
            let go_on = progress(&setting, method.name(), k + 1);
            stopped |= !go_on;
            go_on
        };
        let s = screener().map_err(ReportError::Screener)?;
        let (policy, report) = match self.fly(method, uavs, scenario, s, on_episode)? {
            Flown::Done(policy, report) => (policy, report),
            Flown::Missing(why) => {
                if !missing.contains(&why) {
                    missing.push(why);
                }
                return Ok((None, stopped));
            }
        };
        let stat = report.summary.iter().find(|m| m.metric == "completion_time").map(|m| &m.summary);
        let summary = Summary {
            policy,
            completed: report.episodes.iter().filter(|m| m.completed).count() as u32,
            episodes: report.episodes.len() as u32,
            completion_time: stat.map_or(f64::NAN, |s| s.mean),
            completion_time_ci95: stat.map_or(f64::NAN, |s| s.ci95),
        };
        Ok((Some(summary), stopped))
    }
}

/// One method at one setting of a sweep, summarised.
pub(crate) struct Summary {
    /// The policy file a learned method flew.
    pub(crate) policy: Option<PathBuf>,
    /// Missions completed within the horizon.
    pub(crate) completed: u32,
    /// Missions flown.
    pub(crate) episodes: u32,
    /// Mean completion time (a mission not completed counts the horizon).
    pub(crate) completion_time: f64,
    /// Half-width of its 95% interval.
    pub(crate) completion_time_ci95: f64,
}
