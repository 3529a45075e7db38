//! U0's closed loop and the fine tasks it creates: weights and priorities (section 3.3), view
//! slots, who serves a task, U0's acceptance of fine views (eq 9, 12, 16, 17), deadlines and
//! completion.

use super::*;

impl Environment {
    /// The closed loop at U0 for one screened element: update ω, create a fine task for a new
    /// suspect, give it to the detecting UAV at once if it is free, or queue it by priority.
    pub(super) fn closed_loop(&mut self, detector: usize, task: u32, element: u32, scores: &ClassScores) {
        let gi = self.offsets[task as usize] + element as usize;
        let el = &mut self.elements[gi];
        if el.class == ElementClass::Uninspected || !screening::is_suspected(scores, el.class, &self.spec.screening) {
            return;
        }
        el.suspected = true;
        if self.options.feedback {
            el.weight = feedback::updated_weight(el.weight, screening::c_coarse(scores), true);
        }
        if el.fine_task.is_some() {
            return;
        }
        let id = self.fine.len() as u32;
        el.fine_task = Some(id);
        // Without the loop no priority is known: every task ranks alike, oldest first.
        let priority = if self.options.feedback { feedback::priority(el.weight) } else { 0.0 };
        let slots = self.view_slots(task as usize, element as usize);
        self.fine.push(FineTask {
            task,
            element,
            deadline: self.step + self.spec.fine.deadline,
            priority,
            slots,
            views: Vec::new(),
            coop: Vec::new(),
            status: FineStatus::Queued,
            help_requested: false,
        });
        let u = &self.uavs[detector];
        if self.options.feedback && !u.ledger.depleted() && !matches!(u.assignment, Assignment::Fine { .. }) {
            self.assign_fine(detector, id);
        } else {
            self.queue.push(id, priority);
        }
    }

    /// The views a fine task needs: directions tilted from the element normal so that any two
    /// are at least the least view angle apart, each at a distance where a head-on-equivalent
    /// shot at the longest focal length reaches Q_th plus a margin.
    pub(super) fn view_slots(&self, task: usize, element: usize) -> Vec<ViewSlot> {
        let grid = &self.grids[task];
        let k = self.spec.fine.views_required as usize;
        let n = grid.normals[element];
        let east = grid.east[element];
        let up = n.cross(&east);
        let tilt = if k <= 1 {
            0.0
        } else {
            let sep =
                (self.spec.fine.min_view_angle_deg + SLOT_ANGLE_MARGIN_DEG).to_radians().min(std::f64::consts::PI);
            let s = (sep / 2.0).sin() / (std::f64::consts::PI / k as f64).sin();
            s.min(60f64.to_radians().sin()).asin()
        };
        let camera = &self.spec.uavs[0].camera;
        let q_target = (self.spec.fine.quality_threshold + FINE_QUALITY_MARGIN).min(1.0);
        let q_needed = (q_target / tilt.cos()).min(1.0);
        let distance = imaging::distance_for_quality(camera, camera.focal_max, q_needed);
        (0..k)
            .map(|s| {
                let a = std::f64::consts::TAU * s as f64 / k as f64;
                let dir = (n * tilt.cos() + (east * a.cos() + up * a.sin()) * tilt.sin()).normalize();
                ViewSlot { dir, distance, holder: None, done: false, attempts: 0 }
            })
            .collect()
    }

    pub(super) fn assign_fine(&mut self, i: usize, id: u32) -> bool {
        let f = &mut self.fine[id as usize];
        let Some(slot) = f.slots.iter().position(|s| !s.done && s.holder.is_none()) else {
            return false;
        };
        f.slots[slot].holder = Some(i);
        f.status = FineStatus::Active;
        if !f.coop.iter().any(|&(u, _)| u == i) {
            f.coop.push((i, 0.0)); // eq 18: joins U_coop
        }
        let u = &mut self.uavs[i];
        if let Assignment::Coarse(j) = u.assignment {
            u.suspended_coarse = Some(j);
        }
        u.assignment = Assignment::Fine { task: id, slot };
        true
    }

    /// Ends UAV i's fine work: it resumes its suspended survey, if any, or becomes idle.
    pub(super) fn release_from_fine(&mut self, i: usize) {
        let u = &mut self.uavs[i];
        u.assignment = match u.suspended_coarse.take() {
            Some(j) if !self.surveys[j].done => Assignment::Coarse(j),
            Some(j) => {
                self.surveys[j].holder = None;
                Assignment::Idle
            }
            None => Assignment::Idle,
        };
    }

    /// U0 receives a fine image with effective quality `q` (eq 9): keeps each UAV's best (eq 17),
    /// accepts it as a view if good enough and far enough from earlier views (eq 16), paying eq 20
    /// for an accepted view, and closes the task when all views are in, paying the cooperative
    /// reward (eq 21).
    pub(super) fn receive_fine_view(&mut self, i: usize, view: PendingView, q: f64) {
        let id = view.task as usize;
        let f = &self.fine[id];
        if f.status != FineStatus::Active {
            return;
        }
        let gi = self.offsets[f.task as usize] + f.element as usize;
        let weight = self.elements[gi].weight;
        // U0 screens the fine image too: it refines the identification.
        let frame = [ElementInView {
            task: f.task,
            element: f.element,
            quality: q,
            view_local: view.view_local,
            defect: self.elements[gi].defect,
        }];
        let mut scores = std::mem::take(&mut self.scores);
        let mut rng = ScreeningRng::new(self.screening_seed(i, ScreeningStage::AtU0));
        self.screener.screen(&frame, &mut rng, &mut scores);
        if let Some(s) = scores.first() {
            let s = *s;
            self.record_screening(gi, q, &s);
        }
        self.scores = scores;

        let min_angle = self.spec.fine.min_view_angle_deg.to_radians();
        let f = &mut self.fine[id];
        if let Some(entry) = f.coop.iter_mut().find(|(u, _)| *u == i) {
            entry.1 = entry.1.max(q);
        }
        let q_final = imaging::q_final(f.coop.iter().filter(|(_, b)| *b > 0.0).map(|(_, b)| *b));
        self.elements[gi].delivered_quality = q_final;
        let separated = f.views.iter().all(|v| v.dot(&view.dir).clamp(-1.0, 1.0).acos() >= min_angle - 1e-9);
        let accepted = q >= self.spec.fine.quality_threshold && separated;
        let slot = &mut f.slots[view.slot];
        if !accepted {
            slot.attempts += 1;
            return;
        }
        // Eq 20 for a view U0 keeps; a rejected or repeated shot earns nothing.
        self.r_quality[i] += reward::quality(weight, q);
        f.views.push(view.dir);
        slot.done = true;
        slot.holder = None;
        if f.views.len() >= self.spec.fine.views_required as usize {
            f.status = FineStatus::Done;
            f.help_requested = false;
            let r =
                reward::collab(f.coop.len(), self.spec.fine.max_cooperators, q_final, self.spec.fine.quality_threshold);
            let members: Vec<usize> = f.coop.iter().map(|&(u, _)| u).collect();
            for s in f.slots.iter_mut() {
                s.holder = None;
            }
            for u in members {
                self.r_collab[u] += r;
                if matches!(self.uavs[u].assignment, Assignment::Fine { task, .. } if task as usize == id) {
                    self.release_from_fine(u);
                }
            }
            return;
        }
        // The same UAV takes the next open view if there is one (no cooperation needed).
        if let Some(next) = f.slots.iter().position(|s| !s.done && s.holder.is_none()) {
            f.slots[next].holder = Some(i);
            self.uavs[i].assignment = Assignment::Fine { task: view.task, slot: next };
        } else {
            self.release_from_fine(i);
        }
    }

    pub(super) fn expire_deadlines(&mut self) {
        for id in 0..self.fine.len() {
            let f = &mut self.fine[id];
            if !matches!(f.status, FineStatus::Queued | FineStatus::Active) || self.step < f.deadline {
                continue;
            }
            f.status = FineStatus::Expired;
            f.help_requested = false;
            let holders: Vec<usize> = f.slots.iter_mut().filter_map(|s| s.holder.take()).collect();
            self.queue.remove(id as u32);
            for u in holders {
                self.release_from_fine(u);
            }
        }
    }

    /// A grounded UAV gives its work back to U0.
    pub(super) fn release_depleted(&mut self) {
        for i in 0..self.uavs.len() {
            if !self.uavs[i].ledger.depleted() {
                continue;
            }
            if let Assignment::Fine { task, slot } = self.uavs[i].assignment {
                let f = &mut self.fine[task as usize];
                f.slots[slot].holder = None;
                if f.status == FineStatus::Active && f.slots.iter().all(|s| s.holder.is_none()) {
                    f.status = FineStatus::Queued;
                    self.queue.push(task, f.priority);
                }
            }
            let u = &mut self.uavs[i];
            for j in [u.suspended_coarse.take(), if let Assignment::Coarse(j) = u.assignment { Some(j) } else { None }]
                .into_iter()
                .flatten()
            {
                self.surveys[j].holder = None;
            }
            u.assignment = Assignment::Idle;
        }
    }

    /// Idle UAVs get work: the most important queued fine task first (the closed loop serves
    /// suspected regions first), else a survey chosen by the allocation strategy.
    /// Without the closed loop, fine tasks wait until no survey is open.
    pub(super) fn allocate_idle(&mut self) {
        for i in 0..self.uavs.len() {
            if self.uavs[i].assignment != Assignment::Idle || self.uavs[i].ledger.depleted() {
                continue;
            }
            let fine_allowed = self.options.feedback || self.surveys.iter().all(|s| s.done || s.holder.is_some());
            if let Some(id) = self.queue.pop_first(|_| fine_allowed) {
                self.assign_fine(i, id);
                continue;
            }
            let p = self.uavs[i].position;
            let mut open = self
                .surveys
                .iter()
                .enumerate()
                .filter(|(_, s)| !s.done && s.holder.is_none())
                .map(|(j, _)| (j, self.grids[j].center));
            if let Some(j) = self.allocator.next_coarse(&p, &mut open) {
                self.surveys[j].holder = Some(i);
                self.uavs[i].assignment = Assignment::Coarse(j);
            }
        }
    }

    pub(super) fn check_completion(&mut self) {
        if self.completion_step.is_some() {
            return;
        }
        let surveys_done = self.surveys.iter().all(|s| s.done);
        let fine_open = self.fine.iter().any(|f| matches!(f.status, FineStatus::Queued | FineStatus::Active));
        if surveys_done && !fine_open {
            self.completion_step = Some(self.step);
        }
    }
}
