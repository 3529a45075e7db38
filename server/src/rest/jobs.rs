//! The job routes: submit, list, read, and a job's metrics.

use super::*;

/// Lists jobs, newest first.
#[utoipa::path(get, path = "/jobs", params(ListParams),
    responses((status = 200, body = JobList), (status = 400, body = ErrorBody)))]
pub(super) async fn list_jobs(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    q: Result<Query<ListParams>, QueryRejection>,
) -> Result<Json<JobList>, ApiError> {
    let q = query(q)?;
    let page = Page::from_query(q.cursor, q.limit)?;
    let owner = Principal::only_own(who(&caller));
    let (jobs, next_cursor) = page.cut(app.store.jobs_page(page.before, page.fetch(), owner).await?);
    Ok(Json(JobList { jobs: jobs.into_iter().map(Job::from).collect(), next_cursor }))
}

/// Queues a job.
#[utoipa::path(post, path = "/jobs", request_body = CreateJobBody,
    params(("Idempotency-Key" = Option<String>, Header, description = "Retries with the same key return the first job")),
    responses((status = 201, body = Job, description = "Queued",
               headers(("Location" = String, description = "The job's path, /jobs/{id}"))),
              (status = 200, body = Job, description = "Already queued with this Idempotency-Key"),
              (status = 400, body = ErrorBody), (status = 409, body = ErrorBody, description = "Idempotency-Key used before for a different request"),
              (status = 413, body = ErrorBody)))]
pub(super) async fn create_job(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<impl IntoResponse, ApiError> {
    let body: CreateJobBody = parse_json(&body.map_err(body_error)?)?;
    let key = crate::missions::idempotency_key(idempotency_header(&headers)?, "Idempotency-Key")?;
    let owner = caller.map(|Extension(p)| p.token_id);
    let (job, created) = app.jobs.submit(body.kind, &body.spec.to_string(), owner.as_deref(), key.as_deref()).await?;
    let status = if created { StatusCode::CREATED } else { StatusCode::OK };
    let location = [(axum::http::header::LOCATION, format!("/jobs/{}", job.id))];
    Ok((status, location, Json(Job::from(job))))
}

/// One job.
#[utoipa::path(get, path = "/jobs/{id}", params(("id" = String, Path)),
    responses((status = 200, body = Job), (status = 404, body = ErrorBody)))]
pub(super) async fn get_job(
    State(app): State<Arc<App>>,
    caller: Option<Extension<Principal>>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Json<Job>, ApiError> {
    Ok(Json(Job::from(app.jobs.visible(&path_id(id)?, who(&caller)).await?)))
}

/// A job's metrics after a step, for dashboards that poll.
#[utoipa::path(get, path = "/jobs/{id}/metrics", params(("id" = String, Path), MetricParams),
    responses((status = 200, body = MetricList), (status = 400, body = ErrorBody), (status = 404, body = ErrorBody)))]
pub(super) async fn job_metrics(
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
        .map(|m: JobMetricRecord| Metric { step: m.step, name: m.name, value: m.value })
        .collect();
    Ok(Json(MetricList { metrics }))
}
