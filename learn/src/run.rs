//! What every training loop shares: the per-episode record it reports under stable metric
//! names, the hooks a caller gives it (checkpoint file, cancellation), and the counters and
//! generator state a checkpoint carries so a resumed run continues where it stopped.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use kestrel_core::policy_name::Learner;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::env::MultiAgentEnv;
use crate::error::{LearnError, Result};
use crate::policy::Executor;
use crate::replay::{Batch, ReplayBuffer};
use crate::replay_log::ReplayLog;

/// Metric name of the team-sum episode return.
pub const EPISODIC_RETURN: &str = "charts/episodic_return";
/// Metric name of the mean actor (policy) loss over the episode's updates.
pub const ACTOR_LOSS: &str = "losses/actor_loss";
/// Metric name of the mean critic (TD) loss over the episode's updates.
pub const CRITIC_LOSS: &str = "losses/critic_loss";
/// Metric name of environment steps per second since the run (or its resumption) began.
pub const SPS: &str = "charts/SPS";

/// One finished training episode.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EpisodeRecord {
    /// Episode index, from 0.
    pub episode: u64,
    /// Environment steps so far.
    pub global_step: u64,
    /// Metrics under stable names ([`EPISODIC_RETURN`], [`ACTOR_LOSS`], ..., `mission/*`).
    pub metrics: Vec<(String, f64)>,
}

impl EpisodeRecord {
    /// The metric called `name`.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.metrics.iter().find(|(k, _)| k == name).map(|(_, v)| *v)
    }
}

/// The per-episode callback: `Break` asks the loop to stop.
pub type OnEpisode<'a> = &'a mut dyn FnMut(&EpisodeRecord) -> ControlFlow<()>;

/// The validation callback ([`crate::validation`]): given the episodes done, the environment
/// steps so far and the learner's current policy, it scores the policy and returns the
/// metrics to add to that episode's record.
pub type OnValidate<'a> = &'a mut dyn FnMut(u64, u64, Executor) -> Result<Vec<(String, f64)>>;

/// What a caller hands a training loop.
#[derive(Default)]
pub struct RunHooks<'a> {
    /// Checkpoint file: resumed from when it exists, rewritten every `checkpoint_every` episodes
    /// and at the end.
    pub checkpoint: Option<PathBuf>,
    /// Episodes between checkpoints.
    pub checkpoint_every: u64,
    /// Replay log beside the checkpoint (`ReplayLog`): the buffer's rows, appended at each
    /// checkpoint and read back on resume; deleted when the run finishes.
    pub replay_log: Option<PathBuf>,
    /// Called after every episode; `Break` stops the run after writing a checkpoint (cancel).
    pub on_episode: Option<OnEpisode<'a>>,
    /// Episodes between validations (after the demonstrations, and at the last episode).
    pub validate_every: u64,
    /// Validate also when the demonstrations end, before pretraining: a residual learner's first
    /// policy is its teacher, the incumbent later checkpoints must beat (a plain learner's is
    /// untrained, so it is not validated).
    pub validate_when_demonstrations_end: bool,
    /// Scores the current policy when a validation is due.
    pub on_validate: Option<OnValidate<'a>>,
}

impl RunHooks<'_> {
    /// Report an episode; true when the caller asks to stop.
    pub fn report(&mut self, record: &EpisodeRecord) -> bool {
        self.on_episode.as_mut().is_some_and(|f| f(record).is_break())
    }

    /// True when a validation is due after `episodes_done` of `planned` episodes, the first
    /// `demo_episodes` of them demonstrated (their policy is not the learner's): every
    /// `validate_every` episodes after them and at the last, and when they end if
    /// [`Self::validate_when_demonstrations_end`].
    pub fn validation_due(&self, episodes_done: u64, planned: u64, demo_episodes: u64) -> bool {
        self.on_validate.is_some()
            && self.validate_every > 0
            && ((self.validate_when_demonstrations_end && demo_episodes > 0 && episodes_done == demo_episodes)
                || (episodes_done > demo_episodes
                    && (episodes_done % self.validate_every == 0 || episodes_done == planned)))
    }

    /// True when a checkpoint is due after `episodes_done` episodes.
    pub fn checkpoint_due(&self, episodes_done: u64) -> bool {
        self.checkpoint.is_some() && self.checkpoint_every > 0 && episodes_done % self.checkpoint_every == 0
    }
}

/// The counters and generator a checkpoint carries besides the networks.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TrainState {
    /// Algorithm that wrote it (`maddpg`, `iql`, `cddpg`, `mappo`).
    pub algo: String,
    /// Episodes finished.
    pub episode: u64,
    /// Environment steps taken.
    pub global_step: u64,
    /// The run generator's seed, hex.
    pub rng_seed: String,
    /// Its stream.
    pub rng_stream: u64,
    /// Its word position, decimal (a u128).
    pub rng_word_pos: String,
    /// Rows the replay buffer had taken ([`ReplayBuffer::pushed`]), the replay log's rows this
    /// checkpoint resumes with (0 in checkpoints from before the log: the buffer refills).
    #[serde(default)]
    pub replay_rows: u64,
}

impl TrainState {
    /// Capture counters and generator.
    pub fn capture(algo: Learner, episode: u64, global_step: u64, replay_rows: u64, rng: &ChaCha8Rng) -> Self {
        TrainState {
            algo: algo.name().to_string(),
            episode,
            global_step,
            replay_rows,
            rng_seed: rng.get_seed().iter().map(|b| format!("{b:02x}")).collect(),
            rng_stream: rng.get_stream(),
            rng_word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// The generator exactly where it was captured.
    pub fn rng(&self) -> Result<ChaCha8Rng> {
        let bad = |reason: &str| LearnError::Mismatch { field: "checkpoint.rng", reason: reason.to_string() };
        if self.rng_seed.len() != 64 {
            return Err(bad("seed must be 64 hex digits"));
        }
        let mut seed = [0u8; 32];
        for (k, b) in seed.iter_mut().enumerate() {
            *b = u8::from_str_radix(&self.rng_seed[2 * k..2 * k + 2], 16).map_err(|_| bad("seed is not hex"))?;
        }
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(self.rng_stream);
        rng.set_word_pos(self.rng_word_pos.parse().map_err(|_| bad("word position is not a number"))?);
        Ok(rng)
    }
}

/// What the loop needs of a learner: act while exploring, learn from a minibatch, checkpoint.
pub trait OffPolicy: Sized {
    /// Which learner it is, as checkpoints and metrics name it.
    const LEARNER: Learner;
    /// Width of one agent's action as the replay buffer stores it.
    fn stored_action_dim(&self) -> usize;
    /// The joint action for the environment and, agent-major, the actions to store, exploring
    /// as training `episode` calls for.
    fn explore(&self, joint_obs: &[f32], episode: u64, rng: &mut ChaCha8Rng) -> (Vec<f32>, Vec<f32>);
    /// One update on a minibatch; returns (actor loss if it has an actor, critic loss).
    fn update(&mut self, batch: &Batch, rng: &mut ChaCha8Rng) -> Result<(Option<f64>, f64)>;
    /// What to store for a demonstrated joint action (default: the action itself).
    fn stored_demonstration(&self, demo: &[f32]) -> Vec<f32> {
        demo.to_vec()
    }
    /// Learn from the demonstrations in `buffer` before the first update (default: nothing).
    fn pretrain(&mut self, _buffer: &ReplayBuffer, _rng: &mut ChaCha8Rng) -> Result<()> {
        Ok(())
    }
    /// The current policy for execution (what validation scores and the run ships).
    fn executor(&self) -> Executor;
    /// Write a checkpoint with `state`.
    fn save(&self, path: &Path, state: &TrainState) -> Result<()>;
    /// Restore a checkpoint of the same algorithm and shapes.
    fn restore(&mut self, path: &Path) -> Result<TrainState>;
}

/// The replay and cadence settings every learner's arguments carry.
#[derive(Clone, Copy, Debug)]
pub struct LoopArgs {
    /// Seed of the training missions.
    pub seed: u64,
    /// Training episodes.
    pub episodes: u64,
    /// Minibatch size.
    pub batch_size: usize,
    /// Replay capacity.
    pub buffer_size: usize,
    /// Environment steps stored before the first update.
    pub learning_starts: u64,
    /// Environment steps between updates.
    pub update_every: u64,
    /// Episodes at the start played by the environment's demonstrator (if it has one) to fill
    /// the replay buffer; no updates during them, then [`OffPolicy::pretrain`] once.
    pub demo_episodes: u64,
}

/// Seed of training episode `episode` of run `seed`: at or above 2³², so no training mission is
/// one of the held-out evaluation seeds (which are below 2³²).
pub fn training_seed(seed: u64, episode: u64) -> u64 {
    kestrel_core::eval::FIRST_TRAINING_SEED + seed.wrapping_mul(1 << 20).wrapping_add(episode)
}

/// The training loop (algorithm 1's outer loops): episodes of acting with exploration and
/// storing transitions, an update every `update_every` steps once `learning_starts` are stored,
/// a record per episode to `hooks`, checkpoints and validations as it asks. Resumes from `hooks.checkpoint`
/// when it exists, with the replay buffer read back from `hooks.replay_log`, so the resumed run
/// goes on as the uninterrupted one would; without a usable log it refills `learning_starts`
/// steps before it updates again.
pub fn train_loop<E: MultiAgentEnv + ?Sized, L: OffPolicy>(
    env: &mut E,
    learner: &mut L,
    mut rng: ChaCha8Rng,
    args: LoopArgs,
    hooks: &mut RunHooks<'_>,
) -> Result<()> {
    let (n, od) = (env.n_agents(), env.obs_dim());
    let (mut episode, mut global_step, mut replay_rows) = (0, 0, None);
    if let Some(path) = hooks.checkpoint.as_deref().filter(|p| p.exists()) {
        let state = learner.restore(path)?;
        (episode, global_step, rng) = (state.episode, state.global_step, state.rng()?);
        replay_rows = Some(state.replay_rows);
        tracing::info!(path = %path.display(), episode, global_step, "resumed from checkpoint");
    }
    let new_buffer = || ReplayBuffer::new(args.buffer_size, n, od, learner.stored_action_dim());
    let mut buffer = new_buffer();
    let mut log = match hooks.replay_log.as_deref().filter(|_| episode < args.episodes) {
        None => None,
        Some(path) => Some(match replay_rows {
            None => ReplayLog::create(path, &buffer)?,
            Some(rows) => match ReplayLog::resume(path, &mut buffer, rows) {
                Ok(log) => log,
                Err(e) => {
                    tracing::warn!(error = %e, "replay log unusable: the buffer refills before updates resume");
                    buffer = new_buffer();
                    ReplayLog::create(path, &buffer)?
                }
            },
        }),
    };
    let (mut obs, mut next_obs) = (vec![0.0f32; n * od], vec![0.0f32; n * od]);
    let mut rewards = vec![0.0f32; n];
    let (start, start_step) = (Instant::now(), global_step);
    while episode < args.episodes {
        env.reset(training_seed(args.seed, episode), &mut obs);
        let demonstrating = episode < args.demo_episodes;
        if episode == args.demo_episodes && args.demo_episodes > 0 && !buffer.is_empty() {
            learner.pretrain(&buffer, &mut rng)?;
        }
        let (mut ret, mut actor_loss, mut critic_loss, mut updates) = (0.0, None::<f64>, 0.0, 0u32);
        loop {
            let demo = if demonstrating { env.demonstration() } else { None };
            let demonstrated = demo.is_some();
            let (actions, stored) = match demo {
                Some(d) => {
                    let stored = learner.stored_demonstration(&d);
                    (d, stored)
                }
                None => learner.explore(&obs, episode, &mut rng),
            };
            let end = env.step(&actions, &mut next_obs, &mut rewards);
            buffer.push(&obs, &stored, &rewards, &next_obs, end.terminal, demonstrated);
            ret += rewards.iter().map(|r| f64::from(*r)).sum::<f64>();
            global_step += 1;
            std::mem::swap(&mut obs, &mut next_obs);
            if !demonstrating
                && buffer.len() as u64 >= args.learning_starts.max(args.batch_size as u64)
                && global_step % args.update_every == 0
            {
                let (a, c) = learner.update(&buffer.sample(args.batch_size, &mut rng)?, &mut rng)?;
                actor_loss = a.map(|a| actor_loss.unwrap_or(0.0) + a);
                critic_loss += c;
                updates += 1;
            }
            if end.terminal || end.truncated {
                break;
            }
        }
        episode += 1;
        let mut metrics = vec![(EPISODIC_RETURN.to_string(), ret)];
        if updates > 0 {
            if let Some(a) = actor_loss {
                metrics.push((ACTOR_LOSS.to_string(), a / f64::from(updates)));
            }
            metrics.push((CRITIC_LOSS.to_string(), critic_loss / f64::from(updates)));
        }
        let elapsed = start.elapsed().as_secs_f64().max(1e-9);
        metrics.push((SPS.to_string(), (global_step - start_step) as f64 / elapsed));
        metrics.extend(env.episode_metrics());
        if hooks.validation_due(episode, args.episodes, args.demo_episodes) {
            if let Some(validate) = hooks.on_validate.as_mut() {
                metrics.extend(validate(episode, global_step, learner.executor())?);
            }
        }
        let stop = hooks.report(&EpisodeRecord { episode: episode - 1, global_step, metrics });
        if let Some(path) = hooks.checkpoint.clone() {
            if stop || episode == args.episodes || hooks.checkpoint_due(episode) {
                if let Some(log) = log.as_mut() {
                    log.sync(&buffer)?;
                }
                let state = TrainState::capture(L::LEARNER, episode, global_step, buffer.pushed(), &rng);
                learner.save(&path, &state)?;
            }
        }
        if stop {
            break;
        }
    }
    if let Some(log) = log.filter(|_| episode >= args.episodes) {
        log.remove()?;
    }
    Ok(())
}

/// Read a checkpoint's [`TrainState`] and check it belongs to `algo`.
pub fn read_state(path: &Path, meta: &serde_json::Value, algo: Learner) -> Result<TrainState> {
    let state: TrainState = serde_json::from_value(meta["state"].clone())
        .map_err(|e| LearnError::Checkpoint { path: path.to_path_buf(), reason: e.to_string() })?;
    if state.algo != algo.name() {
        return Err(LearnError::Mismatch {
            field: "algo",
            reason: format!("checkpoint is {}, not {algo}", state.algo),
        });
    }
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn the_generator_resumes_exactly() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        for _ in 0..1001 {
            let _: u32 = rng.random();
        }
        let state = TrainState::capture(Learner::Maddpg, 3, 75, 75, &rng);
        let json = serde_json::to_value(&state).unwrap();
        let mut back = serde_json::from_value::<TrainState>(json).unwrap().rng().unwrap();
        let want: Vec<u64> = (0..8).map(|_| rng.random()).collect();
        let got: Vec<u64> = (0..8).map(|_| back.random()).collect();
        assert_eq!(want, got);
    }
}
