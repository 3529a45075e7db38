//! Helpers shared by the core integration tests.

use kestrel_core::action::{Action, Coop};
use kestrel_core::observation::{AssignmentKind, LocalObservation};
use kestrel_core::policy::{GreedyFine, Policy};

/// Greedy-Fine flight, but UAVs on a fine task offer their open views (a_coop = 1) and the
/// others take any offer (a_coop = 2).
pub(crate) struct Cooperative;

impl Policy for Cooperative {
    fn name(&self) -> &str {
        "cooperative-test"
    }
    fn act(&mut self, observations: &[LocalObservation], actions: &mut [Action]) {
        GreedyFine.act(observations, actions);
        for (o, a) in observations.iter().zip(actions.iter_mut()) {
            a.coop = if o.assignment == AssignmentKind::Fine { Coop::Request } else { Coop::Accept };
        }
    }
}
