//! Building an environment for a mission and resetting it to an episode's start: the elements,
//! their weights and planted defects, the surveys, the fleet at the base, and the take-off plan.

use super::*;

impl Environment {
    /// Builds the environment for a validated mission with the calibrated surrogate screener
    /// and the nearest-first allocator. Call [`Environment::reset`] before stepping.
    pub fn new(spec: MissionSpec, options: EnvOptions) -> Result<Self, SpecError> {
        Self::with_parts(spec, options, Box::new(CalibratedSurrogate::embedded()), Box::new(NearestFirst))
    }

    /// The same environment screening with `screener` (U0's own screening of fine views and
    /// uploads; the on-board screenings come from outside in a split step).
    pub fn with_screener(mut self, screener: Box<dyn Screener>) -> Self {
        self.screener = screener;
        self
    }

    /// Gives back the screener, so the next environment can use it.
    pub fn into_screener(self) -> Box<dyn Screener> {
        self.screener
    }

    /// The name of the screener in use.
    pub fn screener_name(&self) -> &str {
        self.screener.name()
    }

    /// Builds the environment with a chosen screener and allocation strategy.
    pub fn with_parts(
        spec: MissionSpec,
        options: EnvOptions,
        screener: Box<dyn Screener>,
        allocator: Box<dyn Allocator>,
    ) -> Result<Self, SpecError> {
        spec.validate()?;
        let grids: Vec<SphereGrid> = spec.task_points.iter().map(SphereGrid::new).collect();
        let clearance = spec.min_separation / 2.0;
        let airspace = Airspace {
            size: spec.space.size,
            min_separation: spec.min_separation,
            obstacles: grids.iter().map(|g| Obstacle { center: g.center, radius: g.radius + clearance }).collect(),
        };
        let n = spec.uavs.len();
        let wind = spec.wind.as_ref().map(WindField::new);
        let occluders = spec.occlusion.then(|| Occluders::new(spec.task_points.iter().map(|t| (t.center, t.radius))));
        let mut env = Environment {
            wind,
            occluders,
            near_occluders: Occluders::default(),
            options,
            grids,
            airspace,
            screener,
            allocator,
            seed: 0,
            awaiting_screening: false,
            finished_early: false,
            coop_actions: Vec::with_capacity(n),
            screened: vec![Vec::new(); n],
            elements: Vec::new(),
            offsets: Vec::new(),
            surveys: Vec::new(),
            fine: Vec::new(),
            queue: FineQueue::default(),
            uavs: Vec::new(),
            step: 0,
            inspected: 0,
            captured_inspected: 0,
            completion_step: None,
            total_bandwidth: 0.0,
            last_utilisation: 0.0,
            uploaders_last_step: 0,
            shots: 0,
            interventions: 0,
            replan: false,
            survey_costs: Vec::new(),
            foresight: None,
            constructing: true,
            observations: vec![LocalObservation::default(); n],
            rewards: vec![0.0; n],
            current: Vec::with_capacity(n),
            proposed: vec![Vec3::zeros(); n],
            resolved: Vec::with_capacity(n),
            pushed: vec![Vec3::zeros(); n],
            cruising: vec![false; n],
            frames: vec![Vec::new(); n],
            step_shots: Vec::with_capacity(n),
            scores: Vec::new(),
            pending: vec![None; n],
            demands: vec![0.0; n],
            report_demand: vec![0.0; n],
            allocations: vec![0.0; n],
            r_quality: vec![0.0; n],
            r_collab: vec![0.0; n],
            r_expiry: vec![0.0; n],
            spent: vec![0.0; n],
            touched: Vec::new(),
            spec,
        };
        env.build_static();
        env.reset(0);
        env.constructing = false;
        Ok(env)
    }

    /// Starts a new episode; `seed` drives everything stochastic (screening noise), so the same
    /// seed gives the same episode bit for bit.
    pub fn reset(&mut self, seed: u64) -> &[LocalObservation] {
        self.seed = seed;
        self.awaiting_screening = false;
        self.finished_early = false;
        self.frames.iter_mut().for_each(Vec::clear);
        self.elements.clear();
        for (j, t) in self.spec.task_points.iter().enumerate() {
            let grid = &self.grids[j];
            let start = self.elements.len();
            for _ in 0..grid.len() {
                self.elements.push(ElementState {
                    class: ElementClass::Normal,
                    weight: self.spec.weights.normal,
                    captured: false,
                    c_coarse: 0.0,
                    defect: None,
                    identified: None,
                    delivered_quality: 0.0,
                    suspected: false,
                    fine_task: None,
                });
            }
            for e in &t.key {
                let i = start + grid.index(sphere::ElementId { band: e[0], sector: e[1] });
                self.elements[i].class = ElementClass::Key;
                self.elements[i].weight = self.spec.weights.major;
            }
            for e in &t.uninspected {
                let i = start + grid.index(sphere::ElementId { band: e[0], sector: e[1] });
                self.elements[i].class = ElementClass::Uninspected;
                self.elements[i].weight = 0.0;
            }
            for d in &t.defects {
                let i = start + grid.index(sphere::ElementId { band: d.element[0], sector: d.element[1] });
                self.elements[i].defect = Some(d.screened());
            }
            let survey = &mut self.surveys[j];
            survey.uncaptured.iter_mut().for_each(|w| *w = 0);
            let mut weight_sum = 0.0;
            let mut inspected = 0;
            for e in 0..grid.len() {
                let el = &self.elements[start + e];
                if el.class != ElementClass::Uninspected {
                    survey.uncaptured[e / 64] |= 1 << (e % 64);
                    weight_sum += el.weight;
                    inspected += 1;
                }
            }
            survey.mean_weight = if inspected > 0 { weight_sum / f64::from(inspected) } else { 0.0 };
            survey.used.iter_mut().for_each(|u| *u = false);
            survey.shots.iter_mut().for_each(|n| *n = 0);
            survey.holder = None;
            survey.done = false;
        }
        for j in 0..self.surveys.len() {
            self.update_survey_done(j);
        }
        self.inspected = self.elements.iter().filter(|e| e.class != ElementClass::Uninspected).count();
        self.captured_inspected = 0;
        self.fine.clear();
        self.queue.clear();
        let wind = self.wind.as_ref();
        self.uavs = self
            .spec
            .uavs
            .iter()
            .enumerate()
            .map(|(i, u)| UavState {
                position: u.start,
                ledger: EnergyLedger::new(u.energy),
                fine_mode: false,
                assignment: Assignment::Idle,
                suspended_coarse: None,
                distance: 0.0,
                viewpoint: u.start,
                aim: u.start - Vec3::z(),
                reward_sum: 0.0,
                own: Vec::new(),
                plan: Vec::new(),
                exposure: None,
                route: Vec::new(),
                gust: wind
                    .map_or_else(Vec3::zeros, |w| w.initial_gust(u.start.z, crate::wind::normals(seed, u32::MAX, i))),
            })
            .collect();
        self.step = 0;
        self.completion_step = None;
        self.total_bandwidth = 0.0;
        self.last_utilisation = 0.0;
        self.uploaders_last_step = 0;
        self.shots = 0;
        self.interventions = 0;
        self.replan = false;
        self.rewards.iter_mut().for_each(|r| *r = 0.0);
        if self.service() == FineService::Planner && !self.constructing {
            self.plan_take_off();
            self.serve_planned();
        }
        self.allocate_idle();
        self.check_completion();
        self.refresh_targets();
        self.observe();
        &self.observations
    }
}
