//! A sequential single-item auction (SSI) over fine-task view slots: the classical multi-robot
//! task-allocation planner that stands beside the learned policies as the strongest hand-written
//! rival. U0 runs it whenever the set of open view slots changes (a suspect arrives, a
//! view is accepted, a task expires, a UAV is grounded), so the plan is re-made as suspects arrive.
//!
//! It follows the SSI auctions of Lagoudakis et al., "Auction-Based Multi-Robot Routing" (RSS 2005)
//! and Koenig, Tovey, Lagoudakis et al., "The Power of Sequential Single-Item Auctions for Agent
//! Coordination" (AAAI 2006): in each round every bidder bids, for every unallocated item, the cost
//! of its path with the item inserted at the best place, and the lowest bid over all items wins one
//! item; rounds repeat until every item is allocated. U0 bids MiniSum costs (the time an insertion
//! adds to the bidder's path), ties broken by the bidder's finishing time; MiniMax and MiniAve bids
//! finished missions later (docs/model.md, "The auction planner"). Items whose deadline no
//! insertion can meet are allocated last, by the same rule without deadlines, so they are still
//! tried.

use crate::vector::Vec3;

/// One UAV as a bidder.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Bidder {
    /// Where its path starts: its position, or the viewpoint of the slot it is flying to now.
    pub start: Vec3,
    /// Seconds until it is at `start` and free (0, or the time to finish its current slot).
    pub ready_in: f64,
    /// Its speed limit.
    pub speed: f64,
    /// The items it has won, in the order it will serve them (indices into the item list).
    pub plan: Vec<usize>,
}

/// One view slot to allocate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Item {
    /// The viewpoint to fly to.
    pub position: Vec3,
    /// Seconds from now by which the view must be taken (its task's deadline).
    pub deadline: f64,
    /// Seconds spent at the viewpoint (the shot).
    pub service: f64,
}

/// The cost of `bidder` serving `plan`: (finishing time, sum of the times at which each item is
/// served), or `None` if an item misses its deadline and `deadlines` is set.
fn path_cost(bidder: &Bidder, plan: &[usize], items: &[Item], deadlines: bool) -> Option<(f64, f64)> {
    let speed = bidder.speed.max(1e-9);
    let mut t = bidder.ready_in;
    let mut latency = 0.0;
    let mut at = bidder.start;
    for &k in plan {
        let item = &items[k];
        t += (item.position - at).norm() / speed;
        if deadlines && t > item.deadline {
            return None;
        }
        t += item.service;
        latency += t;
        at = item.position;
    }
    Some((t, latency))
}

/// The cheapest place to insert `item` into `bidder`'s plan: (position, finishing time, added
/// cost), where the cost is what [`Objective`] weighs.
fn best_insertion(
    bidder: &Bidder,
    item: usize,
    items: &[Item],
    deadlines: bool,
    objective: Objective,
) -> Option<(usize, f64, f64)> {
    let (before_t, before_l) = path_cost(bidder, &bidder.plan, items, false)?;
    let mut best: Option<(usize, f64, f64)> = None;
    let mut trial = Vec::with_capacity(bidder.plan.len() + 1);
    for at in 0..=bidder.plan.len() {
        trial.clear();
        trial.extend_from_slice(&bidder.plan[..at]);
        trial.push(item);
        trial.extend_from_slice(&bidder.plan[at..]);
        if let Some((t, l)) = path_cost(bidder, &trial, items, deadlines) {
            let added = match objective {
                Objective::MiniSum => t - before_t,
                Objective::MiniMax => t,
                Objective::MiniAve => l - before_l,
            };
            if best.is_none_or(|(_, bt, ba)| (added, t) < (ba, bt)) {
                best = Some((at, t, added));
            }
        }
    }
    best
}

/// What a bid weighs (Lagoudakis et al. 2005). The auction bids MiniSum; MiniMax and MiniAve are the
/// alternatives docs/model.md measured against it, kept with the test that pins each.
#[cfg_attr(not(test), allow(dead_code))]
#[allow(clippy::enum_variant_names, reason = "the literature's names for the three bids")]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Objective {
    /// The time the item adds to the bidder's path.
    MiniSum,
    /// The bidder's finishing time with the item.
    MiniMax,
    /// The increase of the sum of the times at which the bidder's items are served.
    MiniAve,
}

/// Allocates every item to one bidder, appending to the bidders' plans (which may already hold
/// items won earlier). Deterministic: ties go to the lower item, then the lower bidder index.
pub(crate) fn allocate(bidders: &mut [Bidder], items: &[Item], objective: Objective) {
    if bidders.is_empty() {
        return;
    }
    let mut open: Vec<usize> = (0..items.len()).filter(|k| !bidders.iter().any(|b| b.plan.contains(k))).collect();
    for deadlines in [true, false] {
        loop {
            // (added cost, finishing time, item, bidder, insertion point)
            let mut best: Option<(f64, f64, usize, usize, usize)> = None;
            for &k in &open {
                for (b, bidder) in bidders.iter().enumerate() {
                    let Some((at, t, added)) = best_insertion(bidder, k, items, deadlines, objective) else { continue };
                    if best.is_none_or(|w| (added, t) < (w.0, w.1)) {
                        best = Some((added, t, k, b, at));
                    }
                }
            }
            let Some((_, _, k, b, at)) = best else { break };
            bidders[b].plan.insert(at, k);
            open.retain(|&x| x != k);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bidder(x: f64) -> Bidder {
        Bidder { start: Vec3::new(x, 0.0, 0.0), ready_in: 0.0, speed: 1.0, plan: Vec::new() }
    }

    fn item(x: f64) -> Item {
        Item { position: Vec3::new(x, 0.0, 0.0), deadline: f64::INFINITY, service: 1.0 }
    }

    #[test]
    fn each_item_goes_to_the_bidder_that_finishes_it_soonest() {
        let mut bidders = vec![bidder(0.0), bidder(100.0)];
        let items = [item(10.0), item(90.0), item(20.0)];
        allocate(&mut bidders, &items, Objective::MiniSum);
        assert_eq!(bidders[0].plan, vec![0, 2]);
        assert_eq!(bidders[1].plan, vec![1]);
    }

    #[test]
    fn a_cluster_stays_with_the_bidder_next_to_it_and_is_served_in_path_order() {
        // Bidder 1 is far: the cluster costs it more than bidder 0's short hops between items.
        let mut bidders = vec![bidder(0.0), bidder(-300.0)];
        let items = [item(103.0), item(101.0), item(100.0), item(102.0)];
        allocate(&mut bidders, &items, Objective::MiniSum);
        assert_eq!(bidders[0].plan, vec![2, 1, 3, 0]);
        assert!(bidders[1].plan.is_empty());
    }

    #[test]
    fn the_objectives_weigh_what_they_say() {
        // Bidder 0 is busy for 50 s but next to the item; bidder 1 is free 25 m away.
        let mut busy = bidder(0.0);
        busy.ready_in = 50.0;
        let won_by = |objective| {
            let mut bidders = vec![busy.clone(), bidder(30.0)];
            allocate(&mut bidders, &[item(5.0)], objective);
            bidders.iter().position(|b| !b.plan.is_empty())
        };
        assert_eq!(won_by(Objective::MiniSum), Some(0), "5 m added beats 25 m");
        assert_eq!(won_by(Objective::MiniMax), Some(1), "done at 26 s beats done at 56 s");
        assert_eq!(won_by(Objective::MiniAve), Some(1), "served at 26 s beats served at 56 s");
    }

    #[test]
    fn a_deadline_sends_the_item_to_whoever_can_meet_it() {
        let mut bidders = vec![bidder(0.0), bidder(50.0)];
        bidders[0].plan.push(0);
        // Bidder 0 already holds a far item; the urgent one near it cannot wait for that.
        let items = [item(-40.0), Item { deadline: 20.0, ..item(40.0) }];
        allocate(&mut bidders, &items, Objective::MiniSum);
        assert_eq!(bidders[1].plan, vec![1]);
        assert_eq!(bidders[0].plan, vec![0]);
    }

    #[test]
    fn items_no_one_can_reach_in_time_are_still_allocated() {
        let mut bidders = vec![bidder(0.0)];
        let items = [Item { deadline: 1.0, ..item(500.0) }];
        allocate(&mut bidders, &items, Objective::MiniSum);
        assert_eq!(bidders[0].plan, vec![0]);
    }
}
