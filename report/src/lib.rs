//! `kestrel report`: every method of the paper's section 5.3 and both ablations, evaluated on
//! held-out seeds at each scenario scale, written as the paper's figures 4-10 (PNG), CSV files
//! and a markdown summary with means and 95% intervals.
//!
//! # Layout
//!
//! - `sources`: where a learned method's policy file and training curve are found.
//! - [`plot`]: the figures: training curves (4-6), bars with 95% intervals (7-10).
//! - [`table`]: the CSV files and the markdown summary.
//! - [`site_map`]: one mission's sites, tracks and defects from above, for its report.
//! - `contenders`: a method flown by name at one setting of a sweep (a rule, or a learner picked
//!   for the fleet size).
//! - [`sensitivity`]: MADDPG-Fine's gain over each rival as view angle and fleet size vary.
//! - [`wind_sweep`]: every method's completion time and missions completed as the wind grows.
//! - this file: [`ReportConfig`], [`build`] (runs the evaluations) and [`Report::write`].

mod contenders;
mod csv_text;
pub mod plot;
pub mod sensitivity;
pub mod site_map;
mod sources;
pub mod table;
pub mod wind_sweep;

use std::path::{Path, PathBuf};

use kestrel_core::Preset;
use kestrel_core::eval::{self, EvalReport, Method, ReportRequest, Scenario};
use kestrel_core::policy_name::{Learner, PolicyName};
use kestrel_core::screening::Screener;
use serde::Serialize;

pub use sources::Curve;

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A setting is out of range.
    #[error("{field}: {reason}")]
    Invalid {
        /// The setting.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The screener could not be built.
    #[error("screener: {0}")]
    Screener(String),
    /// An evaluation failed.
    #[error("evaluating {method} on {scenario}: {reason}")]
    Eval {
        /// Method being evaluated.
        method: String,
        /// Scenario it ran on.
        scenario: String,
        /// The failure.
        reason: String,
    },
    /// Writing an output file failed.
    #[error("writing {path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The failure.
        reason: String,
    },
}

/// What a report covers.
#[derive(Clone, Debug, Serialize)]
pub struct ReportConfig {
    /// Scenario presets, in table order.
    pub scenarios: Vec<Preset>,
    /// Held-out episodes per method and scenario.
    pub episodes: u32,
    /// Seed of the first held-out episode; episode k uses seed + k.
    pub seed: u64,
    /// Folder where learned policies and their training curves are looked up (`sources`).
    pub policies: PathBuf,
}

impl ReportConfig {
    /// The paper's three scales, 20 held-out episodes from seed 1000, the shipped policies.
    pub fn paper() -> Self {
        ReportConfig {
            scenarios: Preset::PAPER.to_vec(),
            episodes: 20,
            seed: 1000,
            policies: kestrel_learn::shipped::dir(),
        }
    }

    /// The report a `report` job asks for, with policies from `policies`; errors name the field.
    pub fn from_request(req: &ReportRequest, policies: PathBuf) -> Result<Self, ReportError> {
        let scenarios = req.presets().map_err(|e| ReportError::Invalid { field: e.field, reason: e.reason })?;
        Ok(ReportConfig { scenarios, episodes: req.episodes, seed: req.seed, policies })
    }

    /// The request that asks for this report.
    pub fn request(&self) -> ReportRequest {
        ReportRequest {
            scenarios: self.scenarios.iter().map(|p| p.name().to_string()).collect(),
            episodes: self.episodes,
            seed: self.seed,
        }
    }

    /// Checks the settings as a `report` job's are checked ([`ReportRequest::presets`]): at
    /// least two episodes (an interval needs two) and seeds that training never uses.
    pub fn validate(&self) -> Result<(), ReportError> {
        self.request().presets().map(|_| ()).map_err(|e| ReportError::Invalid { field: e.field, reason: e.reason })
    }
}

/// A row of the report: a policy, rule-based or learned, or the clairvoyant reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Row {
    /// A method the fleet flies: Greedy-Fine, the auction, the planner, an ablation or a learner.
    Policy(PolicyName),
    /// The planner knowing every fine task at take-off ([`eval::evaluate_clairvoyant`]): a
    /// reference no method can fly, not a method.
    Clairvoyant,
}

impl std::fmt::Display for Row {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// A row reads as its name (`maddpg`, `clairvoyant`) in the report's JSON.
impl Serialize for Row {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl Row {
    /// The report's rows in order: the four methods of figures 7-10, MAPPO, the four rule-based rivals
    /// the paper lacks (decentralised cooperation, U0's queue, the auction and the planner), the
    /// clairvoyant reference, then the two ablations.
    pub const ALL: [Row; 12] = [
        Row::Policy(PolicyName::Learned(Learner::Maddpg)),
        Row::Policy(PolicyName::Rule(Method::GreedyFine)),
        Row::Policy(PolicyName::Learned(Learner::Iql)),
        Row::Policy(PolicyName::Learned(Learner::Cddpg)),
        Row::Policy(PolicyName::Learned(Learner::Mappo)),
        Row::Policy(PolicyName::Rule(Method::GreedyCoop)),
        Row::Policy(PolicyName::Rule(Method::GreedyU0)),
        Row::Policy(PolicyName::Rule(Method::Auction)),
        Row::Policy(PolicyName::Rule(Method::Planner)),
        Row::Clairvoyant,
        Row::Policy(PolicyName::Rule(Method::NoScreening)),
        Row::Policy(PolicyName::Rule(Method::NoFeedback)),
    ];

    /// Name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Row::Policy(p) => p.name(),
            Row::Clairvoyant => eval::CLAIRVOYANT,
        }
    }

    /// Name as the paper writes it.
    pub fn label(self) -> &'static str {
        match self {
            Row::Policy(p) => p.label(),
            Row::Clairvoyant => "Clairvoyant plan",
        }
    }

    /// Name shortened to fit under a bar.
    pub fn short_label(self) -> &'static str {
        match self {
            Row::Policy(p) => p.short_label(),
            Row::Clairvoyant => "Clairv",
        }
    }

    /// What the row is, in a line, for the report's glossary.
    pub fn description(self) -> &'static str {
        let Row::Policy(policy) = self else {
            return "a reference, not a method: the planner knowing at take-off every fine task its own run met, \
                    deadlines relaxed";
        };
        match policy {
            PolicyName::Learned(Learner::Maddpg) => {
                "the paper's method: one actor per UAV trained with centralised critics"
            }
            PolicyName::Learned(Learner::Iql) => {
                "independent Q-learning, one Q-network per UAV over discretised actions"
            }
            PolicyName::Learned(Learner::Cddpg) => "one actor over every UAV's state, paying the uplink for it",
            PolicyName::Learned(Learner::Mappo) => {
                "multi-agent PPO: one actor shared by every UAV, a centralised value function"
            }
            PolicyName::Rule(Method::GreedyFine) => {
                "the paper's rule baseline: the detecting UAV serves its suspects, nearest first"
            }
            PolicyName::Rule(Method::GreedyCoop) => "Greedy-Fine that offers views to nearer idle UAVs",
            PolicyName::Rule(Method::GreedyU0) => "greedy flight on U0's priority queue",
            PolicyName::Rule(Method::Auction) => "greedy flight on a sequential single-item auction over view slots",
            PolicyName::Rule(Method::Planner) => {
                "greedy flight on U0's routes: surveys planned for the fleet before take-off, each its shortest \
                 tour of viewpoints, view slots inserted as suspects arrive"
            }
            PolicyName::Rule(Method::NoScreening) => {
                "ablation: no on-board screening, every image uploaded at one resolution"
            }
            PolicyName::Rule(Method::NoFeedback) => "ablation: no closed loop, fine tasks wait for the survey",
        }
    }
}

/// One method on one scenario: its evaluation, or why there is none.
#[derive(Clone, Debug, Serialize)]
pub struct Cell {
    /// Scenario name.
    pub scenario: String,
    /// The method (or the clairvoyant reference), written as its name.
    pub method: Row,
    /// The paper's label of the method.
    pub label: String,
    /// The policy file a learned method ran (None for rule-based ones).
    pub policy: Option<PathBuf>,
    /// The evaluation, when the method could run.
    pub eval: Option<EvalReport>,
    /// Why it did not (no trained policy, say).
    pub missing: Option<String>,
}

impl Cell {
    /// Mean and 95% half-width of `metric`, when evaluated.
    pub fn stat(&self, metric: &str) -> Option<(f64, f64)> {
        let eval = self.eval.as_ref()?;
        eval.summary.iter().find(|m| m.metric == metric).map(|m| (m.summary.mean, m.summary.ci95))
    }
}

/// Everything a report shows.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// What was asked.
    pub config: ReportConfig,
    /// Screener of every evaluation.
    pub screener: String,
    /// Every (scenario, method) pair, scenario-major in [`Row::ALL`] order.
    pub cells: Vec<Cell>,
    /// Each learner's training curve per scenario, where one was found.
    pub curves: Vec<Curve>,
    /// The sensitivity sweep ([`sensitivity`]), run when the report covers `paper-default`.
    pub sensitivity: Option<sensitivity::Sweep>,
    /// The wind sweep ([`wind_sweep`]), run when the report covers `paper-hard`.
    pub wind: Option<wind_sweep::WindSweep>,
}

/// Runs every evaluation of `config`. `screener` builds a fresh screener per evaluation;
/// `progress(scenario, method, episode)` is called after each episode, and a false answer
/// stops the report (what ran so far is kept, the rest is marked as cancelled).
pub fn build(
    config: &ReportConfig,
    screener: &mut dyn FnMut() -> Result<Box<dyn Screener>, String>,
    progress: &mut dyn FnMut(&str, &str, u32) -> bool,
) -> Result<Report, ReportError> {
    config.validate()?;
    let mut cells = Vec::new();
    let mut curves = Vec::new();
    let mut screener_name = String::new();
    let mut stopped = false;
    for &preset in &config.scenarios {
        let scenario = Scenario::Preset(preset);
        curves.extend(Learner::ALL.iter().filter_map(|&algo| sources::curve(&config.policies, algo, preset.name())));
        // The clairvoyant plan flies each seed after the planner, which finds its fine tasks.
        let mut foreseen: Option<EvalReport> = None;
        for contender in Row::ALL {
            let mut cell = Cell {
                scenario: preset.name().to_string(),
                method: contender,
                label: contender.label().to_string(),
                policy: None,
                eval: None,
                missing: None,
            };
            if stopped {
                cell.missing = Some("cancelled".into());
                cells.push(cell);
                continue;
            }
            let fail = |reason: String| ReportError::Eval {
                method: contender.name().into(),
                scenario: preset.name().into(),
                reason,
            };
            let mut on_episode = |k: u32, _: &kestrel_core::metrics::EpisodeMetrics| {
                let go_on = progress(preset.name(), contender.name(), k + 1);
                stopped |= !go_on;
                go_on
            };
            let result = match contender {
                Row::Clairvoyant => foreseen.take().map(Ok),
                Row::Policy(PolicyName::Rule(Method::Planner)) => {
                    let s = screener().map_err(ReportError::Screener)?;
                    let both = eval::evaluate_clairvoyant(&scenario, config.episodes, config.seed, s, &mut on_episode);
                    Some(both.map(|(planner, clairvoyant)| {
                        foreseen = Some(clairvoyant);
                        planner
                    }))
                }
                Row::Policy(PolicyName::Rule(method)) => {
                    let s = screener().map_err(ReportError::Screener)?;
                    Some(eval::evaluate(&scenario, method, config.episodes, config.seed, s, &mut on_episode))
                }
                // A preset with no policies of its own flies those of the preset it was trained on.
                Row::Policy(PolicyName::Learned(algo)) => match sources::policy(&config.policies, algo, preset.name())
                    .or_else(|why| {
                        let trained = preset.trained_on();
                        if trained == preset {
                            Err(why)
                        } else {
                            sources::policy(&config.policies, algo, trained.name())
                        }
                    }) {
                    Ok((path, mut policy)) => {
                        cell.policy = Some(path);
                        let s = screener().map_err(ReportError::Screener)?;
                        Some(eval::evaluate_policy(
                            &scenario,
                            algo.name(),
                            algo.env_options(),
                            &mut policy,
                            config.episodes,
                            config.seed,
                            s,
                            &mut on_episode,
                        ))
                    }
                    Err(why) => {
                        cell.missing = Some(why);
                        None
                    }
                },
            };
            if let Some(result) = result {
                let report = result.map_err(|e| fail(e.to_string()))?;
                screener_name.clone_from(&report.screener);
                cell.eval = Some(report);
            }
            cells.push(cell);
        }
    }
    // The sweeps after the tables; a false answer to `progress` in one stops the rest.
    let halted = std::cell::Cell::new(stopped);
    let mut watch = |setting: &str, method: &str, k: u32| {
        let go_on = progress(setting, method, k);
        halted.set(halted.get() || !go_on);
        go_on
    };
    let sweep = if config.scenarios.contains(&sensitivity::PRESET) && !halted.get() {
        Some(sensitivity::run(config, screener, &mut watch)?)
    } else {
        None
    };
    let wind = if config.scenarios.contains(&wind_sweep::PRESET) && !halted.get() {
        Some(wind_sweep::run(config, screener, &mut watch)?)
    } else {
        None
    };
    Ok(Report { config: config.clone(), screener: screener_name, cells, curves, sensitivity: sweep, wind })
}

/// The figures, in the paper's numbering: file name, the metric, its axis label.
pub const COMPARISONS: [(&str, &str, &str); 4] = [
    ("fig7_completion_time.png", "completion_time", "task completion time (steps)"),
    ("fig8_total_bandwidth.png", "total_bandwidth", "data sent over the uplink (uplink units; a fine image is 25)"),
    ("fig9_avg_movement_distance.png", "avg_movement_distance", "movement distance per UAV (m)"),
    ("fig10_image_quality.png", "image_quality", "image quality (mean Q_final of the defects, 0 to 1)"),
];

/// Figures 7-10 over training: file name, the mission metric in `metrics.jsonl`, the same
/// metric in an evaluation (for Greedy-Fine's line), its axis label.
pub const TRAINING: [(&str, &str, &str, &str); 4] = [
    ("fig7_completion_time_training.png", "mission/completion_time", "completion_time", "task completion time (steps)"),
    (
        "fig8_total_bandwidth_training.png",
        "mission/total_bandwidth",
        "total_bandwidth",
        "data sent over the uplink (uplink units; a fine image is 25)",
    ),
    (
        "fig9_avg_movement_distance_training.png",
        "mission/avg_movement_distance",
        "avg_movement_distance",
        "movement distance per UAV (m)",
    ),
    (
        "fig10_image_quality_training.png",
        "mission/image_quality",
        "image_quality",
        "image quality (mean Q_final of the defects, 0 to 1)",
    ),
];

/// MADDPG-Fine's training-curve figures: file name, the metric in `metrics.jsonl`, its axis label.
pub const CURVES: [(&str, &str, &str); 3] = [
    ("fig4_reward.png", kestrel_learn::run::EPISODIC_RETURN, "episode reward (team sum)"),
    ("fig5_actor_loss.png", kestrel_learn::run::ACTOR_LOSS, "actor loss"),
    ("fig6_critic_loss.png", kestrel_learn::run::CRITIC_LOSS, "critic loss"),
];

impl Report {
    /// Writes `report.json`, `summary.csv`, `episodes.csv`, `curves.csv`, `summary.md`,
    /// `ceiling.csv` and the figures into `dir`; returns the files written.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
        let io = |path: &Path, e: &dyn std::fmt::Display| ReportError::Write {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, &e))?;
        let mut written = Vec::new();
        let mut put = |name: &str, bytes: Vec<u8>| -> Result<(), ReportError> {
            let path = dir.join(name);
            std::fs::write(&path, bytes).map_err(|e| io(&path, &e))?;
            written.push(path);
            Ok(())
        };
        let json = serde_json::to_vec_pretty(self).map_err(|e| io(&dir.join("report.json"), &e))?;
        put("report.json", json)?;
        put("summary.csv", table::summary_csv(self).into_bytes())?;
        put("episodes.csv", table::episodes_csv(self).into_bytes())?;
        put("curves.csv", table::curves_csv(self).into_bytes())?;
        put("summary.md", table::markdown(self).into_bytes())?;
        put("ceiling.csv", table::ceiling_csv(self).into_bytes())?;
        let maddpg: Vec<Curve> = self.curves.iter().filter(|c| c.algo == Learner::Maddpg.name()).cloned().collect();
        for (file, metric, label) in CURVES {
            let path = dir.join(file);
            plot::curves(&path, &maddpg, metric, label).map_err(|e| io(&path, &e))?;
            written.extend([path.with_extension("svg"), path]);
        }
        for (file, metric, eval_metric, label) in TRAINING {
            let path = dir.join(file);
            plot::training(&path, self, metric, eval_metric, label).map_err(|e| io(&path, &e))?;
            written.extend([path.with_extension("svg"), path]);
        }
        for (file, metric, label) in COMPARISONS {
            let path = dir.join(file);
            plot::bars(&path, self, metric, label).map_err(|e| io(&path, &e))?;
            written.extend([path.with_extension("svg"), path]);
        }
        if let Some(sweep) = &self.sensitivity {
            let path = dir.join("sensitivity.csv");
            std::fs::write(&path, sensitivity::csv(sweep)).map_err(|e| io(&path, &e))?;
            written.push(path);
            let path = dir.join("fig11_sensitivity.png");
            plot::sensitivity(&path, sweep).map_err(|e| io(&path, &e))?;
            written.extend([path.with_extension("svg"), path]);
        }
        if let Some(sweep) = &self.wind {
            let path = dir.join("wind_sensitivity.csv");
            std::fs::write(&path, wind_sweep::csv(sweep)).map_err(|e| io(&path, &e))?;
            written.push(path);
            let path = dir.join("fig12_wind.png");
            plot::wind(&path, sweep).map_err(|e| io(&path, &e))?;
            written.extend([path.with_extension("svg"), path]);
        }
        Ok(written)
    }
}
