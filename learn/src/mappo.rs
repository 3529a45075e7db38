//! MAPPO: multi-agent PPO (Yu et al., NeurIPS 2022, "The Surprising Effectiveness of PPO in
//! Cooperative Multi-Agent Games") as its MPE setting trains it. One actor π(a | o_i) shared by
//! every agent on its own observation, one centralised value function V(o_1..o_N) with a value
//! per agent (each agent has its own reward), PPO's clipped surrogate on GAE advantages, and the
//! paper's value-side choices: value normalisation, value clipping and a Huber loss.
//!
//! Each discrete head is a categorical over its logits, the move a Gaussian on the pre-tanh
//! value u with a learned, state-independent log σ; the environment gets the heads' one-hot
//! and tanh(u). The ratio π_new/π_old is taken on u, where the tanh's Jacobian cancels. The
//! policy executes its mode (`policy_head::mode`).
//!
//! Read top to bottom: [`MappoArgs`] (every hyperparameter, the paper's MPE values first), the
//! learner [`Mappo`] (acting, `Mappo::update`), then [`train`], its own loop: on-policy, it
//! plays a batch of whole episodes, updates on them, and discards them, so a checkpoint (always
//! written between batches) carries no rollout.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use candle_core::{Device, Tensor, Var};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::adam::Adam;
use crate::checkpoint;
use crate::env::{ActionSpec, MultiAgentEnv};
use crate::error::{LearnError, Result};
use crate::nn::{MlpSnapshot, MlpStack};
use crate::policy::Executor;
use crate::policy_head;
use crate::residual;
use crate::run::{self, ACTOR_LOSS, CRITIC_LOSS, EPISODIC_RETURN, EpisodeRecord, RunHooks, SPS, TrainState};
use kestrel_core::policy_name::Learner;

/// Metric name of the mean policy entropy over the batch's last epoch (CleanRL's).
pub const ENTROPY: &str = "losses/entropy";
/// Metric name of the approximate KL divergence of the update, E[(r − 1) − ln r] (CleanRL's).
pub const APPROX_KL: &str = "losses/approx_kl";
/// Metric name of the fraction of samples whose ratio was clipped (CleanRL's).
pub const CLIP_FRACTION: &str = "losses/clipfrac";

/// ln √(2π).
const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_7;

/// MAPPO's hyperparameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MappoArgs {
    /// Seed of the networks' initialisation, the action samples and the training missions.
    pub seed: u64,
    /// Training episodes.
    pub episodes: u64,
    /// Whole episodes played per update (MAPPO's MPE runs: 128 rollout threads of one episode).
    pub episodes_per_batch: u64,
    /// Discount factor γ (MAPPO: 0.99).
    pub gamma: f64,
    /// GAE's λ (MAPPO: 0.95).
    pub gae_lambda: f64,
    /// Actor learning rate (MAPPO, MPE: 7e-4).
    pub actor_lr: f64,
    /// Critic learning rate (MAPPO, MPE: 7e-4).
    pub critic_lr: f64,
    /// Passes over each batch (MAPPO, MPE: 10).
    pub epochs: u64,
    /// Minibatches per pass, split by environment step (MAPPO, MPE: 1).
    pub minibatches: usize,
    /// PPO's clip ε of the ratio, also the value clip (MAPPO: 0.2).
    pub clip: f64,
    /// Weight of the entropy bonus (MAPPO: 0.01).
    pub ent_coef: f64,
    /// Weight of the value loss (MAPPO: 1).
    pub value_coef: f64,
    /// δ of the Huber value loss (MAPPO: 10).
    pub huber_delta: f64,
    /// Gradient-norm clip of each network (MAPPO: 10).
    pub max_grad_norm: f64,
    /// Stop a batch's epochs once the approximate KL divergence of a pass exceeds this
    /// (CleanRL's `target_kl`; None, as MAPPO: every epoch runs).
    #[serde(default)]
    pub target_kl: Option<f64>,
    /// Hidden widths of the actor and the critic (MAPPO, MPE: 64, 64).
    pub hidden: Vec<usize>,
    /// Initial log σ of the move's Gaussian (CleanRL: 0).
    pub init_log_std: f64,
    /// Learn a residual on the rule whose prior each observation carries (`residual`).
    #[serde(default)]
    pub residual: bool,
}

impl MappoArgs {
    /// The MAPPO paper's MPE setting (its appendix, simple_spread): 128 episodes of 25 steps per
    /// update, 10 epochs of one minibatch.
    pub fn simple_spread(seed: u64) -> Self {
        MappoArgs {
            seed,
            episodes: 40_000,
            episodes_per_batch: 128,
            gamma: 0.99,
            gae_lambda: 0.95,
            actor_lr: 7e-4,
            critic_lr: 7e-4,
            epochs: 10,
            minibatches: 1,
            clip: 0.2,
            ent_coef: 0.01,
            value_coef: 1.0,
            huber_delta: 10.0,
            max_grad_norm: 10.0,
            target_kl: None,
            hidden: vec![64, 64],
            init_log_std: 0.0,
            residual: false,
        }
    }

    /// The inspection scenarios: MADDPG-Fine's 2,000 episodes and γ 0.95 (the paper's), four
    /// episodes per update (each of hundreds of steps of every UAV: a batch of thousands of
    /// samples, as MPE's 128 short ones), 4 minibatches.
    pub fn inspection(seed: u64) -> Self {
        MappoArgs {
            episodes: 2000,
            episodes_per_batch: 4,
            gamma: 0.95,
            minibatches: 4,
            ..MappoArgs::simple_spread(seed)
        }
    }

    /// A residual run: the move's σ starts at MADDPG-Fine's exploration noise (0.1) and no
    /// entropy bonus pulls the heads away from the rule (it would push every head toward
    /// uniform, away from the teacher the run starts at).
    pub fn with_residual(self) -> Self {
        MappoArgs {
            residual: true,
            init_log_std: 0.1f64.ln(),
            ent_coef: 0.0,
            actor_lr: 1e-4,
            target_kl: Some(0.02),
            ..self
        }
    }
}

/// Running mean and variance of the value targets (MAPPO's `ValueNorm`: a debiased exponential
/// average, β = 0.99999), so the critic regresses targets of unit scale whatever the reward's.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
struct ValueNorm {
    /// Average of the targets.
    mean: f64,
    /// Average of their squares.
    mean_sq: f64,
    /// The weight the averages have gathered (1 − βᵏ), which debiases them.
    debias: f64,
}

impl ValueNorm {
    /// β of the averages.
    const BETA: f64 = 0.99999;

    fn new() -> Self {
        ValueNorm { mean: 0.0, mean_sq: 0.0, debias: 0.0 }
    }

    /// Fold a batch of targets in.
    fn update(&mut self, x: &[f64]) {
        let n = x.len().max(1) as f64;
        let (m, sq) = (x.iter().sum::<f64>() / n, x.iter().map(|v| v * v).sum::<f64>() / n);
        self.mean = Self::BETA * self.mean + (1.0 - Self::BETA) * m;
        self.mean_sq = Self::BETA * self.mean_sq + (1.0 - Self::BETA) * sq;
        self.debias = Self::BETA * self.debias + (1.0 - Self::BETA);
    }

    /// Debiased mean and standard deviation (variance at least 0.01, as MAPPO clamps it).
    fn moments(&self) -> (f64, f64) {
        if self.debias <= 0.0 {
            return (0.0, 1.0);
        }
        let d = self.debias.max(1e-5);
        let mean = self.mean / d;
        (mean, (self.mean_sq / d - mean * mean).max(1e-2).sqrt())
    }

    fn normalize(&self, x: f64) -> f64 {
        let (m, s) = self.moments();
        (x - m) / s
    }

    fn denormalize(&self, x: f64) -> f64 {
        let (m, s) = self.moments();
        x * s + m
    }
}

/// One batch of whole episodes, step-major: row t holds every agent's values at step t.
#[derive(Default)]
struct Rollout {
    /// Joint observations, `N·obs_dim` a row.
    obs: Vec<f32>,
    /// Actions as the log-probability reads them: heads one-hot, the move's pre-tanh u; `N·act`.
    act: Vec<f32>,
    /// ln π_old(a_i | o_i), `N` a row.
    logp: Vec<f32>,
    /// The critic's (normalised) values at collection, `N` a row.
    value: Vec<f32>,
    /// Rewards, `N` a row.
    rew: Vec<f32>,
    /// For the last step of an episode, the (denormalised) values to bootstrap from, per agent
    /// (zeros when it ended terminally); None inside an episode.
    last: Vec<Option<Vec<f64>>>,
}

impl Rollout {
    fn steps(&self) -> usize {
        self.last.len()
    }
}

/// The MAPPO learner.
pub struct Mappo {
    /// Its hyperparameters.
    args: MappoArgs,
    /// Agents.
    n: usize,
    /// One agent's observation width.
    obs_dim: usize,
    /// One agent's action shape.
    spec: ActionSpec,
    /// The shared actor: o_i → the heads' logits and the move's mean (one member).
    actor: MlpStack,
    /// log σ of the move's Gaussian, `[1, 1, continuous]` (None without a continuous part).
    log_std: Option<Var>,
    /// The centralised value function: (o_1..o_N) → (V_1..V_N), normalised (one member).
    critic: MlpStack,
    /// The actor's (and log σ's) optimizer.
    actor_opt: Adam,
    /// The critic's optimizer.
    critic_opt: Adam,
    /// Statistics of the value targets.
    value_norm: ValueNorm,
    /// Plain copies for acting.
    actor_snapshot: MlpSnapshot,
    /// Plain copy of the critic for the values at collection.
    critic_snapshot: MlpSnapshot,
}

impl Mappo {
    /// Fresh networks for `n` agents, initialised from `rng`; the actor's output layer starts
    /// at zero (uniform heads and a zero move; MAPPO scales it by 0.01), so a residual starts at
    /// its rule.
    pub fn new(n: usize, obs_dim: usize, spec: ActionSpec, args: MappoArgs, rng: &mut ChaCha8Rng) -> Result<Self> {
        let sizes = |inp: usize, out: usize| [vec![inp], args.hidden.clone(), vec![out]].concat();
        let actor = MlpStack::new(1, &sizes(obs_dim, spec.dim()), rng)?;
        actor.zero_output_layer()?;
        let critic = MlpStack::new(1, &sizes(n * obs_dim, n), rng)?;
        let log_std = match spec.continuous {
            0 => None,
            c => Some(Var::from_tensor(&Tensor::full(args.init_log_std as f32, (1, 1, c), &Device::Cpu)?)?),
        };
        let mut actor_vars = actor.vars();
        actor_vars.extend(log_std.iter().cloned());
        let clip = Some(args.max_grad_norm);
        Ok(Mappo {
            actor_opt: Adam::new(actor_vars, 1, args.actor_lr, clip),
            critic_opt: Adam::new(critic.vars(), 1, args.critic_lr, clip),
            actor_snapshot: actor.snapshot(0)?,
            critic_snapshot: critic.snapshot(0)?,
            value_norm: ValueNorm::new(),
            actor,
            log_std,
            critic,
            args,
            n,
            obs_dim,
            spec,
        })
    }

    /// σ of the move's Gaussian, per continuous dimension.
    fn std(&self) -> Result<Vec<f32>> {
        Ok(match &self.log_std {
            Some(v) => v.as_tensor().flatten_all()?.to_vec1::<f32>()?.into_iter().map(f32::exp).collect(),
            None => Vec::new(),
        })
    }

    /// One agent's raw output: the actor's, plus the rule's prior for a residual.
    fn raw(&self, obs: &[f32]) -> Vec<f32> {
        let mut raw = self.actor_snapshot.forward(obs);
        if self.args.residual {
            residual::add(&self.spec, &mut raw, obs);
        }
        raw
    }

    /// A sampled joint action: (what the environment gets, what the rollout stores, ln π per
    /// agent). Each head draws its category by the Gumbel-max trick, the move u ~ N(μ, σ).
    fn sample(&self, joint_obs: &[f32], std: &[f32], rng: &mut ChaCha8Rng) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let ad = self.spec.dim();
        let (mut env_act, mut stored, mut logps) = (Vec::with_capacity(self.n * ad), Vec::new(), Vec::new());
        for obs in joint_obs.chunks_exact(self.obs_dim) {
            let raw = self.raw(obs);
            let mut a = vec![0.0f32; ad];
            let mut logp = 0.0f64;
            for (o, k) in self.spec.heads() {
                let logits = &raw[o..o + k];
                let pick = policy_head::gumbel_max(logits, rng);
                a[o + pick] = 1.0;
                logp += f64::from(policy_head::log_softmax_at(logits, pick));
            }
            let c = self.spec.continuous_offset();
            let mut u = a.clone();
            for (j, s) in std.iter().enumerate() {
                let z: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng);
                let v = f64::from(raw[c + j]) + f64::from(*s) * z;
                u[c + j] = v as f32;
                a[c + j] = v.tanh() as f32;
                logp += -0.5 * z * z - f64::from(s.ln()) - LN_SQRT_2PI;
            }
            env_act.extend_from_slice(&a);
            stored.extend_from_slice(&u);
            logps.push(logp as f32);
        }
        (env_act, stored, logps)
    }

    /// The critic's normalised values of a joint observation, one per agent.
    fn values(&self, joint_obs: &[f32]) -> Vec<f32> {
        self.critic_snapshot.forward(joint_obs)
    }

    /// The log-probability and entropy of stored actions under the current actor, one each per
    /// row: `obs` `[1, M, obs_dim]`, `act` `[1, M, act]` → `[1, M]`, `[1, M]`.
    fn log_prob_entropy(&self, obs: &Tensor, act: &Tensor) -> Result<(Tensor, Tensor)> {
        let mut raw = self.actor.forward(obs)?;
        if self.args.residual {
            raw = residual::add_tensor(&self.spec, &raw, obs)?;
        }
        let (mut logp, mut ent) = (obs.narrow(2, 0, 1)?.squeeze(2)?.zeros_like()?, None::<Tensor>);
        for (o, k) in self.spec.heads() {
            let lp = candle_nn::ops::log_softmax(&raw.narrow(2, o, k)?, 2)?;
            logp = (logp + (&lp * act.narrow(2, o, k)?)?.sum(2)?)?;
            let h = (lp.exp()? * &lp)?.sum(2)?.neg()?;
            ent = Some(match ent {
                Some(e) => (e + h)?,
                None => h,
            });
        }
        let mut ent = match ent {
            Some(e) => e,
            None => logp.zeros_like()?,
        };
        if let Some(log_std) = &self.log_std {
            let (c, w) = (self.spec.continuous_offset(), self.spec.continuous);
            let log_std = log_std.as_tensor();
            let z = (act.narrow(2, c, w)? - raw.narrow(2, c, w)?)?.broadcast_mul(&log_std.neg()?.exp()?)?;
            let lp = (z.sqr()?.affine(-0.5, -LN_SQRT_2PI)?.broadcast_sub(log_std))?.sum(2)?;
            logp = (logp + lp)?;
            // A Gaussian's entropy, ln σ + ½ ln(2πe) per dimension, the same on every row.
            let h = log_std.affine(1.0, 0.5 + LN_SQRT_2PI)?.sum_all()?;
            ent = ent.broadcast_add(&h)?;
        }
        Ok((logp, ent))
    }

    /// Returns and advantages of a rollout by GAE(γ, λ), per step and agent (values
    /// denormalised; an episode's last step bootstraps from its `last` values).
    fn advantages(&self, r: &Rollout) -> (Vec<f64>, Vec<f64>) {
        let (n, t_max) = (self.n, r.steps());
        let (g, lam) = (self.args.gamma, self.args.gae_lambda);
        let v = |t: usize, i: usize| self.value_norm.denormalize(f64::from(r.value[t * n + i]));
        let (mut adv, mut ret) = (vec![0.0; t_max * n], vec![0.0; t_max * n]);
        for i in 0..n {
            let mut gae = 0.0;
            for t in (0..t_max).rev() {
                let (next, continues) = match &r.last[t] {
                    Some(last) => (last[i], 0.0),
                    None => (v(t + 1, i), 1.0),
                };
                let delta = f64::from(r.rew[t * n + i]) + g * next - v(t, i);
                gae = delta + g * lam * continues * gae;
                adv[t * n + i] = gae;
                ret[t * n + i] = gae + v(t, i);
            }
        }
        (ret, adv)
    }

    /// One PPO update on a rollout (MAPPO's `ppo_update`, `epochs` passes of `minibatches`):
    /// the actor by the clipped surrogate on normalised advantages plus the entropy bonus, the
    /// critic by the larger of the clipped and unclipped Huber losses toward the normalised
    /// returns. Returns the last pass's mean (policy loss, value loss, entropy, approx KL, clip
    /// fraction).
    fn update(&mut self, r: &Rollout, rng: &mut ChaCha8Rng) -> Result<[f64; 5]> {
        let (n, od, ad, t_max) = (self.n, self.obs_dim, self.spec.dim(), r.steps());
        let (ret, mut adv) = self.advantages(r);
        self.value_norm.update(&ret);
        let (mean, var) = mean_var(&adv);
        adv.iter_mut().for_each(|a| *a = (*a - mean) / (var.sqrt() + 1e-5));
        let ret_norm: Vec<f32> = ret.iter().map(|x| self.value_norm.normalize(*x) as f32).collect();
        let dev = Device::Cpu;
        let table = |v: &[f32], w: usize| Tensor::from_slice(v, (t_max, w), &dev);
        let (obs, act, logp_old) = (table(&r.obs, n * od)?, table(&r.act, n * ad)?, table(&r.logp, n)?);
        let (v_old, ret_t) = (table(&r.value, n)?, table(&ret_norm, n)?);
        let adv_f: Vec<f32> = adv.iter().map(|a| *a as f32).collect();
        let adv_t = table(&adv_f, n)?;
        let (eps, delta) = (self.args.clip, self.args.huber_delta);
        let mut steps: Vec<u32> = (0..t_max as u32).collect();
        let size = t_max.div_ceil(self.args.minibatches.max(1));
        let mut last = [0.0; 5];
        for _ in 0..self.args.epochs {
            steps.shuffle(rng);
            let mut sums = [0.0; 5];
            let chunks: Vec<&[u32]> = steps.chunks(size).collect();
            for idx in &chunks {
                let m = idx.len();
                let idx = Tensor::from_slice(idx, m, &dev)?;
                let pick = |t: &Tensor| t.index_select(&idx, 0);
                // Actor: every agent of the chosen steps, as rows of one shared network.
                let o = pick(&obs)?.reshape((1, m * n, od))?;
                let a = pick(&act)?.reshape((1, m * n, ad))?;
                let (logp, ent) = self.log_prob_entropy(&o, &a)?;
                let log_ratio = (logp - pick(&logp_old)?.reshape((1, m * n))?)?;
                let ratio = log_ratio.exp()?;
                let adv = pick(&adv_t)?.reshape((1, m * n))?;
                let surr = (&ratio * &adv)?.minimum(&(ratio.clamp(1.0 - eps, 1.0 + eps)? * &adv)?)?;
                let entropy = ent.mean_all()?;
                let actor_loss = (surr.mean_all()?.neg()? - entropy.affine(self.args.ent_coef, 0.0)?)?;
                self.actor_opt.step(&actor_loss.backward()?)?;
                // Critic: the clipped and unclipped Huber losses, the larger of the two.
                let o_joint = pick(&obs)?.reshape((1, m, n * od))?;
                let v = self.critic.forward(&o_joint)?.squeeze(0)?;
                let v_prev = pick(&v_old)?;
                let v_clipped = (&v_prev + (&v - &v_prev)?.clamp(-eps, eps)?)?;
                let target = pick(&ret_t)?;
                let loss = huber(&(&target - &v)?, delta)?.maximum(&huber(&(&target - &v_clipped)?, delta)?)?;
                let value_loss = loss.mean_all()?.affine(self.args.value_coef, 0.0)?;
                self.critic_opt.step(&value_loss.backward()?)?;
                let kl = ((&ratio - 1.0)? - &log_ratio)?.mean_all()?;
                let clipped = (ratio - 1.0)?.abs()?.gt(eps)?.to_dtype(candle_core::DType::F32)?.mean_all()?;
                for (s, t) in sums.iter_mut().zip([&actor_loss, &value_loss, &entropy, &kl, &clipped]) {
                    *s += f64::from(t.to_scalar::<f32>()?);
                }
            }
            last = sums.map(|s| s / chunks.len().max(1) as f64);
            if self.args.target_kl.is_some_and(|kl| last[3] > kl) {
                break;
            }
        }
        self.actor_snapshot = self.actor.snapshot(0)?;
        self.critic_snapshot = self.critic.snapshot(0)?;
        Ok(last)
    }

    /// The trained policy for execution: the shared actor, its mode.
    pub fn executor(&self) -> Executor {
        Executor::Shared(self.actor_snapshot.clone())
    }

    /// Every network, optimizer moment and the value statistics, named.
    fn tensors(&self) -> Result<HashMap<String, Tensor>> {
        let mut out = HashMap::new();
        self.actor.named_tensors("actor", &mut out);
        self.critic.named_tensors("critic", &mut out);
        if let Some(v) = &self.log_std {
            out.insert("log_std".into(), v.as_tensor().clone());
        }
        self.actor_opt.named_tensors("actor_opt", &mut out)?;
        self.critic_opt.named_tensors("critic_opt", &mut out)?;
        Ok(out)
    }

    /// Write a checkpoint with `state` (between batches: no rollout to keep).
    fn save(&self, path: &Path, state: &TrainState) -> Result<()> {
        let meta = serde_json::json!({ "state": state, "args": self.args, "value_norm": self.value_norm,
            "n_agents": self.n, "obs_dim": self.obs_dim,
            "discrete": self.spec.discrete, "continuous": self.spec.continuous });
        checkpoint::write(path, &self.tensors()?, &meta)
    }

    /// Restore a checkpoint of the same shapes.
    fn restore(&mut self, path: &Path) -> Result<TrainState> {
        let (t, meta) = checkpoint::read(path)?;
        let state = run::read_state(path, &meta, Learner::Mappo)?;
        self.actor.load_named("actor", &t)?;
        self.critic.load_named("critic", &t)?;
        if let Some(v) = &self.log_std {
            let saved = t.get("log_std").ok_or_else(|| LearnError::Mismatch {
                field: "checkpoint",
                reason: "tensor log_std is missing".into(),
            })?;
            v.set(saved)?;
        }
        self.actor_opt.load_named("actor_opt", &t)?;
        self.critic_opt.load_named("critic_opt", &t)?;
        self.value_norm = serde_json::from_value(meta["value_norm"].clone())
            .map_err(|e| LearnError::Checkpoint { path: path.to_path_buf(), reason: e.to_string() })?;
        self.actor_snapshot = self.actor.snapshot(0)?;
        self.critic_snapshot = self.critic.snapshot(0)?;
        Ok(state)
    }
}

/// Mean and variance of `x`.
fn mean_var(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let mean = x.iter().sum::<f64>() / n;
    (mean, x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n)
}

/// Huber loss of errors `e`, elementwise: ½e² within δ, δ(|e| − ½δ) beyond.
fn huber(e: &Tensor, delta: f64) -> Result<Tensor> {
    let a = e.abs()?;
    let q = a.clamp(0.0, delta)?;
    Ok(((&q * &q)?.affine(0.5, 0.0)? + (a - q)?.affine(delta, 0.0)?)?)
}

/// Play one episode from `seed` with the current policy into `rollout`; returns its team-sum
/// return and steps.
fn play_episode<E: MultiAgentEnv + ?Sized>(
    env: &mut E,
    learner: &Mappo,
    seed: u64,
    rollout: &mut Rollout,
    rng: &mut ChaCha8Rng,
) -> Result<(f64, u64)> {
    let (n, od) = (learner.n, learner.obs_dim);
    let (mut obs, mut next, mut rewards) = (vec![0.0f32; n * od], vec![0.0f32; n * od], vec![0.0f32; n]);
    let std = learner.std()?;
    env.reset(seed, &mut obs);
    let (mut ret, mut steps) = (0.0, 0);
    loop {
        let (env_act, stored, logp) = learner.sample(&obs, &std, rng);
        let end = env.step(&env_act, &mut next, &mut rewards);
        rollout.obs.extend_from_slice(&obs);
        rollout.act.extend_from_slice(&stored);
        rollout.logp.extend_from_slice(&logp);
        rollout.value.extend(learner.values(&obs));
        rollout.rew.extend_from_slice(&rewards);
        ret += rewards.iter().map(|r| f64::from(*r)).sum::<f64>();
        steps += 1;
        let done = end.terminal || end.truncated;
        rollout.last.push(done.then(|| {
            if end.terminal {
                vec![0.0; n]
            } else {
                learner.values(&next).iter().map(|v| learner.value_norm.denormalize(f64::from(*v))).collect()
            }
        }));
        std::mem::swap(&mut obs, &mut next);
        if done {
            return Ok((ret, steps));
        }
    }
}

/// Train MAPPO on `env`: seeding first, then batches of whole episodes, each followed by one
/// PPO update; a record per episode to `hooks` once its batch is learned from (the batch's last
/// carries the update's losses and any validation due within the batch), checkpoints between
/// batches. A residual run validates its first policy, the rule, before the first batch.
pub fn train<E: MultiAgentEnv + ?Sized>(env: &mut E, args: &MappoArgs, hooks: &mut RunHooks<'_>) -> Result<Mappo> {
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut learner = Mappo::new(env.n_agents(), env.obs_dim(), env.action_spec(), args.clone(), &mut rng)?;
    let (mut episode, mut global_step) = (0, 0);
    if let Some(path) = hooks.checkpoint.as_deref().filter(|p| p.exists()) {
        let state = learner.restore(path)?;
        (episode, global_step, rng) = (state.episode, state.global_step, state.rng()?);
        tracing::info!(path = %path.display(), episode, global_step, "resumed from checkpoint");
    }
    let mut first_validation = Vec::new();
    if episode == 0 && hooks.validate_when_demonstrations_end && hooks.validate_every > 0 {
        if let Some(validate) = hooks.on_validate.as_mut() {
            first_validation = validate(0, 0, learner.executor())?;
        }
    }
    let (start, start_step) = (Instant::now(), global_step);
    while episode < args.episodes {
        let batch_start = episode;
        let mut rollout = Rollout::default();
        let mut records = Vec::new();
        while episode < args.episodes && episode - batch_start < args.episodes_per_batch.max(1) {
            let (ret, steps) =
                play_episode(env, &learner, run::training_seed(args.seed, episode), &mut rollout, &mut rng)?;
            global_step += steps;
            episode += 1;
            let sps = (global_step - start_step) as f64 / start.elapsed().as_secs_f64().max(1e-9);
            let mut metrics = vec![(EPISODIC_RETURN.to_string(), ret), (SPS.to_string(), sps)];
            metrics.extend(env.episode_metrics());
            records.push(EpisodeRecord { episode: episode - 1, global_step, metrics });
        }
        let [actor_loss, value_loss, entropy, kl, clipfrac] = learner.update(&rollout, &mut rng)?;
        let mut extra = std::mem::take(&mut first_validation);
        extra.extend([
            (ACTOR_LOSS.to_string(), actor_loss),
            (CRITIC_LOSS.to_string(), value_loss),
            (ENTROPY.to_string(), entropy),
            (APPROX_KL.to_string(), kl),
            (CLIP_FRACTION.to_string(), clipfrac),
        ]);
        if (batch_start + 1..=episode).any(|e| hooks.validation_due(e, args.episodes, 0)) {
            if let Some(validate) = hooks.on_validate.as_mut() {
                extra.extend(validate(episode, global_step, learner.executor())?);
            }
        }
        if let Some(last) = records.last_mut() {
            last.metrics.extend(extra);
        }
        let mut stop = false;
        for r in &records {
            stop |= hooks.report(r);
        }
        let due = (batch_start + 1..=episode).any(|e| hooks.checkpoint_due(e));
        if let Some(path) = hooks.checkpoint.clone().filter(|_| stop || due || episode == args.episodes) {
            learner.save(&path, &TrainState::capture(Learner::Mappo, episode, global_step, 0, &rng))?;
        }
        if stop {
            break;
        }
    }
    Ok(learner)
}
