//! The multi-agent environment (section 4.1): `reset(seed)`, `step(joint action)` → local
//! observations, per-agent rewards, done, and the episode metrics. U0's side of the mission
//! (coarse allocation, the closed loop, the fine-task queue) runs inside it, so a policy only
//! chooses each UAV's composite action.
//!
//! One step, in order: resolution changes; moves (eq 14) with separation; energy (eq 3 / 15);
//! captures (eq 5, 7, 8) and on-board screening (eq 10); uplink sharing (eq 19) and Q_eff (eq 9);
//! U0 accepts fine views (eq 16, 17), fuses them (eq 12) and runs the closed loop; cooperation
//! (eq 18); deadlines; who serves which fine task; rewards (eq 20-23).
//!
//! # Layout
//!
//! - this file: the [`Environment`], its options, and the step itself (`begin_step`, `finish_step`).
//! - `state`: what each UAV, element, survey and fine task is doing between steps.
//! - `survey`: coarse viewpoints and when a survey is done.
//! - `capture`: what an image shows, capture state, and U0's record of the screenings.
//! - `fine`: the closed loop, fine tasks, U0's acceptance of views, deadlines and completion.
//! - `cooperation`: neighbours in range, help requests and their acceptance (eq 18).
//! - `observe`: the local and joint states, and the targets they report.
//! - `snapshot`: the episode state for a restarted U0.
//! - `report`: element, fine-task and UAV rows, and the episode metrics.

// Steps index several per-UAV buffers in lockstep; index loops read clearer than zips here.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};

use crate::action::{Action, Coop, Shoot};
use crate::allocation::{Allocator, NearestFirst};
use crate::auction;
use crate::bandwidth;
use crate::defect::DefectClass;
use crate::energy::{EnergyLedger, Spend};
use crate::feedback::{self, FineQueue};
use crate::imaging;
use crate::kinematics::{self, Airspace, Obstacle};
use crate::metrics::EpisodeMetrics;
use crate::mission::MissionSpec;
use crate::observation::{AssignmentKind, LocalObservation, MAX_NEIGHBOURS, Neighbour};
use crate::occlusion::Occluders;
use crate::reward;
use crate::screening::{self, ClassScores, ElementClass, ElementInView, Screener, ScreeningRng};
use crate::spec_error::SpecError;
use crate::sphere::{self, SphereGrid};
use crate::surrogate::CalibratedSurrogate;
use crate::vector::Vec3;
use crate::wind::{self, WindField};

mod capture;
mod cooperation;
mod fine;
mod observe;
mod planner;
mod report;
mod reset;
mod snapshot;
mod state;
mod survey;

pub use planner::PlannedShot;
pub use report::{ElementReport, FineTaskReport, ShotReport, UavReport};
pub use snapshot::{EnvSnapshot, RestoreError};
pub use state::{AcceptedView, FineStatus};
use state::{Assignment, CoarseSurvey, ElementState, Exposure, FineTask, PendingView, Stop, UavState, ViewSlot};

/// Coarse viewpoints per task point: directions spread over the sphere (Fibonacci lattice).
const COARSE_VIEWPOINTS: usize = 14;
/// Coarse viewpoints sit this much farther than the distance at which the sphere fills the view.
const COARSE_MARGIN: f64 = 1.15;
/// A fine viewpoint aims for Q_th plus this much, so a slightly-off shot still passes.
const FINE_QUALITY_MARGIN: f64 = 0.1;
/// Most shots from one coarse viewpoint in wind: a shot that left something it covers
/// uncaptured is retaken, at most this many in all.
const SURVEY_SHOTS_MAX: u32 = 3;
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
        x = screening::splitmix64(x.wrapping_add(v));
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
    /// Who serves a fine task once the closed loop has created it.
    pub service: FineService,
}

impl Default for EnvOptions {
    fn default() -> Self {
        EnvOptions { screening: true, feedback: true, control_uplink: false, service: FineService::Detector }
    }
}

/// Who serves the fine tasks the closed loop creates (section 5.3's baselines and the planner).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FineService {
    /// U0's priority queue: the detecting UAV takes a new suspect at once only when it has no
    /// fine task; every other suspect waits in U0's queue for whichever UAV goes idle, however
    /// far (`greedy-u0`).
    U0Queue,
    /// Decentralised service, the method's (section 4.1): the detecting UAV keeps every suspect
    /// it finds and serves their view slots nearest first, retaking a view that falls short of
    /// Q_th; it may offer open views to neighbours in range (a_coop = 1), and a free neighbour
    /// may take one (a_coop = 2). U0 relays offers and assigns nothing (only a grounded UAV's
    /// suspects are handed to the nearest active UAV). Greedy-Fine never offers.
    #[default]
    Detector,
    /// A sequential single-item auction over view slots (`crate::auction`), re-run whenever
    /// the set of open slots changes: each UAV serves the slots it won, in its plan's order.
    Auction,
    /// U0 plans every UAV's route ([`crate::plan`]): the surveys before take-off, for the fleet to
    /// finish soonest, each laid out as its shortest tour of viewpoints; view slots inserted as
    /// suspects arrive, where they add least with every deadline kept.
    Planner,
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
    /// The mission flown: site, fleet, weights, budgets (validated).
    spec: MissionSpec,
    /// How fine work is served and what the UAVs are told ([`EnvOptions`]).
    options: EnvOptions,
    /// Each task point's sphere of m × n elements and its projection (eq 5), in task order.
    grids: Vec<SphereGrid>,
    /// The separation rule that resolves proposed moves into flown ones.
    airspace: Airspace,
    /// The wind over the site, if the mission has one ([`crate::wind`]).
    wind: Option<WindField>,
    /// The spheres that hide what lies behind them, if the mission models occlusion.
    occluders: Option<Occluders>,
    /// Scratch: those of them within reach of the image being taken.
    near_occluders: Occluders,
    /// The on-board screener that scores each element in view (eq 10's P^k).
    screener: Box<dyn Screener>,
    /// How U0 hands queued fine tasks to UAVs.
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
    /// Where each task point's elements start in `elements`.
    offsets: Vec<usize>,
    /// Each task point's survey: its viewpoints and which elements no image has captured yet.
    surveys: Vec<CoarseSurvey>,
    /// Every fine task created so far, by id.
    fine: Vec<FineTask>,
    /// U0's queue of fine tasks waiting for a UAV, by priority.
    queue: FineQueue,
    /// Each UAV's position, energy ledger and assignment.
    uavs: Vec<UavState>,
    /// Steps taken this episode.
    step: u32,
    /// Inspected elements (weight > 0) in the mission.
    inspected: usize,
    /// Inspected elements some image has captured so far.
    captured_inspected: usize,
    /// The step at which every task point was served, once it was.
    completion_step: Option<u32>,
    /// Bandwidth used over the episode, summed over steps (MB).
    total_bandwidth: f64,
    /// The share of the uplink used in the last step, observed by every UAV.
    last_utilisation: f64,
    /// UAVs that uploaded in the last step, which sets the share a UAV expects.
    uploaders_last_step: usize,
    /// Images taken this episode.
    shots: u32,
    /// Moves the separation rule changed this episode.
    interventions: u32,
    /// The open view slots changed since the auction last ran ([`FineService::Auction`]), or
    /// since the planner last re-planned ([`FineService::Planner`]).
    replan: bool,
    /// What each task point's survey costs the planner (empty unless [`FineService::Planner`]).
    survey_costs: Vec<planner::SurveyCost>,
    /// The fine tasks known at take-off ([`Environment::with_foresight`]).
    foresight: Option<Vec<crate::plan::FineWork>>,
    /// Set while the constructor resets: the first real reset plans the take-off.
    constructing: bool,
    // Per-step buffers, one entry a UAV unless said, kept to avoid allocating each step.
    /// Each UAV's local observation after the step (section 4.1's local state).
    observations: Vec<LocalObservation>,
    /// Each UAV's reward for the step (eq 23).
    rewards: Vec<f64>,
    /// Positions at the step's start.
    current: Vec<Vec3>,
    /// Positions the actions ask for.
    proposed: Vec<Vec3>,
    /// Positions after the separation rule.
    resolved: Vec<Vec3>,
    /// How far each UAV's gust pushed it this step ([`Environment::blow`]).
    pushed: Vec<Vec3>,
    /// Each UAV was asked for its full speed this step: it flies on through its shot instead
    /// of braking onto its point (what motion blur takes as its speed at the shot).
    cruising: Vec<bool>,
    /// The elements in each UAV's image this step.
    frames: Vec<Vec<ElementInView>>,
    /// The images taken in the step in progress ([`Environment::step_shots`]).
    step_shots: Vec<ShotReport>,
    /// Scratch for one image's class scores.
    scores: Vec<ClassScores>,
    /// A fine view taken this step, delivered to its task once the upload is allocated.
    pending: Vec<Option<PendingView>>,
    /// What each UAV asks of the uplink this step (MB/s).
    demands: Vec<f64>,
    /// The part of each demand that is the screening report, not the image.
    report_demand: Vec<f64>,
    /// What the uplink grants each UAV this step (eq 19).
    allocations: Vec<f64>,
    /// Each UAV's quality term of the reward this step (eq 20).
    r_quality: Vec<f64>,
    /// Each UAV's cooperation term of the reward this step (eq 21).
    r_collab: Vec<f64>,
    /// Each UAV's expiry penalty this step.
    r_expiry: Vec<f64>,
    /// Energy each UAV spent this step (eq 3; eq 22 charges it).
    spent: Vec<f64>,
    /// Task points whose elements changed this step, for the report.
    touched: Vec<usize>,
}

fn words(n: usize) -> usize {
    n.div_ceil(64)
}

fn and_count(a: &[u64], b: &[u64]) -> u32 {
    a.iter().zip(b).map(|(x, y)| (x & y).count_ones()).sum()
}

impl Environment {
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

    /// Steps a mission that has ended before its horizon without completing forfeits (every
    /// battery flat, or its surveys flown with elements left uncaptured or a fine task expired):
    /// the horizon's remaining steps, as the completion-time metric counts them; else 0.
    fn steps_forfeited(&self) -> f64 {
        if self.done() && !self.completed() { f64::from(self.spec.horizon.saturating_sub(self.step)) } else { 0.0 }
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
        self.step_shots.clear();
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
            self.r_expiry[i] = 0.0;
            self.spent[i] = 0.0;
            self.demands[i] = 0.0;
            self.report_demand[i] = 0.0;
            self.pending[i] = None;
        }
        self.touched.clear();
        let dt = self.spec.time_step;

        // Resolution changes (a_shoot = 2); not while a fine image is being exposed.
        for (u, a) in self.uavs.iter_mut().zip(actions) {
            if !u.ledger.depleted() && u.exposure.is_none() && a.shoot == Shoot::AdjustResolution {
                u.fine_mode = !u.fine_mode;
            }
        }

        // Moves (eq 14), shortened to what the battery can pay for.
        let e_fly = self.spec.energy.per_distance;
        for (i, (u, a)) in self.uavs.iter().zip(actions).enumerate() {
            // A UAV exposing a fine image holds still.
            self.cruising[i] = false;
            self.proposed[i] = if u.ledger.depleted() || u.exposure.is_some() {
                u.position
            } else {
                let max_speed = self.spec.uavs[i].max_speed;
                let mut v = kinematics::clip_speed(a.movement, max_speed) * dt;
                self.cruising[i] = v.norm() >= max_speed * dt * (1.0 - 1e-9);
                let d = v.norm();
                if e_fly > 0.0 && d * e_fly > u.ledger.remaining {
                    v *= u.ledger.remaining / (d * e_fly);
                }
                u.position + v
            };
        }
        self.current.clear();
        self.current.extend(self.uavs.iter().map(|u| u.position));
        self.blow(dt);
        self.interventions += self.airspace.resolve(&self.current, &self.proposed, &mut self.resolved);

        // Energy (eq 3 / eq 15): flight distance, time aloft, shots.
        for i in 0..n {
            let u = &mut self.uavs[i];
            if u.ledger.depleted() {
                continue;
            }
            let d = (self.resolved[i] - u.position).norm();
            // Through the air: the powered part of the move against the mean wind (a gust's
            // push is not flown); in calm air the ground distance.
            let flown = match &self.wind {
                Some(w) => (self.resolved[i] - u.position - self.pushed[i] - w.mean_at(u.position.z) * dt).norm(),
                None => d,
            };
            u.position = self.resolved[i];
            u.distance += d;
            self.spent[i] += u.ledger.spend(Spend::Flight, flown * e_fly);
            self.spent[i] += u.ledger.spend(Spend::Hover, self.spec.energy.per_time * dt);
        }
        // Where it flew says which of its own fine tasks it serves now (before it shoots).
        self.follow_own_choice();
        for i in 0..n {
            if self.uavs[i].exposure.is_some() {
                self.continue_exposure(i);
                continue;
            }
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
            let u = &self.uavs[i];
            self.step_shots.push(ShotReport {
                uav: i as u32,
                step: self.step,
                position: u.position,
                aim: u.aim,
                fine: u.fine_mode,
                elements: self.frames[i].len() as u32,
            });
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
        self.serve_fine();
        self.allocate_idle();
        self.check_completion();

        // The mission's clock runs for the whole fleet until it completes: every UAV pays the
        // step's time (the step that completes the mission included), a UAV with a flat battery
        // too, and a mission that ends before its horizon without completing pays the steps left
        // to the horizon now. Each UAV's time term then sums to the completion time the metric
        // counts, so ending a mission early and incomplete is not a shortcut for the reward.
        let time = -1.0 - self.steps_forfeited();
        for i in 0..n {
            let terms = reward::Terms {
                quality: self.r_quality[i],
                collab: self.r_collab[i],
                energy: reward::energy(self.spent[i]),
                time,
                uplink: -self.allocations[i] * dt,
                expiry: self.r_expiry[i],
            };
            let r = reward::total(&self.spec.reward, &terms);
            self.rewards[i] = r;
            self.uavs[i].reward_sum += r;
        }
        self.refresh_targets();
        self.observe();
        let done = self.done();
        Ok(StepOutcome { observations: &self.observations, rewards: &self.rewards, done })
    }

    /// Wind, between the commands and the separation rule: each flying UAV's gust moves one
    /// step on (Dryden, [`crate::wind`]), and the change in its offset from where it was
    /// commanded (position_lag × gust) pushes it. Nothing happens in calm air.
    fn blow(&mut self, dt: f64) {
        let Some(w) = &self.wind else { return };
        let lag = w.position_lag();
        for i in 0..self.uavs.len() {
            let u = &mut self.uavs[i];
            if u.ledger.depleted() {
                self.pushed[i] = Vec3::zeros();
                continue;
            }
            let air_velocity = (self.proposed[i] - u.position) / dt - w.mean_at(u.position.z);
            let next =
                w.next_gust(u.gust, u.position.z, air_velocity.norm(), dt, wind::normals(self.seed, self.step, i));
            self.pushed[i] = (next - u.gust) * lag;
            self.proposed[i] += self.pushed[i];
            u.gust = next;
        }
    }

    /// Seed of the screener's randomness for UAV `uav`'s image (or U0's screening of it) in the
    /// current step: a pure function of the episode seed, step and UAV, so any process that
    /// screens the image (a worker, or this environment) draws the same numbers.
    pub fn screening_seed(&self, uav: usize, stage: ScreeningStage) -> u64 {
        screening_seed(self.seed, self.step, uav, stage)
    }
}
