//! The rows the store reads back, and how they spell the model's kinds.

use super::*;
use kestrel_core::env::FineStatus;

use crate::role::Role;

/// A bearer token as stored: never the secret, only its hash.
#[derive(Clone, Debug, FromRow)]
pub struct TokenRecord {
    /// Public id, the `<id>` of `kst_<id>_<secret>`.
    pub id: String,
    /// Who or what it is for.
    pub name: String,
    /// What it may do (the schema's CHECK admits these names only).
    #[sqlx(try_from = "String")]
    pub role: Role,
    /// Hex SHA-256 of the secret.
    pub secret_hash: String,
    /// Creation time, UTC.
    pub created_at: String,
    /// Revocation time, UTC, once revoked.
    pub revoked_at: Option<String>,
    /// Hex SHA-256 of the client certificate (DER) the token is bound to, if any.
    pub cert_sha256: Option<String>,
}

/// A registered worker as stored.
#[derive(Clone, Debug, FromRow)]
pub struct WorkerRecord {
    /// Its capabilities, as JSON.
    pub capabilities_json: String,
    /// The token that registered it (none for workers registered before tokens existed).
    pub token_id: Option<String>,
}

/// A mission as stored.
#[derive(Clone, Debug, FromRow)]
pub struct MissionRecord {
    /// Mission id.
    pub id: String,
    /// Mission name.
    pub name: String,
    /// Episode seed.
    pub seed: i64,
    /// The name of the policy the workers run, as stored: parsed where the mission is resumed,
    /// so a name only another build knows fails that mission and not every read of the table.
    pub policy: String,
    /// Whether steps wait for every action.
    pub lockstep: bool,
    /// Where it is in its life.
    #[sqlx(try_from = "String")]
    pub status: MissionStatus,
    /// Steps committed.
    pub step: i64,
    /// Most steps the mission may take.
    pub horizon: i64,
    /// Number of UAVs.
    pub uavs: i64,
    /// Number of task points.
    pub task_points: i64,
    /// Metrics after the last committed step, as JSON.
    pub metrics_json: String,
    /// Detections stored.
    pub detections: i64,
    /// Why it failed, if it did.
    pub error: Option<String>,
    /// When it was created (UTC, ISO 8601).
    pub created_at: String,
    /// The id of the token that created it (`None` for missions from before tokens).
    #[sqlx(rename = "token_id")]
    pub owner: Option<String>,
}

/// A stored shot: one image a UAV took ([`kestrel_core::env::ShotReport`]).
#[derive(Clone, Debug, FromRow)]
pub struct ShotRecord {
    /// Step it was taken in.
    pub step: i64,
    /// UAV that took it.
    pub uav: i64,
    /// Where the UAV stood, local metres.
    pub x: f64,
    /// North.
    pub y: f64,
    /// Up.
    pub z: f64,
    /// Where its gimbal aimed, local metres.
    pub aim_x: f64,
    /// North.
    pub aim_y: f64,
    /// Up.
    pub aim_z: f64,
    /// At the fine focal length.
    pub fine: bool,
    /// Surface elements in view.
    pub elements: i64,
}

/// A stored detection.
#[derive(Clone, Debug, FromRow)]
pub struct DetectionRecord {
    /// Row id, also the pagination cursor.
    pub id: i64,
    /// Step of the image.
    pub step: i64,
    /// UAV that took it.
    pub uav: i64,
    /// Task point.
    pub task: i64,
    /// Element.
    pub element: i64,
    /// Image quality of the element.
    pub quality: f64,
    /// Crack confidence.
    pub crack: f64,
    /// Corrosion confidence.
    pub corrosion: f64,
    /// Loosening confidence.
    pub loosening: f64,
    /// Deformation confidence.
    pub deformation: f64,
    /// c_coarse (eq 10).
    pub c_coarse: f64,
}

/// One detection to store: an element in an image, the image's quality there, and what the
/// screener said of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectionRow {
    /// Task point.
    pub task: u32,
    /// Element of the task point's grid.
    pub element: u32,
    /// The image's quality at the element.
    pub quality: f64,
    /// Confidences: crack, corrosion, loosening, deformation.
    pub scores: kestrel_core::screening::ClassScores,
}

impl DetectionRow {
    /// c_coarse (eq 10), as core computes it.
    pub fn c_coarse(&self) -> f64 {
        kestrel_core::screening::c_coarse(&self.scores)
    }
}

/// A row with the integer key that orders its list (`crate::paging`).
#[derive(FromRow)]
pub(super) struct Keyed<T> {
    /// The key.
    #[sqlx(rename = "seq")]
    pub(super) key: i64,
    /// The row.
    #[sqlx(flatten)]
    pub(super) row: T,
}

/// A stored UAV: where it was at the last commit.
#[derive(Clone, Debug, FromRow)]
pub struct UavRecord {
    /// UAV index.
    pub uav: i64,
    /// Position, metres (local frame).
    pub x: f64,
    /// Position.
    pub y: f64,
    /// Position.
    pub z: f64,
    /// Remaining energy.
    pub energy: f64,
    /// What it works on (survey, fine, ...).
    pub assignment: String,
    /// The worker whose lease it is under, if any.
    pub worker_id: Option<String>,
}

/// A stored element.
#[derive(Clone, Debug, FromRow)]
pub struct ElementRecord {
    /// Task point.
    pub task: i64,
    /// Element.
    pub element: i64,
    /// key | normal | uninspected.
    pub class: String,
    /// Importance weight.
    pub weight: f64,
    /// Capture state.
    pub captured: bool,
    /// Highest c_coarse.
    pub c_coarse: f64,
    /// Quality U0 holds.
    pub q_final: f64,
    /// Flagged as suspect.
    pub suspected: bool,
}

/// A stored fine task.
#[derive(Clone, Debug, FromRow)]
pub struct FineTaskRecord {
    /// Id within the mission.
    pub id: i64,
    /// Task point.
    pub task: i64,
    /// Element.
    pub element: i64,
    /// Queue priority.
    pub priority: f64,
    /// Where it is in its life.
    #[sqlx(try_from = "String")]
    pub status: FineStatus,
    /// Deadline step.
    pub deadline: i64,
    /// Accepted views.
    pub views_done: i64,
    /// U_coop as a JSON array.
    pub cooperators: String,
    /// The accepted views as a JSON array (`kestrel_core::env::AcceptedView`).
    pub views_json: String,
    /// The UAV whose offer of its open views stands.
    pub offered_by: Option<i64>,
}

/// A stored job.
#[derive(Clone, Debug, FromRow)]
pub struct JobRecord {
    /// Job id.
    pub id: String,
    /// What it does.
    #[sqlx(try_from = "String")]
    pub kind: JobKind,
    /// Parameters as JSON.
    pub spec_json: String,
    /// Where it is in its life.
    #[sqlx(try_from = "String")]
    pub status: JobStatus,
    /// Worker running it.
    pub worker_id: Option<String>,
    /// Result as JSON when done.
    pub result_json: Option<String>,
    /// Error when failed.
    pub error: Option<String>,
    /// The id of the token that submitted it (`None` for jobs from before tokens).
    #[sqlx(rename = "token_id")]
    pub owner: Option<String>,
}

/// One job metric.
#[derive(Clone, Debug, FromRow)]
pub struct JobMetricRecord {
    /// Step (for evaluation jobs: the episode index).
    pub step: i64,
    /// Stable metric name.
    pub name: String,
    /// Value.
    pub value: f64,
}
