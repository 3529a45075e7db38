//! The OpenAPI document: every route and schema, and the bearer token each route asks for.

use super::*;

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
    components(schemas(ErrorBody, ApiError, Liveness, ReportFormat, crate::evidence::ImageView)),
    modifiers(&BearerAuth),
    security(("bearer" = []))
)]
pub(super) struct ApiDoc;

/// Declares the bearer token every route asks for, and the 401 and 403 every route may answer.
pub(super) struct BearerAuth;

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

pub(super) async fn openapi_json() -> Json<utoipa::openapi::OpenApi> {
    Json(openapi())
}

/// A string schema whose values are `names`: how each status and kind appears in the document,
/// from the one table that spells it.
fn named(names: impl IntoIterator<Item = &'static str>) -> utoipa::openapi::Object {
    utoipa::openapi::ObjectBuilder::new()
        .schema_type(utoipa::openapi::schema::Type::String)
        .enum_values(Some(names))
        .build()
}

/// A mission's status.
pub(crate) fn mission_status() -> utoipa::openapi::Object {
    named(MissionStatus::ALL.map(MissionStatus::name))
}

/// A job's status.
pub(crate) fn job_status() -> utoipa::openapi::Object {
    named(JobStatus::ALL.map(JobStatus::name))
}

/// A job's kind.
pub(crate) fn job_kind() -> utoipa::openapi::Object {
    named(JobKind::ALL.map(JobKind::name))
}

/// A fine task's status.
pub(crate) fn fine_status() -> utoipa::openapi::Object {
    named(FineStatus::ALL.map(FineStatus::name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_document_lists_each_status_and_kind_as_its_table_spells_it() {
        let doc = serde_json::to_value(openapi()).unwrap();
        let values = |schema: &str, field: &str| -> Vec<String> {
            let property = &doc["components"]["schemas"][schema]["properties"][field];
            property["enum"]
                .as_array()
                .unwrap_or_else(|| panic!("{schema}.{field}: {property}"))
                .iter()
                .map(|v| v.to_string())
                .collect()
        };
        let quoted = |names: &[&str]| -> Vec<String> { names.iter().map(|n| format!("\"{n}\"")).collect() };
        assert_eq!(values("Mission", "status"), quoted(&MissionStatus::ALL.map(MissionStatus::name)));
        assert_eq!(values("Job", "status"), quoted(&JobStatus::ALL.map(JobStatus::name)));
        assert_eq!(values("Job", "kind"), quoted(&JobKind::ALL.map(JobKind::name)));
        assert_eq!(values("CreateJobBody", "kind"), quoted(&JobKind::ALL.map(JobKind::name)));
        assert_eq!(values("FineTask", "status"), quoted(&FineStatus::ALL.map(FineStatus::name)));
    }
}
