//! The local state s_i(t) of every UAV (section 4.1) and the joint state S(t), with the targets
//! (viewpoint, aim) the observation reports.

use super::*;

impl Environment {
    /// The joint state S(t) for centralised critics: every local feature vector, concatenated.
    pub fn joint_state(&self, out: &mut Vec<f32>) {
        let scale = self.scale();
        out.clear();
        out.resize(self.observations.len() * crate::observation::FEATURES, 0.0);
        for (o, chunk) in self.observations.iter().zip(out.chunks_mut(crate::observation::FEATURES)) {
            o.write_features(scale, chunk);
        }
    }

    /// Where each UAV should fly next and where its gimbal aims.
    pub(super) fn refresh_targets(&mut self) {
        for i in 0..self.uavs.len() {
            let (viewpoint, aim) = match self.uavs[i].assignment {
                // Idle UAVs hold position until the mission is over, spread out and ready for
                // the next fine task, then return to base.
                Assignment::Idle if self.completion_step.is_none() => {
                    (self.uavs[i].position, self.uavs[i].position - Vec3::z())
                }
                Assignment::Idle => (self.spec.base, self.uavs[i].position - Vec3::z()),
                Assignment::Coarse(j) => {
                    let s = &self.surveys[j];
                    let p = self.uavs[i].position;
                    // The planner's route names the viewpoint; otherwise the most new elements.
                    let planned = match self.uavs[i].route.first() {
                        Some(&Stop::Viewpoint { task, viewpoint }) if task as usize == j => Some(viewpoint as usize),
                        _ => None,
                    };
                    let mut best: Option<(u32, f64, usize)> = planned.map(|k| (u32::MAX, 0.0, k));
                    for k in 0..s.viewpoints.len() {
                        if s.used[k] {
                            continue;
                        }
                        let gain = and_count(&s.coverage[k], &s.uncaptured);
                        let d = (s.viewpoints[k] - p).norm_squared();
                        if gain > 0 && best.is_none_or(|(bg, bd, _)| gain > bg || (gain == bg && d < bd)) {
                            best = Some((gain, d, k));
                        }
                    }
                    match best {
                        Some((_, _, k)) => (s.viewpoints[k], s.aims[k]),
                        None => (p, self.grids[j].center),
                    }
                }
                Assignment::Fine { task, slot } => {
                    let f = &self.fine[task as usize];
                    (self.slot_viewpoint(task, slot), self.grids[f.task as usize].point(f.element as usize))
                }
            };
            self.uavs[i].viewpoint = viewpoint;
            self.uavs[i].aim = aim;
        }
    }

    /// Builds s_i(t) for every UAV.
    pub(super) fn observe(&mut self) {
        let n = self.uavs.len();
        let coarse_progress = self.captured_inspected as f64 / self.inspected.max(1) as f64;
        let resolved = self.fine.iter().filter(|f| matches!(f.status, FineStatus::Done | FineStatus::Expired)).count();
        let fine_progress = if self.fine.is_empty() { 1.0 } else { resolved as f64 / self.fine.len() as f64 };
        let any_request = self.fine.iter().any(|f| f.help_requested);
        let budget: f64 = self.uavs.iter().map(|u| u.ledger.start).sum();
        let used: f64 = self.uavs.iter().map(|u| u.ledger.used()).sum();
        let time_fraction = f64::from(self.step) / f64::from(self.spec.horizon);
        let band_share = self.spec.bandwidth.total / (1 + self.uploaders_last_step) as f64;
        let band_available = (band_share / self.spec.bandwidth.fine_required).min(1.0);
        for i in 0..n {
            let u = &self.uavs[i];
            let p = u.position;
            let mut o = LocalObservation {
                target_offset: u.viewpoint - p,
                aim_offset: u.aim - p,
                position: p,
                base_offset: self.spec.base - p,
                energy: u.ledger.remaining,
                energy_fraction: u.ledger.remaining / u.ledger.start,
                max_speed: self.spec.uavs[i].max_speed,
                time_step: self.spec.time_step,
                min_separation: self.spec.min_separation,
                space_scale: self.scale(),
                bandwidth_available: band_available,
                fine_mode: u.fine_mode,
                active: !u.ledger.depleted(),
                coarse_progress,
                fine_progress,
                bandwidth_utilisation: self.last_utilisation,
                energy_used_fraction: used / budget,
                time_fraction,
                deadline_left: 1.0,
                views_required: self.spec.fine.views_required,
                ..Default::default()
            };
            match u.assignment {
                Assignment::Idle => {}
                Assignment::Coarse(j) => {
                    o.assignment = AssignmentKind::Coarse;
                    o.wants_fine_resolution = !self.options.screening;
                    o.priority = self.surveys[j].mean_weight;
                    o.region_offset = self.grids[j].center - p;
                    o.region_radius = self.grids[j].radius;
                }
                Assignment::Fine { task, .. } => {
                    let f = &self.fine[task as usize];
                    let grid = &self.grids[f.task as usize];
                    o.assignment = AssignmentKind::Fine;
                    o.wants_fine_resolution = true;
                    o.priority = f.priority;
                    o.deadline_left =
                        f64::from(f.deadline.saturating_sub(self.step)) / f64::from(self.spec.fine.deadline);
                    o.views_done = f.views.len() as u32;
                    o.views_required = f.slots.len() as u32;
                    o.last_view_dir = f.views.last().copied().unwrap_or_else(Vec3::zeros);
                    o.region_offset = grid.center - p;
                    o.region_radius = grid.radius;
                    o.element_normal = grid.normals[f.element as usize];
                    o.cooperators = f.coop.len() as u32;
                }
            }
            // Group 4: the nearest neighbours in range.
            let mut near: [(f64, usize); MAX_NEIGHBOURS] = [(f64::INFINITY, usize::MAX); MAX_NEIGHBOURS];
            for (k, other) in self.uavs.iter().enumerate() {
                if k == i {
                    continue;
                }
                let d = (other.position - p).norm();
                if d > self.spec.communication_range {
                    continue;
                }
                if d < near[MAX_NEIGHBOURS - 1].0 {
                    let mut at = MAX_NEIGHBOURS - 1;
                    while at > 0 && near[at - 1].0 > d {
                        near[at] = near[at - 1];
                        at -= 1;
                    }
                    near[at] = (d, k);
                }
            }
            for (slot, &(d, k)) in o.neighbours.iter_mut().zip(&near) {
                if d.is_finite() {
                    let other = &self.uavs[k];
                    *slot = Neighbour {
                        present: true,
                        offset: other.position - p,
                        assignment: other.assignment.kind(),
                        views_done: self.completed_views(other.assignment).len() as u32,
                    };
                }
            }
            if any_request {
                o.help_request = self.nearest_request(i).map(|(_, _, off)| off);
            }
            o.pending_views = self.pending_views(i);
            if o.pending_views > 0 && self.service() == FineService::Detector {
                o.own_alternative = self.nearest_own_slot(i).map(|(_, id, k)| self.slot_viewpoint(id, k) - p);
            }
            o.exposing = self.uavs[i].exposure.is_some();
            self.observations[i] = o;
        }
    }
}
