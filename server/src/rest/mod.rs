//! The REST API (axum) and its OpenAPI document, generated from these handlers and types.
//! Every error is JSON `{"error": {"code", "message", "field"}}` with a 4xx status for bad input.
//!
//! Layout: this file holds the router and the extractors every route shares; `missions`, `jobs`
//! and `probes` the handlers; `dto` the bodies they read and answer; `openapi` the document.

mod dto;
mod jobs;
mod missions;
pub(crate) mod openapi;
mod probes;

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
use crate::missions::CreateMission;
use crate::paging::Page;
use crate::store::{
    DetectionRecord, ElementRecord, FineTaskRecord, JobKind, JobMetricRecord, JobRecord, JobStatus, MissionRecord,
    MissionStatus,
};
use kestrel_core::env::FineStatus;

pub(crate) use dto::*;
use jobs::*;
use missions::*;
use openapi::*;
use probes::*;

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

/// The request's `Idempotency-Key` header, unchecked but for being text.
fn idempotency_header(headers: &HeaderMap) -> Result<Option<String>, ApiError> {
    headers
        .get("idempotency-key")
        .map(|v| {
            v.to_str().map(str::to_string).map_err(|_| ApiError::invalid("Idempotency-Key", "must be visible ASCII"))
        })
        .transpose()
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
