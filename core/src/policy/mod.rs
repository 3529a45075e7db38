//! Policies: a policy maps every UAV's local observation to its composite action. Rule-based
//! ones live here, one per file; learned ones (MADDPG-Fine, IQL, Centralized-DDPG) live in
//! kestrel-learn behind the same trait.

mod greedy_coop;
mod greedy_fine;
mod steering;

pub use greedy_coop::GreedyCoop;
pub use greedy_fine::GreedyFine;
pub use steering::steer;

use crate::action::Action;
use crate::observation::LocalObservation;

/// Decentralised execution: each action may depend only on that UAV's own observation.
pub trait Policy: Send {
    /// Short name for tables and files, e.g. `greedy-fine`.
    fn name(&self) -> &str;
    /// Chooses `actions[i]` from `observations[i]` for every UAV.
    fn act(&mut self, observations: &[LocalObservation], actions: &mut [Action]);
}
