//! The closed loop at U0 (sections 1 and 3.3), as pure logic the simulator and the server share:
//! a screening result raises a suspected element's importance weight, a suspected element becomes
//! a fine task, and fine tasks wait in a queue ordered by priority so later allocation serves the
//! most suspicious regions first.

/// The weight after a screening result: a suspected element's weight rises towards 1 in
/// proportion to the confidence, ω' = ω + (1 - ω) · c_coarse; others keep theirs. Bounded in
/// [0, 1], monotone in both ω and c, and 0 stays 0 (uninspected elements never rise).
pub(crate) fn updated_weight(weight: f64, c_coarse: f64, suspected: bool) -> f64 {
    if !suspected || weight <= 0.0 {
        return weight;
    }
    (weight + (1.0 - weight) * c_coarse.clamp(0.0, 1.0)).clamp(0.0, 1.0)
}

/// Queue priority of a fine task: its updated weight.
pub(crate) fn priority(updated_weight: f64) -> f64 {
    updated_weight
}

/// Fine tasks waiting for a UAV, highest priority first, first come first served among equals.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct FineQueue {
    /// (priority, arrival number, task id), kept sorted best first.
    entries: Vec<(f64, u64, u32)>,
    /// Arrival counter for ties.
    arrivals: u64,
}

impl FineQueue {
    /// Inserts task `id` at its place by priority.
    pub(crate) fn push(&mut self, id: u32, priority: f64) {
        let seq = self.arrivals;
        self.arrivals += 1;
        let at = self.entries.partition_point(|&(p, s, _)| p > priority || (p == priority && s < seq));
        self.entries.insert(at, (priority, seq, id));
    }

    /// Removes and returns the best task that `keep` accepts, dropping none of the others.
    pub(crate) fn pop_first(&mut self, mut keep: impl FnMut(u32) -> bool) -> Option<u32> {
        let at = self.entries.iter().position(|&(_, _, id)| keep(id))?;
        Some(self.entries.remove(at).2)
    }

    /// Removes task `id` wherever it is.
    pub(crate) fn remove(&mut self, id: u32) {
        self.entries.retain(|&(_, _, i)| i != id);
    }

    /// Task ids in service order.
    pub(crate) fn ids(&self) -> impl Iterator<Item = u32> + '_ {
        self.entries.iter().map(|&(_, _, id)| id)
    }

    /// Empties the queue.
    pub(crate) fn clear(&mut self) {
        self.entries.clear();
        self.arrivals = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn queue_serves_highest_priority_first_and_ties_in_arrival_order() {
        let mut q = FineQueue::default();
        q.push(1, 0.5);
        q.push(2, 0.9);
        q.push(3, 0.5);
        q.push(4, 0.7);
        assert_eq!(q.ids().collect::<Vec<_>>(), vec![2, 4, 1, 3]);
        assert_eq!(q.pop_first(|id| id != 2), Some(4));
        q.remove(1);
        assert_eq!(q.ids().collect::<Vec<_>>(), vec![2, 3]);
    }

    proptest! {
        #[test]
        fn updated_weight_stays_in_unit_interval_and_never_falls(w in 0.0f64..=1.0, c in -1.0f64..2.0, s: bool) {
            let u = updated_weight(w, c, s);
            prop_assert!((0.0..=1.0).contains(&u));
            prop_assert!(u >= w);
            if !s || w == 0.0 { prop_assert_eq!(u, w); }
        }
    }
}
