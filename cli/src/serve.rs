//! `kestrel serve`: U0, the coordinator, with its REST and gRPC APIs.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Args;

use crate::output;

/// Arguments of `kestrel serve`.
#[derive(Args, Debug)]
pub struct ServeArgs {
    /// A TOML file of these settings, one key per flag (`snapshot-every = 7`); flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Where U0 keeps its state: a SQLite file (a path or `sqlite://PATH`, created if missing),
    /// or a PostgreSQL database (`postgres://user@host:port/db`), which several replicas share.
    #[arg(long, default_value = "kestrel.db")]
    db: kestrel_server::Database,
    /// This replica's name in the mission leases (default: `u0` on SQLite, `u0-<random>` on
    /// PostgreSQL). A replica restarted under its old name takes its missions back at once.
    #[arg(long)]
    replica_id: Option<String>,
    /// The gRPC address workers of other replicas are told to reach this one at (default:
    /// `http://` and the bound --grpc address).
    #[arg(long)]
    advertise_grpc: Option<String>,
    /// How long a replica's lease on a mission lasts unrenewed, in ms: a replica that dies has
    /// its missions taken over by another within about this long.
    #[arg(long, default_value_t = 3000, value_parser = clap::value_parser!(u64).range(150..))]
    mission_lease_ms: u64,
    /// What U0 itself screens received fine views and uploads with (workers screen on board
    /// with their own `--screener`).
    #[command(flatten)]
    screener: crate::screener::ScreenerChoice,
    /// REST address (port 0 picks a free one).
    #[arg(long, default_value = "127.0.0.1:8080")]
    http: SocketAddr,
    /// gRPC address (port 0 picks a free one).
    #[arg(long, default_value = "127.0.0.1:50051")]
    grpc: SocketAddr,
    /// Lease time of UAVs and jobs, in milliseconds.
    #[arg(long, default_value_t = 3000)]
    lease_ttl_ms: u64,
    /// Without lockstep, how long a step waits for actions, in milliseconds.
    #[arg(long, default_value_t = 200)]
    step_timeout_ms: u64,
    /// Each mission step takes at least this long, in milliseconds (0: as fast as workers
    /// answer; 1000 flies a Δt = 1 s mission in real time, for watching it on the dashboard).
    #[arg(long, default_value_t = 0)]
    step_interval_ms: u64,
    /// How long a worker may take to answer for a UAV before its lease moves, in milliseconds.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..))]
    answer_timeout_ms: u64,
    /// How long the REST API waits for a request's headers, and keeps an idle connection, in ms.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..))]
    http_header_timeout_ms: u64,
    /// Longest a REST request may take, its body's upload included, in ms (then 408).
    #[arg(long, default_value_t = 30_000, value_parser = clap::value_parser!(u64).range(1..))]
    http_request_timeout_ms: u64,
    /// Connections U0 holds open at once, REST and gRPC together; one more is closed at once.
    #[arg(long, default_value_t = 4096, value_parser = clap::value_parser!(u32).range(1..))]
    max_connections: u32,
    /// Connections U0 holds open at once from one IP address.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..))]
    max_connections_per_peer: u32,
    /// A connection on which no request has presented a valid token within this many ms is closed.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..))]
    authenticate_within_ms: u64,
    /// A REST connection this many ms old is asked to close (HTTP/2: GOAWAY) once its open calls
    /// end; a gRPC connection is closed at twice this age (tonic 0.14.5 cannot close it gracefully).
    #[arg(long, default_value_t = 300_000, value_parser = clap::value_parser!(u64).range(1..))]
    max_connection_age_ms: u64,
    /// Largest REST request body, in bytes (then 413).
    #[arg(long, default_value_t = 4 * 1024 * 1024)]
    max_body_bytes: usize,
    /// Largest gRPC message, in bytes (then RESOURCE_EXHAUSTED).
    #[arg(long, default_value_t = 16 * 1024 * 1024)]
    max_message_bytes: usize,
    /// Missions one token may have running (then 429 / RESOURCE_EXHAUSTED).
    #[arg(long, default_value_t = 8)]
    max_missions_per_token: u32,
    /// Jobs one token may have queued or running.
    #[arg(long, default_value_t = 16)]
    max_jobs_per_token: u32,
    /// Elements of all running missions together.
    #[arg(long, default_value_t = 2_000_000)]
    max_running_elements: u64,
    /// Workers one token may have registered; a registration past it forgets the token's oldest.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    max_workers_per_token: u32,
    /// Calls a second one token may make, in bursts of twice that (0: no limit); a worker's
    /// session is one call, whatever it streams.
    #[arg(long, default_value_t = 200)]
    rate_limit_per_token: u32,
    /// Serve REST and gRPC over TLS with this PEM certificate chain (with --tls-key).
    #[arg(long, requires = "tls_key")]
    tls_cert: Option<PathBuf>,
    /// The PEM private key of --tls-cert.
    #[arg(long, requires = "tls_cert")]
    tls_key: Option<PathBuf>,
    /// Verify client certificates against this PEM CA on the gRPC port (mutual TLS for
    /// workers; needs --tls-cert): a token minted with `token create --cert` is then accepted
    /// only from a connection that presented that certificate.
    #[arg(long, requires = "tls_cert")]
    tls_client_ca: Option<PathBuf>,
    /// Store each mission's snapshot every this many steps; a restart replays the steps since.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    snapshot_every: u32,
}

/// Runs U0 until interrupted. Prints one line `listening http=ADDR grpc=ADDR` once ready.
/// U0's screener from `--screener`: the detector is loaded once here, so a bad model is refused at
/// start, and again for each mission (each holds its own ONNX Runtime session).
fn screener_source(choice: &crate::screener::ScreenerChoice) -> Result<kestrel_server::ScreenerSource> {
    let model = choice.model()?;
    kestrel_screener::onnx_screener::load_or_surrogate(model.as_deref())?;
    Ok(kestrel_server::ScreenerSource(std::sync::Arc::new(move || {
        kestrel_screener::onnx_screener::load_or_surrogate(model.as_deref()).map_err(|e| e.to_string())
    })))
}

pub async fn serve(args: ServeArgs) -> Result<()> {
    let tls = match (&args.tls_cert, &args.tls_key) {
        (Some(cert), Some(key)) => Some(kestrel_server::TlsIdentity {
            cert_pem: std::fs::read(cert).with_context(|| format!("--tls-cert: cannot read {}", cert.display()))?,
            key_pem: std::fs::read(key).with_context(|| format!("--tls-key: cannot read {}", key.display()))?,
            client_ca_pem: args
                .tls_client_ca
                .as_ref()
                .map(|ca| std::fs::read(ca).with_context(|| format!("--tls-client-ca: cannot read {}", ca.display())))
                .transpose()?,
        }),
        _ => None,
    };
    let config = kestrel_server::ServerConfig {
        database: args.db,
        replica_id: args.replica_id,
        advertise_grpc: args.advertise_grpc,
        mission_lease: Duration::from_millis(args.mission_lease_ms),
        tls,
        max_body_bytes: args.max_body_bytes,
        max_message_bytes: args.max_message_bytes,
        limits: kestrel_server::Limits {
            running_missions_per_token: args.max_missions_per_token,
            jobs_per_token: args.max_jobs_per_token,
            running_elements: args.max_running_elements,
            requests_per_second: args.rate_limit_per_token,
            workers_per_token: args.max_workers_per_token,
        },
        http: args.http,
        grpc: args.grpc,
        lease_ttl: Duration::from_millis(args.lease_ttl_ms),
        step_timeout: Duration::from_millis(args.step_timeout_ms),
        step_interval: Duration::from_millis(args.step_interval_ms),
        answer_timeout: Duration::from_millis(args.answer_timeout_ms),
        http_timeouts: kestrel_server::HttpTimeouts {
            header: Duration::from_millis(args.http_header_timeout_ms),
            request: Duration::from_millis(args.http_request_timeout_ms),
        },
        connections: kestrel_server::ConnectionLimits {
            total: args.max_connections,
            per_peer: args.max_connections_per_peer,
            authenticate_within: Duration::from_millis(args.authenticate_within_ms),
            max_age: Duration::from_millis(args.max_connection_age_ms),
        },
        snapshot_every: args.snapshot_every,
        screener: screener_source(&args.screener)?,
        evidence_model: args.screener.model()?,
    };
    let running = kestrel_server::start(config).await?;
    output::print(&format!("listening http={} grpc={}\n", running.http, running.grpc))?;
    tokio::select! {
        r = running.http_task => r??,
        r = running.grpc_task => r??,
        _ = crate::shutdown::signal() => tracing::info!("shutting down"),
    }
    Ok(())
}
