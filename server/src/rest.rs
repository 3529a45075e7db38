//! The REST API (axum) and its OpenAPI document, generated from these handlers and types.
//! Every error is JSON `{"error": {"code", "message", "field"}}` with a 4xx status for bad input.

use std::sync::Arc;

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, PathRejection, QueryRejection};
use axum::extract::{DefaultBodyLimit, Path, Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Extension, Json, Router};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, OpenApi, ToSchema};

use crate::App;
use crate::auth::Principal;
use crate::error::{ApiError, ErrorBody, ErrorCode};
use crate::missions::{self, CreateMission};
use crate::paging::Page;
use crate::store::{DetectionRecord, ElementRecord, FineTaskRecord, JobMetricRecord, JobRecord, MissionRecord};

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
    /// small, medium or paper-default.
    pub name: String,
    /// Generator seed.
    pub seed: u64,
}

/// A mission.
#[derive(Debug, Serialize, ToSchema)]
pub(crate) struct MissionView {
    /// Mission id.
    pub id: String,
    /// Name.
    pub name: String,
    /// running, completed, cancelled or failed.
    pub status: String,
    /// Steps committed.
    pub step: i64,
    /// Most steps the mission may take.
    pub horizon: i64,
    /// Episode seed.
    pub seed: u64,
    /// Policy.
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
    pub missions: Vec<MissionView>,
    /// Pass as `cursor` for the next page; absent on the last.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_cursor: Option<i64>,
}

/// A page of jobs.
#[derive(Serialize, ToSchema)]
pub(crate) struct JobList {
    /// Newest first.
    pub jobs: Vec<JobView>,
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
pub(crate) struct ElementView {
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
    pub elements: Vec<ElementView>,
}

/// A UAV as last committed.
#[derive(Serialize, ToSchema)]
pub(crate) struct UavView {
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
    pub uavs: Vec<UavView>,
}

/// One image a UAV took: a waypoint with its camera action, as flight-plan export writes it.
#[derive(Serialize, Deserialize, ToSchema)]
pub(crate) struct ShotView {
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
    pub shots: Vec<ShotView>,
}

/// A fine task in U0's queue.
#[derive(Serialize, ToSchema)]
pub(crate) struct TaskView {
    /// Id within the mission.
    pub id: i64,
    /// Task point.
    pub task: i64,
    /// Element.
    pub element: i64,
    /// Priority.
    pub priority: f64,
    /// queued, active, done or expired.
    pub status: String,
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
    pub tasks: Vec<TaskView>,
}

/// One stored detection.
#[derive(Serialize, ToSchema)]
pub(crate) struct DetectionView {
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
    pub detections: Vec<DetectionView>,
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
    /// `eval`, `report` or `train`.
    pub kind: JobKind,
    /// The kind's request: eval {"scenario": "small", "method": "greedy-fine", "episodes": 5, "seed":
    /// 1000}; report {"episodes": 20, "seed": 1000}; train {"algo": "maddpg", "scenario": "small",
    /// "episodes": 2000, "seed": 1}.
    #[schema(value_type = Object)]
    pub spec: serde_json::Value,
}

/// A job.
#[derive(Serialize, ToSchema)]
pub(crate) struct JobView {
    /// Job id.
    pub id: String,
    /// Kind.
    pub kind: String,
    /// queued, running, succeeded, failed or cancelled.
    pub status: String,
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

/// The kinds of job U0 queues (`kestrel_core::job::JobRequest`).
#[derive(Clone, Copy, Debug, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub(crate) enum JobKind {
    /// Evaluate one method on a scenario over seeds.
    Eval,
    /// The paper's tables and figures.
    Report,
    /// Train a learner.
    Train,
}

impl JobKind {
    /// The job kind this names.
    pub(crate) fn kind(self) -> kestrel_core::job::JobKind {
        match self {
            JobKind::Eval => kestrel_core::job::JobKind::Eval,
            JobKind::Report => kestrel_core::job::JobKind::Report,
            JobKind::Train => kestrel_core::job::JobKind::Train,
        }
    }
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
pub(crate) struct MetricView {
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
    pub metrics: Vec<MetricView>,
}

fn mission_view(r: &MissionRecord) -> MissionView {
    MissionView {
        metrics: serde_json::from_str(&r.metrics_json).unwrap_or(serde_json::Value::Null),
        id: r.id.clone(),
        name: r.name.clone(),
        status: r.status.name().to_string(),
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

fn job_view(j: JobRecord) -> JobView {
    JobView {
        spec: serde_json::from_str(&j.spec_json).unwrap_or(serde_json::Value::Null),
        result: j.result_json.as_deref().and_then(|r| serde_json::from_str(r).ok()),
        id: j.id,
        kind: j.kind.name().to_string(),
        status: j.status.name().to_string(),
        worker_id: j.worker_id,
        error: j.error,
        owner: j.owner,
    }
}

fn body_error(r: BytesRejection) -> ApiError {
    if r.status() == StatusCode::PAYLOAD_TOO_LARGE {
        ApiError { code: ErrorCode::TooLarge, message: "the request body is too large".into(), field: None }
    } else {
        ApiError::invalid("(body)", r.body_text())
    }
}

fn parse_json<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let de = &mut serde_json::Deserializer::from_slice(bytes);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        ApiError::invalid(if path == "." { "(body)".to_string() } else { path }, e.into_inner().to_string())
    })
}

fn path_id(p: Result<Path<String>, PathRejection>) -> Result<String, ApiError> {
    p.map(|Path(id)| id).map_err(|e| ApiError::invalid("id", e.body_text()))
}

fn query<T>(q: Result<Query<T>, QueryRejection>) -> Result<T, ApiError> {
    q.map(|Query(t)| t).map_err(|e| ApiError::invalid("(query)", e.body_text()))
}

/// Parses the body of `POST /missions` into a [`CreateMission`].
pub(crate) fn create_request(body: CreateMissionBody, key: Option<String>) -> Result<CreateMission, ApiError> {
    let (spec, default_seed) = match (body.spec, body.preset) {
        (Some(spec), None) => (missions::spec_from_json(&spec.to_string(), "spec")?, 0),
        (None, Some(p)) => (missions::preset_mission(&p.name, p.seed)?, p.seed),
        (Some(_), Some(_)) => return Err(ApiError::invalid("spec", "give either spec or preset, not both")),
        (None, None) => return Err(ApiError::invalid("spec", "give spec (a mission spec) or preset")),
    };
    let key = missions::idempotency_key(key, "Idempotency-Key")?;
    Ok(CreateMission {
        spec,
        seed: body.seed.unwrap_or(default_seed),
        policy: missions::policy_name(body.policy.as_deref().unwrap_or_default(), "policy")?,
        lockstep: body.lockstep.unwrap_or(false),
        idempotency_key: key,
        owner: None,
    })
}

/// The request's `Idempotency-Key` header, unchecked but for being text.
fn idempotency_header(headers: &HeaderMap) -> Result<Option<String>, ApiError> {
    headers
        .get("idempotency-key")
        .map(|v| {
            v.to_str().map(str::to_string).map_err(|_| ApiError::invalid("Idempotency-Key", "must be visible ASCII"))
        })
        .transpose()
}

/// Creates a mission.
#[utoipa::path(post, path = "/missions", request_body = CreateMissionBody,
    params(("Idempotency-Key" = Option<String>, Header, description = "Retries with the same key return the first mission")),
    responses((status = 201, body = MissionView, description = "Created",
               headers(("Location" = String, description = "The mission's path, /missions/{id}"))), (status = 200, body = MissionView, description = "Already created with this Idempotency-Key"),
              (status = 400, body = ErrorBody), (status = 409, body = ErrorBody, description = "Idempotency-Key used before for a different request"),
              (status = 413, body = ErrorBody)))]
async fn create_mission(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<impl IntoResponse, ApiError> {
    let body: CreateMissionBody = parse_json(&body.map_err(body_error)?)?;
    let mut req = create_request(body, idempotency_header(&headers)?)?;
    req.owner = caller.map(|Extension(p)| p.token_id);
    let (rec, created) = app.missions.create(req).await?;
    let status = if created { StatusCode::CREATED } else { StatusCode::OK };
    let location = [(axum::http::header::LOCATION, format!("/missions/{}", rec.id))];
    Ok((status, location, Json(mission_view(&rec))))
}

/// Lists missions, newest first.
#[utoipa::path(get, path = "/missions", params(ListParams),
    responses((status = 200, body = MissionList), (status = 400, body = ErrorBody)))]
async fn list_missions(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    q: Result<Query<ListParams>, QueryRejection>,
) -> Result<Json<MissionList>, ApiError> {
    let q = query(q)?;
    let page = Page::from_query(q.cursor, q.limit)?;
    let owner = Principal::only_own(who(&caller));
    let (missions, next_cursor) = page.cut(app.store.missions(page.before, page.fetch(), owner).await?);
    Ok(Json(MissionList { missions: missions.iter().map(mission_view).collect(), next_cursor }))
}

/// Lists jobs, newest first.
#[utoipa::path(get, path = "/jobs", params(ListParams),
    responses((status = 200, body = JobList), (status = 400, body = ErrorBody)))]
async fn list_jobs(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    q: Result<Query<ListParams>, QueryRejection>,
) -> Result<Json<JobList>, ApiError> {
    let q = query(q)?;
    let page = Page::from_query(q.cursor, q.limit)?;
    let owner = Principal::only_own(who(&caller));
    let (jobs, next_cursor) = page.cut(app.store.jobs_page(page.before, page.fetch(), owner).await?);
    Ok(Json(JobList { jobs: jobs.into_iter().map(job_view).collect(), next_cursor }))
}

/// Mission `id` if `caller` may see it (see [`Principal::sees`]), else NOT_FOUND as for no mission.
async fn find_mission(app: &App, id: &str, caller: Option<&Principal>) -> Result<Arc<MissionRecord>, ApiError> {
    app.missions.visible(id, caller).await
}

/// The caller the authentication middleware found.
fn who(caller: &Option<Extension<Principal>>) -> Option<&Principal> {
    caller.as_ref().map(|Extension(p)| p)
}

/// Mission `id`'s spec as stored, JSON.
async fn stored_spec(app: &App, id: &str) -> Result<String, ApiError> {
    app.store
        .mission_spec(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no mission '{}'", crate::error::shown(id))))
}

/// One mission: status, progress and metrics.
#[utoipa::path(get, path = "/missions/{id}", params(("id" = String, Path)),
    responses((status = 200, body = MissionView), (status = 404, body = ErrorBody)))]
async fn get_mission(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Json<MissionView>, ApiError> {
    let id = path_id(id)?;
    Ok(Json(mission_view(&*find_mission(&app, &id, who(&caller)).await?)))
}

/// Cancels a running mission (a finished one is returned as it is).
#[utoipa::path(delete, path = "/missions/{id}", params(("id" = String, Path)),
    responses((status = 200, body = MissionView), (status = 404, body = ErrorBody)))]
async fn cancel_mission(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Json<MissionView>, ApiError> {
    let id = path_id(id)?;
    Ok(Json(mission_view(&app.missions.cancel(&id, who(&caller)).await?)))
}

/// The mission's spec as U0 flies it (a preset's generated in full): the world, the fleet, the
/// task points and their geometry, and the geographic origin if it has one.
#[utoipa::path(get, path = "/missions/{id}/spec", params(("id" = String, Path)),
    responses((status = 200, body = Object, description = "A mission spec, the document `kestrel scenario` prints"),
        (status = 404, body = ErrorBody)))]
async fn mission_spec(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Response, ApiError> {
    let id = path_id(id)?;
    find_mission(&app, &id, who(&caller)).await?;
    let spec = stored_spec(&app, &id).await?;
    Ok(([(axum::http::header::CONTENT_TYPE, "application/json")], spec).into_response())
}

/// U0's fine tasks for a mission.
#[utoipa::path(get, path = "/missions/{id}/tasks", params(("id" = String, Path)),
    responses((status = 200, body = TaskList), (status = 404, body = ErrorBody)))]
async fn mission_tasks(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Json<TaskList>, ApiError> {
    let id = path_id(id)?;
    find_mission(&app, &id, who(&caller)).await?;
    let tasks = app
        .store
        .fine_tasks(&id)
        .await?
        .into_iter()
        .map(|t: FineTaskRecord| TaskView {
            cooperators: serde_json::from_str(&t.cooperators).unwrap_or_default(),
            views: serde_json::from_str::<Vec<kestrel_core::env::AcceptedView>>(&t.views_json)
                .unwrap_or_default()
                .iter()
                .map(crate::mission_report::FineView::from)
                .collect(),
            offered_by: t.offered_by,
            id: t.id,
            task: t.task,
            element: t.element,
            priority: t.priority,
            status: t.status,
            deadline: t.deadline,
            views_done: t.views_done,
        })
        .collect();
    Ok(Json(TaskList { tasks }))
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

/// The mission report: metrics, accuracy per category, every flagged element with its fine
/// views, the planted defects missed. So far, while the mission runs.
#[utoipa::path(get, path = "/missions/{id}/report", params(("id" = String, Path), ReportParams),
    responses((status = 200, description = "The report: JSON, or one HTML page with format=html",
            content((crate::mission_report::MissionReport = "application/json"), (String = "text/html"))),
        (status = 400, body = ErrorBody), (status = 404, body = ErrorBody)))]
async fn mission_report(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
    params: Result<Query<ReportParams>, QueryRejection>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let id = path_id(id)?;
    let p = query(params)?;
    let record = find_mission(&app, &id, who(&caller)).await?;
    let spec = missions::spec_from_json(&stored_spec(&app, &id).await?, "spec")?;
    let elements = app.store.elements(&id).await?;
    let tasks = app.store.fine_tasks(&id).await?;
    let scores = app.store.element_scores(&id).await?;
    let report = crate::mission_report::build(&crate::mission_report::Inputs {
        record: &record,
        spec: &spec,
        elements: &elements,
        tasks: &tasks,
        scores: &scores,
    });
    let accept = headers.get(axum::http::header::ACCEPT).and_then(|v| v.to_str().ok()).unwrap_or("");
    let wants_html = accept.contains("text/html") && !accept.contains("application/json");
    match p.format.unwrap_or(if wants_html { ReportFormat::Html } else { ReportFormat::Json }) {
        ReportFormat::Json => Ok(([(axum::http::header::VARY, "Accept")], Json(report)).into_response()),
        // Served beside the dashboard, whose token a script could read: no script may run here.
        ReportFormat::Html => Ok((
            [
                (axum::http::header::CONTENT_TYPE, "text/html; charset=utf-8"),
                (
                    axum::http::header::CONTENT_SECURITY_POLICY,
                    "default-src 'none'; style-src 'unsafe-inline'; img-src 'self' data:",
                ),
                (axum::http::header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
                (axum::http::header::VARY, "Accept"),
            ],
            crate::mission_report::html(&report),
        )
            .into_response()),
    }
}

/// Every UAV: position, energy, assignment and worker, as of the last committed step.
#[utoipa::path(get, path = "/missions/{id}/uavs", params(("id" = String, Path)),
    responses((status = 200, body = UavList), (status = 404, body = ErrorBody)))]
async fn mission_uavs(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Json<UavList>, ApiError> {
    let id = path_id(id)?;
    find_mission(&app, &id, who(&caller)).await?;
    let uavs = app
        .store
        .uavs(&id)
        .await?
        .into_iter()
        .map(|u| UavView {
            uav: u.uav,
            position: [u.x, u.y, u.z],
            energy: u.energy,
            assignment: u.assignment,
            worker: u.worker_id,
        })
        .collect();
    Ok(Json(UavList { uavs }))
}

/// Every image the UAVs took: where each stood, what it aimed at and at which resolution; the
/// flown routes that `kestrel mission export --format plan|wpl|kml` turns into flight plans.
#[utoipa::path(get, path = "/missions/{id}/shots", params(("id" = String, Path)),
    responses((status = 200, body = ShotList), (status = 404, body = ErrorBody)))]
async fn mission_shots(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Json<ShotList>, ApiError> {
    let id = path_id(id)?;
    find_mission(&app, &id, who(&caller)).await?;
    let shots = app
        .store
        .shots(&id)
        .await?
        .into_iter()
        .map(|s| ShotView {
            step: s.step,
            uav: s.uav,
            position: [s.x, s.y, s.z],
            aim: [s.aim_x, s.aim_y, s.aim_z],
            resolution: if s.fine { "fine" } else { "coarse" }.to_string(),
            elements: s.elements,
        })
        .collect();
    Ok(Json(ShotList { shots }))
}

/// The picture behind an element, re-drawn exactly as it was screened: its best accepted fine
/// view (`view=best`) or the survey image that gave it its highest c_coarse (`view=coarse`), with
/// the planted defect's box in green, U0's detector's boxes in red, and a caption. The
/// `X-Kestrel-Screener` header says what drew the boxes (`surrogate`: no detector, the planted
/// box only, the scores the surrogate's).
#[utoipa::path(get, path = "/missions/{id}/elements/{task}/{element}/image",
    params(("id" = String, Path), ("task" = i64, Path), ("element" = i64, Path), crate::evidence::ImageParams),
    responses((status = 200, description = "A PNG 256 pixels wide and at most 320 high (the view and its caption)",
            content_type = "image/png", body = Vec<u8>),
        (status = 400, body = ErrorBody), (status = 404, body = ErrorBody)))]
async fn element_image(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    path: Result<Path<(String, i64, i64)>, PathRejection>,
    params: Result<Query<crate::evidence::ImageParams>, QueryRejection>,
) -> Result<Response, ApiError> {
    let (id, task, element) = path.map(|Path(p)| p).map_err(|e| ApiError::invalid("task, element", e.body_text()))?;
    let p = params.map(|Query(p)| p).map_err(|e| ApiError::invalid("view", e.body_text()))?;
    let record = find_mission(&app, &id, who(&caller)).await?;
    let spec: kestrel_core::MissionSpec =
        serde_json::from_str(&stored_spec(&app, &id).await?).map_err(ApiError::internal)?;
    let png = crate::evidence::picture(
        &app.store,
        &app.evidence,
        &id,
        record.seed as u64,
        &spec,
        (task, element),
        p.view.unwrap_or_default(),
    )
    .await?;
    Ok((
        [
            (axum::http::header::CONTENT_TYPE, "image/png".to_string()),
            (axum::http::header::X_CONTENT_TYPE_OPTIONS, "nosniff".to_string()),
            (axum::http::HeaderName::from_static("x-kestrel-screener"), app.evidence.name()),
        ],
        png,
    )
        .into_response())
}

/// Every surface element: weight, capture state, c_coarse and Q_final.
#[utoipa::path(get, path = "/missions/{id}/elements", params(("id" = String, Path)),
    responses((status = 200, body = ElementList), (status = 404, body = ErrorBody)))]
async fn mission_elements(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Json<ElementList>, ApiError> {
    let id = path_id(id)?;
    find_mission(&app, &id, who(&caller)).await?;
    let elements = app
        .store
        .elements(&id)
        .await?
        .into_iter()
        .map(|e: ElementRecord| ElementView {
            task: e.task,
            element: e.element,
            class: e.class,
            weight: e.weight,
            captured: e.captured,
            c_coarse: e.c_coarse,
            q_final: e.q_final,
            suspected: e.suspected,
        })
        .collect();
    Ok(Json(ElementList { elements }))
}

/// Detections, oldest first, a page at a time.
#[utoipa::path(get, path = "/missions/{id}/detections", params(("id" = String, Path), PageParams),
    responses((status = 200, body = DetectionPage), (status = 400, body = ErrorBody), (status = 404, body = ErrorBody)))]
async fn mission_detections(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
    params: Result<Query<PageParams>, QueryRejection>,
) -> Result<Json<DetectionPage>, ApiError> {
    let id = path_id(id)?;
    let p = query(params)?;
    let limit = p.limit.unwrap_or(1000);
    if !(1..=10_000).contains(&limit) {
        return Err(ApiError::invalid("limit", format!("must be in 1..=10000, got {limit}")));
    }
    let cursor = p.cursor.unwrap_or(0);
    if cursor < 0 {
        return Err(ApiError::invalid("cursor", "must be >= 0"));
    }
    find_mission(&app, &id, who(&caller)).await?;
    if p.task.is_some_and(|t| t < 0) {
        return Err(ApiError::invalid("task", "must be >= 0"));
    }
    let rows = app.store.detections(&id, p.task, cursor, limit).await?;
    let next_cursor = (rows.len() as i64 == limit).then(|| rows.last().map(|r| r.id)).flatten();
    let detections = rows
        .into_iter()
        .map(|d: DetectionRecord| DetectionView {
            id: d.id,
            step: d.step,
            uav: d.uav,
            task: d.task,
            element: d.element,
            quality: d.quality,
            scores: [d.crack, d.corrosion, d.loosening, d.deformation],
            c_coarse: d.c_coarse,
        })
        .collect();
    Ok(Json(DetectionPage { detections, next_cursor }))
}

/// Queues a job.
#[utoipa::path(post, path = "/jobs", request_body = CreateJobBody,
    params(("Idempotency-Key" = Option<String>, Header, description = "Retries with the same key return the first job")),
    responses((status = 201, body = JobView, description = "Queued",
               headers(("Location" = String, description = "The job's path, /jobs/{id}"))),
              (status = 200, body = JobView, description = "Already queued with this Idempotency-Key"),
              (status = 400, body = ErrorBody), (status = 409, body = ErrorBody, description = "Idempotency-Key used before for a different request"),
              (status = 413, body = ErrorBody)))]
async fn create_job(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<impl IntoResponse, ApiError> {
    let body: CreateJobBody = parse_json(&body.map_err(body_error)?)?;
    let key = missions::idempotency_key(idempotency_header(&headers)?, "Idempotency-Key")?;
    let owner = caller.map(|Extension(p)| p.token_id);
    let (job, created) =
        app.jobs.submit(body.kind.kind().name(), &body.spec.to_string(), owner.as_deref(), key.as_deref()).await?;
    let status = if created { StatusCode::CREATED } else { StatusCode::OK };
    let location = [(axum::http::header::LOCATION, format!("/jobs/{}", job.id))];
    Ok((status, location, Json(job_view(job))))
}

/// One job.
#[utoipa::path(get, path = "/jobs/{id}", params(("id" = String, Path)),
    responses((status = 200, body = JobView), (status = 404, body = ErrorBody)))]
async fn get_job(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Json<JobView>, ApiError> {
    Ok(Json(job_view(app.jobs.visible(&path_id(id)?, who(&caller)).await?)))
}

/// A job's metrics after a step, for dashboards that poll.
#[utoipa::path(get, path = "/jobs/{id}/metrics", params(("id" = String, Path), MetricParams),
    responses((status = 200, body = MetricList), (status = 400, body = ErrorBody), (status = 404, body = ErrorBody)))]
async fn job_metrics(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
    params: Result<Query<MetricParams>, QueryRejection>,
) -> Result<Json<MetricList>, ApiError> {
    let id = path_id(id)?;
    let p = query(params)?;
    app.jobs.visible(&id, who(&caller)).await?;
    let metrics = app
        .store
        .job_metrics(&id, p.after, 100_000)
        .await?
        .into_iter()
        .map(|m: JobMetricRecord| MetricView { step: m.step, name: m.name, value: m.value })
        .collect();
    Ok(Json(MetricList { metrics }))
}

#[derive(OpenApi)]
#[openapi(
    info(title = "Kestrel", description = "U0, the coordinator of cooperative multi-UAV inspection."),
    paths(
        create_mission,
        list_missions,
        get_mission,
        cancel_mission,
        mission_spec,
        mission_uavs,
        mission_shots,
        mission_report,
        mission_tasks,
        mission_elements,
        element_image,
        mission_detections,
        create_job,
        list_jobs,
        get_job,
        job_metrics,
        healthz,
        readyz,
        metrics
    ),
    components(schemas(ErrorBody, ApiError, LivenessView, ReportFormat, crate::evidence::ImageView)),
    modifiers(&BearerAuth),
    security(("bearer" = []))
)]
struct ApiDoc;

/// Declares the bearer token every route asks for, and the 401 and 403 every route may answer.
struct BearerAuth;

impl utoipa::Modify for BearerAuth {
    fn modify(&self, doc: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityScheme};
        use utoipa::openapi::{RefOr, ResponseBuilder, content::ContentBuilder};
        let components = doc.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                Http::builder()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some("A token from `kestrel token create`: viewers read, operators also write"))
                    .build(),
            ),
        );
        let error = || {
            ContentBuilder::new().schema(Some(RefOr::Ref(utoipa::openapi::Ref::from_schema_name("ErrorBody")))).build()
        };
        for (path, item) in doc.paths.paths.iter_mut() {
            if crate::auth::rest_access(&axum::http::Method::GET, path) == crate::auth::Access::Open {
                continue;
            }
            for op in [&mut item.get, &mut item.post, &mut item.delete].into_iter().flatten() {
                for (code, why) in [
                    ("401", "No token, or one U0 does not accept"),
                    ("403", "The token's role may not do this"),
                    ("429", "The token's rate limit or quota is reached"),
                ] {
                    let response = ResponseBuilder::new().description(why).content("application/json", error()).build();
                    op.responses.responses.insert(code.into(), RefOr::T(response));
                }
            }
        }
    }
}

/// The OpenAPI document of this API.
pub(crate) fn openapi() -> utoipa::openapi::OpenApi {
    ApiDoc::openapi()
}

/// What `/readyz` checked.
#[derive(Serialize, ToSchema)]
pub(crate) struct ReadinessView {
    /// Every check passed: U0 can serve.
    pub ready: bool,
    /// U0 could take the database's write lock (nothing written).
    pub database_writable: bool,
    /// Migrations applied to the database.
    pub migrations_applied: Option<u64>,
    /// Migrations this build carries; ready needs them all applied.
    pub migrations_known: u64,
    /// What failed, when something did.
    pub problems: Vec<String>,
}

/// Readiness: 200 when the database is writable and its migrations current, else 503. Open.
#[utoipa::path(get, path = "/readyz", security(()),
    responses((status = 200, body = ReadinessView), (status = 503, body = ReadinessView)))]
async fn readyz(State(app): State<Arc<App>>) -> (StatusCode, Json<ReadinessView>) {
    let r = app.store.readiness().await;
    let mut problems = Vec::new();
    if let Err(e) = &r.writable {
        problems.push(format!("database not writable: {e}"));
    }
    match &r.applied {
        Ok(n) if *n == r.known => {}
        Ok(n) => problems.push(format!("{n} of {} migrations applied", r.known)),
        Err(e) => problems.push(format!("migrations unreadable: {e}")),
    }
    let view = ReadinessView {
        ready: problems.is_empty(),
        database_writable: r.writable.is_ok(),
        migrations_applied: r.applied.ok().map(|n| n as u64),
        migrations_known: r.known as u64,
        problems,
    };
    (if view.ready { StatusCode::OK } else { StatusCode::SERVICE_UNAVAILABLE }, Json(view))
}

/// Prometheus metrics in the text exposition format (0.0.4): missions and jobs by status,
/// workers and leases, detections, screening confidences, fine tasks, uplink and energy, job
/// progress, request latencies. Needs a viewer or operator token.
#[utoipa::path(get, path = "/metrics",
    responses((status = 200, body = String, content_type = "text/plain; version=0.0.4"), (status = 401, body = ErrorBody)))]
async fn metrics(State(app): State<Arc<App>>) -> Result<Response, ApiError> {
    let counts = app.store.status_counts().await?;
    let body = app.telemetry.encode(&counts, app.registry.stats());
    Ok(([(axum::http::header::CONTENT_TYPE, crate::telemetry::Telemetry::content_type())], body).into_response())
}

/// What `/healthz` checked.
#[derive(Serialize, ToSchema)]
pub(crate) struct LivenessView {
    /// U0 answered: its HTTP server and async runtime run, and the worker registry's and the
    /// mission runners' locks were free to take (a deadlock there would hang this answer).
    pub alive: bool,
    /// The checks, in words.
    pub checked: Vec<&'static str>,
    /// Seconds since U0 started.
    pub uptime_s: f64,
    /// Missions whose runner runs in this U0.
    pub missions_hosted: u64,
    /// Workers with an open session.
    pub workers_connected: u64,
}

/// Liveness: 200 with what it checked; the database is not touched (that is readiness), so a
/// busy disk does not get U0 restarted. Open.
#[utoipa::path(get, path = "/healthz", security(()), responses((status = 200, body = LivenessView)))]
async fn healthz(State(app): State<Arc<App>>) -> Json<LivenessView> {
    let workers_connected = app.registry.stats().workers_connected;
    Json(LivenessView {
        alive: true,
        checked: vec![
            "the HTTP server and its async runtime answer",
            "the worker registry's lock is free",
            "the mission runners' lock is free",
        ],
        uptime_s: app.started.elapsed().as_secs_f64(),
        missions_hosted: app.missions.hosted() as u64,
        workers_connected,
    })
}

async fn openapi_json() -> Json<utoipa::openapi::OpenApi> {
    Json(openapi())
}

async fn not_found() -> ApiError {
    ApiError::not_found("no such route")
}

/// A known route asked with a method it does not answer: 405 with the JSON error, like every
/// other refusal (axum answers an empty body otherwise).
async fn method_not_allowed(method: axum::http::Method, uri: axum::http::Uri) -> ApiError {
    ApiError {
        code: crate::error::ErrorCode::MethodNotAllowed,
        message: format!("{} does not answer {method}", uri.path()),
        field: None,
    }
}

/// The REST router.
pub(crate) fn router(app: Arc<App>, max_body_bytes: usize) -> Router {
    Router::new()
        .route("/missions", get(list_missions).post(create_mission))
        .route("/missions/{id}", get(get_mission).delete(cancel_mission))
        .route("/missions/{id}/spec", get(mission_spec))
        .route("/missions/{id}/uavs", get(mission_uavs))
        .route("/missions/{id}/shots", get(mission_shots))
        .route("/missions/{id}/report", get(mission_report))
        .route("/missions/{id}/tasks", get(mission_tasks))
        .route("/missions/{id}/elements", get(mission_elements))
        .route("/missions/{id}/elements/{task}/{element}/image", get(element_image))
        .route("/missions/{id}/detections", get(mission_detections))
        .route("/jobs", get(list_jobs).post(create_job))
        .route("/jobs/{id}", get(get_job))
        .route("/jobs/{id}/metrics", get(job_metrics))
        .route("/openapi.json", get(openapi_json))
        .route("/metrics", get(metrics))
        .route("/healthz", get(healthz))
        .route("/readyz", get(readyz))
        .merge(crate::dashboard::router())
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(max_body_bytes))
        .with_state(app)
}

#[cfg(test)]
mod tests {
    use super::JobKind;

    #[test]
    fn the_documented_job_kinds_are_the_kinds_core_parses() {
        let documented = [JobKind::Eval, JobKind::Report, JobKind::Train].map(JobKind::kind);
        assert_eq!(documented, kestrel_core::job::JobKind::ALL);
        for kind in documented {
            // The REST body spells each kind as core names it.
            let parsed: JobKind = serde_json::from_value(serde_json::json!(kind.name())).unwrap();
            assert_eq!(parsed.kind(), kind);
        }
    }
}
