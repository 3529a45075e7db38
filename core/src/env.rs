//! The multi-agent environment (section 4.1): `reset(seed)`, `step(joint action)` → local
//! observations, per-agent rewards, done, and the episode metrics. U0's side of the mission
//! (coarse allocation, the closed loop, the fine-task queue) runs inside it, so a policy only
//! chooses each UAV's composite action.
//!
//! One step, in order: resolution changes; moves (eq 14) with separation; energy (eq 3 / 15);
//! captures (eq 5, 7, 8) and on-board screening (eq 10); uplink sharing (eq 19) and Q_eff (eq 9);
//! U0 accepts fine views (eq 16, 17), fuses them (eq 12) and runs the closed loop; cooperation
//! (eq 18); deadlines; allocation of idle UAVs; rewards (eq 20-23).

// Steps index several per-UAV buffers in lockstep; index loops read clearer than zips here.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};

use crate::action::{Action, Coop, Shoot};
use crate::allocation::{Allocator, NearestFirst};
use crate::bandwidth;
use crate::defect::DefectClass;
use crate::energy::{EnergyLedger, Spend};
use crate::feedback::{self, FineQueue};
use crate::imaging;
use crate::kinematics::{self, Airspace, Obstacle};
use crate::metrics::EpisodeMetrics;
use crate::mission::{MissionSpec, Vec3};
use crate::observation::{AssignmentKind, LocalObservation, MAX_NEIGHBOURS, Neighbour};
use crate::reward;
use crate::screening::{self, ClassScores, Defect, ElementClass, ElementInView, Screener, ScreeningRng};
use crate::sphere::{self, SphereGrid};
use crate::surrogate::CalibratedSurrogate;
use crate::validation::SpecError;

/// Coarse viewpoints per task point: directions spread over the sphere (Fibonacci lattice).
const COARSE_VIEWPOINTS: usize = 14;
/// Coarse viewpoints sit this much farther than the distance at which the sphere fills the view.
const COARSE_MARGIN: f64 = 1.15;
/// A fine viewpoint aims for Q_th plus this much, so a slightly-off shot still passes.
const FINE_QUALITY_MARGIN: f64 = 0.1;
/// After a fine view fails, its viewpoint moves this factor closer (Greedy's "adjust position").
const RETRY_CLOSER: f64 = 0.85;
/// Extra angle in degrees added to the least view separation when laying out view slots.
const SLOT_ANGLE_MARGIN_DEG: f64 = 5.0;

/// Who screens an image: the UAV on board, or U0 after upload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScreeningStage {
    /// On-board coarse screening of a captured frame.
    OnBoard = 0,
    /// U0's screening of an uploaded image (fine views; every image in the ablation).
    AtU0 = 1,
}

/// The screener seed of one image: SplitMix64 over (episode seed, step, UAV, stage).
pub fn screening_seed(episode_seed: u64, step: u32, uav: usize, stage: ScreeningStage) -> u64 {
    let mut x = episode_seed ^ 0x6b65_7374_7265_6c00;
    for v in [u64::from(step), uav as u64, stage as u64] {
        x = x.wrapping_add(0x9e37_79b9_7f4a_7c15).wrapping_add(v);
        x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        x ^= x >> 31;
    }
    x
}

/// A step driven from outside (a networked mission) went wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// `begin_step` and `finish_step` were not called alternately.
    #[error("{0}")]
    OutOfOrder(&'static str),
    /// Not one action per UAV.
    #[error("expected {expected} actions, one per UAV, got {got}")]
    ActionCount {
        /// UAVs in the mission.
        expected: usize,
        /// Actions given.
        got: usize,
    },
    /// Screening results do not match the frames.
    #[error("screening of uav {uav:?}: expected {expected} results, got {got}")]
    ScreeningCount {
        /// The UAV whose results are off (None: the outer list).
        uav: Option<usize>,
        /// Elements in its frame.
        expected: usize,
        /// Results given.
        got: usize,
    },
    /// A confidence outside [0, 1] or not a number.
    #[error("screening of uav {uav}: confidences must be numbers in [0, 1]")]
    BadScore {
        /// The UAV whose results are off.
        uav: usize,
    },
}

/// One element as U0 reports it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ElementReport {
    /// Task point index.
    pub task: u32,
    /// Element index in its grid.
    pub element: u32,
    /// Key, normal or uninspected.
    pub class: ElementClass,
    /// Current importance weight ω (raised by the closed loop for suspects).
    pub weight: f64,
    /// Capture state c_{d,b} (eq 7).
    pub captured: bool,
    /// Highest c_coarse screened so far (eq 10).
    pub c_coarse: f64,
    /// Quality U0 holds for it (Q_final of eq 12 for fine-imaged elements).
    pub q_final: f64,
    /// Flagged as a suspected defect.
    pub suspected: bool,
}

/// One fine task as U0 reports it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FineTaskReport {
    /// Id, its index in creation order.
    pub id: u32,
    /// Task point index.
    pub task: u32,
    /// Element index.
    pub element: u32,
    /// Queue priority.
    pub priority: f64,
    /// Queued, active, done or expired.
    pub status: FineStatus,
    /// Step by which it must be done.
    pub deadline: u32,
    /// Accepted views so far.
    pub views_done: u32,
    /// U_coop: the UAVs that worked on it.
    pub cooperators: Vec<u32>,
}

/// One UAV as U0 reports it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct UavReport {
    /// Position.
    pub position: Vec3,
    /// Remaining energy.
    pub energy: f64,
    /// What it is working on.
    pub assignment: AssignmentKind,
}

/// The dynamic state of an episode between two steps (see [`Environment::snapshot`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EnvSnapshot {
    seed: u64,
    step: u32,
    completion_step: Option<u32>,
    uavs: Vec<UavState>,
    elements: Vec<ElementState>,
    surveys: Vec<CoarseSurvey>,
    fine: Vec<FineTask>,
    queue: FineQueue,
    captured_inspected: usize,
    total_bandwidth: f64,
    last_utilisation: f64,
    uploaders_last_step: usize,
    shots: u32,
    interventions: u32,
}

impl EnvSnapshot {
    /// The step the snapshot was taken after.
    pub fn step(&self) -> u32 {
        self.step
    }
}

/// A snapshot that does not belong to the mission it is restored with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestoreError {
    /// The mission itself is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// Different numbers of UAVs, elements or viewpoints.
    #[error("the snapshot does not match the mission (different fleet, grid or viewpoints)")]
    Mismatch,
}

/// Switches that turn the method into one of its ablations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EnvOptions {
    /// Coarse screening on board (the method). `false` is the no-screening ablation: with nothing
    /// to tell suspects apart, every inspected element is imaged at one (the fine) resolution and
    /// every image is uploaded and analysed at U0; no fine tasks are created.
    pub screening: bool,
    /// The closed loop at U0 (the method). `false` is the no-feedback ablation: screening results
    /// raise no importance weight and reorder nothing; fine tasks wait, in the order they arose,
    /// until the coarse survey is finished, and are then served (survey first, revisit after).
    pub feedback: bool,
    /// Centralised control (Centralized-DDPG): every active UAV uplinks its state to the
    /// controller each step, a message the size of a screening report, sharing the channel
    /// with images and counted in the total bandwidth. `false` for decentralised execution.
    pub control_uplink: bool,
}

impl Default for EnvOptions {
    fn default() -> Self {
        EnvOptions { screening: true, feedback: true, control_uplink: false }
    }
}

/// What a UAV is doing, as U0 assigned it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
enum Assignment {
    Idle,
    Coarse(usize),
    Fine { task: u32, slot: usize },
}

impl Assignment {
    /// What kind of work it is, as observations and reports name it.
    fn kind(self) -> AssignmentKind {
        match self {
            Assignment::Idle => AssignmentKind::Idle,
            Assignment::Coarse(_) => AssignmentKind::Coarse,
            Assignment::Fine { .. } => AssignmentKind::Fine,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct UavState {
    position: Vec3,
    ledger: EnergyLedger,
    fine_mode: bool,
    assignment: Assignment,
    /// A survey put on hold while the UAV does a fine task; it resumes afterwards.
    suspended_coarse: Option<usize>,
    distance: f64,
    /// Where to fly and where to aim.
    viewpoint: Vec3,
    aim: Vec3,
    reward_sum: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct ElementState {
    class: ElementClass,
    weight: f64,
    captured: bool,
    c_coarse: f64,
    defect: Option<Defect>,
    /// Screening of the best-quality image U0 knows of: (quality, scores).
    identified: Option<(f64, ClassScores)>,
    /// Best quality delivered to U0 (Q_final for fine-imaged elements).
    delivered_quality: f64,
    suspected: bool,
    fine_task: Option<u32>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct CoarseSurvey {
    #[serde(skip)]
    viewpoints: Vec<Vec3>,
    /// Where the gimbal aims from each viewpoint.
    #[serde(skip)]
    aims: Vec<Vec3>,
    /// Bitset over elements per viewpoint: what a shot from there would capture.
    #[serde(skip)]
    coverage: Vec<Vec<u64>>,
    used: Vec<bool>,
    /// Bitset of inspected elements not captured yet.
    uncaptured: Vec<u64>,
    holder: Option<usize>,
    done: bool,
    mean_weight: f64,
}

/// State of a fine task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FineStatus {
    /// Waiting in U0's queue.
    Queued,
    /// Held by at least one UAV.
    Active,
    /// All views accepted.
    Done,
    /// Deadline passed first.
    Expired,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct ViewSlot {
    dir: Vec3,
    distance: f64,
    holder: Option<usize>,
    done: bool,
    attempts: u32,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct FineTask {
    task: u32,
    element: u32,
    deadline: u32,
    priority: f64,
    slots: Vec<ViewSlot>,
    /// Unit directions of accepted views, Φ_done (eq 16).
    views: Vec<Vec3>,
    /// U_coop with each member's best Q (eq 17, eq 18).
    coop: Vec<(usize, f64)>,
    status: FineStatus,
    help_requested: bool,
}

/// A fine view waiting for its upload to finish.
#[derive(Clone, Copy, Debug)]
struct PendingView {
    task: u32,
    slot: usize,
    q_shot: f64,
    dir: Vec3,
    view_local: Vec3,
}

/// What one step returned.
#[derive(Clone, Debug)]
pub struct StepOutcome<'a> {
    /// s_i(t+1) for every UAV.
    pub observations: &'a [LocalObservation],
    /// r_i(t) for every UAV (eq 23).
    pub rewards: &'a [f64],
    /// True when the mission is complete, the horizon reached or every battery empty.
    pub done: bool,
}

/// The environment for one mission.
pub struct Environment {
    spec: MissionSpec,
    options: EnvOptions,
    grids: Vec<SphereGrid>,
    airspace: Airspace,
    screener: Box<dyn Screener>,
    allocator: Box<dyn Allocator>,
    /// The episode seed given to [`Environment::reset`].
    seed: u64,
    /// True between `begin_step` and `finish_step`.
    awaiting_screening: bool,
    /// The step began on a finished episode: nothing happened.
    finished_early: bool,
    /// a_coop of the step in progress, applied after U0 took in the uploads.
    coop_actions: Vec<Coop>,
    /// Reused per-UAV screening buffers of `step`.
    screened: Vec<Vec<ClassScores>>,
    /// Element state flattened: task j's elements start at `offsets[j]`.
    elements: Vec<ElementState>,
    offsets: Vec<usize>,
    surveys: Vec<CoarseSurvey>,
    fine: Vec<FineTask>,
    queue: FineQueue,
    uavs: Vec<UavState>,
    step: u32,
    /// Inspected elements (weight > 0) in the mission, and how many are captured so far.
    inspected: usize,
    captured_inspected: usize,
    completion_step: Option<u32>,
    total_bandwidth: f64,
    last_utilisation: f64,
    uploaders_last_step: usize,
    shots: u32,
    interventions: u32,
    // Reused buffers.
    observations: Vec<LocalObservation>,
    rewards: Vec<f64>,
    current: Vec<Vec3>,
    proposed: Vec<Vec3>,
    resolved: Vec<Vec3>,
    frames: Vec<Vec<ElementInView>>,
    scores: Vec<ClassScores>,
    pending: Vec<Option<PendingView>>,
    demands: Vec<f64>,
    report_demand: Vec<f64>,
    allocations: Vec<f64>,
    r_quality: Vec<f64>,
    r_collab: Vec<f64>,
    spent: Vec<f64>,
    touched: Vec<usize>,
}

fn words(n: usize) -> usize {
    n.div_ceil(64)
}

fn and_count(a: &[u64], b: &[u64]) -> u32 {
    a.iter().zip(b).map(|(x, y)| (x & y).count_ones()).sum()
}

/// Unit vectors spread evenly over the sphere (Fibonacci lattice).
fn fibonacci_directions(n: usize) -> impl Iterator<Item = Vec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n).map(move |k| {
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
        let rho = (1.0 - z * z).sqrt();
        let a = golden * k as f64;
        Vec3::new(rho * a.cos(), rho * a.sin(), z)
    })
}

impl Environment {
    /// Builds the environment for a validated mission with the calibrated surrogate screener
    /// and the nearest-first allocator. Call [`Environment::reset`] before stepping.
    pub fn new(spec: MissionSpec, options: EnvOptions) -> Result<Self, SpecError> {
        Self::with_parts(spec, options, Box::new(CalibratedSurrogate::embedded()), Box::new(NearestFirst))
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
        let mut env = Environment {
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
            observations: vec![LocalObservation::default(); n],
            rewards: vec![0.0; n],
            current: Vec::with_capacity(n),
            proposed: vec![Vec3::zeros(); n],
            resolved: Vec::with_capacity(n),
            frames: vec![Vec::new(); n],
            scores: Vec::new(),
            pending: vec![None; n],
            demands: vec![0.0; n],
            report_demand: vec![0.0; n],
            allocations: vec![0.0; n],
            r_quality: vec![0.0; n],
            r_collab: vec![0.0; n],
            spent: vec![0.0; n],
            touched: Vec::new(),
            spec,
        };
        env.build_static();
        env.reset(0);
        Ok(env)
    }

    /// Element classes and coarse viewpoints: fixed for the mission.
    fn build_static(&mut self) {
        self.offsets.clear();
        self.surveys.clear();
        let mut offset = 0;
        for j in 0..self.spec.task_points.len() {
            self.offsets.push(offset);
            let grid = &self.grids[j];
            offset += grid.len();
            let (viewpoints, aims, coverage) = self.survey_viewpoints(j);
            self.surveys.push(CoarseSurvey {
                used: vec![false; viewpoints.len()],
                viewpoints,
                aims,
                coverage,
                uncaptured: vec![0; words(grid.len())],
                holder: None,
                done: false,
                mean_weight: 0.0,
            });
        }
    }

    /// Survey viewpoints of task point `j`, with their aim points and what each would capture.
    /// With screening, a few wide shots at the shortest focal length from where the whole
    /// sphere fits the view. Without (the ablation), one resolution for everything: a head-on
    /// shot of every inspected element at the longest focal length from the fine distance.
    #[allow(clippy::type_complexity)]
    fn survey_viewpoints(&self, j: usize) -> (Vec<Vec3>, Vec<Vec3>, Vec<Vec<u64>>) {
        let t = &self.spec.task_points[j];
        let grid = &self.grids[j];
        let camera = &self.spec.uavs[0].camera;
        let mut viewpoints = Vec::new();
        let mut aims = Vec::new();
        let mut coverage = Vec::new();
        let mut add = |p: Vec3, aim: Vec3, focal: f64| {
            let dir = (aim - p).normalize();
            let mut bits = vec![0u64; words(grid.len())];
            let view = sphere::CameraView::new(p, dir, camera, focal);
            sphere::project(grid, &view, |e| bits[e / 64] |= 1 << (e % 64));
            viewpoints.push(p);
            aims.push(aim);
            coverage.push(bits);
        };
        if self.options.screening {
            let half = sphere::half_fov(camera, camera.focal_min);
            let standoff = (t.radius / half.sin() * COARSE_MARGIN).max(t.radius + self.spec.min_separation);
            for dir in fibonacci_directions(COARSE_VIEWPOINTS) {
                add(self.clamp_to_space(t.center + dir * standoff), t.center, camera.focal_min);
            }
        } else {
            let q_target = (self.spec.fine.quality_threshold + FINE_QUALITY_MARGIN).min(1.0);
            let distance =
                imaging::distance_for_quality(camera, camera.focal_max, q_target).max(self.spec.min_separation);
            let skip: std::collections::BTreeSet<[u32; 2]> = t.uninspected.iter().copied().collect();
            for e in 0..grid.len() {
                let id = grid.id(e);
                if skip.contains(&[id.band, id.sector]) {
                    continue;
                }
                let point = grid.point(e);
                add(self.clamp_to_space(point + grid.normals[e] * distance), point, camera.focal_max);
            }
        }
        (viewpoints, aims, coverage)
    }

    fn clamp_to_space(&self, p: Vec3) -> Vec3 {
        let s = &self.spec.space.size;
        Vec3::new(p.x.clamp(0.0, s.x), p.y.clamp(0.0, s.y), p.z.clamp(0.0, s.z))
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
                let orientation = d.orientation_deg.unwrap_or(0.0).to_radians();
                self.elements[i].defect = Some(Defect { class: d.class, orientation });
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
        self.uavs = self
            .spec
            .uavs
            .iter()
            .map(|u| UavState {
                position: u.start,
                ledger: EnergyLedger::new(u.energy),
                fine_mode: false,
                assignment: Assignment::Idle,
                suspended_coarse: None,
                distance: 0.0,
                viewpoint: u.start,
                aim: u.start - Vec3::z(),
                reward_sum: 0.0,
            })
            .collect();
        self.step = 0;
        self.completion_step = None;
        self.total_bandwidth = 0.0;
        self.last_utilisation = 0.0;
        self.uploaders_last_step = 0;
        self.shots = 0;
        self.interventions = 0;
        self.rewards.iter_mut().for_each(|r| *r = 0.0);
        self.allocate_idle();
        self.check_completion();
        self.refresh_targets();
        self.observe();
        &self.observations
    }

    /// The mission this environment runs.
    pub fn spec(&self) -> &MissionSpec {
        &self.spec
    }

    /// Number of agents (inspection UAVs).
    pub fn agents(&self) -> usize {
        self.uavs.len()
    }

    /// Current local observations.
    pub fn observations(&self) -> &[LocalObservation] {
        &self.observations
    }

    /// Steps taken in this episode.
    pub fn steps(&self) -> u32 {
        self.step
    }

    /// True once the mission is complete, the horizon reached or every battery empty.
    pub fn done(&self) -> bool {
        self.completion_step.is_some()
            || self.step >= self.spec.horizon
            || self.uavs.iter().all(|u| u.ledger.depleted())
    }

    /// Energy books of each UAV.
    pub fn ledgers(&self) -> impl Iterator<Item = &EnergyLedger> {
        self.uavs.iter().map(|u| &u.ledger)
    }

    /// Positions of the UAVs.
    pub fn positions(&self) -> impl Iterator<Item = Vec3> + '_ {
        self.uavs.iter().map(|u| u.position)
    }

    /// Capture state c_{d,b} (eq 7) of every element of task point `j`.
    pub fn captured(&self, j: usize) -> impl Iterator<Item = bool> + '_ {
        let start = self.offsets[j];
        self.elements[start..start + self.grids[j].len()].iter().map(|e| e.captured)
    }

    /// Current importance weight of every element of task point `j`.
    pub fn weights(&self, j: usize) -> impl Iterator<Item = f64> + '_ {
        let start = self.offsets[j];
        self.elements[start..start + self.grids[j].len()].iter().map(|e| e.weight)
    }

    /// Every element's state, for U0's store and the REST API, task point by task point.
    pub fn element_reports(&self) -> impl Iterator<Item = ElementReport> + '_ {
        self.offsets.iter().enumerate().flat_map(move |(j, &start)| {
            (0..self.grids[j].len()).map(move |e| {
                let el = &self.elements[start + e];
                ElementReport {
                    task: j as u32,
                    element: e as u32,
                    class: el.class,
                    weight: el.weight,
                    captured: el.captured,
                    c_coarse: el.c_coarse,
                    q_final: el.delivered_quality,
                    suspected: el.suspected,
                }
            })
        })
    }

    /// Every fine task (U0's queue and its history), in creation order.
    pub fn fine_task_reports(&self) -> impl Iterator<Item = FineTaskReport> + '_ {
        self.fine.iter().enumerate().map(|(id, f)| FineTaskReport {
            id: id as u32,
            task: f.task,
            element: f.element,
            priority: f.priority,
            status: f.status,
            deadline: f.deadline,
            views_done: f.views.len() as u32,
            cooperators: f.coop.iter().map(|&(u, _)| u as u32).collect(),
        })
    }

    /// Each UAV's position, energy and assignment.
    pub fn uav_reports(&self) -> impl Iterator<Item = UavReport> + '_ {
        self.uavs.iter().map(|u| UavReport {
            position: u.position,
            energy: u.ledger.remaining,
            assignment: u.assignment.kind(),
        })
    }

    /// Unit directions of the views completed on the fine task of an assignment (none otherwise).
    fn completed_views(&self, a: Assignment) -> &[Vec3] {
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

    /// The joint state S(t) for centralised critics: every local feature vector, concatenated.
    pub fn joint_state(&self, out: &mut Vec<f32>) {
        let scale = self.scale();
        out.clear();
        out.resize(self.observations.len() * crate::observation::FEATURES, 0.0);
        for (o, chunk) in self.observations.iter().zip(out.chunks_mut(crate::observation::FEATURES)) {
            o.write_features(scale, chunk);
        }
    }

    /// The largest extent of the space, the unit of the feature vectors.
    pub fn scale(&self) -> f64 {
        self.spec.space.size.max()
    }

    /// Advances one step under the joint action A(t) = `actions` (one per UAV), screening
    /// every image with this environment's own screener. Equal, bit for bit, to
    /// [`Environment::begin_step`], screening each [`Environment::frames`] entry with the seed it
    /// names, and [`Environment::finish_step`]: the path a networked mission takes.
    pub fn step(&mut self, actions: &[Action]) -> StepOutcome<'_> {
        if let Err(e) = self.begin_step(actions) {
            panic!("{e}");
        }
        let mut screened = std::mem::take(&mut self.screened);
        for (i, out) in screened.iter_mut().enumerate() {
            out.clear();
            if self.options.screening && !self.frames[i].is_empty() {
                let mut rng = ScreeningRng::new(self.screening_seed(i, ScreeningStage::OnBoard));
                self.screener.screen(&self.frames[i], &mut rng, out);
            }
        }
        let result = self.finish_step(&screened);
        if let Err(e) = result {
            panic!("{e}");
        }
        self.screened = screened;
        StepOutcome { observations: &self.observations, rewards: &self.rewards, done: self.done() }
    }

    /// First half of a step: resolution changes, moves (eq 14), energy (eq 3 / 15) and captures
    /// (eq 5, 7, 8). Afterwards [`Environment::frames`] lists the images to screen on board.
    pub fn begin_step(&mut self, actions: &[Action]) -> Result<(), StepError> {
        if self.awaiting_screening {
            return Err(StepError::OutOfOrder("begin_step called twice without finish_step"));
        }
        if actions.len() != self.uavs.len() {
            return Err(StepError::ActionCount { expected: self.uavs.len(), got: actions.len() });
        }
        let n = self.uavs.len();
        for i in 0..n {
            self.frames[i].clear();
        }
        if self.done() {
            self.rewards.iter_mut().for_each(|r| *r = 0.0);
            self.finished_early = true;
            self.awaiting_screening = true;
            return Ok(());
        }
        self.finished_early = false;
        self.coop_actions.clear();
        self.coop_actions.extend(actions.iter().map(|a| a.coop));
        for i in 0..n {
            self.r_quality[i] = 0.0;
            self.r_collab[i] = 0.0;
            self.spent[i] = 0.0;
            self.demands[i] = 0.0;
            self.report_demand[i] = 0.0;
            self.pending[i] = None;
        }
        self.touched.clear();
        let dt = self.spec.time_step;

        // Resolution changes (a_shoot = 2).
        for (u, a) in self.uavs.iter_mut().zip(actions) {
            if !u.ledger.depleted() && a.shoot == Shoot::AdjustResolution {
                u.fine_mode = !u.fine_mode;
            }
        }

        // Moves (eq 14), shortened to what the battery can pay for.
        let e_fly = self.spec.energy.per_distance;
        for (i, (u, a)) in self.uavs.iter().zip(actions).enumerate() {
            self.proposed[i] = if u.ledger.depleted() {
                u.position
            } else {
                let mut v = kinematics::clip_speed(a.movement, self.spec.uavs[i].max_speed) * dt;
                let d = v.norm();
                if e_fly > 0.0 && d * e_fly > u.ledger.remaining {
                    v *= u.ledger.remaining / (d * e_fly);
                }
                u.position + v
            };
        }
        self.current.clear();
        self.current.extend(self.uavs.iter().map(|u| u.position));
        self.interventions += self.airspace.resolve(&self.current, &self.proposed, &mut self.resolved);

        // Energy (eq 3 / eq 15): flight distance, time aloft, shots.
        for i in 0..n {
            let u = &mut self.uavs[i];
            if u.ledger.depleted() {
                continue;
            }
            let d = (self.resolved[i] - u.position).norm();
            u.position = self.resolved[i];
            u.distance += d;
            self.spent[i] += u.ledger.spend(Spend::Flight, d * e_fly);
            self.spent[i] += u.ledger.spend(Spend::Hover, self.spec.energy.per_time * dt);
        }
        for i in 0..n {
            let u = &self.uavs[i];
            if actions[i].shoot != Shoot::Capture || u.ledger.depleted() {
                continue;
            }
            if u.ledger.remaining + 1e-12 < self.spec.energy.per_shot {
                continue;
            }
            self.spent[i] += self.uavs[i].ledger.spend(Spend::Shot, self.spec.energy.per_shot);
            self.shots += 1;
            self.capture(i);
        }
        self.awaiting_screening = true;
        Ok(())
    }

    /// Images taken in the step begun by [`Environment::begin_step`] that need on-board
    /// screening: (UAV, seed for the screener's randomness, elements in view). Empty with
    /// screening off (the ablation uploads its images and U0 screens them itself).
    pub fn frames(&self) -> impl Iterator<Item = (usize, u64, &[ElementInView])> + '_ {
        let on = self.options.screening && self.awaiting_screening && !self.finished_early;
        (0..self.frames.len())
            .filter(move |&i| on && !self.frames[i].is_empty())
            .map(|i| (i, self.screening_seed(i, ScreeningStage::OnBoard), self.frames[i].as_slice()))
    }

    /// Second half of a step: takes the on-board screening of each frame (`screened[i]`: one
    /// [`ClassScores`] per element of UAV i's frame, empty when it took none), runs the closed
    /// loop, shares the uplink (eq 19), lets U0 take in fine views (eq 9, 12, 16, 17), handles
    /// cooperation (eq 18), deadlines and allocation, and pays the rewards (eq 20-23).
    pub fn finish_step(&mut self, screened: &[Vec<ClassScores>]) -> Result<StepOutcome<'_>, StepError> {
        if !self.awaiting_screening {
            return Err(StepError::OutOfOrder("finish_step called before begin_step"));
        }
        let n = self.uavs.len();
        if screened.len() != n {
            return Err(StepError::ScreeningCount { uav: None, expected: n, got: screened.len() });
        }
        let on = self.options.screening && !self.finished_early;
        for i in 0..n {
            let expected = if on { self.frames[i].len() } else { 0 };
            if screened[i].len() != expected {
                return Err(StepError::ScreeningCount { uav: Some(i), expected, got: screened[i].len() });
            }
            if screened[i].iter().flatten().any(|c| !c.is_finite() || !(0.0..=1.0).contains(c)) {
                return Err(StepError::BadScore { uav: i });
            }
        }
        self.awaiting_screening = false;
        if self.finished_early {
            return Ok(StepOutcome { observations: &self.observations, rewards: &self.rewards, done: true });
        }
        let dt = self.spec.time_step;
        // On-board screening results reach U0: the closed loop (eq 10, section 3.3).
        if on {
            for i in 0..n {
                let frame = std::mem::take(&mut self.frames[i]);
                for (e, s) in frame.iter().zip(&screened[i]) {
                    let gi = self.offsets[e.task as usize] + e.element as usize;
                    self.record_screening(gi, e.quality, s);
                    self.closed_loop(i, e.task, e.element, s);
                }
                self.frames[i] = frame;
            }
        }

        if self.options.control_uplink {
            for i in (0..n).filter(|&i| !self.uavs[i].ledger.depleted()) {
                self.demands[i] += self.spec.bandwidth.report_required;
                self.report_demand[i] += self.spec.bandwidth.report_required;
            }
        }
        // Uplink (eq 19) and effective quality (eq 9); U0 takes in what arrived.
        bandwidth::allocate(self.spec.bandwidth.total, &self.demands, &mut self.allocations);
        let used: f64 = self.allocations.iter().sum();
        self.total_bandwidth += used * dt;
        self.last_utilisation = used / self.spec.bandwidth.total;
        self.uploaders_last_step = self.demands.iter().filter(|&&d| d > 0.0).count();
        for i in 0..n {
            let image_band = (self.allocations[i] - self.report_demand[i]).max(0.0);
            if self.options.screening {
                if let Some(view) = self.pending[i] {
                    let q = imaging::q_eff(view.q_shot, image_band, self.spec.bandwidth.fine_required);
                    self.receive_fine_view(i, view, q);
                }
            } else if !self.frames[i].is_empty() {
                self.receive_uploaded_frame(i, image_band);
            }
        }

        for i in 0..n {
            match self.coop_actions[i] {
                Coop::Request => self.request_help(i),
                Coop::Accept => self.accept_help(i),
                Coop::Alone => {}
            }
        }
        self.step += 1;
        self.expire_deadlines();
        self.touched.sort_unstable();
        self.touched.dedup();
        for k in 0..self.touched.len() {
            let j = self.touched[k];
            self.update_survey_done(j);
        }
        self.release_finished_surveys();
        self.release_depleted();
        self.allocate_idle();
        self.check_completion();

        for i in 0..n {
            let r =
                reward::total(&self.spec.reward, self.r_quality[i], self.r_collab[i], reward::energy(self.spent[i]));
            self.rewards[i] = r;
            self.uavs[i].reward_sum += r;
        }
        self.refresh_targets();
        self.observe();
        let done = self.done();
        Ok(StepOutcome { observations: &self.observations, rewards: &self.rewards, done })
    }

    /// Seed of the screener's randomness for UAV `uav`'s image (or U0's screening of it) in the
    /// current step: a pure function of the episode seed, step and UAV, so any process that
    /// screens the image (a worker, or this environment) draws the same numbers.
    pub fn screening_seed(&self, uav: usize, stage: ScreeningStage) -> u64 {
        screening_seed(self.seed, self.step, uav, stage)
    }

    /// One image by UAV i: F(p, d) over every task point (eq 5), capture (eq 7), Q_shot (eq 8),
    /// and the uplink it will need: with screening on, a report (screened on board in
    /// [`Environment::finish_step`]) plus the fine upload if it shows the UAV's fine target.
    fn capture(&mut self, i: usize) {
        let u = &self.uavs[i];
        let camera = &self.spec.uavs[i].camera;
        let focal = if u.fine_mode { camera.focal_max } else { camera.focal_min };
        let p = u.position;
        let to_aim = u.aim - p;
        let dir = if to_aim.norm() > 1e-9 { to_aim.normalize() } else { -Vec3::z() };
        let mut frame = std::mem::take(&mut self.frames[i]);
        frame.clear();
        let view = sphere::CameraView::new(p, dir, camera, focal);
        for (j, grid) in self.grids.iter().enumerate() {
            let start = self.offsets[j];
            sphere::project(grid, &view, |e| {
                let to_cam = p - grid.point(e);
                let dist = to_cam.norm();
                let unit = to_cam / dist;
                let up = grid.normals[e].cross(&grid.east[e]);
                let view_local = Vec3::new(unit.dot(&grid.normals[e]), unit.dot(&grid.east[e]), unit.dot(&up));
                let quality = imaging::q_shot(camera, focal, dist, view_local.x);
                frame.push(ElementInView {
                    task: j as u32,
                    element: e as u32,
                    quality,
                    view_local,
                    defect: self.elements[start + e].defect,
                });
            });
        }
        // Uses up the coarse viewpoint it was taken from.
        if let Assignment::Coarse(j) = u.assignment {
            let survey = &mut self.surveys[j];
            for (k, vp) in survey.viewpoints.iter().enumerate() {
                if !survey.used[k] && (vp - p).norm() <= crate::observation::ARRIVAL_TOLERANCE {
                    survey.used[k] = true;
                    self.touched.push(j);
                }
            }
        }
        // Capture state (eq 7) and the coarse share of the quality reward (eq 20).
        for e in &frame {
            let j = e.task as usize;
            let gi = self.offsets[j] + e.element as usize;
            let el = &mut self.elements[gi];
            if !el.captured {
                el.captured = true;
                if el.class != ElementClass::Uninspected {
                    let bit = e.element as usize;
                    self.surveys[j].uncaptured[bit / 64] &= !(1 << (bit % 64));
                    self.captured_inspected += 1;
                    self.r_quality[i] += reward::quality(el.weight, e.quality);
                    self.touched.push(j);
                }
            }
        }
        if !self.options.screening {
            if !frame.is_empty() {
                self.demands[i] = self.spec.bandwidth.fine_required;
            }
            self.frames[i] = frame;
            return;
        }
        if frame.is_empty() {
            self.frames[i] = frame;
            return;
        }
        self.report_demand[i] = self.spec.bandwidth.report_required;
        self.demands[i] = self.spec.bandwidth.report_required;
        if let Assignment::Fine { task, slot } = self.uavs[i].assignment {
            let f = &self.fine[task as usize];
            if self.uavs[i].fine_mode {
                if let Some(e) = frame.iter().find(|e| e.task == f.task && e.element == f.element) {
                    let grid = &self.grids[f.task as usize];
                    let dir = (p - grid.point(f.element as usize)).normalize();
                    self.pending[i] =
                        Some(PendingView { task, slot, q_shot: e.quality, dir, view_local: e.view_local });
                    self.demands[i] += self.spec.bandwidth.fine_required;
                }
            }
        }
        self.frames[i] = frame;
    }

    /// Keeps the screening of the best-quality image of an element: U0's identification.
    fn record_screening(&mut self, gi: usize, quality: f64, scores: &ClassScores) {
        let el = &mut self.elements[gi];
        if el.identified.is_none_or(|(q, _)| quality > q) {
            el.identified = Some((quality, *scores));
        }
        el.c_coarse = el.c_coarse.max(screening::c_coarse(scores));
    }

    /// The closed loop at U0 for one screened element: update ω, create a fine task for a new
    /// suspect, give it to the detecting UAV at once if it is free, or queue it by priority.
    fn closed_loop(&mut self, detector: usize, task: u32, element: u32, scores: &ClassScores) {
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
    fn view_slots(&self, task: usize, element: usize) -> Vec<ViewSlot> {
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

    fn assign_fine(&mut self, i: usize, id: u32) -> bool {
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
    fn release_from_fine(&mut self, i: usize) {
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
    fn receive_fine_view(&mut self, i: usize, view: PendingView, q: f64) {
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

    /// The no-screening ablation: U0 gets the whole frame at Q_eff and screens it there.
    fn receive_uploaded_frame(&mut self, i: usize, band: f64) {
        let factor = imaging::bandwidth_factor(band / self.spec.bandwidth.fine_required);
        let mut frame = std::mem::take(&mut self.frames[i]);
        for e in frame.iter_mut() {
            e.quality *= factor;
        }
        let mut scores = std::mem::take(&mut self.scores);
        let mut rng = ScreeningRng::new(self.screening_seed(i, ScreeningStage::AtU0));
        self.screener.screen(&frame, &mut rng, &mut scores);
        for (e, s) in frame.iter().zip(&scores) {
            let gi = self.offsets[e.task as usize] + e.element as usize;
            self.record_screening(gi, e.quality, s);
            let el = &mut self.elements[gi];
            el.delivered_quality = el.delivered_quality.max(e.quality);
            if el.class != ElementClass::Uninspected && screening::is_suspected(s, el.class, &self.spec.screening) {
                el.suspected = true;
            }
        }
        self.scores = scores;
        self.frames[i] = frame;
    }

    /// a_coop = 1: open the current fine task to helpers, if a view is still unheld.
    fn request_help(&mut self, i: usize) {
        if let Assignment::Fine { task, .. } = self.uavs[i].assignment {
            let f = &mut self.fine[task as usize];
            if f.slots.iter().any(|s| !s.done && s.holder.is_none()) {
                f.help_requested = true;
            }
        }
    }

    /// The nearest open help request whose requester is within communication range of UAV i.
    fn nearest_request(&self, i: usize) -> Option<(u32, Vec3)> {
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
    fn accept_help(&mut self, i: usize) {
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

    fn expire_deadlines(&mut self) {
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

    /// A survey is done when no unused viewpoint would capture anything new.
    fn update_survey_done(&mut self, j: usize) {
        let s = &mut self.surveys[j];
        if s.done {
            return;
        }
        let open = (0..s.viewpoints.len()).any(|k| !s.used[k] && and_count(&s.coverage[k], &s.uncaptured) > 0);
        if !open {
            s.done = true;
        }
    }

    fn release_finished_surveys(&mut self) {
        for u in self.uavs.iter_mut() {
            if let Assignment::Coarse(j) = u.assignment {
                if self.surveys[j].done {
                    self.surveys[j].holder = None;
                    u.assignment = Assignment::Idle;
                }
            }
            if let Some(j) = u.suspended_coarse {
                if self.surveys[j].done {
                    self.surveys[j].holder = None;
                    u.suspended_coarse = None;
                }
            }
        }
    }

    /// A grounded UAV gives its work back to U0.
    fn release_depleted(&mut self) {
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
    fn allocate_idle(&mut self) {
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

    fn check_completion(&mut self) {
        if self.completion_step.is_some() {
            return;
        }
        let surveys_done = self.surveys.iter().all(|s| s.done);
        let fine_open = self.fine.iter().any(|f| matches!(f.status, FineStatus::Queued | FineStatus::Active));
        if surveys_done && !fine_open {
            self.completion_step = Some(self.step);
        }
    }

    /// Where each UAV should fly next and where its gimbal aims.
    fn refresh_targets(&mut self) {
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
                    let mut best: Option<(u32, f64, usize)> = None;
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
                    let grid = &self.grids[f.task as usize];
                    let point = grid.point(f.element as usize);
                    let s = &f.slots[slot];
                    let floor = self.spec.min_separation;
                    let d = (s.distance * RETRY_CLOSER.powi(s.attempts as i32)).max(floor);
                    let mut vp = point + s.dir * d;
                    let r = grid.radius + self.spec.min_separation;
                    let from_center = vp - grid.center;
                    if from_center.norm() < r {
                        vp = grid.center + from_center.normalize() * r;
                    }
                    (self.clamp_to_space(vp), point)
                }
            };
            self.uavs[i].viewpoint = viewpoint;
            self.uavs[i].aim = aim;
        }
    }

    /// Builds s_i(t) for every UAV.
    fn observe(&mut self) {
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
                o.help_request = self.nearest_request(i).map(|(_, off)| off);
            }
            self.observations[i] = o;
        }
    }

    /// Everything that changes during an episode, taken between steps: with the mission and
    /// options it rebuilds this exact environment ([`Environment::restore`]). The server stores it
    /// so that a restarted U0 resumes a mission where it was.
    pub fn snapshot(&self) -> Result<EnvSnapshot, StepError> {
        if self.awaiting_screening {
            return Err(StepError::OutOfOrder("snapshot taken in the middle of a step"));
        }
        Ok(EnvSnapshot {
            seed: self.seed,
            step: self.step,
            completion_step: self.completion_step,
            uavs: self.uavs.clone(),
            elements: self.elements.clone(),
            surveys: self.surveys.clone(),
            fine: self.fine.clone(),
            queue: self.queue.clone(),
            captured_inspected: self.captured_inspected,
            total_bandwidth: self.total_bandwidth,
            last_utilisation: self.last_utilisation,
            uploaders_last_step: self.uploaders_last_step,
            shots: self.shots,
            interventions: self.interventions,
        })
    }

    /// Rebuilds an environment from its mission, options and a [`Environment::snapshot`].
    pub fn restore(spec: MissionSpec, options: EnvOptions, snapshot: EnvSnapshot) -> Result<Self, RestoreError> {
        let mut env = Environment::new(spec, options)?;
        let fits = snapshot.uavs.len() == env.uavs.len()
            && snapshot.elements.len() == env.elements.len()
            && snapshot.surveys.len() == env.surveys.len()
            && snapshot
                .surveys
                .iter()
                .zip(&env.surveys)
                .all(|(a, b)| a.used.len() == b.used.len() && a.uncaptured.len() == b.uncaptured.len());
        if !fits {
            return Err(RestoreError::Mismatch);
        }
        env.reset(snapshot.seed);
        for (mine, theirs) in env.surveys.iter_mut().zip(snapshot.surveys) {
            mine.used = theirs.used;
            mine.uncaptured = theirs.uncaptured;
            mine.holder = theirs.holder;
            mine.done = theirs.done;
        }
        env.step = snapshot.step;
        env.completion_step = snapshot.completion_step;
        env.uavs = snapshot.uavs;
        env.elements = snapshot.elements;
        env.fine = snapshot.fine;
        env.queue = snapshot.queue;
        env.captured_inspected = snapshot.captured_inspected;
        env.total_bandwidth = snapshot.total_bandwidth;
        env.last_utilisation = snapshot.last_utilisation;
        env.uploaders_last_step = snapshot.uploaders_last_step;
        env.shots = snapshot.shots;
        env.interventions = snapshot.interventions;
        env.refresh_targets();
        env.observe();
        Ok(env)
    }

    /// The metrics of the episode so far (final once [`Environment::done`]).
    pub fn metrics(&self) -> EpisodeMetrics {
        let n = self.uavs.len() as f64;
        let mut accuracy = [None; DefectClass::COUNT];
        let mut hits = [0u32; DefectClass::COUNT];
        let mut totals = [0u32; DefectClass::COUNT];
        let mut quality_sum = 0.0;
        let mut defective = 0u32;
        let mut false_alarms = 0;
        let (mut key, mut key_captured, mut inspected, mut inspected_captured) = (0u32, 0u32, 0u32, 0u32);
        for el in &self.elements {
            if el.class == ElementClass::Uninspected {
                continue;
            }
            inspected += 1;
            inspected_captured += u32::from(el.captured);
            if el.class == ElementClass::Key {
                key += 1;
                key_captured += u32::from(el.captured);
            }
            match el.defect {
                Some(d) => {
                    defective += 1;
                    quality_sum += el.delivered_quality;
                    totals[d.class.index()] += 1;
                    let correct = el.identified.is_some_and(|(_, s)| {
                        screening::is_suspected(&s, el.class, &self.spec.screening)
                            && screening::top_class(&s) == d.class
                    });
                    hits[d.class.index()] += u32::from(correct);
                }
                None => false_alarms += u32::from(el.suspected),
            }
        }
        for k in 0..DefectClass::COUNT {
            if totals[k] > 0 {
                accuracy[k] = Some(f64::from(hits[k]) / f64::from(totals[k]));
            }
        }
        let ratio = |a: u32, b: u32| if b == 0 { 1.0 } else { f64::from(a) / f64::from(b) };
        let steps = self.completion_step.unwrap_or(self.step);
        EpisodeMetrics {
            completed: self.completion_step.is_some(),
            completion_time: f64::from(steps) * self.spec.time_step,
            total_bandwidth: self.total_bandwidth,
            avg_movement_distance: self.uavs.iter().map(|u| u.distance).sum::<f64>() / n,
            image_quality: if defective == 0 { 0.0 } else { quality_sum / f64::from(defective) },
            detection_accuracy: accuracy,
            energy_used: self.uavs.iter().map(|u| u.ledger.used()).sum(),
            key_coverage: ratio(key_captured, key),
            coverage: ratio(inspected_captured, inspected),
            fine_tasks: self.fine.len() as u32,
            fine_completed: self.fine.iter().filter(|f| f.status == FineStatus::Done).count() as u32,
            fine_expired: self.fine.iter().filter(|f| f.status == FineStatus::Expired).count() as u32,
            false_alarms,
            shots: self.shots,
            separation_interventions: self.interventions,
            episode_return: self.uavs.iter().map(|u| u.reward_sum).sum::<f64>() / n,
            steps: self.step,
        }
    }
}
