//! kestrel-learn: multi-agent reinforcement learning for Kestrel, on candle.
//!
//! # Layout
//!
//! - [`env`](mod@env): the interface learners train on ([`env::MultiAgentEnv`], [`env::ActionSpec`]).
//! - `nn`: stacks of MLPs trained through candle (`nn::MlpStack`) and their plain forward
//!   pass for on-board execution (`nn::MlpSnapshot`).
//! - `actor_critic`: actor and critic stacks with targets and optimizers (MADDPG, CDDPG).
//! - `adam`: Adam with global gradient-norm clipping, its moments checkpointable.
//! - `policy_head`: raw actor outputs → actions (Gumbel-softmax heads, tanh move).
//! - `action_codec`: the composite action as a learner's vector (discrete shoot and coop heads,
//!   the move in the steering frame, [`action_codec::MoveFrame`]).
//! - `action_set`: the discretised action set IQL learns and acts over.
//! - [`replay`]: the replay buffer.
//! - `replay_log`: the replay buffer on disk, appended at checkpoints, so a resumed run is exact.
//! - `residual`: residual learning on Greedy-Coop: the rule's action carried in each
//!   observation, added to what a network outputs, so a learner starts at its teacher.
//! - `checkpoint`: safetensors checkpoint files with the run's state.
//! - [`run`]: the training loop every learner shares ([`run::train_loop`]), its per-episode
//!   records under stable metric names, hooks, and the state a checkpoint resumes.
//! - [`maddpg`]: MADDPG-Fine, the paper's learner.
//! - [`iql`]: independent Q-learning, the decentralised baseline.
//! - [`cddpg`]: Centralized-DDPG, the centralised baseline.
//! - [`mappo`]: MAPPO, multi-agent PPO: a shared actor and a centralised value function, on
//!   its own on-policy loop.
//! - [`inspection_env`]: Kestrel's mission as a [`env::MultiAgentEnv`].
//! - [`policy`]: a trained policy for execution ([`policy::LearnedPolicy`]), core's `Policy`
//!   on plain forward passes, per UAV for workers, its file, and a folder of them
//!   ([`policy::PolicyLibrary`]).
//! - [`shipped`]: the trained policies embedded in the binary and unpacked on first use.
//! - [`validation`]: model selection, the run's policy scored on validation missions.
//! - [`trainer`]: one training run as the CLI and workers start it (run folder, resume).
//! - [`simple_spread`]: a port of PettingZoo/MPE2 `simple_spread_v3`, equal to the Python
//!   environment step for step, the peer environment the learners are proven on.

mod action_codec;
mod action_set;
mod actor_critic;
mod adam;
pub mod cddpg;
mod checkpoint;
pub mod env;
mod error;
pub mod inspection_env;
pub mod iql;
pub mod maddpg;
pub mod mappo;
mod nn;
pub mod policy;
mod policy_head;
pub mod replay;
mod replay_log;
mod residual;
pub mod run;
pub mod shipped;
pub mod simple_spread;
pub mod trainer;
pub mod validation;

pub use error::{LearnError, Result};
