//! kestrel-learn: multi-agent reinforcement learning for Kestrel.
//!
//! # Layout
//!
//! - [`simple_spread`]: a port of PettingZoo/MPE2 `simple_spread_v3`, equal to the Python
//!   environment step for step, the peer environment the learners are proven on.
//!
//! The learners themselves (MADDPG-Fine, IQL, Centralized-DDPG) are the MADDPG issue's work.

pub mod simple_spread;
