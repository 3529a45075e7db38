//! Evaluation over episodes: run a method on a scenario for a set of seeds and summarise every
//! metric as mean and 95% interval. Episode k uses seed `seed + k` both for the mission layout
//! (presets) and for the environment's randomness, so a run is reproducible from its arguments.

use serde::Serialize;

use crate::action::Action;
use crate::allocation::NearestFirst;
use crate::env::{EnvOptions, Environment, FineService};
use crate::metrics::EpisodeMetrics;
use crate::mission::MissionSpec;
use crate::policy::{GreedyCoop, GreedyFine, Policy};
use crate::preset::Preset;
use crate::screening::Screener;
use crate::spec_error::SpecError;
use crate::stats::{self, Summary};

/// A method to evaluate: a policy together with the environment switches it runs under.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Greedy-Fine as the paper writes it (section 5.3): the detecting UAV keeps its suspects and
    /// serves them nearest first, retaking a view that falls short of Q_th; no cooperation.
    GreedyFine,
    /// Greedy-Fine's service and flight with decentralised cooperation: a UAV offers the open
    /// views it keeps to neighbours in range, and a free neighbour takes one
    /// ([`crate::policy::GreedyCoop`]).
    GreedyCoop,
    /// Greedy flight on U0's priority queue: the detector takes its first suspect, every other
    /// waits for whichever UAV goes idle (the environment the learned policies were trained in).
    GreedyU0,
    /// Greedy flight on the plan of a sequential single-item auction over view slots, re-run as
    /// suspects arrive (`crate::auction`): the strongest hand-written rival.
    Auction,
    /// Greedy flight on U0's plan ([`crate::plan`]): survey routes for the whole fleet solved
    /// before take-off, each survey its shortest tour of viewpoints, and view slots inserted as
    /// suspects arrive where they add least with every deadline kept.
    Planner,
    /// Ablation: no coarse screening; Greedy-Fine flight, every image uploaded at one resolution.
    NoScreening,
    /// Ablation: no closed-loop feedback; screening on board, but fine tasks wait unranked
    /// until the survey is done.
    NoFeedback,
}

impl Method {
    /// Every rule-based method, in table order.
    pub const ALL: [Method; 7] = [
        Method::GreedyFine,
        Method::GreedyCoop,
        Method::GreedyU0,
        Method::Auction,
        Method::Planner,
        Method::NoScreening,
        Method::NoFeedback,
    ];

    /// The method's name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Method::GreedyFine => "greedy-fine",
            Method::GreedyCoop => "greedy-coop",
            Method::GreedyU0 => "greedy-u0",
            Method::Auction => "auction",
            Method::Planner => "planner",
            Method::NoScreening => "no-screening",
            Method::NoFeedback => "no-feedback",
        }
    }

    /// Looks a method up by name.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The environment switches of this method.
    pub fn options(self) -> EnvOptions {
        let method = EnvOptions::default();
        match self {
            Method::GreedyFine | Method::GreedyCoop => EnvOptions { service: FineService::Detector, ..method },
            Method::GreedyU0 => EnvOptions { service: FineService::U0Queue, ..method },
            Method::Auction => EnvOptions { service: FineService::Auction, ..method },
            Method::Planner => EnvOptions { service: FineService::Planner, ..method },
            Method::NoScreening => EnvOptions { screening: false, ..method },
            Method::NoFeedback => EnvOptions { feedback: false, ..method },
        }
    }

    /// A fresh policy for this method.
    pub fn policy(self) -> Box<dyn Policy> {
        match self {
            Method::GreedyCoop => Box::new(GreedyCoop),
            _ => Box::new(GreedyFine),
        }
    }
}

/// Where each episode's mission comes from.
#[derive(Clone, Debug)]
pub enum Scenario {
    /// A preset, generated anew from each episode's seed.
    Preset(Preset),
    /// One fixed mission (e.g. read from a file); seeds vary only the randomness.
    Fixed(Box<MissionSpec>),
    /// A preset's layouts flown by another fleet size and with another required angle between
    /// the views of a fine task (the report's sensitivity sweep).
    Varied {
        /// The preset whose task points are used.
        preset: Preset,
        /// UAVs in the fleet ([`Preset::generate_with_fleet`]).
        uavs: usize,
        /// Least angle between two views of one fine task, in degrees.
        min_view_angle_deg: f64,
    },
    /// A preset's missions in another wind (the report's wind sweep): its layouts, fleet and
    /// wind direction, with the mean wind at 20 ft set to `speed_20ft` (0 is calm air).
    Windy {
        /// The preset whose missions are used.
        preset: Preset,
        /// W20, m/s ([`crate::mission::WindSpec::speed_20ft`]).
        speed_20ft: f64,
    },
}

impl Scenario {
    /// Name for tables: the preset name or the mission's name.
    pub fn name(&self) -> String {
        match self {
            Scenario::Preset(p) => p.name().to_string(),
            Scenario::Fixed(m) => m.name.clone(),
            Scenario::Varied { preset, uavs, min_view_angle_deg } => {
                format!("{}/{uavs}-uavs/{min_view_angle_deg}deg", preset.name())
            }
            Scenario::Windy { preset, speed_20ft } => format!("{}/wind-{speed_20ft}mps", preset.name()),
        }
    }

    /// The mission for episode seed `seed`.
    pub fn mission(&self, seed: u64) -> MissionSpec {
        match self {
            Scenario::Preset(p) => p.generate(seed),
            Scenario::Fixed(m) => (**m).clone(),
            Scenario::Varied { preset, uavs, min_view_angle_deg } => {
                let mut spec = preset.generate_with_fleet(seed, *uavs);
                spec.fine.min_view_angle_deg = *min_view_angle_deg;
                spec
            }
            Scenario::Windy { preset, speed_20ft } => {
                let mut spec = preset.generate(seed);
                let wind = spec.wind.get_or_insert(crate::mission::WindSpec {
                    speed_20ft: 0.0,
                    direction_deg: 0.0,
                    position_lag: 1.0,
                });
                wind.speed_20ft = *speed_20ft;
                spec
            }
        }
    }
}

/// Most episodes one evaluation or report request may ask for: a few minutes of a worker on
/// `paper-default` (100,000 held one for hours, and were accepted).
pub const MAX_EPISODES: u32 = 10_000;

/// An evaluation as a job asks for it (the JSON of an `eval` job): what `kestrel eval` takes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalRequest {
    /// Preset scenario name.
    pub scenario: String,
    /// Method name.
    pub method: String,
    /// Number of episodes.
    pub episodes: u32,
    /// Seed of the first episode.
    pub seed: u64,
}

impl EvalRequest {
    /// Parses the JSON of a request; errors name the field.
    pub fn from_json(text: &str) -> Result<Self, SpecError> {
        let req: EvalRequest = crate::spec_error::parse_json(text)?;
        req.resolve()?;
        Ok(req)
    }

    /// The scenario and method it names, checked.
    pub fn resolve(&self) -> Result<(Scenario, Method), SpecError> {
        let preset = Preset::from_name(&self.scenario).ok_or_else(|| {
            let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
            SpecError::new(
                "scenario",
                format!("unknown scenario '{}'; choose one of {}", self.scenario, names.join(", ")),
            )
        })?;
        let method = Method::from_name(&self.method).ok_or_else(|| {
            let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
            SpecError::new("method", format!("unknown method '{}'; choose one of {}", self.method, names.join(", ")))
        })?;
        if self.episodes == 0 || self.episodes > MAX_EPISODES {
            return Err(SpecError::new("episodes", format!("must be in 1..={MAX_EPISODES}, got {}", self.episodes)));
        }
        Ok((Scenario::Preset(preset), method))
    }
}

/// Held-out evaluation seeds stay below this; training seeds start here
/// (`kestrel_learn::run::training_seed`).
pub const FIRST_TRAINING_SEED: u64 = 1 << 32;

/// Validation seeds: training picks its policy on these missions (`kestrel_learn::validation`),
/// so a report, which must measure on missions nothing was chosen on, refuses them.
pub const VALIDATION_SEEDS: std::ops::Range<u64> = 5000..5020;

fn default_report_scenarios() -> Vec<String> {
    Preset::PAPER.iter().map(|p| p.name().to_string()).collect()
}

fn default_report_episodes() -> u32 {
    20
}

fn default_report_seed() -> u64 {
    1000
}

/// A report as a job asks for it (the JSON of a `report` job): what `kestrel report` takes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportRequest {
    /// Preset scenario names, in table order (default: all three scales).
    #[serde(default = "default_report_scenarios")]
    pub scenarios: Vec<String>,
    /// Held-out episodes per method and scenario (default 20; at least 2, for an interval).
    #[serde(default = "default_report_episodes")]
    pub episodes: u32,
    /// Seed of the first held-out episode (default 1000).
    #[serde(default = "default_report_seed")]
    pub seed: u64,
}

impl ReportRequest {
    /// Parses the JSON of a request; errors name the field.
    pub fn from_json(text: &str) -> Result<Self, SpecError> {
        let req: ReportRequest = crate::spec_error::parse_json(text)?;
        req.presets()?;
        Ok(req)
    }

    /// The presets it names, checked with the episodes and seeds: at least two episodes, and
    /// seeds that training never uses.
    pub fn presets(&self) -> Result<Vec<Preset>, SpecError> {
        if self.scenarios.is_empty() {
            return Err(SpecError::new("scenarios", "name at least one scenario"));
        }
        let presets = self
            .scenarios
            .iter()
            .enumerate()
            .map(|(k, name)| {
                Preset::from_name(name).ok_or_else(|| {
                    let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
                    SpecError::new(
                        format!("scenarios[{k}]"),
                        format!("unknown scenario '{name}'; choose one of {}", names.join(", ")),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        if !(2..=MAX_EPISODES).contains(&self.episodes) {
            return Err(SpecError::new(
                "episodes",
                format!("must be in 2..={MAX_EPISODES} (an interval needs two), got {}", self.episodes),
            ));
        }
        if self.seed.saturating_add(u64::from(self.episodes)) > FIRST_TRAINING_SEED {
            return Err(SpecError::new(
                "seed",
                format!("held-out seeds must stay below {FIRST_TRAINING_SEED}, where training seeds start"),
            ));
        }
        let end = self.seed + u64::from(self.episodes);
        if self.seed < VALIDATION_SEEDS.end && VALIDATION_SEEDS.start < end {
            return Err(SpecError::new(
                "seed",
                format!(
                    "seeds {}..{end} overlap the validation seeds {}..{} that training selects its policy on",
                    self.seed, VALIDATION_SEEDS.start, VALIDATION_SEEDS.end
                ),
            ));
        }
        Ok(presets)
    }
}

/// Runs one episode to its end and returns its metrics.
pub fn run_episode(env: &mut Environment, policy: &mut dyn Policy, seed: u64) -> EpisodeMetrics {
    run_episode_observed(env, policy, seed, |_| {})
}

/// [`run_episode`], calling `on_step` with the number of steps taken after each.
fn run_episode_observed(
    env: &mut Environment,
    policy: &mut dyn Policy,
    seed: u64,
    mut on_step: impl FnMut(u32),
) -> EpisodeMetrics {
    env.reset(seed);
    let mut actions = vec![Action::default(); env.agents()];
    while !env.done() {
        policy.act(env.observations(), &mut actions);
        env.step(&actions);
        on_step(env.steps());
    }
    env.metrics()
}

/// What an evaluation reports as it goes: each finished episode and, for a progress display
/// on long episodes, each step. Any `FnMut(episode, &metrics) -> bool` (its
/// argument types written out) is one that ignores steps, and `()` one that reports nothing.
pub trait EvalProgress {
    /// After episode `k` (0-based) ended with `metrics`; false stops the evaluation there.
    fn episode(&mut self, k: u32, metrics: &EpisodeMetrics) -> bool;
    /// After step `step` of episode `k`, whose horizon is `horizon`.
    fn step(&mut self, _k: u32, _step: u32, _horizon: u32) {}
}

/// Nothing to report: every episode runs.
impl EvalProgress for () {
    fn episode(&mut self, _k: u32, _metrics: &EpisodeMetrics) -> bool {
        true
    }
}

impl<F: FnMut(u32, &EpisodeMetrics) -> bool> EvalProgress for F {
    fn episode(&mut self, k: u32, metrics: &EpisodeMetrics) -> bool {
        self(k, metrics)
    }
}

/// One metric's summary over the episodes.
#[derive(Clone, Debug, Serialize)]
pub struct MetricSummary {
    /// Stable metric name.
    pub metric: String,
    /// Its statistics.
    #[serde(flatten)]
    pub summary: Summary,
}

/// The result of an evaluation.
#[derive(Clone, Debug, Serialize)]
pub struct EvalReport {
    /// Scenario name.
    pub scenario: String,
    /// Name of the method evaluated (`greedy-fine`, `maddpg`, ...).
    pub method: String,
    /// Screener used.
    pub screener: String,
    /// The seed of each episode, in order.
    pub seeds: Vec<u64>,
    /// Per-episode metrics, in seed order.
    pub episodes: Vec<EpisodeMetrics>,
    /// Mean and 95% interval of every metric.
    pub summary: Vec<MetricSummary>,
}

/// Evaluates `method` on `scenario` for `episodes` seeds starting at `seed`, screening with
/// `screener` (the calibrated surrogate unless the real detector is wanted); tells `on_episode`
/// of each episode (and step, for progress bars and job reports, [`EvalProgress`]); when it
/// returns false the evaluation stops there and the report holds the episodes run so far.
pub fn evaluate(
    scenario: &Scenario,
    method: Method,
    episodes: u32,
    seed: u64,
    screener: Box<dyn Screener>,
    on_episode: impl EvalProgress,
) -> Result<EvalReport, SpecError> {
    let mut policy = method.policy();
    evaluate_policy(scenario, method.name(), method.options(), policy.as_mut(), episodes, seed, screener, on_episode)
}

/// [`evaluate`] for any policy (a learned one from kestrel-learn), named `name`, run under
/// the environment switches `options`.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_policy(
    scenario: &Scenario,
    name: &str,
    options: EnvOptions,
    policy: &mut dyn Policy,
    episodes: u32,
    seed: u64,
    screener: Box<dyn Screener>,
    mut progress: impl EvalProgress,
) -> Result<EvalReport, SpecError> {
    let screener_name = screener.name().to_string();
    let mut spare = Some(screener);
    let mut results = Vec::with_capacity(episodes as usize);
    let mut seeds = Vec::with_capacity(episodes as usize);
    let mut env: Option<Environment> = None;
    for k in 0..episodes {
        let s = seed.wrapping_add(u64::from(k));
        // A fixed mission keeps its environment; a preset builds each episode's mission anew.
        if env.is_none() || !matches!(scenario, Scenario::Fixed(_)) {
            let Some(screener) = spare.take().or_else(|| env.take().map(Environment::into_screener)) else {
                unreachable!("the screener is either spare or in the last environment")
            };
            env = Some(Environment::with_parts(scenario.mission(s), options, screener, Box::new(NearestFirst))?);
        }
        let Some(e) = env.as_mut() else { unreachable!("environment was just built") };
        let horizon = e.spec().horizon;
        let m = run_episode_observed(e, policy, s, |step| progress.step(k, step, horizon));
        let go_on = progress.episode(k, &m);
        seeds.push(s);
        results.push(m);
        if !go_on {
            break;
        }
    }
    Ok(EvalReport {
        scenario: scenario.name(),
        method: name.to_string(),
        screener: screener_name,
        seeds,
        summary: summarize(&results),
        episodes: results,
    })
}

/// The planner and the clairvoyant reference over the same seeds: for each, the planner flies
/// the mission on line, then the clairvoyant plan flies it again knowing at take-off every fine
/// task the planner's run raised, false alarms included ([`Environment::with_foresight`]; its
/// fine tasks have no deadline, the relaxation docs/model.md states). Returns (planner,
/// clairvoyant); `progress` hears of each seed once, after both.
pub fn evaluate_clairvoyant(
    scenario: &Scenario,
    episodes: u32,
    seed: u64,
    screener: Box<dyn Screener>,
    mut progress: impl EvalProgress,
) -> Result<(EvalReport, EvalReport), SpecError> {
    let screener_name = screener.name().to_string();
    let options = Method::Planner.options();
    let mut policy = Method::Planner.policy();
    let mut spare = Some(screener);
    let (mut online, mut foresight, mut seeds) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..episodes {
        let s = seed.wrapping_add(u64::from(k));
        let spec = scenario.mission(s);
        let Some(screener) = spare.take() else { unreachable!("the screener is returned after every episode") };
        let mut env = Environment::with_parts(spec.clone(), options, screener, Box::new(NearestFirst))?;
        let horizon = env.spec().horizon;
        let m = run_episode_observed(&mut env, policy.as_mut(), s, |step| progress.step(k, step, horizon));
        let known = env.fine_work();
        let mut env =
            Environment::with_parts(spec, options, env.into_screener(), Box::new(NearestFirst))?.with_foresight(known);
        let c = run_episode_observed(&mut env, policy.as_mut(), s, |step| progress.step(k, step, horizon));
        spare = Some(env.into_screener());
        let go_on = progress.episode(k, &c);
        seeds.push(s);
        online.push(m);
        foresight.push(c);
        if !go_on {
            break;
        }
    }
    let report = |method: &str, episodes: Vec<EpisodeMetrics>| EvalReport {
        scenario: scenario.name(),
        method: method.to_string(),
        screener: screener_name.clone(),
        seeds: seeds.clone(),
        summary: summarize(&episodes),
        episodes,
    };
    Ok((report(Method::Planner.name(), online), report(CLAIRVOYANT, foresight)))
}

/// The name of the clairvoyant reference in tables and files.
pub const CLAIRVOYANT: &str = "clairvoyant";

/// Mean and 95% interval of every scalar metric over `episodes`.
pub fn summarize(episodes: &[EpisodeMetrics]) -> Vec<MetricSummary> {
    let mut names: Vec<String> = Vec::new();
    for m in episodes {
        for (name, _) in m.scalars() {
            if !names.contains(&name) {
                names.push(name);
            }
        }
    }
    names
        .into_iter()
        .filter_map(|name| {
            let values: Vec<f64> = episodes
                .iter()
                .filter_map(|m| m.scalars().into_iter().find(|(n, _)| *n == name).map(|(_, v)| v))
                .collect();
            stats::summarize(&values).map(|summary| MetricSummary { metric: name, summary })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_evaluation_asks_for_a_bounded_number_of_episodes() {
        let req = |episodes| EvalRequest { scenario: "small".into(), method: "greedy-fine".into(), episodes, seed: 1 };
        assert!(req(MAX_EPISODES).resolve().is_ok());
        for episodes in [0, MAX_EPISODES + 1, 100_000] {
            assert_eq!(req(episodes).resolve().unwrap_err().field, "episodes", "{episodes}");
        }
    }

    #[test]
    fn a_report_refuses_training_and_validation_seeds() {
        let req = |seed: u64, episodes: u32| ReportRequest { scenarios: vec!["small".into()], episodes, seed };
        assert!(req(1000, 20).presets().is_ok());
        assert!(req(VALIDATION_SEEDS.end, 20).presets().is_ok());
        assert!(req(VALIDATION_SEEDS.start - 20, 20).presets().is_ok());
        for (seed, episodes) in [(VALIDATION_SEEDS.start - 19, 20), (5010, 2), (FIRST_TRAINING_SEED - 1, 2)] {
            let e = req(seed, episodes).presets().unwrap_err();
            assert_eq!(e.field, "seed", "{seed}: {e}");
        }
    }
}
