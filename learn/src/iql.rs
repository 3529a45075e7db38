//! IQL, independent Q-learning (Tan 1993; the paper's baseline \[19\]): each UAV learns its own
//! Q_i(o_i, a) over a discretised action set by DQN, treating the others as part of the
//! environment. No centralised critic, no cooperation modelled.
//!
//! Read top to bottom: [`IqlArgs`], the learner over the discretised action set
//! (`crate::action_set::IqlActions`),
//! [`Iql`] and its [`Iql::update`], then [`train`], which hands it to [`run::train_loop`].

use std::collections::HashMap;
use std::path::Path;

use candle_core::{DType, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::action_set::{IqlActions, argmax};
use crate::adam::Adam;
use crate::checkpoint;
use crate::env::{ActionSpec, MultiAgentEnv};
use crate::error::Result;
use crate::nn::{MlpSnapshot, MlpStack};
use crate::policy::Executor;
use crate::replay::{Batch, ReplayBuffer};
use crate::residual;
use crate::run::{self, LoopArgs, OffPolicy, RunHooks, TrainState};
use kestrel_core::policy_name::Learner;

/// IQL's hyperparameters (the paper gives its own learner's; IQL takes the same where they apply).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct IqlArgs {
    /// Seed of initialisation, exploration, replay sampling and training missions.
    pub seed: u64,
    /// Training episodes (paper: 2000).
    pub episodes: u64,
    /// Discount factor γ (paper: 0.95).
    pub gamma: f64,
    /// Q-network learning rate (the paper's critic rate, 1e-3).
    pub lr: f64,
    /// Soft target update rate τ.
    pub tau: f64,
    /// Minibatch size.
    pub batch_size: usize,
    /// Replay capacity in joint transitions.
    pub buffer_size: usize,
    /// Environment steps stored before the first update.
    pub learning_starts: u64,
    /// Environment steps between updates (as MADDPG, so both get the same number of updates).
    pub update_every: u64,
    /// Hidden widths of the Q-networks.
    pub hidden: Vec<usize>,
    /// Global gradient-norm clip per agent.
    pub max_grad_norm: f64,
    /// ε of ε-greedy exploration at the start (paper: 0.2, the initial rate).
    pub epsilon: f64,
    /// ε at the last episode, reached linearly (as MADDPG's, docs/model.md "Exploration").
    pub epsilon_final: f64,
    /// Episodes played by the environment's demonstrator before learning, as for MADDPG.
    pub demo_episodes: u64,
    /// TD steps on the demonstrations before the first regular update.
    pub pretrain_steps: u64,
    /// DQfD's large margin l(a_E, a) for every action but the demonstrated one (Hester et al.
    /// 2018: 0.8): the demonstrated action's value must beat every other's by it.
    #[serde(default)]
    pub margin: f64,
    /// Weight of the large-margin loss on demonstrated rows, averaged over them (DQfD's λ2: 1.0;
    /// 0 turns it off, leaving TD alone).
    #[serde(default)]
    pub margin_weight: f64,
    /// Learn a residual on the rule whose prior each observation carries (`residual`): Q is
    /// the network's value plus `residual::Q_BONUS` on the rule's action, the network starting
    /// at zero (off: plain IQL).
    #[serde(default)]
    pub residual: bool,
    /// Fraction of the episodes over which ε falls from [`Self::epsilon`] to
    /// [`Self::epsilon_final`] (CleanRL's `exploration_fraction`; 1: the whole run).
    #[serde(default = "whole_run")]
    pub exploration_fraction: f64,
}

fn whole_run() -> f64 {
    1.0
}

impl IqlArgs {
    /// The paper's setting, shared with [`crate::maddpg::MaddpgArgs::paper`] where it applies.
    pub fn paper(seed: u64) -> Self {
        IqlArgs {
            seed,
            episodes: 2000,
            gamma: 0.95,
            lr: 1e-3,
            tau: 0.01,
            batch_size: 1024,
            buffer_size: 1_000_000,
            learning_starts: 25_600,
            update_every: 100,
            hidden: vec![64, 64],
            max_grad_norm: 0.5,
            epsilon: 0.2,
            epsilon_final: 0.0,
            demo_episodes: 0,
            pretrain_steps: 2000,
            margin: 0.8,
            margin_weight: 1.0,
            residual: false,
            exploration_fraction: 1.0,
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
}

/// Independent Q-learners, one per agent (member i of each stack).
pub struct Iql {
    /// Its hyperparameters.
    args: IqlArgs,
    /// Agents.
    n: usize,
    /// One agent's observation width.
    obs_dim: usize,
    /// The discretised actions.
    actions: IqlActions,
    /// Q_i(o_i, ·).
    q: MlpStack,
    /// Target Q'_i.
    target_q: MlpStack,
    /// Adam of the Q-networks.
    opt: Adam,
    /// Plain copies for acting.
    snapshots: Vec<MlpSnapshot>,
}

impl Iql {
    /// Fresh networks for `n` agents.
    pub fn new(n: usize, obs_dim: usize, spec: ActionSpec, args: IqlArgs, rng: &mut ChaCha8Rng) -> Result<Self> {
        let actions = IqlActions::new(spec);
        let sizes: Vec<usize> =
            std::iter::once(obs_dim).chain(args.hidden.iter().copied()).chain(std::iter::once(actions.len())).collect();
        let q = MlpStack::new(n, &sizes, rng)?;
        if args.residual {
            q.zero_output_layer()?;
        }
        Ok(Iql {
            opt: Adam::new(q.vars(), n, args.lr, Some(args.max_grad_norm)),
            args,
            n,
            obs_dim,
            target_q: q.duplicate()?,
            snapshots: q.snapshots()?,
            q,
            actions,
        })
    }

    /// Each agent's action index: greedy in its own Q, or uniform with probability `epsilon`.
    pub fn choose(&self, joint_obs: &[f32], explore: Option<(&mut ChaCha8Rng, f64)>) -> Vec<usize> {
        let mut explore = explore;
        (0..self.n)
            .map(|i| {
                if let Some((rng, eps)) = explore.as_mut() {
                    if rng.random_bool(eps.clamp(0.0, 1.0)) {
                        return rng.random_range(0..self.actions.len());
                    }
                }
                let obs = &joint_obs[i * self.obs_dim..(i + 1) * self.obs_dim];
                let mut q = self.snapshots[i].forward(obs);
                if self.args.residual {
                    residual::add_q_bonus(&mut q, &self.actions, obs);
                }
                argmax(&q)
            })
            .collect()
    }

    /// One DQN update of every agent: Q_i(o_i, a_i) toward r_i + γ (1 − done) max_a Q'_i(o'_i, a)
    /// by mean squared error, plus DQfD's large-margin loss max_a [Q_i(o_i, a) + l(a_E, a)] −
    /// Q_i(o_i, a_E) on demonstrated rows (the counterpart of MADDPG-Fine's TD3+BC term), then
    /// soft target updates. `batch.act` holds action indices. Returns the mean TD loss over the
    /// agents.
    pub fn update(&mut self, batch: &Batch) -> Result<f64> {
        let (n, od) = (self.n, self.obs_dim);
        let args = &self.args;
        let b = batch.obs.dim(0)?;
        let per_agent =
            |t: &Tensor, w: usize| -> Result<Tensor> { Ok(t.reshape((b, n, w))?.transpose(0, 1)?.contiguous()?) };
        // Q(o, ·): the network's values, plus the rule's bonus when residual.
        let q_of = |net: Tensor, joint_obs: &Tensor| -> Result<Tensor> {
            if args.residual { Ok((net + residual::q_bonus_tensor(&self.actions, joint_obs, n)?)?) } else { Ok(net) }
        };
        let q_next =
            q_of(self.target_q.forward_frozen(&per_agent(&batch.next_obs, od)?)?, &batch.next_obs)?.max_keepdim(2)?;
        let rew = batch.rew.t()?.unsqueeze(2)?;
        let not_done = (1.0 - &batch.done)?.unsqueeze(0)?;
        let y = (rew + q_next.broadcast_mul(&not_done)?.affine(args.gamma, 0.0)?)?.detach();
        let idx = batch.act.t()?.unsqueeze(2)?.to_dtype(DType::U32)?.contiguous()?;
        let q_all = q_of(self.q.forward(&per_agent(&batch.obs, od)?)?, &batch.obs)?;
        let q = q_all.gather(&idx, 2)?;
        let td = (&q - y)?.sqr()?.mean(1)?.sum_all()?;
        let demonstrated = f64::from(batch.demo.sum_all()?.to_scalar::<f32>()?);
        let loss = if args.margin_weight > 0.0 && demonstrated > 0.0 {
            let a = self.actions.len();
            let taken: Vec<Vec<f32>> = batch.act.t()?.to_vec2()?;
            let mut margins = vec![args.margin as f32; n * b * a];
            for (i, row) in taken.iter().enumerate() {
                for (k, &act) in row.iter().enumerate() {
                    margins[(i * b + k) * a + act as usize] = 0.0;
                }
            }
            let margins = Tensor::from_vec(margins, (n, b, a), q_all.device())?;
            let violation = ((q_all + margins)?.max_keepdim(2)? - &q)?;
            let violation = violation.broadcast_mul(&batch.demo.unsqueeze(0)?)?;
            (&td + violation.sum_all()?.affine(args.margin_weight / demonstrated, 0.0)?)?
        } else {
            td.clone()
        };
        self.opt.step(&loss.backward()?)?;
        self.target_q.soft_update(&self.q, args.tau)?;
        self.snapshots = self.q.snapshots()?;
        Ok(f64::from(td.to_scalar::<f32>()?) / n as f64)
    }

    /// The Q-networks for execution, one per agent.
    pub fn q_networks(&self) -> &[MlpSnapshot] {
        &self.snapshots
    }

    /// The discretised action set.
    pub fn action_set(&self) -> &IqlActions {
        &self.actions
    }
}

impl OffPolicy for Iql {
    const LEARNER: Learner = Learner::Iql;

    fn stored_action_dim(&self) -> usize {
        1
    }

    fn explore(&self, joint_obs: &[f32], episode: u64, rng: &mut ChaCha8Rng) -> (Vec<f32>, Vec<f32>) {
        let end = self.args.exploration_fraction * self.args.episodes.max(1) as f64;
        let frac = if end > 0.0 { (episode as f64 / end).min(1.0) } else { 1.0 };
        let epsilon = self.args.epsilon + (self.args.epsilon_final - self.args.epsilon) * frac;
        let chosen = self.choose(joint_obs, Some((rng, epsilon)));
        let actions = chosen.iter().flat_map(|&k| self.actions.vector(k)).collect();
        (actions, chosen.iter().map(|&k| k as f32).collect())
    }

    fn update(&mut self, batch: &Batch, _rng: &mut ChaCha8Rng) -> Result<(Option<f64>, f64)> {
        Ok((None, Iql::update(self, batch)?))
    }

    /// A demonstrated action is stored as the index of the nearest discretised action.
    fn stored_demonstration(&self, demo: &[f32]) -> Vec<f32> {
        demo.chunks_exact(self.actions.spec.dim()).map(|a| self.actions.nearest(a) as f32).collect()
    }

    fn pretrain(&mut self, buffer: &ReplayBuffer, rng: &mut ChaCha8Rng) -> Result<()> {
        for _ in 0..self.args.pretrain_steps {
            Iql::update(self, &buffer.sample(self.args.batch_size, rng)?)?;
        }
        Ok(())
    }

    fn executor(&self) -> Executor {
        Executor::QNetworks(self.q_networks().to_vec())
    }

    fn save(&self, path: &Path, state: &TrainState) -> Result<()> {
        let mut t = HashMap::new();
        self.q.named_tensors("q", &mut t);
        self.target_q.named_tensors("target_q", &mut t);
        self.opt.named_tensors("q_opt", &mut t)?;
        checkpoint::write(path, &t, &serde_json::json!({ "state": state, "args": self.args }))
    }

    fn restore(&mut self, path: &Path) -> Result<TrainState> {
        let (t, meta) = checkpoint::read(path)?;
        let state = run::read_state(path, &meta, Learner::Iql)?;
        self.q.load_named("q", &t)?;
        self.target_q.load_named("target_q", &t)?;
        self.opt.load_named("q_opt", &t)?;
        self.snapshots = self.q.snapshots()?;
        Ok(state)
    }
}

/// Train IQL on `env` (seeding first, then [`run::train_loop`]).
pub fn train<E: MultiAgentEnv + ?Sized>(env: &mut E, args: &IqlArgs, hooks: &mut RunHooks<'_>) -> Result<Iql> {
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut learner = Iql::new(env.n_agents(), env.obs_dim(), env.action_spec(), args.clone(), &mut rng)?;
    run::train_loop(env, &mut learner, rng, args.loop_args(), hooks)?;
    Ok(learner)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How often the greedy Q-policy picks the demonstrated action on fresh observations, after
    /// pretraining on demonstrations of "the index of the largest of the first three features"
    /// (reward 0, every transition terminal) with margin weight `margin_weight`.
    fn imitation_accuracy(margin_weight: f64) -> f64 {
        let (obs_dim, spec) = (4, ActionSpec { discrete: vec![3], continuous: 0 });
        let rule = |o: &[f32]| argmax(&o[..3]);
        let args =
            IqlArgs { batch_size: 64, pretrain_steps: 300, hidden: vec![32, 32], margin_weight, ..IqlArgs::paper(3) };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut iql = Iql::new(1, obs_dim, spec, args, &mut rng).unwrap();
        let mut buffer = ReplayBuffer::new(10_000, 1, obs_dim, 1);
        let draw = |rng: &mut ChaCha8Rng| (0..obs_dim).map(|_| rng.random_range(-1.0f32..1.0)).collect::<Vec<f32>>();
        for _ in 0..2_000 {
            let o = draw(&mut rng);
            buffer.push(&o, &[rule(&o) as f32], &[0.0], &o, true, true);
        }
        iql.pretrain(&buffer, &mut rng).unwrap();
        let hits = (0..500)
            .filter(|_| {
                let o = draw(&mut rng);
                iql.choose(&o, None)[0] == rule(&o)
            })
            .count();
        hits as f64 / 500.0
    }

    #[test]
    fn the_margin_loss_makes_the_q_policy_imitate_and_td_alone_does_not() {
        let (td_only, with_margin) = (imitation_accuracy(0.0), imitation_accuracy(1.0));
        assert!(with_margin > 0.9, "with DQfD's margin the demonstrated action should win: {with_margin}");
        assert!(td_only < with_margin - 0.3, "TD alone on zero rewards learns no preference: {td_only}");
    }

    #[test]
    fn every_index_is_a_distinct_valid_action() {
        let set = IqlActions::new(ActionSpec { discrete: vec![3, 3], continuous: 3 });
        assert_eq!(set.len(), 3 * 3 * 27);
        let mut seen = std::collections::HashSet::new();
        for k in 0..set.len() {
            let a = set.vector(k);
            assert_eq!(a[..3].iter().sum::<f32>(), 1.0);
            assert_eq!(a[3..6].iter().sum::<f32>(), 1.0);
            let speed = a[6..].iter().map(|c| c * c).sum::<f32>().sqrt();
            assert!(speed < 1e-6 || (speed - 1.0).abs() < 1e-5);
            assert!(seen.insert(a.iter().map(|v| (v * 1000.0) as i32).collect::<Vec<_>>()));
            assert_eq!(set.nearest(&a), k, "the nearest action of action {k} is itself");
        }
    }
}
