//! The per-episode state the environment keeps: what each UAV, element, survey and fine task is
//! doing between steps. Snapshots serialise it as it is.

use serde::{Deserialize, Serialize};

use crate::energy::EnergyLedger;
use crate::observation::AssignmentKind;
use crate::screening::{ClassScores, Defect, ElementClass};
use crate::vector::Vec3;

/// What a UAV is doing, as U0 assigned it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(super) enum Assignment {
    /// Nothing: holding position (or flying to base once the mission is over).
    Idle,
    /// Surveying task point j.
    Coarse(usize),
    /// Flying or shooting view slot `slot` of fine task `task`.
    Fine {
        /// Fine task id.
        task: u32,
        /// Its view slot.
        slot: usize,
    },
}

impl Assignment {
    /// What kind of work it is, as observations and reports name it.
    pub(super) fn kind(self) -> AssignmentKind {
        match self {
            Assignment::Idle => AssignmentKind::Idle,
            Assignment::Coarse(_) => AssignmentKind::Coarse,
            Assignment::Fine { .. } => AssignmentKind::Fine,
        }
    }
}

/// One UAV.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct UavState {
    /// p_i(t) (eq 2).
    pub(super) position: Vec3,
    /// Its energy books (eq 3, 15).
    pub(super) ledger: EnergyLedger,
    /// Camera at the longest focal length.
    pub(super) fine_mode: bool,
    /// What it works on now.
    pub(super) assignment: Assignment,
    /// A survey put on hold while the UAV does a fine task; it resumes afterwards.
    pub(super) suspended_coarse: Option<usize>,
    /// Distance flown so far.
    pub(super) distance: f64,
    /// Where to fly next.
    pub(super) viewpoint: Vec3,
    /// Where the gimbal aims.
    pub(super) aim: Vec3,
    /// Reward summed over the episode.
    pub(super) reward_sum: f64,
    /// The open fine tasks it detected and keeps ([`super::FineService::Detector`]).
    #[serde(default)]
    pub(super) own: Vec<u32>,
    /// The view slots (task, slot) it won, in service order ([`super::FineService::Auction`]).
    #[serde(default)]
    pub(super) plan: Vec<(u32, usize)>,
    /// A fine image being exposed: the UAV holds still until it is taken.
    #[serde(default)]
    pub(super) exposure: Option<Exposure>,
    /// What it does next, in order ([`super::FineService::Planner`]).
    #[serde(default)]
    pub(super) route: Vec<Stop>,
    /// The Dryden gust it flies in, world frame, m/s ([`crate::wind`]); zero in calm air.
    #[serde(default)]
    pub(super) gust: Vec3,
}

/// One stop of a UAV's route under the planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(super) enum Stop {
    /// Survey task point j; laid out as viewpoints ([`Stop::Viewpoint`]) when the UAV begins it.
    Survey(u32),
    /// Shoot from coarse viewpoint `viewpoint` of task point `task`.
    Viewpoint {
        /// Task point index.
        task: u32,
        /// Its viewpoint.
        viewpoint: u32,
    },
    /// Fly view slot `slot` of fine task `task`.
    View {
        /// Fine task id.
        task: u32,
        /// Its view slot.
        slot: u32,
    },
}

/// A fine image in the making: shot on the viewpoint, taken after the UAV has held still for
/// `FineSpec::hover_steps` steps (the shooting step counts), then uploaded.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub(super) struct Exposure {
    /// The view it will deliver.
    pub(super) view: PendingView,
    /// Steps still to hold after this one.
    pub(super) steps_left: u32,
}

/// One surface element c_{d,b}. In a snapshot, a field at its starting value is left out (most
/// elements are never seen): the stream bench's snapshot (48,000 elements) went from 8.7 to 3.2 MB,
/// and snapshots written with every field still read.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct ElementState {
    /// Key, normal or uninspected.
    pub(super) class: ElementClass,
    /// Importance weight ω (eq 6), raised by the closed loop.
    pub(super) weight: f64,
    /// Capture state (eq 7).
    #[serde(default, skip_serializing_if = "is_false")]
    pub(super) captured: bool,
    /// Highest c_coarse screened so far (eq 10).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub(super) c_coarse: f64,
    /// The planted defect, if any (ground truth).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) defect: Option<Defect>,
    /// Screening of the best-quality image U0 knows of: (quality, scores).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) identified: Option<(f64, ClassScores)>,
    /// Best quality delivered to U0 (Q_final for fine-imaged elements).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub(super) delivered_quality: f64,
    /// Flagged as a suspected defect.
    #[serde(default, skip_serializing_if = "is_false")]
    pub(super) suspected: bool,
    /// The fine task raised for it, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) fine_task: Option<u32>,
}

/// Whether a flag is at its starting value (left out of snapshots).
fn is_false(b: &bool) -> bool {
    !*b
}

/// Whether a value is exactly +0.0, its starting value (left out of snapshots; -0.0 is kept, so
/// a restored state is bit for bit the same).
fn is_zero(x: &f64) -> bool {
    x.to_bits() == 0
}

/// The coarse survey of one task point.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct CoarseSurvey {
    /// Where its shots are taken from.
    #[serde(skip)]
    pub(super) viewpoints: Vec<Vec3>,
    /// Where the gimbal aims from each viewpoint.
    #[serde(skip)]
    pub(super) aims: Vec<Vec3>,
    /// Bitset over elements per viewpoint: what a shot from there would capture.
    #[serde(skip)]
    pub(super) coverage: Vec<Vec<u64>>,
    /// Viewpoints used up: shot from (in wind: with nothing they cover left, or
    /// `SURVEY_SHOTS_MAX` times).
    pub(super) used: Vec<bool>,
    /// Shots taken from each viewpoint so far.
    #[serde(default)]
    pub(super) shots: Vec<u32>,
    /// Bitset of inspected elements not captured yet.
    pub(super) uncaptured: Vec<u64>,
    /// The UAV surveying it.
    pub(super) holder: Option<usize>,
    /// No unused viewpoint would capture anything new.
    pub(super) done: bool,
    /// Mean weight of its inspected elements (the observation's priority).
    pub(super) mean_weight: f64,
}

/// State of a fine task.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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

impl FineStatus {
    /// Every status, in the order [`FineStatus::name`] spells them.
    pub const ALL: [FineStatus; 4] = [FineStatus::Queued, FineStatus::Active, FineStatus::Done, FineStatus::Expired];

    /// Its name, as snapshots, the store and REST spell it: `queued`, `active`, `done`, `expired`.
    pub fn name(self) -> &'static str {
        match self {
            FineStatus::Queued => "queued",
            FineStatus::Active => "active",
            FineStatus::Done => "done",
            FineStatus::Expired => "expired",
        }
    }

    /// The status called `name`.
    pub fn from_name(name: &str) -> Option<FineStatus> {
        FineStatus::ALL.into_iter().find(|s| s.name() == name)
    }
}

impl TryFrom<String> for FineStatus {
    type Error = crate::spec_error::SpecError;

    fn try_from(name: String) -> Result<Self, Self::Error> {
        FineStatus::from_name(&name)
            .ok_or_else(|| crate::spec_error::SpecError::new("status", format!("unknown fine-task status '{name}'")))
    }
}

impl std::fmt::Display for FineStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

impl Serialize for FineStatus {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for FineStatus {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        FineStatus::try_from(String::deserialize(d)?).map_err(|e| serde::de::Error::custom(e.reason))
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
/// One view a fine task needs.
pub(super) struct ViewSlot {
    /// Unit direction from the element to the viewpoint.
    pub(super) dir: Vec3,
    /// Distance of the viewpoint from the element, before retakes move it closer.
    pub(super) distance: f64,
    /// The UAV flying it now.
    pub(super) holder: Option<usize>,
    /// Its view was accepted.
    pub(super) done: bool,
    /// Views U0 rejected so far; each retake flies closer.
    pub(super) attempts: u32,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
/// One fine task: a suspect's view slots, who works on it, and what U0 has of it.
pub(super) struct FineTask {
    /// Task point index.
    pub(super) task: u32,
    /// Element index in its grid.
    pub(super) element: u32,
    /// The UAV whose on-board screening raised it.
    #[serde(default)]
    pub(super) detector: usize,
    /// Step by which it must be done.
    pub(super) deadline: u32,
    /// The UAV that offered its open views to neighbours (a_coop = 1), if any.
    #[serde(default)]
    pub(super) offered_by: Option<usize>,
    /// When a helper first joined: the step by which the offering UAV alone would have taken
    /// every view still open then. Eq 21 is paid only if the task is done sooner.
    #[serde(default)]
    pub(super) solo_finish: Option<u32>,
    /// U0's priority: the element's updated weight.
    pub(super) priority: f64,
    /// The views it needs (one accepted view per slot; more for a suspect that looks
    /// directional), each with its holder and attempts.
    pub(super) slots: Vec<ViewSlot>,
    /// Unit directions of accepted views, Φ_done (eq 16).
    pub(super) views: Vec<Vec3>,
    /// What U0 kept of each accepted view, in order (for the mission report).
    #[serde(default)]
    pub(super) accepted: Vec<AcceptedView>,
    /// U_coop with each member's best Q (eq 17, eq 18).
    pub(super) coop: Vec<(usize, f64)>,
    /// Queued, active, done or expired.
    pub(super) status: FineStatus,
    /// Offered to neighbours in range (a_coop = 1).
    pub(super) help_requested: bool,
}

impl FineTask {
    /// A new task for element `element` of task point `task`, queued, with nothing done yet.
    pub(super) fn new(
        task: u32,
        element: u32,
        detector: usize,
        deadline: u32,
        priority: f64,
        slots: Vec<ViewSlot>,
    ) -> Self {
        FineTask {
            task,
            element,
            detector,
            deadline,
            offered_by: None,
            solo_finish: None,
            priority,
            slots,
            views: Vec::new(),
            accepted: Vec::new(),
            coop: Vec::new(),
            status: FineStatus::Queued,
            help_requested: false,
        }
    }
}

/// A fine view U0 accepted: who shot it, when, how well, and from where.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AcceptedView {
    /// The UAV that shot it.
    pub uav: u32,
    /// The step its upload finished.
    pub step: u32,
    /// Its effective quality at U0 (eq 9).
    pub quality: f64,
    /// The camera's direction in the element's tangent frame (x along the outward normal).
    pub view_local: Vec3,
    /// The seed of U0's screening of it: with the real detector at U0 it re-renders exactly the
    /// image U0 scored (the surrogate renders nothing).
    pub seed: u64,
}

impl AcceptedView {
    /// Angle between the camera's direction and the element's outward normal, degrees.
    pub fn incidence_deg(&self) -> f64 {
        self.view_local.x.clamp(-1.0, 1.0).acos().to_degrees()
    }
}

/// A fine view waiting for its upload to finish.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub(super) struct PendingView {
    /// Fine task id.
    pub(super) task: u32,
    /// The view slot it was shot for.
    pub(super) slot: usize,
    /// Q_shot before the uplink (eq 8).
    pub(super) q_shot: f64,
    /// Unit direction from the element to the camera.
    pub(super) dir: Vec3,
    /// That direction in the element's tangent frame.
    pub(super) view_local: Vec3,
    /// Shot from the slot's viewpoint (within the arrival tolerance): only then does a rejection
    /// move the viewpoint closer for a retake.
    pub(super) on_viewpoint: bool,
}

#[cfg(test)]
mod tests {
    use super::FineStatus;

    #[test]
    fn a_fine_status_reads_and_writes_as_its_name() {
        // Snapshots hold these spellings: they must never change.
        let names: Vec<&str> = FineStatus::ALL.iter().map(|s| s.name()).collect();
        assert_eq!(names, ["queued", "active", "done", "expired"]);
        for s in FineStatus::ALL {
            assert_eq!(serde_json::to_value(s).unwrap(), s.name());
            assert_eq!(serde_json::from_value::<FineStatus>(s.name().into()).unwrap(), s);
            assert_eq!(FineStatus::try_from(s.to_string()), Ok(s));
        }
        let unknown = serde_json::from_str::<FineStatus>(r#""stale""#).unwrap_err().to_string();
        assert!(unknown.contains("unknown fine-task status 'stale'"), "{unknown}");
    }
}
