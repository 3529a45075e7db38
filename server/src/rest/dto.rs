//! What the REST API reads and answers: request bodies, query parameters and response bodies, each a schema of the OpenAPI document.

use super::*;

/// Body of `POST /missions`: a full mission spec, or a preset and its seed.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct CreateMissionBody {
    /// A mission spec: the JSON document `kestrel scenario` prints.
    #[schema(value_type = Option<Object>)]
    pub spec: Option<serde_json::Value>,
    /// Or a preset to generate.
    pub preset: Option<PresetBody>,
    /// Episode seed (screening randomness); defaults to the preset's seed, or 0.
    pub seed: Option<u64>,
    /// The policy the workers fly: greedy-fine (default), greedy-coop, greedy-u0, auction, no-screening,
    /// no-feedback, or a learned one the workers hold (maddpg, iql, mappo).
    pub policy: Option<String>,
    /// Step only when every UAV's action is in; the metrics then equal `kestrel eval`'s.
    pub lockstep: Option<bool>,
}

/// A preset and the seed to generate it with.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct PresetBody {
    /// small, medium, paper-default or paper-hard.
    pub name: String,
    /// Generator seed.
    pub seed: u64,
}

/// A mission.
#[derive(Debug, Serialize, ToSchema)]
pub(crate) struct Mission {
    /// Mission id.
    pub id: String,
    /// Name.
    pub name: String,
    /// Where it is in its life.
    #[schema(schema_with = super::openapi::mission_status)]
    pub status: MissionStatus,
    /// Steps committed.
    pub step: i64,
    /// Most steps the mission may take.
    pub horizon: i64,
    /// Episode seed.
    pub seed: u64,
    /// The name of the policy the workers fly.
    pub policy: String,
    /// Lockstep stepping.
    pub lockstep: bool,
    /// Number of UAVs.
    pub uavs: i64,
    /// Number of task points.
    pub task_points: i64,
    /// Detections stored.
    pub detections: u64,
    /// Metrics so far (final once ended), as `kestrel eval` names them.
    #[schema(value_type = Object)]
    pub metrics: serde_json::Value,
    /// Why it failed.
    pub error: Option<String>,
    /// Creation time, UTC.
    pub created_at: String,
    /// The id of the token that created it (`null` for missions from before tokens): an
    /// operator sees and cancels its own missions, viewers and admins every one.
    pub owner: Option<String>,
}

/// A list of missions.
#[derive(Serialize, ToSchema)]
pub(crate) struct MissionList {
    /// Newest first.
    pub missions: Vec<Mission>,
    /// Pass as `cursor` for the next page; absent on the last.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_cursor: Option<i64>,
}

/// A page of jobs.
#[derive(Serialize, ToSchema)]
pub(crate) struct JobList {
    /// Newest first.
    pub jobs: Vec<Job>,
    /// Pass as `cursor` for the next page; absent on the last.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_cursor: Option<i64>,
}

/// Which page of a list (`crate::paging`): newest first.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub(crate) struct ListParams {
    /// The previous page's `next_cursor`; absent for the first page.
    #[param(minimum = 1)]
    pub cursor: Option<i64>,
    /// At most this many (1..=1000, default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<i64>,
}

/// A surface element at U0.
#[derive(Serialize, ToSchema)]
pub(crate) struct Element {
    /// Task point.
    pub task: i64,
    /// Element index (band * sectors + sector).
    pub element: i64,
    /// key, normal or uninspected.
    pub class: String,
    /// Importance weight ω.
    pub weight: f64,
    /// Captured at least once (eq 7).
    pub captured: bool,
    /// Highest c_coarse (eq 10).
    pub c_coarse: f64,
    /// Q_final (eq 12) or best delivered quality.
    pub q_final: f64,
    /// Flagged as a suspected defect.
    pub suspected: bool,
}

/// Elements of a mission.
#[derive(Serialize, ToSchema)]
pub(crate) struct ElementList {
    /// Task point by task point.
    pub elements: Vec<Element>,
}

/// A UAV as last committed.
#[derive(Serialize, ToSchema)]
pub(crate) struct Uav {
    /// UAV index.
    pub uav: i64,
    /// Position [x, y, z], metres in the mission's local frame (x east, y north, z up).
    pub position: [f64; 3],
    /// Remaining energy.
    pub energy: f64,
    /// What it works on: idle, survey, fine, ...
    pub assignment: String,
    /// The worker flying it, if any.
    pub worker: Option<String>,
}

/// The UAVs of a mission.
#[derive(Serialize, ToSchema)]
pub(crate) struct UavList {
    /// By index.
    pub uavs: Vec<Uav>,
}

/// One image a UAV took: a waypoint with its camera action, as flight-plan export writes it.
#[derive(Serialize, Deserialize, ToSchema)]
pub(crate) struct Shot {
    /// Step it was taken in (its detections carry the same step).
    pub step: i64,
    /// UAV index.
    pub uav: i64,
    /// Where the UAV stood [x, y, z], metres in the mission's local frame (x east, y north, z up).
    pub position: [f64; 3],
    /// The point its gimbal aimed at, in the same frame.
    pub aim: [f64; 3],
    /// `fine` (f_max, a close view of one element) or `coarse` (f_min, a survey image).
    pub resolution: String,
    /// Surface elements in view (eq 5).
    pub elements: i64,
}

/// The images a mission's UAVs took, in step then UAV order.
#[derive(Serialize, Deserialize, ToSchema)]
pub(crate) struct ShotList {
    /// Every image, as of the last committed step.
    pub shots: Vec<Shot>,
}

/// A fine task in U0's queue.
#[derive(Serialize, ToSchema)]
pub(crate) struct FineTask {
    /// Id within the mission.
    pub id: i64,
    /// Task point.
    pub task: i64,
    /// Element.
    pub element: i64,
    /// Priority.
    pub priority: f64,
    /// Where it is in its life.
    #[schema(schema_with = super::openapi::fine_status)]
    pub status: FineStatus,
    /// Deadline step.
    pub deadline: i64,
    /// Accepted views.
    pub views_done: i64,
    /// U_coop.
    pub cooperators: Vec<u32>,
    /// The views U0 accepted, in order.
    pub views: Vec<crate::mission_report::FineView>,
    /// The UAV offering its open views to neighbours (a_coop = 1), while the offer stands.
    pub offered_by: Option<i64>,
}

/// Fine tasks of a mission.
#[derive(Serialize, ToSchema)]
pub(crate) struct TaskList {
    /// In creation order.
    pub tasks: Vec<FineTask>,
}

/// One stored detection.
#[derive(Serialize, ToSchema)]
pub(crate) struct Detection {
    /// Row id (cursor).
    pub id: i64,
    /// Step.
    pub step: i64,
    /// UAV.
    pub uav: i64,
    /// Task point.
    pub task: i64,
    /// Element.
    pub element: i64,
    /// Image quality of the element.
    pub quality: f64,
    /// Confidences: crack, corrosion, loosening, deformation.
    pub scores: [f64; 4],
    /// c_coarse.
    pub c_coarse: f64,
}

/// A page of detections.
#[derive(Serialize, ToSchema)]
pub(crate) struct DetectionPage {
    /// Oldest first.
    pub detections: Vec<Detection>,
    /// Pass as `cursor` for the next page; absent on the last.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_cursor: Option<i64>,
}

/// Cursor pagination.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub(crate) struct PageParams {
    /// Start after this detection id (0: from the start).
    #[param(minimum = 0)]
    pub cursor: Option<i64>,
    /// At most this many (1..=10000, default 1000).
    #[param(minimum = 1, maximum = 10000)]
    pub limit: Option<i64>,
    /// Only the detections of this task point.
    #[param(minimum = 0)]
    pub task: Option<i64>,
}

/// Body of `POST /jobs`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct CreateJobBody {
    /// What it does.
    #[schema(schema_with = super::openapi::job_kind)]
    pub kind: JobKind,
    /// The kind's request: eval {"scenario": "small", "method": "greedy-fine", "episodes": 5, "seed":
    /// 1000}; report {"episodes": 20, "seed": 1000}; train {"algo": "maddpg", "scenario": "small",
    /// "episodes": 2000, "seed": 1}.
    #[schema(value_type = Object)]
    pub spec: serde_json::Value,
}

/// A job.
#[derive(Serialize, ToSchema)]
pub(crate) struct Job {
    /// Job id.
    pub id: String,
    /// What it does.
    #[schema(schema_with = super::openapi::job_kind)]
    pub kind: JobKind,
    /// Where it is in its life.
    #[schema(schema_with = super::openapi::job_status)]
    pub status: JobStatus,
    /// Parameters.
    #[schema(value_type = Object)]
    pub spec: serde_json::Value,
    /// Worker running it.
    pub worker_id: Option<String>,
    /// Result when done.
    #[schema(value_type = Option<Object>)]
    pub result: Option<serde_json::Value>,
    /// Error when failed.
    pub error: Option<String>,
    /// The id of the token that submitted it (`null` for jobs from before tokens).
    pub owner: Option<String>,
}

/// Metric query.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub(crate) struct MetricParams {
    /// Only metrics with a step greater than this.
    pub after: Option<i64>,
}

/// One job metric.
#[derive(Serialize, ToSchema)]
pub(crate) struct Metric {
    /// Step (episode for evaluation jobs).
    pub step: i64,
    /// Stable name, e.g. eval/completion_time.
    pub name: String,
    /// Value.
    pub value: f64,
}

/// Metrics of a job.
#[derive(Serialize, ToSchema)]
pub(crate) struct MetricList {
    /// In step order.
    pub metrics: Vec<Metric>,
}

/// A stored mission as the API shows it.
impl From<&MissionRecord> for Mission {
    fn from(r: &MissionRecord) -> Self {
        Mission {
            metrics: serde_json::from_str(&r.metrics_json).unwrap_or(serde_json::Value::Null),
            id: r.id.clone(),
            name: r.name.clone(),
            status: r.status,
            step: r.step,
            horizon: r.horizon,
            seed: r.seed as u64,
            policy: r.policy.clone(),
            lockstep: r.lockstep,
            uavs: r.uavs,
            task_points: r.task_points,
            detections: r.detections as u64,
            error: r.error.clone(),
            created_at: r.created_at.clone(),
            owner: r.owner.clone(),
        }
    }
}

/// A stored job as the API shows it.
impl From<JobRecord> for Job {
    fn from(j: JobRecord) -> Self {
        Job {
            spec: serde_json::from_str(&j.spec_json).unwrap_or(serde_json::Value::Null),
            result: j.result_json.as_deref().and_then(|r| serde_json::from_str(r).ok()),
            id: j.id,
            kind: j.kind,
            status: j.status,
            worker_id: j.worker_id,
            error: j.error,
            owner: j.owner,
        }
    }
}

/// Which form of the mission report.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub(crate) struct ReportParams {
    /// json or html; without it, html when the client accepts HTML and not JSON, else json.
    pub format: Option<ReportFormat>,
}

/// The forms of the mission report.
#[derive(Clone, Copy, Debug, Deserialize, ToSchema, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub(crate) enum ReportFormat {
    /// The report as JSON.
    Json,
    /// The report as one HTML page.
    Html,
}
