//! Centralized-DDPG (the paper's centralised baseline): one controller for the whole fleet. A
//! single actor maps the joint observation S = (o_1..o_N) to the joint action, a single critic
//! Q(S, A) learns the team reward (the mean of the UAVs' rewards). Executing it needs every
//! UAV's state at the controller each step; evaluation counts that uplink as bandwidth
//! (`EnvOptions::control_uplink`).
//!
//! Read top to bottom: [`CddpgArgs`], the learner [`Cddpg`] and its [`Cddpg::update`], then
//! [`train`], which hands it to [`run::train_loop`].

use std::path::Path;

use candle_core::Tensor;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::actor_critic::ActorCritic;
use crate::adam::Adam;
use crate::checkpoint;
use crate::env::{ActionSpec, MultiAgentEnv};
use crate::error::Result;
use crate::maddpg::MaddpgArgs;
use crate::nn::MlpSnapshot;
use crate::policy::Executor;
use crate::policy_head::{self, Exploration, joint_action};
use crate::replay::{Batch, ReplayBuffer};
use crate::residual;
use crate::run::{self, OffPolicy, RunHooks, TrainState};
use kestrel_core::policy_name::Learner;

/// Centralized-DDPG takes MADDPG's hyperparameters ([`MaddpgArgs`]): the same learning rates,
/// exploration, batch, replay and update cadence, so the comparison isolates centralisation.
pub type CddpgArgs = MaddpgArgs;

/// One actor and one critic over the whole fleet (stacks of one member).
pub struct Cddpg {
    /// Its hyperparameters.
    args: CddpgArgs,
    /// Agents.
    n: usize,
    /// One agent's action shape.
    spec: ActionSpec,
    /// π(S) → the joint raw action and Q(S, A) (one member each), targets and optimizers.
    nets: ActorCritic,
    /// Plain copy of the actor for acting.
    snapshot: MlpSnapshot,
}

impl Cddpg {
    /// Fresh networks for a fleet of `n`.
    pub fn new(n: usize, obs_dim: usize, spec: ActionSpec, args: CddpgArgs, rng: &mut ChaCha8Rng) -> Result<Self> {
        let joint_act = n * spec.dim();
        let nets = ActorCritic::new(1, (n * obs_dim, joint_act), n * obs_dim + joint_act, args.networks(), rng)?;
        if args.residual {
            nets.zero_actor_outputs()?;
        }
        Ok(Cddpg { snapshot: nets.actors.snapshot(0)?, nets, args, n, spec })
    }

    /// The joint action for the joint observation, every UAV's slice through the action heads.
    pub fn act(&self, joint_obs: &[f32], explore: Option<(&mut ChaCha8Rng, Exploration)>) -> Vec<f32> {
        let mut raw = self.snapshot.forward(joint_obs);
        if self.args.residual {
            residual::add_joint(&self.spec, &mut raw, joint_obs);
        }
        joint_action(&self.spec, &raw, explore)
    }

    /// The joint actor's raw outputs with the rule's prior when residual ([`residual`]).
    fn full(&self, raw: Tensor, obs: &Tensor) -> Result<Tensor> {
        if self.args.residual { residual::add_joint_tensor(&self.spec, &raw, obs, self.n) } else { Ok(raw) }
    }

    /// The relaxed joint action of raw outputs `[1, B, N·act]`.
    fn relaxed(&self, raw: &Tensor, rng: &mut ChaCha8Rng) -> Result<Tensor> {
        let (b, ad) = (raw.dim(1)?, self.spec.dim());
        let per_uav = raw.reshape((1, b * self.n, ad))?;
        let noise = policy_head::gumbel_noise(&self.spec, 1, b * self.n, rng)?;
        Ok(policy_head::act_tensor(&self.spec, &per_uav, Some(&noise))?.reshape((1, b, self.n * ad))?)
    }

    /// One DDPG update on the team reward: the critic toward y = r̄ + γ (1 − done) Q'(S', π'(S')),
    /// the actor along ∇ Q(S, π(S)) with the same TD3+BC term as MADDPG-Fine's, soft target
    /// updates. Returns (actor loss, critic loss).
    pub fn update(&mut self, batch: &Batch, rng: &mut ChaCha8Rng) -> Result<(f64, f64)> {
        let critic_loss = self.critic_step(batch, rng)?;
        let args = &self.args;
        let obs = batch.obs.unsqueeze(0)?;
        let raw = self.nets.actors.forward(&obs)?;
        let full = self.full(raw.clone(), &obs)?;
        let act = self.relaxed(&full, rng)?;
        let q_pi = self.nets.critics.forward_frozen(&Tensor::cat(&[&obs, &act], 2)?)?;
        let reg = raw.sqr()?.mean_all()?.affine(args.actor_reg, 0.0)?;
        let actor_loss = if args.bc_alpha > 0.0 {
            // TD3+BC as MADDPG-Fine has it: λ Q with λ = α / mean|Q|, plus the imitation loss of
            // every UAV's part of the joint action averaged over the demonstrated rows.
            let (b, ad) = (raw.dim(1)?, self.spec.dim());
            let mean_q = f64::from(q_pi.abs()?.mean_all()?.to_scalar::<f32>()?);
            let q_term = q_pi.mean_all()?.affine(-args.bc_alpha / (mean_q + 1e-6), 0.0)?;
            let per_uav = full.reshape((b * self.n, ad))?;
            let want = batch.act.reshape((b * self.n, ad))?;
            let gap = policy_head::imitation_loss(&self.spec, &per_uav, &want)?.reshape((b, self.n))?.sum(1)?;
            let gap = (gap * batch.demo.reshape(b)?)?;
            let demonstrated = f64::from(batch.demo.sum_all()?.to_scalar::<f32>()?).max(1.0);
            (q_term + gap.sum_all()?.affine(1.0 / demonstrated, 0.0)? + reg)?
        } else {
            (q_pi.mean_all()?.neg()? + reg)?
        };
        self.nets.actor_opt.step(&actor_loss.backward()?)?;
        self.nets.soft_update(args.tau)?;
        self.snapshot = self.nets.actors.snapshot(0)?;
        Ok((f64::from(actor_loss.to_scalar::<f32>()?), critic_loss))
    }

    /// The critic half of [`Self::update`] (targets not moved); returns its TD loss.
    fn critic_step(&mut self, batch: &Batch, rng: &mut ChaCha8Rng) -> Result<f64> {
        let one = |t: &Tensor| -> Result<Tensor> { Ok(t.unsqueeze(0)?) };
        let next_obs = one(&batch.next_obs)?;
        let raw_next = self.full(self.nets.target_actors.forward_frozen(&next_obs)?, &next_obs)?;
        let next_act = self.relaxed(&raw_next, rng)?;
        let q_next = self.nets.target_critics.forward_frozen(&Tensor::cat(&[&one(&batch.next_obs)?, &next_act], 2)?)?;
        let team = one(&batch.rew.mean_keepdim(1)?)?;
        let not_done = one(&(1.0 - &batch.done)?)?;
        let y = (team + (q_next * not_done)?.affine(self.args.gamma, 0.0)?)?.detach();
        let q = self.nets.critics.forward(&one(&Tensor::cat(&[&batch.obs, &batch.act], 1)?)?)?;
        let critic_loss = (q - y)?.sqr()?.mean_all()?;
        self.nets.critic_opt.step(&critic_loss.backward()?)?;
        Ok(f64::from(critic_loss.to_scalar::<f32>()?))
    }

    /// Behaviour cloning of the joint actor on the demonstrations, then critic-only TD steps,
    /// as [`crate::maddpg::Maddpg`] pretrains (a residual actor clones nothing).
    fn pretrain_from(&mut self, buffer: &ReplayBuffer, rng: &mut ChaCha8Rng) -> Result<()> {
        let (b, ad) = (self.args.batch_size, self.spec.dim());
        let mut bc = Adam::new(self.nets.actors.vars(), 1, self.args.bc_lr, Some(self.args.max_grad_norm));
        let clone_steps = if self.args.residual { 0 } else { self.args.pretrain_steps };
        for _ in 0..clone_steps {
            let batch = buffer.sample(b, rng)?;
            let raw = self.nets.actors.forward(&batch.obs.unsqueeze(0)?)?.reshape((b * self.n, ad))?;
            let want = batch.act.reshape((b * self.n, ad))?;
            let loss = policy_head::imitation_loss(&self.spec, &raw, &want)?.mean_all()?;
            bc.step(&loss.backward()?)?;
        }
        self.nets.target_actors.soft_update(&self.nets.actors, 1.0)?;
        self.snapshot = self.nets.actors.snapshot(0)?;
        for _ in 0..self.args.pretrain_steps {
            let batch = buffer.sample(b, rng)?;
            self.critic_step(&batch, rng)?;
        }
        self.nets.target_critics.soft_update(&self.nets.critics, 1.0)?;
        Ok(())
    }

    /// The joint actor for execution.
    pub fn actor(&self) -> &MlpSnapshot {
        &self.snapshot
    }
}

impl OffPolicy for Cddpg {
    const LEARNER: Learner = Learner::Cddpg;

    fn stored_action_dim(&self) -> usize {
        self.spec.dim()
    }

    fn explore(&self, joint_obs: &[f32], episode: u64, rng: &mut ChaCha8Rng) -> (Vec<f32>, Vec<f32>) {
        let a = self.act(joint_obs, Some((rng, self.args.exploration_at(episode))));
        (a.clone(), a)
    }

    fn update(&mut self, batch: &Batch, rng: &mut ChaCha8Rng) -> Result<(Option<f64>, f64)> {
        let (a, c) = Cddpg::update(self, batch, rng)?;
        Ok((Some(a), c))
    }

    fn pretrain(&mut self, buffer: &ReplayBuffer, rng: &mut ChaCha8Rng) -> Result<()> {
        self.pretrain_from(buffer, rng)
    }

    fn executor(&self) -> Executor {
        Executor::Joint(self.actor().clone())
    }

    fn save(&self, path: &Path, state: &TrainState) -> Result<()> {
        checkpoint::write(path, &self.nets.tensors()?, &serde_json::json!({ "state": state, "args": self.args }))
    }

    fn restore(&mut self, path: &Path) -> Result<TrainState> {
        let (t, meta) = checkpoint::read(path)?;
        let state = run::read_state(path, &meta, Learner::Cddpg)?;
        self.nets.load(&t)?;
        self.snapshot = self.nets.actors.snapshot(0)?;
        Ok(state)
    }
}

/// Train Centralized-DDPG on `env` (seeding first, then [`run::train_loop`]).
pub fn train<E: MultiAgentEnv + ?Sized>(env: &mut E, args: &CddpgArgs, hooks: &mut RunHooks<'_>) -> Result<Cddpg> {
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut learner = Cddpg::new(env.n_agents(), env.obs_dim(), env.action_spec(), args.clone(), &mut rng)?;
    run::train_loop(env, &mut learner, rng, args.loop_args(), hooks)?;
    Ok(learner)
}
