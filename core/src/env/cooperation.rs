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

    /// The fine tasks UAV i may offer: the one it flies and, under the detector service, the
    /// suspects it keeps.
    fn offerable(&self, i: usize) -> Vec<u32> {
        let u = &self.uavs[i];
        let mut ids = u.own.clone();
        if let Assignment::Fine { task, .. } = u.assignment {
            if !ids.contains(&task) {
                ids.push(task);
            }
        }
        ids.retain(|&id| {
            let f = &self.fine[id as usize];
            matches!(f.status, FineStatus::Queued | FineStatus::Active)
        });
        ids
    }

    /// Open view slots UAV i keeps and is not flying now: its backlog (the observation's
    /// `pending_views`).
    pub(super) fn pending_views(&self, i: usize) -> u32 {
        let u = &self.uavs[i];
        let current = match u.assignment {
            Assignment::Fine { task, .. } if !u.own.contains(&task) => Some(task),
            _ => None,
        };
        // Every step, for every UAV: no allocation (`offerable` builds a list).
        u.own
            .iter()
            .chain(current.as_ref())
            .map(|&id| {
                let f = &self.fine[id as usize];
                if matches!(f.status, FineStatus::Queued | FineStatus::Active) {
                    f.slots.iter().filter(|s| !s.done && s.holder.is_none()).count() as u32
                } else {
                    0
                }
            })
            .sum()
    }

    /// a_coop = 1: offer neighbours the open, unheld view slots of every fine task UAV i may
    /// offer. U0 relays the offer to the UAVs within communication range of i; it stands until
    /// its slots are taken or the task ends.
    pub(super) fn request_help(&mut self, i: usize) {
        for id in self.offerable(i) {
            let f = &mut self.fine[id as usize];
            if f.slots.iter().any(|s| !s.done && s.holder.is_none()) {
                f.help_requested = true;
                f.offered_by = Some(i);
            }
        }
    }

    /// The nearest offered view slot (task, slot, offset to its viewpoint) whose offering UAV
    /// is within communication range of UAV i; i's own offers do not count.
    pub(super) fn nearest_request(&self, i: usize) -> Option<(u32, usize, Vec3)> {
        let p = self.uavs[i].position;
        let range = self.spec.communication_range;
        let mut best: Option<(f64, u32, usize, Vec3)> = None;
        for (id, f) in self.fine.iter().enumerate() {
            if !f.help_requested || !matches!(f.status, FineStatus::Queued | FineStatus::Active) {
                continue;
            }
            let Some(r) = f.offered_by.filter(|&r| r != i) else { continue };
            if (self.uavs[r].position - p).norm() > range {
                continue;
            }
            for (k, s) in f.slots.iter().enumerate() {
                if s.done || s.holder.is_some() {
                    continue;
                }
                let off = self.slot_viewpoint(id as u32, k) - p;
                let d = off.norm();
                if best.is_none_or(|(bd, ..)| d < bd) {
                    best = Some((d, id as u32, k, off));
                }
            }
        }
        best.map(|(_, id, k, off)| (id, k, off))
    }

    /// a_coop = 2: take the nearest offered slot in range (joining U_coop, eq 18), pausing any
    /// survey. The first helper of a task fixes when its offering UAV alone would have finished
    /// it, which decides eq 21.
    pub(super) fn accept_help(&mut self, i: usize) {
        if self.uavs[i].ledger.depleted() || matches!(self.uavs[i].assignment, Assignment::Fine { .. }) {
            return;
        }
        let Some((id, k, _)) = self.nearest_request(i) else { return };
        if self.fine[id as usize].solo_finish.is_none() {
            let owner = self.fine[id as usize].offered_by.unwrap_or(i);
            self.fine[id as usize].solo_finish = Some(self.solo_finish(owner, id));
        }
        self.assign_slot(i, id, k);
        let f = &mut self.fine[id as usize];
        if !f.slots.iter().any(|s| !s.done && s.holder.is_none()) {
            f.help_requested = false;
        }
    }

    /// The step by which UAV `owner` alone would have taken every open view of fine task `id`:
    /// it finishes the view it flies now, then flies the open ones nearest first at its speed
    /// limit, holding still `hover_steps` on each.
    fn solo_finish(&self, owner: usize, id: u32) -> u32 {
        let dt = self.spec.time_step.max(1e-9);
        let speed = (self.spec.uavs[owner].max_speed * dt).max(1e-9);
        let hover = f64::from(self.spec.fine.hover_steps.max(1));
        let u = &self.uavs[owner];
        let (mut at, mut steps) = match u.assignment {
            Assignment::Fine { task, slot } => {
                let vp = self.slot_viewpoint(task, slot);
                let left = u.exposure.map_or(hover, |x| f64::from(x.steps_left));
                (vp, ((vp - u.position).norm() / speed).ceil() + left)
            }
            _ => (u.position, 0.0),
        };
        let mut open: Vec<Vec3> = self.fine[id as usize]
            .slots
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.done && s.holder.is_none())
            .map(|(k, _)| self.slot_viewpoint(id, k))
            .collect();
        while !open.is_empty() {
            let (k, d) = open
                .iter()
                .enumerate()
                .map(|(k, v)| (k, (v - at).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, 0.0));
            steps += (d / speed).ceil() + hover;
            at = open.swap_remove(k);
        }
        self.step + steps as u32
    }
}
