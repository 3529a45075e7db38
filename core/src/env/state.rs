//! The per-episode state the environment keeps: what each UAV, element, survey and fine task is
//! doing between steps. Snapshots serialise it as it is.

use serde::{Deserialize, Serialize};

use crate::energy::EnergyLedger;
use crate::mission::Vec3;
use crate::observation::AssignmentKind;
use crate::screening::{ClassScores, Defect, ElementClass};

/// What a UAV is doing, as U0 assigned it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(super) enum Assignment {
    Idle,
    Coarse(usize),
    Fine { task: u32, slot: usize },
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

#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct UavState {
    pub(super) position: Vec3,
    pub(super) ledger: EnergyLedger,
    pub(super) fine_mode: bool,
    pub(super) assignment: Assignment,
    /// A survey put on hold while the UAV does a fine task; it resumes afterwards.
    pub(super) suspended_coarse: Option<usize>,
    pub(super) distance: f64,
    /// Where to fly and where to aim.
    pub(super) viewpoint: Vec3,
    pub(super) aim: Vec3,
    pub(super) reward_sum: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct ElementState {
    pub(super) class: ElementClass,
    pub(super) weight: f64,
    pub(super) captured: bool,
    pub(super) c_coarse: f64,
    pub(super) defect: Option<Defect>,
    /// Screening of the best-quality image U0 knows of: (quality, scores).
    pub(super) identified: Option<(f64, ClassScores)>,
    /// Best quality delivered to U0 (Q_final for fine-imaged elements).
    pub(super) delivered_quality: f64,
    pub(super) suspected: bool,
    pub(super) fine_task: Option<u32>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct CoarseSurvey {
    #[serde(skip)]
    pub(super) viewpoints: Vec<Vec3>,
    /// Where the gimbal aims from each viewpoint.
    #[serde(skip)]
    pub(super) aims: Vec<Vec3>,
    /// Bitset over elements per viewpoint: what a shot from there would capture.
    #[serde(skip)]
    pub(super) coverage: Vec<Vec<u64>>,
    pub(super) used: Vec<bool>,
    /// Bitset of inspected elements not captured yet.
    pub(super) uncaptured: Vec<u64>,
    pub(super) holder: Option<usize>,
    pub(super) done: bool,
    pub(super) mean_weight: f64,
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
pub(super) struct ViewSlot {
    pub(super) dir: Vec3,
    pub(super) distance: f64,
    pub(super) holder: Option<usize>,
    pub(super) done: bool,
    pub(super) attempts: u32,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct FineTask {
    pub(super) task: u32,
    pub(super) element: u32,
    pub(super) deadline: u32,
    pub(super) priority: f64,
    pub(super) slots: Vec<ViewSlot>,
    /// Unit directions of accepted views, Φ_done (eq 16).
    pub(super) views: Vec<Vec3>,
    /// U_coop with each member's best Q (eq 17, eq 18).
    pub(super) coop: Vec<(usize, f64)>,
    pub(super) status: FineStatus,
    pub(super) help_requested: bool,
}

/// A fine view waiting for its upload to finish.
#[derive(Clone, Copy, Debug)]
pub(super) struct PendingView {
    pub(super) task: u32,
    pub(super) slot: usize,
    pub(super) q_shot: f64,
    pub(super) dir: Vec3,
    pub(super) view_local: Vec3,
}
