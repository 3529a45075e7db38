//! The mission routes: create, list, read, cancel, and what a mission stored (spec, UAVs, shots, tasks, elements, detections, report, evidence images).

use super::*;

/// Parses the body of `POST /missions` into a [`CreateMission`].
pub(crate) fn create_request(body: CreateMissionBody, key: Option<String>) -> Result<CreateMission, ApiError> {
    let (spec, default_seed) = match (body.spec, body.preset) {
        (Some(spec), None) => (crate::missions::spec_from_json(&spec.to_string(), "spec")?, 0),
        (None, Some(p)) => (crate::missions::preset_mission(&p.name, p.seed)?, p.seed),
        (Some(_), Some(_)) => return Err(ApiError::invalid("spec", "give either spec or preset, not both")),
        (None, None) => return Err(ApiError::invalid("spec", "give spec (a mission spec) or preset")),
    };
    let key = crate::missions::idempotency_key(key, "Idempotency-Key")?;
    Ok(CreateMission {
        spec,
        seed: body.seed.unwrap_or(default_seed),
        policy: crate::missions::policy_name(body.policy.as_deref().unwrap_or_default(), "policy")?,
        lockstep: body.lockstep.unwrap_or(false),
        idempotency_key: key,
        owner: None,
    })
}

/// Creates a mission.
#[utoipa::path(post, path = "/missions", request_body = CreateMissionBody,
    params(("Idempotency-Key" = Option<String>, Header, description = "Retries with the same key return the first mission")),
    responses((status = 201, body = Mission, description = "Created",
               headers(("Location" = String, description = "The mission's path, /missions/{id}"))), (status = 200, body = Mission, description = "Already created with this Idempotency-Key"),
              (status = 400, body = ErrorBody), (status = 409, body = ErrorBody, description = "Idempotency-Key used before for a different request"),
              (status = 413, body = ErrorBody)))]
pub(super) async fn create_mission(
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
    Ok((status, location, Json(Mission::from(&rec))))
}

/// Lists missions, newest first.
#[utoipa::path(get, path = "/missions", params(ListParams),
    responses((status = 200, body = MissionList), (status = 400, body = ErrorBody)))]
pub(super) async fn list_missions(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    q: Result<Query<ListParams>, QueryRejection>,
) -> Result<Json<MissionList>, ApiError> {
    let q = query(q)?;
    let page = Page::from_query(q.cursor, q.limit)?;
    let owner = Principal::only_own(who(&caller));
    let (missions, next_cursor) = page.cut(app.store.missions(page.before, page.fetch(), owner).await?);
    Ok(Json(MissionList { missions: missions.iter().map(Mission::from).collect(), next_cursor }))
}

/// One mission: status, progress and metrics.
#[utoipa::path(get, path = "/missions/{id}", params(("id" = String, Path)),
    responses((status = 200, body = Mission), (status = 404, body = ErrorBody)))]
pub(super) async fn get_mission(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Json<Mission>, ApiError> {
    let id = path_id(id)?;
    Ok(Json(Mission::from(&*find_mission(&app, &id, who(&caller)).await?)))
}

/// Cancels a running mission (a finished one is returned as it is).
#[utoipa::path(delete, path = "/missions/{id}", params(("id" = String, Path)),
    responses((status = 200, body = Mission), (status = 404, body = ErrorBody)))]
pub(super) async fn cancel_mission(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Json<Mission>, ApiError> {
    let id = path_id(id)?;
    Ok(Json(Mission::from(&app.missions.cancel(&id, who(&caller)).await?)))
}

/// The mission's spec as U0 flies it (a preset's generated in full): the world, the fleet, the
/// task points and their geometry, and the geographic origin if it has one.
#[utoipa::path(get, path = "/missions/{id}/spec", params(("id" = String, Path)),
    responses((status = 200, body = Object, description = "A mission spec, the document `kestrel scenario` prints"),
        (status = 404, body = ErrorBody)))]
pub(super) async fn mission_spec(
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
pub(super) async fn mission_tasks(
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
        .map(|t: FineTaskRecord| FineTask {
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

/// The mission report: metrics, accuracy per category, every flagged element with its fine
/// views, the planted defects missed. So far, while the mission runs.
#[utoipa::path(get, path = "/missions/{id}/report", params(("id" = String, Path), ReportParams),
    responses((status = 200, description = "The report: JSON, or one HTML page with format=html",
            content((crate::mission_report::MissionReport = "application/json"), (String = "text/html"))),
        (status = 400, body = ErrorBody), (status = 404, body = ErrorBody)))]
pub(super) async fn mission_report(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
    params: Result<Query<ReportParams>, QueryRejection>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let id = path_id(id)?;
    let p = query(params)?;
    let record = find_mission(&app, &id, who(&caller)).await?;
    let spec = crate::missions::spec_from_json(&stored_spec(&app, &id).await?, "spec")?;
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
pub(super) async fn mission_uavs(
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
        .map(|u| Uav {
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
pub(super) async fn mission_shots(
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
        .map(|s| Shot {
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
pub(super) async fn element_image(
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
pub(super) async fn mission_elements(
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
        .map(|e: ElementRecord| Element {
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
pub(super) async fn mission_detections(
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
        .map(|d: DetectionRecord| Detection {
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
