//! The dashboard U0 serves at `/`: three static files compiled into the binary (no build chain,
//! no CDN), a plain ES module that polls the public REST API with the user's own token. Static
//! files rather than server-rendered pages because the views are live (UAVs move, curves grow)
//! and must show exactly what a client of the API gets; the pages themselves hold no data, so
//! they are open, while every API call they make needs a viewer token.

use axum::Router;
use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::get;

/// The page, its script and its style.
const INDEX: &str = include_str!("dashboard/index.html");
const APP_JS: &str = include_str!("dashboard/app.js");
const STYLE: &str = include_str!("dashboard/style.css");

/// Only this origin's script and style, no inline script, no framing: the page renders API text
/// as text, and this stops anything else from running if that ever slipped.
const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; connect-src 'self'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

fn file(content_type: &'static str, body: &'static str) -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CONTENT_SECURITY_POLICY, CSP),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
}

/// Whether `path` is one of the dashboard's files (open to all: they carry no data).
pub(crate) fn serves(path: &str) -> bool {
    matches!(path, "/" | "/ui/app.js" | "/ui/style.css")
}

/// The dashboard's routes.
pub(crate) fn router<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/", get(|| async { file("text/html; charset=utf-8", INDEX) }))
        .route("/ui/app.js", get(|| async { file("text/javascript; charset=utf-8", APP_JS) }))
        .route("/ui/style.css", get(|| async { file("text/css; charset=utf-8", STYLE) }))
}
