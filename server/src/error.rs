//! The one error type of the API: a code, a message and the field at fault, rendered as JSON
//! with an HTTP status for REST and as a gRPC status for gRPC.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// What kind of failure, as REST and gRPC both understand it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The request is malformed or a field is invalid (400 / INVALID_ARGUMENT).
    InvalidArgument,
    /// No token, or one U0 does not accept (401 / UNAUTHENTICATED).
    Unauthenticated,
    /// A valid token whose role may not do this (403 / PERMISSION_DENIED).
    PermissionDenied,
    /// No such mission, job or worker (404 / NOT_FOUND).
    NotFound,
    /// The request conflicts with the resource's state (409 / FAILED_PRECONDITION).
    FailedPrecondition,
    /// The route has no such method (405 / UNIMPLEMENTED).
    MethodNotAllowed,
    /// The request took longer than U0 waits (408 / DEADLINE_EXCEEDED).
    DeadlineExceeded,
    /// A quota or rate limit is reached (429 / RESOURCE_EXHAUSTED).
    QuotaExceeded,
    /// The body is too large (413 / RESOURCE_EXHAUSTED).
    TooLarge,
    /// Something on our side failed (500 / INTERNAL); never caused by input.
    Internal,
}

/// An API error.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct ApiError {
    /// Stable error code: invalid_argument, unauthenticated, permission_denied, not_found,
    /// method_not_allowed, deadline_exceeded, failed_precondition, quota_exceeded, too_large,
    /// internal.
    #[schema(value_type = String)]
    pub code: ErrorCode,
    /// What went wrong, for people.
    pub message: String,
    /// The request field at fault, when one is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

impl ApiError {
    /// An invalid field.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        ApiError { code: ErrorCode::InvalidArgument, message: message.into(), field: Some(field.into()) }
    }

    /// An unknown resource.
    pub fn not_found(what: impl Into<String>) -> Self {
        ApiError { code: ErrorCode::NotFound, message: what.into(), field: None }
    }

    /// A request the resource's state does not allow.
    pub fn precondition(message: impl Into<String>) -> Self {
        ApiError { code: ErrorCode::FailedPrecondition, message: message.into(), field: None }
    }

    /// A quota or rate limit reached.
    pub fn quota(message: impl Into<String>) -> Self {
        ApiError { code: ErrorCode::QuotaExceeded, message: message.into(), field: None }
    }

    /// Our failure; the details go to the log, not to the client.
    pub fn internal(err: impl std::fmt::Display) -> Self {
        tracing::error!(error = %err, "internal error");
        ApiError { code: ErrorCode::Internal, message: "internal error".into(), field: None }
    }
}

impl From<crate::store::StoreError> for ApiError {
    fn from(e: crate::store::StoreError) -> Self {
        ApiError::internal(e)
    }
}

impl From<kestrel_core::validation::SpecError> for ApiError {
    fn from(e: kestrel_core::validation::SpecError) -> Self {
        ApiError::invalid(e.field, e.reason)
    }
}

/// Longest message an error carries back, in characters: a client's 16 MiB id is not echoed
/// back as a 16 MiB `grpc-message`.
pub(crate) const MAX_MESSAGE_CHARS: usize = 500;

/// A client-sent id as an error message shows it: as it is when it looks like an id U0 mints (at
/// most 64 of `A-Z a-z 0-9 - _ . :`), else its first 32 characters escaped and its length, so
/// nothing a client sends reaches a log line or a status raw.
pub(crate) fn shown(id: &str) -> String {
    let plain = id.len() <= 64 && id.chars().all(|c| c.is_ascii_alphanumeric() || "-_.:".contains(c));
    if plain {
        return id.to_string();
    }
    let head: String = id.chars().take(32).flat_map(char::escape_default).collect();
    format!("{head}… ({} bytes)", id.len())
}

/// The JSON body of an error response.
#[derive(Serialize, utoipa::ToSchema)]
pub(crate) struct ErrorBody {
    /// The error.
    pub error: ApiError,
}

impl ApiError {
    /// The message, cut to [`MAX_MESSAGE_CHARS`] and made safe to show.
    fn bounded(mut self) -> Self {
        if self.message.chars().count() > MAX_MESSAGE_CHARS
            || self.message.chars().any(|c| c.is_control() || kestrel_core::validation::is_bidi_control(c))
        {
            self.message = kestrel_core::validation::clean_text(&self.message, MAX_MESSAGE_CHARS);
        }
        if let Some(f) = &self.field {
            if f.chars().count() > 64 {
                self.field = Some(kestrel_core::validation::clean_text(f, 64));
            }
        }
        self
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let this = self.bounded();
        let status = match this.code {
            ErrorCode::InvalidArgument => StatusCode::BAD_REQUEST,
            ErrorCode::Unauthenticated => StatusCode::UNAUTHORIZED,
            ErrorCode::PermissionDenied => StatusCode::FORBIDDEN,
            ErrorCode::NotFound => StatusCode::NOT_FOUND,
            ErrorCode::FailedPrecondition => StatusCode::CONFLICT,
            ErrorCode::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ErrorCode::DeadlineExceeded => StatusCode::REQUEST_TIMEOUT,
            ErrorCode::QuotaExceeded => StatusCode::TOO_MANY_REQUESTS,
            ErrorCode::TooLarge => StatusCode::PAYLOAD_TOO_LARGE,
            ErrorCode::Internal => StatusCode::INTERNAL_SERVER_ERROR,
        };
        (status, Json(ErrorBody { error: this })).into_response()
    }
}

impl From<ApiError> for tonic::Status {
    fn from(e: ApiError) -> Self {
        let e = e.bounded();
        let message = match &e.field {
            Some(f) => format!("{f}: {}", e.message),
            None => e.message.clone(),
        };
        match e.code {
            ErrorCode::InvalidArgument => tonic::Status::invalid_argument(message),
            ErrorCode::Unauthenticated => tonic::Status::unauthenticated(message),
            ErrorCode::PermissionDenied => tonic::Status::permission_denied(message),
            ErrorCode::NotFound => tonic::Status::not_found(message),
            ErrorCode::FailedPrecondition => tonic::Status::failed_precondition(message),
            ErrorCode::MethodNotAllowed => tonic::Status::unimplemented(message),
            ErrorCode::DeadlineExceeded => tonic::Status::deadline_exceeded(message),
            ErrorCode::QuotaExceeded | ErrorCode::TooLarge => tonic::Status::resource_exhausted(message),
            ErrorCode::Internal => tonic::Status::internal(message),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_id_a_client_sent_is_shown_escaped_and_short() {
        assert_eq!(shown("0123abcd-ef"), "0123abcd-ef");
        let forged = shown("x\nERROR kestrel_server: forged");
        assert!(!forged.contains('\n') && forged.starts_with("x\\nERROR"), "{forged}");
        let huge = shown(&"a".repeat(15 << 20));
        assert!(huge.len() < 64 && huge.ends_with("(15728640 bytes)"), "{huge}");
    }

    #[test]
    fn an_error_message_is_bounded_and_clean_on_both_apis() {
        let e = ApiError::invalid("f", format!("{}\u{202E}", "m".repeat(10_000)));
        let status = tonic::Status::from(e.clone());
        assert!(status.message().chars().count() <= MAX_MESSAGE_CHARS + 8, "{}", status.message().len());
        assert!(!status.message().contains('\u{202E}'));
        let body = e.bounded();
        assert!(body.message.chars().count() <= MAX_MESSAGE_CHARS + 1);
    }
}
