//! MADDPG-Fine: multi-agent DDPG (Lowe et al. 2017) as the paper's section 4.2 and algorithm 1
//! train it. Each UAV has an actor on its local observation and a centralised critic
//! Q_i(o_1..o_N, a_1..a_N); discrete heads (shoot, coop) are relaxed with Gumbel-softmax so the
//! critic's gradient reaches them, the move head is tanh-bounded. Target copies of every network
//! follow by soft updates.
//!
//! Read top to bottom: [`MaddpgArgs`] (every hyperparameter, paper defaults first), the learner
//! [`Maddpg`] and its [`Maddpg::update`] (algorithm 1, lines 12-19), then [`train`], which hands
//! it to the loop every learner shares ([`run::train_loop`]).

use std::collections::HashMap;
use std::path::Path;

use candle_core::Tensor;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::actor_critic::{ActorCritic, NetworkArgs};
use crate::adam::Adam;
use crate::checkpoint;
use crate::env::{ActionSpec, MultiAgentEnv};
use crate::error::Result;
use crate::nn::MlpSnapshot;
use crate::policy::Executor;
use crate::policy_head::{self, Exploration, Sampling};
use crate::replay::{Batch, ReplayBuffer};
use crate::residual;
use crate::run::{self, LoopArgs, OffPolicy, RunHooks, TrainState};
use kestrel_core::policy_name::Learner;

/// `[B, N·w]` (agent-major) → `[N, B, w]`: agent i's own slice as stack member i.
fn per_agent(t: &Tensor, n: usize, w: usize) -> Result<Tensor> {
    Ok(t.reshape((t.dim(0)?, n, w))?.transpose(0, 1)?.contiguous()?)
}

/// MADDPG's hyperparameters.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct MaddpgArgs {
    /// Seed of the networks' initialisation, exploration, replay sampling and training missions.
    pub seed: u64,
    /// Training episodes (paper: 2000).
    pub episodes: u64,
    /// Discount factor γ (paper: 0.95).
    pub gamma: f64,
    /// Actor learning rate (paper: 1e-4).
    pub actor_lr: f64,
    /// Critic learning rate (paper: 1e-3).
    pub critic_lr: f64,
    /// Soft target update rate τ (paper: silent; 0.01 as the original MADDPG).
    pub tau: f64,
    /// Minibatch size (paper: silent; 1024 as the original MADDPG).
    pub batch_size: usize,
    /// Replay capacity in joint transitions (original MADDPG: 1e6).
    pub buffer_size: usize,
    /// Environment steps stored before the first update.
    pub learning_starts: u64,
    /// Environment steps between updates (original MADDPG: 100).
    pub update_every: u64,
    /// Hidden widths of actors and critics (original MADDPG: 64, 64).
    pub hidden: Vec<usize>,
    /// Global gradient-norm clip of every update (original MADDPG: 0.5).
    pub max_grad_norm: f64,
    /// Probability of a uniform-random action at the start (paper: ε-greedy, 0.2; 0 here: the
    /// Gumbel sample and move noise explore, and uniform actions flood the shared uplink; see
    /// docs/model.md, "Exploration").
    pub epsilon: f64,
    /// ε at the end of training, reached linearly (paper: 0.2 is the *initial* rate, so a run
    /// with ε > 0 decays it to 0).
    pub epsilon_final: f64,
    /// Standard deviation of the Gaussian on the move head while exploring.
    pub noise_std: f64,
    /// Weight of the penalty on the actor's raw outputs (original MADDPG: 1e-3), which keeps the
    /// Gumbel-softmax logits from saturating.
    pub actor_reg: f64,
    /// Episodes played by the environment's demonstrator (Greedy-Coop) before learning
    /// (paper: none, the default; docs/experiments.md, "Demonstrations and the TD3+BC term", records what it did when tried).
    pub demo_episodes: u64,
    /// Behaviour-cloning steps of the actors on the demonstrations, then as many critic-only
    /// TD steps, before MADDPG proper.
    pub pretrain_steps: u64,
    /// Learning rate of behaviour cloning.
    pub bc_lr: f64,
    /// Weight α of the Q term against behaviour cloning on demonstrated rows in the actor loss,
    /// with Q scaled by its mean magnitude (TD3+BC, Fujimoto & Gu 2021: 2.5; 0.5 here, chosen
    /// on validation missions, docs/model.md "Demonstrations"); 0 turns the BC term off.
    pub bc_alpha: f64,
    /// Learn a residual on the rule whose prior each observation carries (`residual`): the
    /// actor's output is added to the rule's, starts at zero, and executes its mode (off: the
    /// paper's MADDPG, the actor alone).
    #[serde(default)]
    pub residual: bool,
    /// Fraction of the episodes over which the exploration noise (the Gumbel noise on the heads'
    /// logits and the move noise) falls linearly to none, so the policy's mode acts from then on
    /// (None: constant, as the original MADDPG explores).
    #[serde(default)]
    pub explore_fraction: Option<f64>,
}

impl MaddpgArgs {
    /// The actor and critic networks' shape and learning rates.
    pub(crate) fn networks(&self) -> NetworkArgs<'_> {
        NetworkArgs {
            hidden: &self.hidden,
            actor_lr: self.actor_lr,
            critic_lr: self.critic_lr,
            max_grad_norm: self.max_grad_norm,
        }
    }

    /// The paper's setting (section 5.1) for the inspection scenarios; what the paper leaves out
    /// follows the original MADDPG (see docs/model.md, "Learning").
    pub fn paper(seed: u64) -> Self {
        MaddpgArgs {
            seed,
            episodes: 2000,
            gamma: 0.95,
            actor_lr: 1e-4,
            critic_lr: 1e-3,
            tau: 0.01,
            batch_size: 1024,
            buffer_size: 1_000_000,
            learning_starts: 25_600,
            update_every: 100,
            hidden: vec![64, 64],
            max_grad_norm: 0.5,
            epsilon: 0.0,
            epsilon_final: 0.0,
            noise_std: 0.1,
            actor_reg: 1e-3,
            demo_episodes: 0,
            pretrain_steps: 2000,
            bc_lr: 1e-3,
            bc_alpha: 0.5,
            residual: false,
            explore_fraction: None,
        }
    }

    /// The reference MADDPG's setting on simple_spread (openai/maddpg's defaults: 2×64 MLPs, lr 1e-2, batch
    /// 1024, an update every 100 steps, τ 0.01, clip 0.5), 750,000 steps = 30,000 episodes of 25.
    /// Exploration is the Gumbel-softmax sample alone, as in the original.
    pub fn simple_spread(seed: u64) -> Self {
        MaddpgArgs {
            episodes: 30_000,
            actor_lr: 1e-2,
            critic_lr: 1e-2,
            epsilon: 0.0,
            epsilon_final: 0.0,
            noise_std: 0.0,
            pretrain_steps: 0,
            bc_alpha: 0.0,
            ..MaddpgArgs::paper(seed)
        }
    }

    /// The loop's share of the settings.
    pub fn loop_args(&self) -> LoopArgs {
        LoopArgs {
            seed: self.seed,
            episodes: self.episodes,
            batch_size: self.batch_size,
            buffer_size: self.buffer_size,
            learning_starts: self.learning_starts,
            update_every: self.update_every,
            demo_episodes: self.demo_episodes,
        }
    }

    /// ε after `episode` of [`Self::episodes`].
    pub fn epsilon_at(&self, episode: u64) -> f64 {
        let frac = episode as f64 / self.episodes.max(1) as f64;
        self.epsilon + (self.epsilon_final - self.epsilon) * frac.min(1.0)
    }

    /// How the behaviour policy explores in training episode `episode`: ε, and the move and
    /// Gumbel noise scaled down over [`Self::explore_fraction`] of the run.
    pub fn exploration_at(&self, episode: u64) -> Exploration {
        let scale = self.explore_fraction.map_or(1.0, |f| {
            let end = f * self.episodes.max(1) as f64;
            if end > 0.0 { (1.0 - episode as f64 / end).max(0.0) } else { 0.0 }
        });
        Exploration { epsilon: self.epsilon_at(episode), noise_std: self.noise_std * scale, gumbel_scale: scale }
    }
}

/// The MADDPG learner for N agents with identical observation and action shapes. Member i of
/// each stack is agent i's network.
pub struct Maddpg {
    /// Its hyperparameters.
    args: MaddpgArgs,
    /// Agents.
    n: usize,
    /// One agent's observation width.
    obs_dim: usize,
    /// One agent's action shape.
    spec: ActionSpec,
    /// Actor π_i(o_i) and centralised critic Q_i(o_1..o_N, a_1..a_N) of each agent (member i),
    /// targets and optimizers.
    nets: ActorCritic,
    /// Plain copies of the actors, refreshed after each update, for acting.
    snapshots: Vec<MlpSnapshot>,
}

impl Maddpg {
    /// Fresh networks for `n` agents, initialised from `rng`.
    pub fn new(n: usize, obs_dim: usize, spec: ActionSpec, args: MaddpgArgs, rng: &mut ChaCha8Rng) -> Result<Self> {
        let act_dim = spec.dim();
        let nets = ActorCritic::new(n, (obs_dim, act_dim), n * (obs_dim + act_dim), args.networks(), rng)?;
        if args.residual {
            nets.zero_actor_outputs()?;
        }
        Ok(Maddpg { n, obs_dim, snapshots: nets.actors.snapshots()?, nets, spec, args })
    }

    /// The joint action for a joint observation; each agent sees only its own slice.
    pub fn act(&self, joint_obs: &[f32], explore: Option<(&mut ChaCha8Rng, Exploration)>) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.n * self.spec.dim());
        let mut explore = explore;
        for (i, actor) in self.snapshots.iter().enumerate() {
            let obs = &joint_obs[i * self.obs_dim..(i + 1) * self.obs_dim];
            let mut raw = actor.forward(obs);
            if self.args.residual {
                residual::add(&self.spec, &mut raw, obs);
            }
            let a = match explore.as_mut() {
                Some((rng, noise)) => {
                    policy_head::act(&self.spec, &raw, Sampling::Explore { rng: &mut **rng, noise: *noise })
                }
                None => policy_head::act::<ChaCha8Rng>(&self.spec, &raw, Sampling::Greedy),
            };
            out.extend(a);
        }
        out
    }

    /// One update of every agent on one minibatch (algorithm 1, lines 12-19): the critic toward
    /// y = r_i + γ (1 − done) Q'_i(o', π'(o')) by mean squared error, the actor along
    /// ∇ Q_i(o, a_1..π_i(o_i)..a_N), then soft target updates. All agents go through each
    /// network stack at once; their losses are summed, which leaves each agent's gradient its own
    /// (the parameters are disjoint). Returns the mean actor and critic losses over the agents.
    pub fn update(&mut self, batch: &Batch, rng: &mut ChaCha8Rng) -> Result<(f64, f64)> {
        let critic_loss = self.critic_step(batch, rng)?;
        let (n, od, ad) = (self.n, self.obs_dim, self.spec.dim());
        let args = &self.args;
        let b = batch.obs.dim(0)?;
        let per_agent = |t: &Tensor, w: usize| per_agent(t, n, w);
        // Actor: agent i's own action re-chosen (relaxed) in row i, the others' from the buffer.
        // `raw` is the network's output (what the regulariser keeps small: a residual's
        // correction), `full` the action's raw outputs (with the rule's prior when residual).
        let obs = per_agent(&batch.obs, od)?;
        let raw = self.nets.actors.forward(&obs)?;
        let full = if args.residual { residual::add_tensor(&self.spec, &raw, &obs)? } else { raw.clone() };
        let noise = policy_head::gumbel_noise(&self.spec, n, b, rng)?;
        let own = policy_head::act_tensor(&self.spec, &full, Some(&noise))?;
        // Critic i's first layer is linear in its input, so on (o, a_1..π_i..a_N) it is its value
        // on the replayed (o, a), shared by every critic and one product for all, plus its
        // weights on agent i's action block times (π_i − a_i): no joint input per critic.
        let replayed = Tensor::cat(&[&batch.obs, &batch.act], 1)?;
        let base = self.nets.critics.first_layer_shared(&replayed, true)?;
        let own_cols = self.nets.critics.first_layer_columns(|i| n * od + i * ad, ad, true)?;
        let change = (own - per_agent(&batch.act, ad)?)?;
        let first = (base + change.matmul(&own_cols.transpose(1, 2)?)?)?;
        let q_pi = self.nets.critics.forward_from_first(first, true)?;
        let reg = raw.sqr()?.mean(2)?.mean(1)?.sum_all()?.affine(args.actor_reg, 0.0)?;
        let actor_loss = if args.bc_alpha > 0.0 {
            // TD3+BC: λ Q with λ = α / mean|Q|, plus the imitation loss averaged over the
            // demonstrated rows of the batch (TD3+BC's mean over its rows, all of them
            // demonstrations offline), so the clone keeps its weight as the buffer fills.
            let lambda = (q_pi.abs()?.mean(1)?.detach().affine(1.0, 1e-6)?.recip()? * args.bc_alpha)?;
            let q_term = (q_pi.mean(1)? * lambda)?.sum_all()?.neg()?;
            let want = per_agent(&batch.act, ad)?;
            let gap = policy_head::imitation_loss(&self.spec, &full, &want)?.unsqueeze(2)?;
            let gap = gap.broadcast_mul(&batch.demo.unsqueeze(0)?)?;
            let demonstrated = f64::from(batch.demo.sum_all()?.to_scalar::<f32>()?).max(1.0);
            (q_term + gap.sum(1)?.sum_all()?.affine(1.0 / demonstrated, 0.0)? + reg)?
        } else {
            (q_pi.mean(1)?.sum_all()?.neg()? + reg)?
        };
        self.nets.actor_opt.step(&actor_loss.backward()?)?;
        self.nets.soft_update(args.tau)?;
        self.snapshots = self.nets.actors.snapshots()?;
        Ok((f64::from(actor_loss.to_scalar::<f32>()?) / n as f64, critic_loss))
    }

    /// The critic half of [`Self::update`] (target networks not moved); returns the mean TD loss.
    fn critic_step(&mut self, batch: &Batch, rng: &mut ChaCha8Rng) -> Result<f64> {
        let (n, od, ad) = (self.n, self.obs_dim, self.spec.dim());
        let args = &self.args;
        let b = batch.obs.dim(0)?;
        let per_agent = |t: &Tensor, w: usize| per_agent(t, n, w);
        // Critic target from the target networks, held constant.
        let next_obs = per_agent(&batch.next_obs, od)?;
        let mut raw_next = self.nets.target_actors.forward_frozen(&next_obs)?;
        if args.residual {
            raw_next = residual::add_tensor(&self.spec, &raw_next, &next_obs)?;
        }
        let noise = policy_head::gumbel_noise(&self.spec, n, b, rng)?;
        let next_act =
            policy_head::act_tensor(&self.spec, &raw_next, Some(&noise))?.transpose(0, 1)?.reshape((b, n * ad))?;
        let q_next = self.nets.target_critics.forward_shared(&Tensor::cat(&[&batch.next_obs, &next_act], 1)?, true)?;
        let rew = batch.rew.t()?.unsqueeze(2)?;
        let not_done = (1.0 - &batch.done)?.unsqueeze(0)?;
        let y = (rew + q_next.broadcast_mul(&not_done)?.affine(args.gamma, 0.0)?)?.detach();
        let q = self.nets.critics.forward_shared(&Tensor::cat(&[&batch.obs, &batch.act], 1)?, false)?;
        let critic_loss = (q - y)?.sqr()?.mean(1)?.sum_all()?;
        self.nets.critic_opt.step(&critic_loss.backward()?)?;
        Ok(f64::from(critic_loss.to_scalar::<f32>()?) / n as f64)
    }

    /// Behaviour cloning (the actors toward the stored demonstrated actions,
    /// [`policy_head::imitation_loss`]), then critic-only TD steps so Q first learns the cloned
    /// policy. A residual actor already is the demonstrator and clones nothing: its critic alone
    /// pretrains.
    fn pretrain_from(&mut self, buffer: &ReplayBuffer, rng: &mut ChaCha8Rng) -> Result<()> {
        let (n, od, b) = (self.n, self.obs_dim, self.args.batch_size);
        let mut bc = Adam::new(self.nets.actors.vars(), n, self.args.bc_lr, Some(self.args.max_grad_norm));
        let clone_steps = if self.args.residual { 0 } else { self.args.pretrain_steps };
        for _ in 0..clone_steps {
            let batch = buffer.sample(b, rng)?;
            let obs = batch.obs.reshape((b, n, od))?.transpose(0, 1)?.contiguous()?;
            let want = per_agent(&batch.act, n, self.spec.dim())?;
            let loss = policy_head::imitation_loss(&self.spec, &self.nets.actors.forward(&obs)?, &want)?;
            let loss = loss.mean(1)?.sum_all()?;
            bc.step(&loss.backward()?)?;
        }
        self.nets.target_actors.soft_update(&self.nets.actors, 1.0)?;
        self.snapshots = self.nets.actors.snapshots()?;
        for _ in 0..self.args.pretrain_steps {
            let batch = buffer.sample(b, rng)?;
            self.critic_step(&batch, rng)?;
        }
        self.nets.target_critics.soft_update(&self.nets.critics, 1.0)?;
        Ok(())
    }

    /// The trained actors for decentralised execution, one per agent.
    pub fn actors(&self) -> &[MlpSnapshot] {
        &self.snapshots
    }

    /// Every network and optimizer moment, named.
    fn tensors(&self) -> Result<HashMap<String, Tensor>> {
        self.nets.tensors()
    }

    /// Overwrite every network and moment from a checkpoint's tensors.
    fn load_tensors(&mut self, t: &HashMap<String, Tensor>) -> Result<()> {
        self.nets.load(t)?;
        self.snapshots = self.nets.actors.snapshots()?;
        Ok(())
    }
}

impl OffPolicy for Maddpg {
    const LEARNER: Learner = Learner::Maddpg;

    fn stored_action_dim(&self) -> usize {
        self.spec.dim()
    }

    fn explore(&self, joint_obs: &[f32], episode: u64, rng: &mut ChaCha8Rng) -> (Vec<f32>, Vec<f32>) {
        let a = self.act(joint_obs, Some((rng, self.args.exploration_at(episode))));
        (a.clone(), a)
    }

    fn update(&mut self, batch: &Batch, rng: &mut ChaCha8Rng) -> Result<(Option<f64>, f64)> {
        let (a, c) = Maddpg::update(self, batch, rng)?;
        Ok((Some(a), c))
    }

    fn pretrain(&mut self, buffer: &ReplayBuffer, rng: &mut ChaCha8Rng) -> Result<()> {
        self.pretrain_from(buffer, rng)
    }

    fn executor(&self) -> Executor {
        Executor::Actors(self.snapshots.clone())
    }

    fn save(&self, path: &Path, state: &TrainState) -> Result<()> {
        let meta = serde_json::json!({ "state": state, "args": self.args, "n_agents": self.n, "obs_dim": self.obs_dim,
            "discrete": self.spec.discrete, "continuous": self.spec.continuous });
        checkpoint::write(path, &self.tensors()?, &meta)
    }

    fn restore(&mut self, path: &Path) -> Result<TrainState> {
        let (tensors, meta) = checkpoint::read(path)?;
        let state = run::read_state(path, &meta, Learner::Maddpg)?;
        self.load_tensors(&tensors)?;
        Ok(state)
    }
}

/// Train MADDPG on `env` (seeding first, then [`run::train_loop`]).
pub fn train<E: MultiAgentEnv + ?Sized>(env: &mut E, args: &MaddpgArgs, hooks: &mut RunHooks<'_>) -> Result<Maddpg> {
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut learner = Maddpg::new(env.n_agents(), env.obs_dim(), env.action_spec(), args.clone(), &mut rng)?;
    run::train_loop(env, &mut learner, rng, args.loop_args(), hooks)?;
    Ok(learner)
}
