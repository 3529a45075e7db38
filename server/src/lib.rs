//! kestrel-server: U0, the coordinator, as a service.
//!
//! The public API is small: [`start`] a U0 from a [`ServerConfig`] and talk to it over REST and
//! gRPC like any client, or administer its bearer [`tokens`] in its database file. Everything
//! else is private to the crate.
//!
//! # Layout
//!
//! - `config`: the typed configuration of `kestrel serve` ([`ServerConfig`], [`Limits`]).
//! - `auth`: bearer tokens and roles, one middleware in front of REST and gRPC; [`tokens`]
//!   administers them.
//! - `store`: SQLite or PostgreSQL through sqlx, with the mission leases that let several
//!   replicas share one database; every SQL statement lives there.
//! - `registry`: connected workers and their leases on UAVs and jobs; `outbox`: the bounded
//!   queue back to each worker's session.
//! - `mission_cache`: the missions' latest rows in memory, for readers.
//! - `runner`: one running mission, stepping the world model with the workers' actions and screenings.
//! - `missions`: creating, resuming, watching and cancelling missions.
//! - `listen`: the REST listener, with header, idle and request timeouts ([`HttpTimeouts`]).
//! - `admission`: the caps on connections, per peer and in total, and the deadline to present a
//!   token ([`ConnectionLimits`]), for both listeners.
//! - `jobs`: the job queue (evaluations, reports, training) and its dispatch to workers.
//! - `grpc`: the mission, agent and job services, health and reflection.
//! - `rest`: the REST API and its OpenAPI document.
//! - `dashboard`: the live dashboard at `/`, static files that poll the REST API.
//! - [`mission_report`]: the report of one mission, as JSON or HTML.
//! - `evidence`: the picture behind an element, re-drawn as it was screened, as PNG.
//! - `telemetry`: the Prometheus metrics at `/metrics` and the request-latency middlewares.
//! - `tls`: TLS for both APIs from one certificate ([`TlsIdentity`]).
//! - `paging`: keyset paging for every list, REST and gRPC.
//! - `error`: the one error type, as JSON for REST and as a status for gRPC.

mod admission;
mod auth;
mod config;
mod dashboard;
mod error;
mod evidence;
mod grpc;
mod jobs;
mod listen;
mod mission_cache;
pub mod mission_report;
mod missions;
mod outbox;
mod paging;
mod registry;
mod rest;
mod role;
mod runner;
/// The store is public only to its own benchmark (`--features bench-store`).
#[cfg(feature = "bench-store")]
pub mod store;
#[cfg(not(feature = "bench-store"))]
#[allow(unreachable_pub, reason = "its API is public to the benchmark under --features bench-store")]
mod store;
mod telemetry;
mod tls;
pub mod tokens;

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

pub use admission::ConnectionLimits;
pub use config::{Limits, ScreenerSource, ServerConfig};
pub use listen::HttpTimeouts;
pub use store::{Database, StoreError};
pub use tls::{TlsError, TlsIdentity};
use tokio::net::TcpListener;
use tokio::task::JoinHandle;

/// Shared state of the services.
pub(crate) struct App {
    /// The store.
    pub store: store::Store,
    /// Workers and leases.
    pub registry: Arc<registry::Registry>,
    /// Missions.
    pub missions: Arc<missions::Missions>,
    /// Jobs.
    pub jobs: Arc<jobs::Jobs>,
    /// The tokens U0 accepts.
    pub auth: Arc<auth::Auth>,
    /// What `/metrics` exports.
    pub telemetry: Arc<telemetry::Telemetry>,
    /// When U0 started (for `/healthz`'s uptime).
    pub started: std::time::Instant,
    /// A replica heard from within this long is alive (told to registering workers).
    pub replica_window: Duration,
    /// This replica's id.
    pub replica: String,
    /// How long an ack waits for room in a session's queue before the session is cut (the
    /// answer timeout: a worker that long behind has lost its leases anyway).
    pub ack_wait: Duration,
    /// Workers one token may have registered (see [`Limits::workers_per_token`]).
    pub workers_per_token: u32,
    /// What evidence images are drawn with.
    pub evidence: Arc<evidence::EvidenceDetector>,
}

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// The database could not be opened.
    #[error(transparent)]
    Store(#[from] store::StoreError),
    /// An address could not be bound.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// Reflection could not be built from the descriptors.
    #[error(transparent)]
    Reflection(#[from] tonic_reflection::server::Error),
    /// The TLS certificate could not be used.
    #[error(transparent)]
    Tls(#[from] tls::TlsError),
    /// Missions could not be resumed.
    #[error("resuming missions: {0}")]
    Resume(String),
}

/// A started server: where it listens, and its tasks.
pub struct Running {
    /// REST address.
    pub http: SocketAddr,
    /// gRPC address.
    pub grpc: SocketAddr,
    /// The REST server task.
    pub http_task: JoinHandle<std::io::Result<()>>,
    /// The gRPC server task.
    pub grpc_task: JoinHandle<Result<(), tonic::transport::Error>>,
}

/// Runs `round` every `period` on a task of its own, forever; a round that overruns delays the
/// next instead of bunching them.
fn every<F, Fut>(period: Duration, mut round: F)
where
    F: FnMut() -> Fut + Send + 'static,
    Fut: std::future::Future<Output = ()> + Send,
{
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(period);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tick.tick().await;
            round().await;
        }
    });
}

/// Opens the store, resumes running missions, and starts both APIs.
pub async fn start(config: ServerConfig) -> Result<Running, ServerError> {
    let store = store::Store::open(&config.database, config.mission_lease).await?;
    let replica = config.replica_id.clone().unwrap_or_else(|| match config.database {
        store::Database::Sqlite(_) => "u0".to_string(),
        store::Database::Postgres(_) => format!("u0-{}", &uuid::Uuid::new_v4().simple().to_string()[..8]),
    });
    // Three missed renewals and a replica is gone.
    let replica_window = config.mission_lease * 3;
    let registry = Arc::new(registry::Registry::new(config.lease_ttl));
    let telemetry = telemetry::Telemetry::new();
    let pace = runner::Pace {
        step_timeout: config.step_timeout,
        answer_timeout: config.answer_timeout,
        snapshot_every: config.snapshot_every,
        step_interval: config.step_interval,
    };
    let missions = Arc::new(missions::Missions::new(
        store.clone(),
        registry.clone(),
        pace,
        config.limits,
        telemetry.clone(),
        config.screener.clone(),
        replica.clone(),
    ));
    let jobs = Arc::new(jobs::Jobs::new(
        store.clone(),
        registry.clone(),
        config.limits.jobs_per_token,
        telemetry.clone(),
        replica.clone(),
        replica_window,
    ));
    let auth = auth::Auth::load(store.clone(), config.limits.requests_per_second).await?;
    tokio::spawn(auth.clone().reload_forever());
    let app = Arc::new(App {
        store,
        registry,
        missions: missions.clone(),
        jobs: jobs.clone(),
        auth: auth.clone(),
        telemetry: telemetry.clone(),
        started: std::time::Instant::now(),
        replica_window,
        replica: replica.clone(),
        ack_wait: config.answer_timeout,
        workers_per_token: config.limits.workers_per_token,
        evidence: Arc::new(evidence::EvidenceDetector::new(config.evidence_model.clone())),
    });

    let http_listener =
        TcpListener::bind(config.http).await.map_err(|source| ServerError::Bind { addr: config.http, source })?;
    let grpc_listener =
        TcpListener::bind(config.grpc).await.map_err(|source| ServerError::Bind { addr: config.grpc, source })?;
    let http = http_listener.local_addr().map_err(|source| ServerError::Bind { addr: config.http, source })?;
    let grpc = grpc_listener.local_addr().map_err(|source| ServerError::Bind { addr: config.grpc, source })?;
    let scheme = if config.tls.is_some() { "https" } else { "http" };
    // Bound to every interface, U0 cannot know which address workers elsewhere reach it at: it
    // advertises none (workers of other replicas then do not connect to it) unless told.
    let advertised = config.advertise_grpc.clone().unwrap_or_else(|| {
        if grpc.ip().is_unspecified() {
            tracing::warn!(%grpc, "bound to every interface and no --advertise-grpc: other replicas' workers will not be sent here");
            String::new()
        } else {
            format!("{scheme}://{grpc}")
        }
    });
    app.store.register_replica(&replica, &advertised).await?;

    // Renewals on a task and a pool of their own, so that they never wait behind takeovers or
    // step commits; takeovers on another task.
    let renew_every = (config.mission_lease / 3).max(Duration::from_millis(50));
    let leases = store::Store::connect(&config.database, config.mission_lease, 2).await?;
    let renewer = missions.clone();
    every(renew_every, move || {
        let (renewer, leases) = (renewer.clone(), leases.clone());
        async move {
            if let Err(e) = renewer.renew_leases(&leases).await {
                tracing::error!(error = %e.message, "renewing mission leases failed");
            }
        }
    });
    let resumed = missions.take_back_all().await.map_err(|e| ServerError::Resume(e.message))?;
    if resumed > 0 {
        tracing::info!(resumed, "resumed running missions");
    }
    tokio::spawn(jobs.dispatch_forever(Duration::from_millis(200)));
    let keeper = missions.clone();
    every(Duration::from_secs(1), move || {
        keeper.reap();
        std::future::ready(())
    });
    every(renew_every, move || {
        let missions = missions.clone();
        async move {
            if let Err(e) = missions.take_over_lapsed().await {
                tracing::error!(error = %e.message, "taking missions over failed");
            }
        }
    });

    let router = rest::router(app.clone(), config.max_body_bytes)
        .layer(axum::middleware::from_fn_with_state(auth, auth::rest_middleware))
        .route_layer(axum::middleware::from_fn_with_state(telemetry.clone(), telemetry::http_latency))
        .layer(axum::middleware::from_fn_with_state(config.http_timeouts.request, listen::request_deadline))
        .layer(tower_http::trace::TraceLayer::new_for_http());
    let rest_tls = config.tls.as_ref().map(tls::TlsIdentity::rest_acceptor).transpose()?;
    let gate = admission::Gate::new(config.connections);
    let http_task = tokio::spawn(listen::serve(http_listener, router, config.http_timeouts, rest_tls, gate.clone()));
    let routes = grpc::routes(app.clone(), config.max_message_bytes)?;
    let header = config.http_timeouts.header;
    let mut grpc_server = tonic::transport::Server::builder()
        // Bounds a call until its answer's headers: a Session that never says hello, say.
        .timeout(config.http_timeouts.request)
        // tonic otherwise lifts hyper's default cap on streams per connection.
        .max_concurrent_streams(Some(256))
        // Pings find dead peers; the connection age closes live ones; the gate closes those that
        // never present a token. tonic 0.14.5 panics in the connection's task when the age comes
        // with no grace (hyperium/tonic#2522: the spent timer is polled again, and the worker's
        // stream dies with it); with a grace it closes the connection at age + grace instead, so
        // the grace is one more age: a gRPC connection lives twice --max-connection-age-ms.
        .http2_keepalive_interval(Some(header))
        .http2_keepalive_timeout(Some(header))
        .max_connection_age(config.connections.max_age)
        .max_connection_age_grace(config.connections.max_age);
    if let Some(identity) = &config.tls {
        grpc_server = grpc_server.tls_config(identity.grpc_config(header)).map_err(tls::TlsError::from)?;
    }
    let grpc_task =
        tokio::spawn(
            async move { grpc_server.add_routes(routes).serve_with_incoming(gate.incoming(grpc_listener)).await },
        );
    tracing::info!(%http, %grpc, tls = config.tls.is_some(), database = %config.database, engine = app.store.engine(), %replica, %advertised, "U0 listening");
    Ok(Running { http, grpc, http_task, grpc_task })
}
