//! The REST listener: hyper's connection loop with the timeouts `axum::serve` does not set.
//! A client that sends its headers slowly, or holds an idle keep-alive connection, is cut off
//! after [`HttpTimeouts::header`]; a request whose body or answer takes longer than
//! [`HttpTimeouts::request`] gets 408 with the usual JSON error ([`request_deadline`]).

use std::time::Duration;

use axum::Router;
use axum::extract::{Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use hyper_util::server::conn::auto;
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;

/// The REST API's time limits.
#[derive(Clone, Copy, Debug)]
pub struct HttpTimeouts {
    /// Longest wait for a request's headers, from the connection's start or the end of the
    /// previous response (so also how long an idle keep-alive connection stays open).
    pub header: Duration,
    /// Longest time from the headers to the end of the answer, the body's upload included.
    pub request: Duration,
}

impl Default for HttpTimeouts {
    fn default() -> Self {
        HttpTimeouts { header: Duration::from_secs(10), request: Duration::from_secs(30) }
    }
}

/// Middleware: a request not answered within `limit` (a slow body upload included) is 408.
pub(crate) async fn request_deadline(State(limit): State<Duration>, req: Request, next: Next) -> Response {
    match tokio::time::timeout(limit, next.run(req)).await {
        Ok(response) => response,
        Err(_) => crate::error::ApiError {
            code: crate::error::ErrorCode::DeadlineExceeded,
            message: format!("the request took longer than {} ms (a slow body?)", limit.as_millis()),
            field: None,
        }
        .into_response(),
    }
}

/// Serves one connection; once it is `max_age` old, shuts it down gracefully (HTTP/2: GOAWAY, and
/// the open requests finish; HTTP/1: after the current response).
macro_rules! serve_until_old {
    ($connection:expr, $max_age:expr) => {{
        let mut connection = std::pin::pin!($connection);
        tokio::select! {
            ended = connection.as_mut() => ended,
            () = tokio::time::sleep($max_age) => {
                connection.as_mut().graceful_shutdown();
                connection.await
            }
        }
    }};
}

/// Serves `router` on `listener` until the listener fails; over TLS with `tls`. Each connection
/// passes `gate` first, and an HTTP/2 one is asked to close (GOAWAY) at the gate's maximum age.
pub(crate) async fn serve(
    listener: TcpListener,
    router: Router,
    timeouts: HttpTimeouts,
    tls: Option<tokio_rustls::TlsAcceptor>,
    gate: std::sync::Arc<crate::admission::Gate>,
) -> std::io::Result<()> {
    let mut builder = auto::Builder::new(TokioExecutor::new());
    builder.http1().timer(TokioTimer::new()).header_read_timeout(timeouts.header);
    builder.http2().timer(TokioTimer::new()).keep_alive_interval(timeouts.header).keep_alive_timeout(timeouts.header);
    let max_age = gate.limits().max_age;
    loop {
        let (stream, peer) = match listener.accept().await {
            Ok(s) => s,
            // Out of file descriptors and the like: wait and go on rather than stop serving.
            Err(e) if !matches!(e.kind(), std::io::ErrorKind::InvalidInput) => {
                tracing::warn!(error = %e, "accept failed");
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
            Err(e) => return Err(e),
        };
        let Some(stream) = gate.admit(stream) else { continue };
        // The authentication middleware finds the connection here to mark it.
        let info = stream.info();
        let service = TowerToHyperService::new(tower::ServiceExt::map_request(
            router.clone(),
            move |mut req: hyper::Request<hyper::body::Incoming>| {
                req.extensions_mut().insert(info.clone());
                req
            },
        ));
        let builder = builder.clone();
        let tls = tls.clone();
        tokio::spawn(async move {
            let ended = match tls {
                None => serve_until_old!(builder.serve_connection(TokioIo::new(stream), service), max_age),
                // The handshake gets the header timeout too, or a silent client holds the socket.
                Some(acceptor) => match tokio::time::timeout(timeouts.header, acceptor.accept(stream)).await {
                    Ok(Ok(stream)) => {
                        serve_until_old!(builder.serve_connection(TokioIo::new(stream), service), max_age)
                    }
                    Ok(Err(e)) => Err(e.into()),
                    Err(_) => Err("TLS handshake timed out".into()),
                },
            };
            if let Err(e) = ended {
                tracing::debug!(%peer, error = %e, "connection ended");
            }
        });
    }
}
