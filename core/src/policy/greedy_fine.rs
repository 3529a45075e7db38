//! Greedy-Fine (section 5.3): fly straight to the nearest best viewpoint of the current task,
//! shoot, and if the image is not good enough move closer and shoot again. No cooperation.

use crate::action::{Action, Coop, Shoot};
use crate::mission::Vec3;
use crate::observation::{AssignmentKind, LocalObservation};
use crate::policy::{Policy, steer};

/// The greedy baseline.
#[derive(Clone, Copy, Debug, Default)]
pub struct GreedyFine;

/// An idle UAV goes where U0 sends it (hold position during the mission, the base after),
/// but first backs away from any neighbour closer than twice the separation, so it never parks
/// on a working UAV's viewpoint.
fn idle_movement(o: &LocalObservation) -> Vec3 {
    let crowd = 2.0 * o.min_separation;
    let away: Vec3 = o
        .neighbours
        .iter()
        .filter(|n| n.present && n.offset.norm() < crowd)
        .map(|n| -n.offset.try_normalize(1e-9).unwrap_or_else(Vec3::z))
        .sum();
    if away.norm() > 1e-9 { away.normalize() * o.max_speed } else { steer(o, o.target_offset) }
}

/// Greedy-Fine's choice for one UAV.
fn act_one(o: &LocalObservation) -> Action {
    if !o.active {
        return Action::default();
    }
    if o.assignment == AssignmentKind::Idle {
        return Action { movement: idle_movement(o), ..Default::default() };
    }
    let arrived = o.landed();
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
