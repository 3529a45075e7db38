//! The dashboard U0 serves at `/`: three static files compiled into the binary (no build chain,
//! no CDN), a plain ES module that polls the public REST API with the user's own token. Static
//! files rather than server-rendered pages because the views are live (UAVs move, curves grow)
//! and must show exactly what a client of the API gets; the pages themselves hold no data, so
//! they are open, while every API call they make needs a viewer token.

use axum::Router;
use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::get;

/// Each file: its path, content type and text.
const FILES: [(&str, &str, &str); 3] = [
    ("/", "text/html; charset=utf-8", include_str!("dashboard/index.html")),
    ("/ui/app.js", "text/javascript; charset=utf-8", include_str!("dashboard/app.js")),
    ("/ui/style.css", "text/css; charset=utf-8", include_str!("dashboard/style.css")),
];

/// Only this origin's script and style, no inline script, no framing: the page renders API text
/// as text, and this stops anything else from running if that ever slipped.
const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; connect-src 'self'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

/// Whether `path` is one of the dashboard's files (open to all: they carry no data).
pub(crate) fn serves(path: &str) -> bool {
    FILES.iter().any(|(p, _, _)| *p == path)
}

/// The dashboard's routes.
pub(crate) fn router<S: Clone + Send + Sync + 'static>() -> Router<S> {
    FILES.iter().fold(Router::new(), |router, &(path, content_type, body)| {
        router.route(
            path,
            get(move || async move {
                let headers = [
                    (header::CONTENT_TYPE, content_type),
                    (header::CONTENT_SECURITY_POLICY, CSP),
                    (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
                    (header::CACHE_CONTROL, "no-cache"),
                ];
                (headers, body).into_response()
            }),
        )
    })
}
