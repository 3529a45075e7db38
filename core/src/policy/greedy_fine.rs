//! The greedy flight rule every rule-based method flies (section 5.3's Greedy-Fine; the methods
//! differ in who serves which fine task, `EnvOptions::service`): fly straight to the current
//! viewpoint, shoot in the step the move lands on it, and if U0 finds the image not good enough,
//! fly to the closer viewpoint it sets and shoot again. No cooperation.

use crate::action::{Action, Coop, Shoot};
use crate::observation::{AssignmentKind, LocalObservation};
use crate::policy::{Policy, steer};
use crate::vector::Vec3;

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
pub(super) fn act_one(o: &LocalObservation) -> Action {
    if !o.active {
        return Action::default();
    }
    if o.assignment == AssignmentKind::Idle {
        return Action { movement: idle_movement(o), ..Default::default() };
    }
    let movement = if o.landed() { Vec3::zeros() } else { steer(o, o.target_offset) };
    // A step moves, then captures: a move that lands on the viewpoint shoots in the same step.
    let dt = if o.time_step > 0.0 { o.time_step } else { 1.0 };
    let lands = (o.target_offset - movement * dt).norm() <= 1e-6;
    let shoot = if o.fine_mode != o.wants_fine_resolution {
        Shoot::AdjustResolution
    } else if lands {
        Shoot::Capture
    } else {
        Shoot::None
    };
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
