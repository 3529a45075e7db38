//! Greedy-Coop: the greedy flight rule with decentralised cooperation over the local link
//! (section 4.1's a_coop), the rule-based answer to "request assistance when a single UAV cannot
//! cover the target alone". A UAV on fine work with more open views of its own waiting offers
//! them (a_coop = 1); a UAV not on fine work takes the nearest offered view (a_coop = 2) when it is
//! idle, or when the view is close enough that the detour is short. Everything else is
//! Greedy-Fine's.

use crate::action::{Action, Coop};
use crate::observation::{AssignmentKind, LocalObservation};
use crate::policy::Policy;
use crate::policy::greedy_fine::act_one;

/// A surveying UAV takes an offered view at most this far away (metres): under three steps at
/// the presets' 15 m/s. Chosen on seeds 7000..7019 of `paper-default` among 0, 40, 80 and 150
/// (docs/experiments.md, "Greedy-Coop parameters").
pub(super) const ACCEPT_DISTANCE: f64 = 40.0;

/// The cooperative greedy rule.
#[derive(Clone, Copy, Debug, Default)]
pub struct GreedyCoop;

/// Greedy-Coop's choice for one UAV.
fn act_coop(o: &LocalObservation) -> Action {
    let mut a = act_one(o);
    if !o.active {
        return a;
    }
    a.coop = match o.assignment {
        AssignmentKind::Fine if o.pending_views > 0 => Coop::Request,
        AssignmentKind::Fine => Coop::Alone,
        AssignmentKind::Idle if o.help_request.is_some() => Coop::Accept,
        AssignmentKind::Coarse if o.help_request.is_some_and(|off| off.norm() <= ACCEPT_DISTANCE) => Coop::Accept,
        _ => Coop::Alone,
    };
    a
}

impl Policy for GreedyCoop {
    fn name(&self) -> &str {
        "greedy-coop"
    }

    fn act(&mut self, observations: &[LocalObservation], actions: &mut [Action]) {
        for (o, a) in observations.iter().zip(actions.iter_mut()) {
            *a = act_coop(o);
        }
    }
}
