//! Greedy-Fine (section 5.3): fly straight to the nearest best viewpoint of the current task,
//! shoot, and if the image is not good enough move closer and shoot again. No cooperation.

use crate::action::{Action, Coop, Shoot};
use crate::observation::{AssignmentKind, LocalObservation};
use crate::policy::{Policy, steer};

/// The greedy baseline.
#[derive(Clone, Copy, Debug, Default)]
pub struct GreedyFine;

/// Greedy-Fine's choice for one UAV.
fn act_one(o: &LocalObservation) -> Action {
    if !o.active {
        return Action::default();
    }
    if o.assignment == AssignmentKind::Idle {
        return Action { movement: steer(o, o.base_offset), ..Default::default() };
    }
    let arrived = o.target_offset.norm() <= 1e-6;
    let shoot = if o.fine_mode != o.wants_fine_resolution {
        Shoot::AdjustResolution
    } else if arrived {
        Shoot::Capture
    } else {
        Shoot::None
    };
    let movement = if arrived { Default::default() } else { steer(o, o.target_offset) };
    Action { shoot, coop: Coop::Alone, movement }
}

impl Policy for GreedyFine {
    fn name(&self) -> &str {
        "greedy-fine"
    }

    fn act(&mut self, observations: &[LocalObservation], actions: &mut [Action]) {
        for (o, a) in observations.iter().zip(actions.iter_mut()) {
            *a = act_one(o);
        }
    }
}
