//! The planner service ([`FineService::Planner`]): every UAV flies a route of stops that U0
//! plans. Before take-off the survey of every task point is given to a UAV, the fleet's routes
//! solved by vrp-core to finish soonest ([`crate::plan::solver`]); a UAV that begins a survey
//! lays it out as the shortest tour of coarse viewpoints that captures everything still to
//! capture ([`crate::plan::survey`]); as suspects arrive, U0 inserts their view slots where they
//! add the fewest steps and every deadline still holds ([`crate::plan::insertion`]). With
//! foresight ([`Environment::with_foresight`], the clairvoyant reference) every fine task is
//! known at take-off and planned with the surveys by vrp-core.

use super::*;
use crate::plan::{FineWork, flight, insertion, solver, survey};

/// vrp-core generations for the survey routes before take-off. The flown missions do not get
/// shorter with more: the plan's survey times leave out the fine work nobody knows of yet
/// (docs/model.md, "The planner").
const PLAN_GENERATIONS: usize = 50;
/// vrp-core generations for the clairvoyant plan, where every job's time is known: 200 flew
/// missions 2% shorter than 50 on the design seeds (docs/experiments.md, "Planner generations").
const FORESIGHT_GENERATIONS: usize = 200;

/// The deadline of a fine task known by foresight: none (the clairvoyant reference relaxes
/// deadlines, docs/model.md, "The ceiling").
pub(super) const NO_DEADLINE: u32 = u32::MAX;

/// One shot of the take-off plan ([`Environment::planned_surveys`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedShot {
    /// The task point it surveys.
    pub task: u32,
    /// The coarse viewpoint to shoot from, local metres.
    pub position: Vec3,
    /// Where the gimbal aims from it.
    pub aim: Vec3,
}

/// One task point's survey as the planner costs it before anyone begins it.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SurveyCost {
    /// Distance of its viewpoints from its centre (the mean): where flights in and out end.
    pub(super) standoff: f64,
    /// Steps of the shortest complete survey, from its first viewpoint to its last.
    pub(super) steps: u32,
}

impl Environment {
    /// The same environment planning with foresight, the clairvoyant reference: the fine tasks
    /// in `fine` (as another episode of the same mission raised them, false alarms and all) exist
    /// from take-off and are planned with the surveys; they have no deadline (the relaxation
    /// docs/model.md states), and no other fine task is created. Only [`FineService::Planner`]
    /// uses it.
    pub fn with_foresight(mut self, fine: Vec<FineWork>) -> Self {
        self.foresight = Some(fine);
        self
    }

    /// U0 re-plans its fine-task service now, as it does whenever the open work changes: the
    /// auction is run again over every open slot ([`FineService::Auction`]), or the planner
    /// places every open slot anew ([`FineService::Planner`]); other services plan nothing. The
    /// same state gives the same plan, so benchmarks may call it over and over.
    pub fn replan_now(&mut self) {
        match self.service() {
            FineService::Auction => self.run_auction(),
            FineService::Planner => self.replan_routes(),
            FineService::U0Queue | FineService::Detector => {}
        }
    }

    /// Most fine images one step's uplink carries at Q_th: a view slot is laid out to reach Q_th
    /// plus a margin head-on ([`FINE_QUALITY_MARGIN`]), and sharing the channel among k uploads
    /// scales quality by g(total / (k band_req)) (eq 9), the reports' share set aside.
    fn uplink_cap(&self) -> u32 {
        let b = &self.spec.bandwidth;
        let q = self.spec.fine.quality_threshold;
        let planned = (q + FINE_QUALITY_MARGIN).min(1.0);
        // g(x) = sqrt(x) ≥ q / planned  ⇔  x ≥ (q / planned)².
        let need = b.fine_required * (q / planned).powi(2);
        let room = b.total - b.report_required * self.uavs.len() as f64;
        ((room / need.max(1e-9)).floor() as u32).clamp(1, self.uavs.len() as u32)
    }

    /// Metres a UAV covers in one step (the fleet's fastest).
    fn step_reach(&self) -> f64 {
        self.spec.uavs.iter().map(|u| u.max_speed).fold(0.0, f64::max) * self.spec.time_step
    }

    /// The survey of task point `j` as [`survey::plan`] takes it.
    fn survey_view(&self, j: usize) -> survey::Survey<'_> {
        let s = &self.surveys[j];
        survey::Survey {
            centre: self.grids[j].center,
            viewpoints: &s.viewpoints,
            coverage: &s.coverage,
            used: &s.used,
            uncaptured: &s.uncaptured,
            step_reach: self.step_reach(),
        }
    }

    /// What each task point's survey costs before anyone begins it (fixed for the mission).
    pub(super) fn cost_surveys(&mut self) {
        self.survey_costs = (0..self.surveys.len())
            .map(|j| {
                let c = self.grids[j].center;
                let vps = &self.surveys[j].viewpoints;
                let standoff = vps.iter().map(|v| (v - c).norm()).sum::<f64>() / vps.len().max(1) as f64;
                SurveyCost { standoff, steps: survey::plan(&self.survey_view(j), None, None).steps }
            })
            .collect();
    }

    /// At take-off: the fine tasks known by foresight, and every UAV's route of surveys (and,
    /// with foresight, view slots).
    pub(super) fn plan_take_off(&mut self) {
        if let Some(known) = self.foresight.clone() {
            for w in known {
                self.create_known_task(w);
            }
        }
        // The jobs: every survey, and with foresight every fine task, each with its place (a
        // centre and the distance from it at which its flights end), its camera and its service
        // steps.
        // A fine task's slots are flown together, in order: one job, its service the holds and
        // the hops between them, its place their middle.
        let reach = self.step_reach();
        let hold = self.spec.fine.hover_steps.max(1) - 1;
        let mut jobs: Vec<(Vec<Stop>, Vec3, f64, bool, f64)> = (0..self.surveys.len())
            .filter(|&j| !self.surveys[j].done)
            .map(|j| {
                let c = self.survey_costs[j];
                (vec![Stop::Survey(j as u32)], self.grids[j].center, c.standoff, false, f64::from(c.steps))
            })
            .collect();
        for (id, f) in self.fine.iter().enumerate() {
            let vps: Vec<Vec3> = (0..f.slots.len()).map(|k| self.slot_viewpoint(id as u32, k)).collect();
            let around = Some(self.grids[f.task as usize].center);
            let between: u32 =
                vps.windows(2).map(|w| flight::steps(flight::distance(w[0], w[1], around), reach).max(1)).sum();
            let middle = vps.iter().sum::<Vec3>() / vps.len().max(1) as f64;
            let spread = vps.iter().map(|v| (v - middle).norm()).fold(0.0, f64::max);
            let stops = (0..f.slots.len() as u32).map(|slot| Stop::View { task: id as u32, slot }).collect();
            jobs.push((stops, middle, spread, true, f64::from(hold * vps.len() as u32 + between)));
        }
        // Steps from one place to another as the route timing counts them: the flight between
        // their edges, and a step more to change the camera.
        let hop = |(a, ra, fa): (Vec3, f64, bool), (b, rb, fb): (Vec3, f64, bool)| {
            let d = ((b - a).norm() - ra - rb).max(0.0);
            f64::from(flight::steps(d, reach).max(1 + u32::from(fa != fb)))
        };
        let problem = solver::Problem {
            vehicles: self.uavs.len(),
            service: jobs.iter().map(|j| j.4).collect(),
            start: self
                .uavs
                .iter()
                .map(|u| jobs.iter().map(|j| hop((u.position, 0.0, u.fine_mode), (j.1, j.2, j.3))).collect())
                .collect(),
            travel: jobs
                .iter()
                .map(|a| {
                    jobs.iter().map(|b| if a.0 == b.0 { 0.0 } else { hop((a.1, a.2, a.3), (b.1, b.2, b.3)) }).collect()
                })
                .collect(),
        };
        // A failed solve leaves the routes empty: every UAV then surveys nearest first.
        let generations = if self.foresight.is_some() { FORESIGHT_GENERATIONS } else { PLAN_GENERATIONS };
        let routes = solver::solve(&problem, generations).unwrap_or_default();
        for (u, r) in self.uavs.iter_mut().zip(routes) {
            u.route = r.into_iter().flat_map(|k| jobs[k].0.iter().copied()).collect();
        }
        self.replan = true;
    }

    /// The survey tours the planner gives each UAV at take-off, as each will lay them out: per
    /// UAV, the coarse viewpoints in the order it will shoot from them and where its gimbal aims
    /// from each (the plan to fly, before any fine task exists). Each survey is laid out from the
    /// last viewpoint of the one before, on towards the next, as [`Environment::step`] lays it
    /// out when the UAV begins it. Empty routes unless the planner ([`FineService::Planner`])
    /// serves this mission; call it after [`Environment::reset`], before the first step.
    pub fn planned_surveys(&self) -> Vec<Vec<PlannedShot>> {
        self.uavs
            .iter()
            .map(|u| {
                let mut from = u.position;
                let mut tour = Vec::new();
                let mut shoot = |j: usize, v: usize, from: &mut Vec3| {
                    let s = &self.surveys[j];
                    tour.push(PlannedShot { task: j as u32, position: s.viewpoints[v], aim: s.aims[v] });
                    *from = s.viewpoints[v];
                };
                for (k, stop) in u.route.iter().enumerate() {
                    match *stop {
                        // The survey it begins at take-off is laid out already.
                        Stop::Viewpoint { task, viewpoint } => shoot(task as usize, viewpoint as usize, &mut from),
                        Stop::Survey(j) => {
                            let exit = u.route.get(k + 1).map(|&s| self.stop_point(s));
                            for v in survey::plan(&self.survey_view(j as usize), Some(from), exit).order {
                                shoot(j as usize, v, &mut from);
                            }
                        }
                        Stop::View { .. } => {}
                    }
                }
                tour
            })
            .collect()
    }

    /// A fine task known by foresight: created at take-off, without a deadline.
    fn create_known_task(&mut self, w: FineWork) {
        let (task, element) = (w.task as usize, w.element as usize);
        if task >= self.grids.len() || element >= self.grids[task].len() || w.views == 0 {
            return;
        }
        let gi = self.offsets[task] + element;
        if self.elements[gi].fine_task.is_some() || self.elements[gi].class == ElementClass::Uninspected {
            return;
        }
        let id = self.fine.len() as u32;
        self.elements[gi].fine_task = Some(id);
        let priority = feedback::priority(self.elements[gi].weight);
        let slots = self.view_slots(task, element, w.views as usize);
        self.fine.push(FineTask::new(w.task, w.element, 0, NO_DEADLINE, priority, slots));
    }

    /// With foresight no fine task is created on the way: the screening of an element with a
    /// known task names its detector. True with foresight (the closed loop then creates none).
    pub(super) fn reveal_known(&mut self, detector: usize, gi: usize) -> bool {
        if self.foresight.is_none() {
            return false;
        }
        if let Some(id) = self.elements[gi].fine_task {
            let f = &mut self.fine[id as usize];
            if f.coop.is_empty() {
                f.detector = detector;
            }
        }
        true
    }

    /// The planner's part of a step, after U0 took in the views and released finished work:
    /// re-plan if the open work changed, then start each UAV on the head of its route.
    pub(super) fn serve_planned(&mut self) {
        if self.replan {
            self.replan_routes();
        }
        for i in 0..self.uavs.len() {
            self.advance_route(i);
        }
    }

    /// Idle UAVs with nothing left on their routes take the nearest survey nobody has begun,
    /// which they then lay out as their own.
    pub(super) fn allocate_planned(&mut self) {
        for i in 0..self.uavs.len() {
            let u = &self.uavs[i];
            if u.assignment != Assignment::Idle || u.ledger.depleted() || !u.route.is_empty() {
                continue;
            }
            if let Some(j) = self.next_survey(i) {
                self.uavs[i].route.push(Stop::Survey(j as u32));
                self.advance_route(i);
            }
        }
    }

    /// Whether a stop still has work in it.
    fn stop_open(&self, i: usize, stop: Stop) -> bool {
        match stop {
            Stop::Survey(j) => {
                let s = &self.surveys[j as usize];
                !s.done && s.holder.is_none_or(|h| h == i)
            }
            Stop::Viewpoint { task, viewpoint } => {
                let s = &self.surveys[task as usize];
                let k = viewpoint as usize;
                !s.done && !s.used[k] && and_count(&s.coverage[k], &s.uncaptured) > 0
            }
            Stop::View { task, slot } => {
                let f = &self.fine[task as usize];
                let open = matches!(f.status, FineStatus::Queued | FineStatus::Active);
                let s = &f.slots[slot as usize];
                open && !s.done && s.holder.is_none()
            }
        }
    }

    /// Starts UAV i on the head of its route: drops stops with nothing left in them, lays out a
    /// survey it begins, takes a view slot when it is free for one, and surveys the task point
    /// of a viewpoint.
    fn advance_route(&mut self, i: usize) {
        if self.uavs[i].ledger.depleted() {
            return;
        }
        while let Some(&head) = self.uavs[i].route.first() {
            if !self.stop_open(i, head) {
                self.uavs[i].route.remove(0);
                continue;
            }
            match head {
                Stop::Survey(j) => {
                    // A survey under way (laid out on the environment's own choice of viewpoints)
                    // is finished before the next begins.
                    if matches!(self.uavs[i].assignment, Assignment::Coarse(k) if k != j as usize && !self.surveys[k].done)
                    {
                        return;
                    }
                    self.uavs[i].route.remove(0);
                    self.lay_out_survey(i, j as usize);
                }
                Stop::Viewpoint { task, .. } => {
                    if !matches!(self.uavs[i].assignment, Assignment::Fine { .. }) {
                        let j = task as usize;
                        self.surveys[j].holder = Some(i);
                        self.uavs[i].assignment = Assignment::Coarse(j);
                    }
                    return;
                }
                Stop::View { task, slot } => {
                    if self.free_for_fine(i) {
                        self.uavs[i].route.remove(0);
                        self.assign_slot(i, task, slot as usize);
                    }
                    return;
                }
            }
        }
    }

    /// UAV i begins the survey of task point j: its shortest tour of viewpoints from where the
    /// UAV will be, on towards its next stop, goes at the head of its route. The view slots on
    /// task point j that were waiting further down its route are placed again among them.
    fn lay_out_survey(&mut self, i: usize, j: usize) {
        let u = &self.uavs[i];
        let from = if matches!(u.assignment, Assignment::Fine { .. }) { u.viewpoint } else { u.position };
        let exit = u.route.first().map(|&s| self.stop_point(s));
        let path = survey::plan(&self.survey_view(j), Some(from), exit);
        self.surveys[j].holder = Some(i);
        if path.order.is_empty() && !matches!(self.uavs[i].assignment, Assignment::Fine { .. }) {
            self.uavs[i].assignment = Assignment::Coarse(j);
        }
        let stops = path.order.into_iter().map(|k| Stop::Viewpoint { task: j as u32, viewpoint: k as u32 });
        let mut route: Vec<Stop> = stops.chain(self.uavs[i].route.iter().copied()).collect();
        let waiting: Vec<Stop> = route
            .iter()
            .copied()
            .filter(|s| matches!(s, Stop::View { task, .. } if self.fine[*task as usize].task as usize == j))
            .collect();
        route.retain(|s| !waiting.contains(s));
        self.uavs[i].route = route;
        if !waiting.is_empty() {
            self.insert_stops(waiting, true, None);
        }
    }

    /// Keeps fine task `id`'s open view slots far enough from the views U0 has accepted, after a
    /// view was refused as too close to one (a slot moved closer by retakes, say, and clamped to
    /// the object's keep-out sphere): each open slot closer than the least view angle (and a
    /// margin) to an accepted view or another slot is laid out anew where it is farthest from
    /// them, tilted from the element's normal no more than a perfect image at Q_th plus the
    /// margin allows, at the distance that tilt needs.
    pub(super) fn relay_slots(&mut self, id: u32) {
        let min_angle = (self.spec.fine.min_view_angle_deg + SLOT_ANGLE_MARGIN_DEG).to_radians();
        let q_target = (self.spec.fine.quality_threshold + FINE_QUALITY_MARGIN).min(1.0);
        // A slot tilted so far that even a perfect image falls to Q_th plus the margin is no use.
        let max_tilt = q_target.clamp(0.0, 1.0).acos();
        let camera = self.spec.uavs[0].camera.clone();
        let f = &self.fine[id as usize];
        let grid = &self.grids[f.task as usize];
        let (n, east) = (grid.normals[f.element as usize], grid.east[f.element as usize]);
        let up = n.cross(&east);
        let mut fixed: Vec<Vec3> = f.views.clone();
        fixed.extend(f.slots.iter().filter(|s| s.done || s.holder.is_some()).map(|s| s.dir));
        let open: Vec<usize> =
            (0..f.slots.len()).filter(|&k| !f.slots[k].done && f.slots[k].holder.is_none()).collect();
        let apart = |d: Vec3, from: &[Vec3]| {
            from.iter().map(|v| v.dot(&d).clamp(-1.0, 1.0).acos()).fold(f64::INFINITY, f64::min)
        };
        for k in open {
            let others: Vec<Vec3> = fixed.clone();
            let current = self.fine[id as usize].slots[k].dir;
            if apart(current, &others) >= min_angle {
                fixed.push(current);
                continue;
            }
            let candidates = (0..=12).flat_map(|t| (0..72).map(move |a| (t, a))).map(|(t, a)| {
                let tilt = max_tilt * f64::from(t) / 12.0;
                let a = std::f64::consts::TAU * f64::from(a) / 72.0;
                (tilt, (n * tilt.cos() + (east * a.cos() + up * a.sin()) * tilt.sin()).normalize())
            });
            let Some((tilt, dir)) = candidates.max_by(|a, b| apart(a.1, &others).total_cmp(&apart(b.1, &others)))
            else {
                continue;
            };
            if apart(dir, &others) > apart(current, &others) {
                let q_needed = (q_target / tilt.cos().max(1e-9)).min(1.0);
                let s = &mut self.fine[id as usize].slots[k];
                s.dir = dir;
                s.distance = imaging::distance_for_quality(&camera, camera.focal_max, q_needed);
                s.attempts = 0;
                fixed.push(dir);
            } else {
                fixed.push(current);
            }
        }
    }

    /// Where a stop is flown to (a task point's centre for a survey not laid out yet).
    fn stop_point(&self, stop: Stop) -> Vec3 {
        match stop {
            Stop::Survey(j) => self.grids[j as usize].center,
            Stop::Viewpoint { task, viewpoint } => self.surveys[task as usize].viewpoints[viewpoint as usize],
            Stop::View { task, slot } => self.slot_viewpoint(task, slot as usize),
        }
    }

    /// A stop as the route timing sees it.
    fn leg(&self, stop: Stop) -> insertion::Leg {
        match stop {
            Stop::Survey(j) => {
                let c = self.survey_costs.get(j as usize).copied().unwrap_or_default();
                insertion::Leg {
                    at: self.grids[j as usize].center,
                    radius: c.standoff,
                    around: Some(self.grids[j as usize].center),
                    service: c.steps,
                    fine: false,
                    deadline: None,
                    uploads: false,
                }
            }
            Stop::Viewpoint { task, viewpoint } => insertion::Leg {
                at: self.surveys[task as usize].viewpoints[viewpoint as usize],
                radius: 0.0,
                around: Some(self.grids[task as usize].center),
                service: 0,
                fine: !self.options.screening,
                deadline: None,
                uploads: false,
            },
            Stop::View { task, slot } => {
                let f = &self.fine[task as usize];
                insertion::Leg {
                    at: self.slot_viewpoint(task, slot as usize),
                    radius: 0.0,
                    around: Some(self.grids[f.task as usize].center),
                    service: self.spec.fine.hover_steps.max(1) - 1,
                    fine: true,
                    deadline: (f.deadline != NO_DEADLINE).then(|| f.deadline.saturating_sub(self.step)),
                    uploads: true,
                }
            }
        }
    }

    /// Where UAV i's route begins: the slot it flies now, done, or where it is.
    fn route_start(&self, i: usize) -> insertion::Start {
        let u = &self.uavs[i];
        let reach = self.step_reach();
        match u.assignment {
            Assignment::Fine { task, slot } => {
                let vp = self.slot_viewpoint(task, slot);
                let ready = match u.exposure {
                    Some(x) => x.steps_left,
                    None => {
                        flight::steps((vp - u.position).norm(), reach).max(1) + self.spec.fine.hover_steps.max(1) - 1
                    }
                };
                insertion::Start { at: vp, ready, fine: true, uploads: true }
            }
            _ => insertion::Start { at: u.position, ready: 0, fine: u.fine_mode, uploads: false },
        }
    }

    /// Re-plans the open work: a grounded UAV's surveys go to the others, stops with nothing
    /// left in them are dropped, and every open view slot nobody flies yet is placed again, the
    /// earliest deadline first, so a new suspect can take a place an older one held.
    fn replan_routes(&mut self) {
        self.replan = false;
        let mut homeless: Vec<Stop> = Vec::new();
        for i in 0..self.uavs.len() {
            if self.uavs[i].ledger.depleted() {
                for stop in std::mem::take(&mut self.uavs[i].route) {
                    let j = match stop {
                        Stop::Survey(j) | Stop::Viewpoint { task: j, .. } => j,
                        Stop::View { .. } => continue,
                    };
                    self.surveys[j as usize].holder = None;
                    if !homeless.contains(&Stop::Survey(j)) {
                        homeless.push(Stop::Survey(j));
                    }
                }
            }
        }
        // Slots whose deadlines run are placed anew; a slot known by foresight whose element
        // nobody has seen yet keeps its place (it has no deadline to keep).
        for i in 0..self.uavs.len() {
            let route = std::mem::take(&mut self.uavs[i].route);
            self.uavs[i].route = route
                .into_iter()
                .filter(|&s| match s {
                    Stop::View { task, .. } => self.fine[task as usize].deadline == NO_DEADLINE && self.stop_open(i, s),
                    _ => self.stop_open(i, s),
                })
                .collect();
        }
        let routed: Vec<Stop> = self.uavs.iter().flat_map(|u| u.route.iter().copied()).collect();
        let mut slots: Vec<(u32, u32, u32)> = Vec::new();
        for (id, f) in self.fine.iter().enumerate() {
            if !matches!(f.status, FineStatus::Queued | FineStatus::Active) {
                continue;
            }
            for (k, s) in f.slots.iter().enumerate() {
                let stop = Stop::View { task: id as u32, slot: k as u32 };
                if !s.done && s.holder.is_none() && !routed.contains(&stop) {
                    slots.push((f.deadline, id as u32, k as u32));
                }
            }
        }
        slots.sort_unstable();
        // Slots with deadlines by regret; a slot known by foresight that left its route (a view U0
        // refused, a UAV grounded) where it adds least.
        let (known, due): (Vec<_>, Vec<_>) = slots.into_iter().partition(|&(d, _, _)| d == NO_DEADLINE);
        homeless.extend(due.into_iter().map(|(_, task, slot)| Stop::View { task, slot }));
        self.insert_stops(homeless, true, None);
        self.insert_stops(known.into_iter().map(|(_, task, slot)| Stop::View { task, slot }).collect(), false, None);
    }

    /// Inserts the stops by regret (Potvin and Rousseau 1993): each round, of all stops left, the
    /// one that would lose most by waiting goes to its best place, every deadline kept. Stops no
    /// place can fit in time go last, each where it misses its deadline by least without making
    /// another late ([`insertion::soonest`]).
    fn insert_stops(&mut self, stops: Vec<Stop>, regret: bool, only: Option<usize>) {
        let active: Vec<usize> =
            (0..self.uavs.len()).filter(|&i| !self.uavs[i].ledger.depleted() && only.is_none_or(|o| o == i)).collect();
        if active.is_empty() || stops.is_empty() {
            return;
        }
        let reach = self.step_reach();
        let starts: Vec<insertion::Start> = active.iter().map(|&i| self.route_start(i)).collect();
        let mut legs: Vec<Vec<insertion::Leg>> =
            active.iter().map(|&i| self.uavs[i].route.iter().map(|&s| self.leg(s)).collect()).collect();
        let mut timed: Vec<insertion::Timed> =
            starts.iter().zip(&legs).map(|(s, l)| insertion::time(s, l, reach)).collect();
        let mut left: Vec<(Stop, insertion::Leg)> = stops.into_iter().map(|s| (s, self.leg(s))).collect();
        while !left.is_empty() {
            let routes: Vec<(insertion::Start, &[insertion::Leg], &insertion::Timed)> =
                starts.iter().zip(&legs).zip(&timed).map(|((s, l), t)| (*s, l.as_slice(), t)).collect();
            let uplink = insertion::Uplink::count(self.uplink_cap(), &routes);
            let legs_left: Vec<insertion::Leg> = left.iter().map(|(_, l)| *l).collect();
            let Some(choice) = insertion::choose(&routes, &legs_left, reach, &uplink, regret).or_else(|| {
                insertion::soonest(&routes, &left[0].1, reach).map(|(route, pos, _)| insertion::Choice {
                    stop: 0,
                    route,
                    pos,
                })
            }) else {
                break;
            };
            let insertion::Choice { stop: k, route: r, pos } = choice;
            let (stop, leg) = left.remove(k);
            let i = active[r];
            self.uavs[i].route.insert(pos, stop);
            legs[r].insert(pos, leg);
            timed[r] = insertion::time(&starts[r], &legs[r], reach);
        }
    }
}
