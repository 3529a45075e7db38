//! One training run as `kestrel train` and a worker's train job start it: algorithm, scenario
//! and seed in; a run folder out, holding the checkpoint (resumed when present), the metrics of
//! every episode (`metrics.jsonl`), the trained policy (`policy.safetensors`) and a summary.

use std::io::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use kestrel_core::Preset;
use serde::{Deserialize, Serialize};

use crate::cddpg;
use crate::checkpoint;
use crate::env::MultiAgentEnv;
use crate::error::{LearnError, Result};
use crate::inspection_env::InspectionEnv;
use crate::iql::{self, IqlArgs};
use crate::maddpg::{self, MaddpgArgs};
use crate::mappo::{self, MappoArgs};
use crate::policy::{Executor, LearnedPolicy, PolicyInfo};
use crate::run::{EpisodeRecord, RunHooks, TrainState};
use crate::simple_spread::{SpreadConfig, SpreadEnv};
use crate::validation::{self, Flown, Score, Validation};

/// The peer benchmark's scenario name.
pub const SIMPLE_SPREAD: &str = kestrel_core::train::SIMPLE_SPREAD;
/// Held-out evaluation episodes of simple_spread after training.
const SPREAD_EVAL_EPISODES: u32 = 100;
/// First held-out seed of that evaluation (training seeds are ≥ 2³²).
const SPREAD_EVAL_SEED: u64 = 1_000;

use kestrel_core::policy_name::Learner;

/// Episodes a learner trains for by default on `scenario`: on the inspection scenarios every
/// learner as long as MADDPG-Fine, so the comparison is fair; on simple_spread each its
/// reference's budget.
pub fn default_episodes(algo: Learner, scenario: &str) -> u64 {
    match (scenario == SIMPLE_SPREAD, algo) {
        (true, Learner::Mappo) => MappoArgs::simple_spread(0).episodes,
        (true, _) => MaddpgArgs::simple_spread(0).episodes,
        (false, _) => MaddpgArgs::paper(0).episodes,
    }
}

/// What to train.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainSpec {
    /// The learner.
    pub algo: Learner,
    /// `simple_spread`, or an inspection preset (`small`, `medium`, `paper-default`).
    pub scenario: String,
    /// Seed of networks, exploration, replay and training missions.
    pub seed: u64,
    /// Episodes, overriding the algorithm's default for the scenario.
    pub episodes: Option<u64>,
    /// Episodes between checkpoints.
    pub checkpoint_every: u64,
    /// Episodes played by the demonstrator (Greedy-Coop on the inspection scenarios) before learning; 0 (the paper) for none.
    #[serde(default)]
    pub demo_episodes: u64,
    /// Episodes between validations, which pick the run's policy (inspection scenarios; 0: no
    /// validation, the last policy is the run's).
    #[serde(default)]
    pub validate_every: u64,
    /// Learn a residual on Greedy-Coop (`crate::residual`, inspection scenarios only); false:
    /// the algorithm's networks alone, as the paper has them.
    #[serde(default)]
    pub residual: bool,
}

impl TrainSpec {
    /// The run a `train` job asks for (checked by [`kestrel_core::train::TrainRequest::from_json`]).
    pub fn from_request(r: &kestrel_core::train::TrainRequest) -> Result<Self> {
        let algo = Learner::from_name(&r.algo)
            .ok_or_else(|| LearnError::Mismatch { field: "algo", reason: format!("unknown algorithm '{}'", r.algo) })?;
        Ok(TrainSpec {
            algo,
            scenario: r.scenario.clone(),
            seed: r.seed,
            episodes: r.episodes,
            checkpoint_every: r.checkpoint_every,
            demo_episodes: r.demo_episodes,
            validate_every: r.validate_every,
            residual: r.residual,
        })
    }
}

/// What a finished (or stopped) run reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainSummary {
    /// The run.
    pub spec: TrainSpec,
    /// Episodes done.
    pub episodes: u64,
    /// Environment steps done.
    pub steps: u64,
    /// Wall time of this invocation, seconds (a resumed run counts from its resumption).
    pub wall_s: f64,
    /// The episode it resumed from, if it found a checkpoint.
    pub resumed_from: Option<u64>,
    /// True when every planned episode ran (false: stopped early).
    pub finished: bool,
    /// simple_spread only: mean team-sum return of the trained actors over 100 held-out episodes.
    pub eval_return: Option<f64>,
    /// The episode whose policy the run kept, by validation (None: the last, not validated).
    #[serde(default)]
    pub selected_episode: Option<u64>,
    /// That policy's validation score.
    #[serde(default)]
    pub validation: Option<Score>,
}

/// Files of a run folder.
pub struct RunDir {
    /// The folder.
    pub dir: PathBuf,
}

impl RunDir {
    /// The checkpoint, rewritten as training goes.
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join("checkpoint.safetensors")
    }
    /// The replay buffer's rows while the run is unfinished (`crate::replay_log`).
    pub fn replay_log(&self) -> PathBuf {
        self.dir.join("replay.log")
    }
    /// One JSON [`EpisodeRecord`] per line.
    pub fn metrics(&self) -> PathBuf {
        self.dir.join("metrics.jsonl")
    }
    /// The trained policy for execution.
    pub fn policy(&self) -> PathBuf {
        self.dir.join("policy.safetensors")
    }
    /// The [`TrainSummary`].
    pub fn summary(&self) -> PathBuf {
        self.dir.join("summary.json")
    }
}

fn io_error(path: &Path, e: impl std::fmt::Display) -> LearnError {
    LearnError::Checkpoint { path: path.to_path_buf(), reason: e.to_string() }
}

/// Keep only the metric lines of episodes before `episode` (those after the last checkpoint
/// are replayed by the resumed run).
fn truncate_metrics(path: &Path, episode: u64) -> Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else { return Ok(()) };
    let kept: String = text
        .lines()
        .filter(|line| serde_json::from_str::<EpisodeRecord>(line).is_ok_and(|r| r.episode < episode))
        .map(|line| format!("{line}\n"))
        .collect();
    std::fs::write(path, kept).map_err(|e| io_error(path, e))
}

/// The episode and step a checkpoint resumes at, if there is one.
fn resume_point(path: &Path) -> Result<Option<(u64, u64)>> {
    if !path.exists() {
        return Ok(None);
    }
    let (_, meta) = checkpoint::read(path)?;
    let state: TrainState = serde_json::from_value(meta["state"].clone()).map_err(|e| io_error(path, e))?;
    Ok(Some((state.episode, state.global_step)))
}

/// Train `spec` in `dir`, calling `on_episode` after every episode (`Break` stops the run after a
/// checkpoint). Unknown scenarios are refused before anything is written.
pub fn run(
    spec: &TrainSpec,
    dir: &Path,
    on_episode: &mut dyn FnMut(&EpisodeRecord) -> ControlFlow<()>,
) -> Result<TrainSummary> {
    let preset = if spec.scenario == SIMPLE_SPREAD {
        None
    } else {
        Some(Preset::from_name(&spec.scenario).ok_or_else(|| LearnError::Mismatch {
            field: "scenario",
            reason: format!(
                "unknown scenario '{}'; choose simple_spread, small, medium, paper-default or paper-hard",
                spec.scenario
            ),
        })?)
    };
    kestrel_core::train::check_combination(spec.algo, &spec.scenario, spec.residual, spec.demo_episodes)?;
    let files = RunDir { dir: dir.to_path_buf() };
    std::fs::create_dir_all(dir).map_err(|e| io_error(dir, e))?;
    let resumed = resume_point(&files.checkpoint())?;
    let resumed_from = resumed.map(|(episode, _)| episode);
    truncate_metrics(&files.metrics(), resumed_from.unwrap_or(0))?;
    let metrics_path = files.metrics();
    let mut metrics = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&metrics_path)
        .map_err(|e| io_error(&metrics_path, e))?;
    let mut write_error = None;
    let mut last = resumed.unwrap_or((0, 0));
    let mut report = |r: &EpisodeRecord| {
        last = (r.episode + 1, r.global_step);
        let line = serde_json::to_string(r).unwrap_or_default();
        if let Err(e) = writeln!(metrics, "{line}") {
            write_error = Some(io_error(&metrics_path, e));
            return ControlFlow::Break(());
        }
        on_episode(r)
    };
    let start = Instant::now();
    let episodes_planned = spec.episodes.unwrap_or_else(|| default_episodes(spec.algo, &spec.scenario));
    let mut spread_env;
    let mut inspection_env;
    let env: &mut dyn MultiAgentEnv = match preset {
        None => {
            spread_env = SpreadEnv::new(SpreadConfig::default());
            &mut spread_env
        }
        Some(p) => {
            inspection_env = InspectionEnv::new(p, spec.algo.env_options()).with_residual(spec.residual);
            &mut inspection_env
        }
    };
    let shapes = (env.n_agents(), env.obs_dim(), env.action_spec());
    let move_noise_std = execution_noise(spec, preset.is_none());
    let info_at = |episodes: u64, steps: u64| PolicyInfo {
        algo: spec.algo.name().to_string(),
        scenario: spec.scenario.clone(),
        seed: spec.seed,
        episodes,
        steps,
        wall_s: start.elapsed().as_secs_f64(),
        obs_dim: shapes.1,
        n_agents: shapes.0,
        discrete: shapes.2.discrete.clone(),
        move_noise_std,
        continuous: shapes.2.continuous,
        validation: None,
        validation_times: Vec::new(),
        residual: spec.residual,
    };
    // Validation (inspection only): the kept policy is the run's policy file, replaced by a
    // checkpoint that beats it beyond the missions' noise; a resumed run goes on gating against
    // the one its earlier part kept.
    let validation = preset.filter(|_| spec.validate_every > 0).map(|p| Validation::new(p, spec.algo.env_options()));
    let mut best: Option<(u64, Flown)> = match (&validation, resumed) {
        (Some(_), Some(_)) => LearnedPolicy::load(&files.policy()).ok().and_then(|p| {
            let info = p.info();
            info.validation
                .map(|score| (info.episodes, Flown { score, completion_times: info.validation_times.clone() }))
        }),
        _ => None,
    };
    let policy_path = files.policy();
    let mut validate = |episode: u64, steps: u64, executor: Executor| -> Result<Vec<(String, f64)>> {
        let Some(validation) = &validation else { return Ok(Vec::new()) };
        let mut policy = LearnedPolicy::new(info_at(episode, steps), executor)?;
        let flown = validation.fly(&mut policy)?;
        let score = flown.score;
        if best.as_ref().is_none_or(|(_, kept)| validation::beats(&flown, kept)) {
            policy.set_validation(&flown);
            policy.save(&policy_path)?;
            best = Some((episode, flown));
            tracing::info!(
                episode,
                completion_time = score.completion_time,
                coverage = score.coverage,
                "kept as the run's policy"
            );
        }
        Ok(score.metrics())
    };
    let mut hooks = RunHooks {
        checkpoint: Some(files.checkpoint()),
        checkpoint_every: spec.checkpoint_every,
        replay_log: Some(files.replay_log()),
        on_episode: Some(&mut report),
        validate_every: spec.validate_every,
        validate_when_demonstrations_end: spec.residual,
        on_validate: Some(&mut validate),
    };
    let executor = train_on(env, spec, episodes_planned, preset.is_none(), &mut hooks)?;
    drop(hooks);
    if let Some(e) = write_error {
        return Err(e);
    }
    let wall_s = start.elapsed().as_secs_f64();
    let (episodes, steps) = last;
    // With a validated policy kept, that file is the run's policy; otherwise the last one is.
    let eval_return = match &best {
        Some(_) => None,
        None => {
            let policy = LearnedPolicy::new(info_at(episodes, steps), executor)?;
            policy.save(&files.policy())?;
            preset.is_none().then(|| spread_return(&policy))
        }
    };
    let summary = TrainSummary {
        spec: spec.clone(),
        episodes,
        steps,
        wall_s,
        resumed_from,
        finished: episodes >= episodes_planned,
        eval_return,
        selected_episode: best.as_ref().map(|(episode, _)| *episode),
        validation: best.map(|(_, flown)| flown.score),
    };
    let text = serde_json::to_string_pretty(&summary).map_err(|e| io_error(&files.summary(), e))?;
    std::fs::write(files.summary(), text + "\n").map_err(|e| io_error(&files.summary(), e))?;
    Ok(summary)
}

/// The move noise a learner's policy executes with ([`policy_head::execute`](crate::policy_head::execute)):
/// none on the inspection scenarios, where the move head executes DDPG's deterministic μ(o) and
/// the training noise only explored (docs/model.md, "Execution"); on simple_spread the
/// actor-critics keep their training noise, as the peer runs they are compared with do; IQL and
/// MAPPO none (they act by their argmax and mode).
fn execution_noise(spec: &TrainSpec, spread: bool) -> f64 {
    if matches!(spec.algo, Learner::Iql | Learner::Mappo) || !spread {
        0.0
    } else {
        maddpg_args(spec, 0, spread).noise_std
    }
}

/// Hidden width of Centralized-DDPG's joint actor and critic on the inspection scenarios: one
/// network answers for every UAV, where MADDPG-Fine has a 64-wide actor per UAV (docs/model.md,
/// "Centralized-DDPG").
const CDDPG_HIDDEN: usize = 128;

/// MADDPG's (and Centralized-DDPG's) arguments for `spec`: the reference setting on
/// simple_spread, the paper's on inspection.
fn maddpg_args(spec: &TrainSpec, episodes: u64, spread: bool) -> MaddpgArgs {
    let mut a = if spread { MaddpgArgs::simple_spread(spec.seed) } else { MaddpgArgs::paper(spec.seed) };
    a.episodes = episodes;
    a.demo_episodes = spec.demo_episodes;
    if spec.residual {
        a.residual = true;
        a.explore_fraction = Some(crate::residual::EXPLORE_FRACTION);
    }
    a
}

/// Train `spec.algo` on `env` for `episodes` with the algorithm's arguments for the scenario;
/// returns its last policy's executor.
fn train_on<E: MultiAgentEnv + ?Sized>(
    env: &mut E,
    spec: &TrainSpec,
    episodes: u64,
    spread: bool,
    hooks: &mut RunHooks<'_>,
) -> Result<Executor> {
    Ok(match spec.algo {
        Learner::Maddpg => {
            Executor::Actors(maddpg::train(env, &maddpg_args(spec, episodes, spread), hooks)?.actors().to_vec())
        }
        Learner::Cddpg => {
            let mut a = maddpg_args(spec, episodes, spread);
            if !spread {
                a.hidden = vec![CDDPG_HIDDEN; 2];
            }
            Executor::Joint(cddpg::train(env, &a, hooks)?.actor().clone())
        }
        Learner::Iql => {
            let mut a = IqlArgs::paper(spec.seed);
            a.episodes = episodes;
            a.demo_episodes = spec.demo_episodes;
            if spec.residual {
                a.residual = true;
                a.exploration_fraction = crate::residual::EXPLORE_FRACTION;
            }
            Executor::QNetworks(iql::train(env, &a, hooks)?.q_networks().to_vec())
        }
        Learner::Mappo => {
            let a = if spread { MappoArgs::simple_spread(spec.seed) } else { MappoArgs::inspection(spec.seed) };
            let a = if spec.residual { a.with_residual() } else { a };
            mappo::train(env, &MappoArgs { episodes, ..a }, hooks)?.executor()
        }
    })
}

/// Mean team-sum return of a simple_spread policy over the held-out episodes.
fn spread_return(policy: &LearnedPolicy) -> f64 {
    let mut env = SpreadEnv::new(SpreadConfig::default());
    let (n, od) = (env.n_agents(), env.obs_dim());
    let (mut obs, mut next, mut rewards) = (vec![0.0f32; n * od], vec![0.0f32; n * od], vec![0.0f32; n]);
    let mut total = 0.0;
    for e in 0..SPREAD_EVAL_EPISODES {
        env.reset(SPREAD_EVAL_SEED + u64::from(e), &mut obs);
        loop {
            let end = env.step(&policy.act_features(&obs), &mut next, &mut rewards);
            total += rewards.iter().map(|r| f64::from(*r)).sum::<f64>();
            std::mem::swap(&mut obs, &mut next);
            if end.terminal || end.truncated {
                break;
            }
        }
    }
    total / f64::from(SPREAD_EVAL_EPISODES)
}
