//! Cooperation over the local link (eq 18): neighbours in communication range, requests for
//! help and their acceptance.

use super::*;

impl Environment {
    /// Unit directions of the views completed on the fine task of an assignment (none otherwise).
    pub(super) fn completed_views(&self, a: Assignment) -> &[Vec3] {
        match a {
            Assignment::Fine { task, .. } => &self.fine[task as usize].views,
            _ => &[],
        }
    }

    /// The UAVs within communication range of UAV `uav`: (index, position, assignment, unit
    /// directions of the views completed on its fine task). What the local link carries.
    pub fn neighbours_of(&self, uav: usize) -> Vec<(usize, Vec3, AssignmentKind, Vec<Vec3>)> {
        let Some(me) = self.uavs.get(uav) else { return Vec::new() };
        let mut out = Vec::new();
        for (k, other) in self.uavs.iter().enumerate() {
            if k == uav || (other.position - me.position).norm() > self.spec.communication_range {
                continue;
            }
            out.push((k, other.position, other.assignment.kind(), self.completed_views(other.assignment).to_vec()));
        }
        out
    }

    /// a_coop = 1: open the current fine task to helpers, if a view is still unheld.
    pub(super) fn request_help(&mut self, i: usize) {
        if let Assignment::Fine { task, .. } = self.uavs[i].assignment {
            let f = &mut self.fine[task as usize];
            if f.slots.iter().any(|s| !s.done && s.holder.is_none()) {
                f.help_requested = true;
            }
        }
    }

    /// The nearest open help request whose requester is within communication range of UAV i.
    pub(super) fn nearest_request(&self, i: usize) -> Option<(u32, Vec3)> {
        let p = self.uavs[i].position;
        let range = self.spec.communication_range;
        let mut best: Option<(f64, u32, Vec3)> = None;
        for (id, f) in self.fine.iter().enumerate() {
            if !f.help_requested || f.status != FineStatus::Active || f.coop.iter().any(|&(u, _)| u == i) {
                continue;
            }
            for &(u, _) in &f.coop {
                let d = (self.uavs[u].position - p).norm();
                if d <= range && best.is_none_or(|(bd, _, _)| d < bd) {
                    best = Some((d, id as u32, self.uavs[u].position - p));
                }
            }
        }
        best.map(|(_, id, off)| (id, off))
    }

    /// a_coop = 2: join the nearest open request in range (eq 18), pausing any survey.
    pub(super) fn accept_help(&mut self, i: usize) {
        if self.uavs[i].ledger.depleted() || matches!(self.uavs[i].assignment, Assignment::Fine { .. }) {
            return;
        }
        if let Some((id, _)) = self.nearest_request(i) {
            if self.assign_fine(i, id) {
                let f = &mut self.fine[id as usize];
                if !f.slots.iter().any(|s| !s.done && s.holder.is_none()) {
                    f.help_requested = false;
                }
            }
        }
    }
}
