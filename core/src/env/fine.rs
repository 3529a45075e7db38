//! U0's closed loop and the fine tasks it creates: weights and priorities (section 3.3), view
//! slots, who serves a task, U0's acceptance of fine views (eq 9, 12, 16, 17), deadlines and
//! completion.

use super::*;

/// How much nearer (metres) another of its own open slots must be before a UAV flying to one
/// serves that one instead ([`Environment::follow_own_choice`]): a move deflected by the
/// separation rule or a retaken slot moved closer does not flip its choice back and forth.
const SWITCH_MARGIN: f64 = 1.0;

impl Environment {
    /// The closed loop at U0 for one screened element: update ω, create a fine task for a new
    /// suspect and hand it on as the [`FineService`] says: to the detecting UAV at once if it is
    /// free, else U0's queue by priority (`U0Queue`); to the detector's own list (`Detector`); or
    /// to the next auction (`Auction`). Without the loop it always waits in the queue.
    pub(super) fn closed_loop(&mut self, detector: usize, task: u32, element: u32, scores: &ClassScores) {
        let gi = self.offsets[task as usize] + element as usize;
        // With foresight the fine tasks are known: screening only starts their deadlines.
        let foreseen = self.reveal_known(detector, gi);
        let el = &mut self.elements[gi];
        if el.class == ElementClass::Uninspected || !screening::is_suspected(scores, el.class, &self.spec.screening) {
            return;
        }
        el.suspected = true;
        if self.options.feedback {
            el.weight = feedback::updated_weight(el.weight, screening::c_coarse(scores), true);
        }
        if el.fine_task.is_some() || foreseen {
            return;
        }
        let id = self.fine.len() as u32;
        el.fine_task = Some(id);
        // Without the loop no priority is known: every task ranks alike, oldest first.
        let priority = if self.options.feedback { feedback::priority(el.weight) } else { 0.0 };
        // A suspect that looks like a crack (directional) needs more angles.
        let fs = &self.spec.fine;
        let views = if fs.directional_views > 0 && screening::top_class(scores) == DefectClass::Crack {
            fs.directional_views
        } else {
            fs.views_required
        };
        let slots = self.view_slots(task as usize, element as usize, views as usize);
        self.fine.push(FineTask::new(task, element, detector, self.step + self.spec.fine.deadline, priority, slots));
        let u = &self.uavs[detector];
        let active = !u.ledger.depleted();
        match self.service() {
            _ if !self.options.feedback => self.queue.push(id, priority),
            FineService::U0Queue if active && !matches!(u.assignment, Assignment::Fine { .. }) => {
                self.assign_fine(detector, id);
            }
            FineService::U0Queue => self.queue.push(id, priority),
            // A grounded detector's suspect is adopted by the nearest active UAV (`serve_fine`).
            FineService::Detector if active => self.uavs[detector].own.push(id),
            FineService::Detector => {}
            FineService::Auction | FineService::Planner => self.replan = true,
        }
    }

    /// The views a fine task needs: directions tilted from the element normal so that any two
    /// are at least the least view angle apart, each at a distance where a head-on-equivalent
    /// shot at the longest focal length reaches Q_th plus a margin.
    pub(super) fn view_slots(&self, task: usize, element: usize, k: usize) -> Vec<ViewSlot> {
        let grid = &self.grids[task];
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

    /// Who serves fine tasks: the options' [`FineService`], except that without the closed loop
    /// (the no-feedback ablation) U0's queue, unranked, serves every one.
    pub(super) fn service(&self) -> FineService {
        if self.options.feedback { self.options.service } else { FineService::U0Queue }
    }

    /// UAV i takes the first open view slot of fine task `id`; false if none is open.
    pub(super) fn assign_fine(&mut self, i: usize, id: u32) -> bool {
        let Some(slot) = self.fine[id as usize].slots.iter().position(|s| !s.done && s.holder.is_none()) else {
            return false;
        };
        self.assign_slot(i, id, slot);
        true
    }

    /// UAV i takes view slot `slot` of fine task `id` (joining U_coop, eq 18), pausing any survey.
    pub(super) fn assign_slot(&mut self, i: usize, id: u32, slot: usize) {
        let f = &mut self.fine[id as usize];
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
    }

    /// Where a view slot is shot from: along its direction at its distance, moved closer after each
    /// failed attempt (the retake rule: "adjusts its position and repeats imaging"), never inside
    /// the object's keep-out sphere and never outside the space.
    pub(super) fn slot_viewpoint(&self, task: u32, slot: usize) -> Vec3 {
        let f = &self.fine[task as usize];
        let grid = &self.grids[f.task as usize];
        let point = grid.point(f.element as usize);
        let s = &f.slots[slot];
        let d = (s.distance * RETRY_CLOSER.powi(s.attempts as i32)).max(self.spec.min_separation);
        let mut vp = point + s.dir * d;
        let r = grid.radius + self.spec.min_separation;
        let from_center = vp - grid.center;
        if from_center.norm() < r {
            vp = grid.center + from_center.normalize() * r;
        }
        self.clamp_to_space(vp)
    }

    /// The open view slots of fine task `id` (not done, not held), if the task is still open.
    fn open_slots(&self, id: u32) -> impl Iterator<Item = usize> + '_ {
        let f = &self.fine[id as usize];
        let open = matches!(f.status, FineStatus::Queued | FineStatus::Active);
        f.slots.iter().enumerate().filter(move |(_, s)| open && !s.done && s.holder.is_none()).map(|(k, _)| k)
    }

    /// Whether UAV i can take fine work now: active and not on a fine task.
    pub(super) fn free_for_fine(&self, i: usize) -> bool {
        let u = &self.uavs[i];
        !u.ledger.depleted() && !matches!(u.assignment, Assignment::Fine { .. })
    }

    /// Hands fine work to every active UAV not on a fine task, as the [`FineService`] says:
    /// the nearest open slot of its own suspects (`Detector`), or the next slot of its auction
    /// plan, re-running the auction first if the open slots changed (`Auction`). `U0Queue` hands
    /// work out in [`Environment::allocate_idle`] and in the closed loop.
    pub(super) fn serve_fine(&mut self) {
        match self.service() {
            FineService::U0Queue => {}
            FineService::Detector => {
                self.adopt_orphans();
                for i in 0..self.uavs.len() {
                    if !self.free_for_fine(i) {
                        continue;
                    }
                    let mut own = std::mem::take(&mut self.uavs[i].own);
                    own.retain(|&id| matches!(self.fine[id as usize].status, FineStatus::Queued | FineStatus::Active));
                    self.uavs[i].own = own;
                    if let Some((_, id, k)) = self.nearest_own_slot(i) {
                        self.assign_slot(i, id, k);
                    }
                }
            }
            FineService::Planner => self.serve_planned(),
            FineService::Auction => {
                if self.replan {
                    self.run_auction();
                }
                for i in 0..self.uavs.len() {
                    if !self.free_for_fine(i) {
                        continue;
                    }
                    let mut plan = std::mem::take(&mut self.uavs[i].plan);
                    plan.retain(|&(id, k)| self.open_slots(id).any(|o| o == k));
                    if !plan.is_empty() {
                        let (id, k) = plan.remove(0);
                        self.assign_slot(i, id, k);
                    }
                    self.uavs[i].plan = plan;
                }
            }
        }
    }

    /// The open, unheld view slot of the fine tasks UAV i keeps whose viewpoint is nearest to it:
    /// (squared distance, task, slot).
    pub(super) fn nearest_own_slot(&self, i: usize) -> Option<(f64, u32, usize)> {
        let p = self.uavs[i].position;
        let mut best: Option<(f64, u32, usize)> = None;
        for &id in &self.uavs[i].own {
            for k in self.open_slots(id) {
                let d = (self.slot_viewpoint(id, k) - p).norm_squared();
                if best.is_none_or(|(bd, _, _)| d < bd) {
                    best = Some((d, id, k));
                }
            }
        }
        best
    }

    /// Detector service: which of its own fine tasks a UAV serves next is its actor's choice,
    /// made by where it flies (section 4.1's a_move). A UAV flying to a slot of its own work that
    /// did not approach it this step and has come nearer (by [`SWITCH_MARGIN`]) to another open
    /// slot it keeps serves that one instead; the observation's `own_alternative` says where that
    /// slot is. The greedy rules always approach their target, so they never switch.
    pub(super) fn follow_own_choice(&mut self) {
        if self.service() != FineService::Detector {
            return;
        }
        for i in 0..self.uavs.len() {
            let u = &self.uavs[i];
            let Assignment::Fine { task, slot } = u.assignment else { continue };
            // A slot taken from a neighbour's offer is a commitment; so is an exposure.
            if u.exposure.is_some() || u.ledger.depleted() || !u.own.contains(&task) {
                continue;
            }
            let target = self.slot_viewpoint(task, slot);
            let current = (target - u.position).norm();
            // A UAV that flew toward its target (`current` holds positions before the move) kept
            // its choice, even where a detour round the object brought another slot nearer.
            if current < (target - self.current[i]).norm() - 1e-9 {
                continue;
            }
            if let Some((d2, id, k)) = self.nearest_own_slot(i) {
                if d2.sqrt() + SWITCH_MARGIN < current {
                    self.fine[task as usize].slots[slot].holder = None;
                    self.assign_slot(i, id, k);
                    // It may shoot the new slot in this step: point the camera there now.
                    let f = &self.fine[id as usize];
                    self.uavs[i].aim = self.grids[f.task as usize].point(f.element as usize);
                    self.uavs[i].viewpoint = self.slot_viewpoint(id, k);
                }
            }
        }
    }

    /// Detector service: an open task nobody keeps and nobody flies (its detector was grounded,
    /// or a mission resumed from a snapshot older than the service) is handed by U0 to the
    /// active UAV nearest its element, which keeps it as its own.
    fn adopt_orphans(&mut self) {
        for id in 0..self.fine.len() as u32 {
            let f = &self.fine[id as usize];
            let open = matches!(f.status, FineStatus::Queued | FineStatus::Active);
            let flown = f.slots.iter().any(|s| s.holder.is_some());
            if !open || flown || self.open_slots(id).next().is_none() {
                continue;
            }
            if self.uavs.iter().any(|u| !u.ledger.depleted() && u.own.contains(&id)) {
                continue;
            }
            let point = self.grids[f.task as usize].point(f.element as usize);
            let nearest = (0..self.uavs.len()).filter(|&i| !self.uavs[i].ledger.depleted()).min_by(|&a, &b| {
                let d = |i: usize| (self.uavs[i].position - point).norm_squared();
                d(a).total_cmp(&d(b))
            });
            if let Some(i) = nearest {
                self.uavs[i].own.push(id);
            }
        }
    }

    /// The sequential single-item auction over every open view slot ([`crate::auction`]): each
    /// active UAV bids from where it will be free (its position, or the end of the slot it flies
    /// to now), at its speed limit, holding still `hover_steps` per shot; a slot must be shot before its task's
    /// deadline. Each UAV's plan is replaced by what it wins.
    pub(super) fn run_auction(&mut self) {
        self.replan = false;
        let dt = self.spec.time_step;
        let shot = dt * f64::from(self.spec.fine.hover_steps.max(1));
        let mut items = Vec::new();
        let mut keys = Vec::new();
        for id in 0..self.fine.len() as u32 {
            let deadline = f64::from(self.fine[id as usize].deadline.saturating_sub(self.step)) * dt;
            for k in self.open_slots(id) {
                items.push(auction::Item { position: self.slot_viewpoint(id, k), deadline, service: shot });
                keys.push((id, k));
            }
        }
        let mut bidders = Vec::new();
        let mut who = Vec::new();
        for (i, u) in self.uavs.iter().enumerate() {
            if u.ledger.depleted() {
                continue;
            }
            let speed = self.spec.uavs[i].max_speed;
            let (start, ready_in) = match u.assignment {
                Assignment::Fine { task, slot } => {
                    let vp = self.slot_viewpoint(task, slot);
                    let left = u.exposure.map_or(shot, |x| f64::from(x.steps_left) * dt);
                    (vp, (vp - u.position).norm() / speed.max(1e-9) + left)
                }
                _ => (u.position, 0.0),
            };
            bidders.push(auction::Bidder { start, ready_in, speed, plan: Vec::new() });
            who.push(i);
        }
        auction::allocate(&mut bidders, &items, auction::Objective::MiniSum);
        for u in self.uavs.iter_mut() {
            u.plan.clear();
        }
        for (b, &i) in bidders.iter().zip(&who) {
            self.uavs[i].plan = b.plan.iter().map(|&k| keys[k]).collect();
        }
    }

    /// Ends UAV i's fine work: it resumes its suspended survey, if any, or becomes idle.
    pub(super) fn release_from_fine(&mut self, i: usize) {
        let u = &mut self.uavs[i];
        u.exposure = None;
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
        let seed = self.screening_seed(i, ScreeningStage::AtU0);
        let mut rng = ScreeningRng::new(seed);
        self.screener.screen(&frame, &mut rng, &mut scores);
        if let Some(s) = scores.first() {
            let s = *s;
            self.record_screening(gi, q, &s);
        }
        self.scores = scores;

        let min_angle = self.spec.fine.min_view_angle_deg.to_radians();
        let service = self.service();
        let f = &mut self.fine[id];
        if let Some(entry) = f.coop.iter_mut().find(|(u, _)| *u == i) {
            entry.1 = entry.1.max(q);
        }
        let q_final = imaging::q_final(f.coop.iter().filter(|(_, b)| *b > 0.0).map(|(_, b)| *b));
        self.elements[gi].delivered_quality = q_final;
        let separated = f.views.iter().all(|v| v.dot(&view.dir).clamp(-1.0, 1.0).acos() >= min_angle - 1e-9);
        // The planner keeps only views shot from their slots, so the slots still open stay as
        // far from the accepted ones as they were laid out.
        let planned = service != FineService::Planner || view.on_viewpoint;
        let accepted = q >= self.spec.fine.quality_threshold && separated && planned;
        let slot = &mut f.slots[view.slot];
        if !accepted {
            // "Adjusts its position and repeats imaging": a view short from where it was planned
            // is retaken closer; a shot from elsewhere (a move cut short by separation, say) is
            // only wasted.
            if view.on_viewpoint {
                slot.attempts += 1;
            }
            // The planner times the retake with the rest of the fleet's uploads, so UAVs that
            // crowded the uplink together do not all retake together.
            if service == FineService::Planner {
                slot.holder = None;
                self.release_from_fine(i);
                self.replan = true;
                if !separated {
                    self.relay_slots(view.task);
                }
            }
            return;
        }
        // Eq 20 for a view U0 keeps; a rejected or repeated shot earns nothing.
        self.r_quality[i] += reward::quality(weight, q);
        f.views.push(view.dir);
        f.accepted.push(AcceptedView { uav: i as u32, step: self.step, quality: q, view_local: view.view_local, seed });
        slot.done = true;
        slot.holder = None;
        if f.views.len() >= f.slots.len() {
            f.status = FineStatus::Done;
            f.help_requested = false;
            // Eq 21, paid only when the helpers' views completed the task sooner than the
            // offering UAV could have alone.
            let sooner = f.coop.len() >= 2 && f.solo_finish.is_some_and(|s| self.step < s);
            let r = if sooner {
                reward::collab(f.coop.len(), self.spec.fine.max_cooperators, q_final, self.spec.fine.quality_threshold)
            } else {
                0.0
            };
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
            self.replan = true;
            return;
        }
        if service != FineService::U0Queue {
            // Its next slot is chosen with the rest of its work (nearest first, or its plan).
            self.release_from_fine(i);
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
            let detector = f.detector;
            let holders: Vec<usize> = f.slots.iter_mut().filter_map(|s| s.holder.take()).collect();
            self.queue.remove(id as u32);
            self.replan = true;
            // Those responsible pay the expiry term: whoever keeps it or flies one of its views,
            // else (a queued task of U0's) its detector.
            let mut charged = false;
            for u in 0..self.uavs.len() {
                if holders.contains(&u) || self.uavs[u].own.contains(&(id as u32)) {
                    self.r_expiry[u] -= 1.0;
                    charged = true;
                }
            }
            if !charged && detector < self.uavs.len() {
                self.r_expiry[detector] -= 1.0;
            }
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
            let held = match self.uavs[i].assignment {
                Assignment::Fine { task, slot } => {
                    self.fine[task as usize].slots[slot].holder = None;
                    Some(task)
                }
                _ => None,
            };
            // Its fine work goes back: to U0's queue (`U0Queue`), to the nearest active UAV
            // (`Detector`, in `serve_fine`), or to the next auction.
            let own = std::mem::take(&mut self.uavs[i].own);
            self.replan |= !self.uavs[i].plan.is_empty() || !self.uavs[i].route.is_empty() || held.is_some();
            self.uavs[i].plan.clear();
            let queued = self.service() == FineService::U0Queue;
            for task in held.into_iter().chain(own) {
                let f = &mut self.fine[task as usize];
                let open = matches!(f.status, FineStatus::Queued | FineStatus::Active);
                if open && f.slots.iter().all(|s| s.holder.is_none()) && queued {
                    f.status = FineStatus::Queued;
                    if !self.queue.ids().any(|q| q == task) {
                        self.queue.push(task, f.priority);
                    }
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
        if self.service() == FineService::Planner {
            self.allocate_planned();
            return;
        }
        for i in 0..self.uavs.len() {
            if self.uavs[i].assignment != Assignment::Idle || self.uavs[i].ledger.depleted() {
                continue;
            }
            let fine_allowed = self.options.feedback || self.surveys.iter().all(|s| s.done || s.holder.is_some());
            if let Some(id) = self.queue.pop_first(|_| fine_allowed) {
                self.assign_fine(i, id);
                continue;
            }
            if let Some(j) = self.next_survey(i) {
                self.surveys[j].holder = Some(i);
                self.uavs[i].assignment = Assignment::Coarse(j);
            }
        }
    }

    /// The survey nobody holds that the allocation strategy gives UAV i next, if any is open.
    pub(super) fn next_survey(&self, i: usize) -> Option<usize> {
        let p = self.uavs[i].position;
        let mut open = self
            .surveys
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.done && s.holder.is_none())
            .map(|(j, _)| (j, self.grids[j].center));
        self.allocator.next_coarse(&p, &mut open)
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
