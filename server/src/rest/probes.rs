//! Liveness, readiness and the Prometheus scrape.

use super::*;

/// What `/readyz` checked.
#[derive(Serialize, ToSchema)]
pub(crate) struct Readiness {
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
    responses((status = 200, body = Readiness), (status = 503, body = Readiness)))]
pub(super) async fn readyz(State(app): State<Arc<App>>) -> (StatusCode, Json<Readiness>) {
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
    let view = Readiness {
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
pub(super) async fn metrics(State(app): State<Arc<App>>) -> Result<Response, ApiError> {
    let counts = app.store.status_counts().await?;
    let body = app.telemetry.encode(&counts, app.registry.stats());
    Ok(([(axum::http::header::CONTENT_TYPE, crate::telemetry::Telemetry::content_type())], body).into_response())
}

/// What `/healthz` checked.
#[derive(Serialize, ToSchema)]
pub(crate) struct Liveness {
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
#[utoipa::path(get, path = "/healthz", security(()), responses((status = 200, body = Liveness)))]
pub(super) async fn healthz(State(app): State<Arc<App>>) -> Json<Liveness> {
    let workers_connected = app.registry.stats().workers_connected;
    Json(Liveness {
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
