//! Typed server configuration.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use kestrel_core::screening::Screener;

/// What one token, and U0 as a whole, may ask for at once; each refused with 429 /
/// RESOURCE_EXHAUSTED and a message that names the limit.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Missions one token may have running.
    pub running_missions_per_token: u32,
    /// Jobs one token may have queued or running.
    pub jobs_per_token: u32,
    /// Elements of all running missions together (one mission is bounded by core's validation).
    pub running_elements: u64,
    /// Requests per second one token may make, in bursts of up to twice that; for a worker token
    /// each call counts (a registration, a session opened), not the messages within a session,
    /// which its bounded queue paces.
    pub requests_per_second: u32,
    /// Workers one token may have registered: a new registration past it forgets the token's
    /// oldest (a worker that restarts registers anew and leaves its old row behind).
    pub workers_per_token: u32,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            running_missions_per_token: 8,
            jobs_per_token: 16,
            running_elements: 2_000_000,
            requests_per_second: 200,
            workers_per_token: 256,
        }
    }
}

/// Makes the screener U0 screens fine views and uploads with, one per mission (the calibrated
/// surrogate unless told otherwise; the CLI passes the ONNX detector for `--screener onnx`).
#[derive(Clone)]
pub struct ScreenerSource(pub Arc<dyn Fn() -> Result<Box<dyn Screener>, String> + Send + Sync>);

impl ScreenerSource {
    /// A new screener, or why there is none.
    pub fn make(&self) -> Result<Box<dyn Screener>, String> {
        (self.0)()
    }
}

impl Default for ScreenerSource {
    fn default() -> Self {
        ScreenerSource(Arc::new(|| Ok(Box::new(kestrel_core::surrogate::CalibratedSurrogate::embedded()))))
    }
}

impl std::fmt::Debug for ScreenerSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ScreenerSource")
    }
}

/// Everything `kestrel serve` can be told.
#[derive(Clone, Debug)]
pub struct ServerConfig {
    /// Where U0 keeps its state: a SQLite file (created if missing) or a PostgreSQL database,
    /// which several replicas can share.
    pub database: crate::store::Database,
    /// This replica's name in the mission leases; by default `u0` on SQLite (one U0 per file,
    /// so a restarted U0 takes its missions back at once) and `u0-<random>` on PostgreSQL.
    pub replica_id: Option<String>,
    /// The gRPC address workers reach this replica at, told to workers of the other replicas;
    /// by default `http://` + the bound gRPC address.
    pub advertise_grpc: Option<String>,
    /// How long a replica's lease on a mission lasts past its last renewal: a replica that dies
    /// has its missions taken over by another within about this long. Renewed every third of it.
    pub mission_lease: Duration,
    /// Address of the REST API (port 0 picks a free one).
    pub http: SocketAddr,
    /// Address of the gRPC API (port 0 picks a free one).
    pub grpc: SocketAddr,
    /// How long a UAV or job lease lasts without a heartbeat.
    pub lease_ttl: Duration,
    /// Without lockstep, how long a step waits for actions before missing UAVs hover.
    pub step_timeout: Duration,
    /// Each mission step takes at least this long (zero: as fast as workers answer).
    pub step_interval: Duration,
    /// How long a worker may take to answer an observation or a screening request before its
    /// lease on that UAV moves to another worker.
    pub answer_timeout: Duration,
    /// The REST API's header, idle and request timeouts.
    pub http_timeouts: crate::listen::HttpTimeouts,
    /// Caps on connections and how soon each must present a token, for both APIs.
    pub connections: crate::admission::ConnectionLimits,
    /// Serve both APIs over TLS with this certificate; plain HTTP/2 and HTTP/1.1 without.
    pub tls: Option<crate::tls::TlsIdentity>,
    /// Quotas and rate limits.
    pub limits: Limits,
    /// Largest request body accepted by the REST API, in bytes.
    pub max_body_bytes: usize,
    /// Largest gRPC message accepted, in bytes (a detection batch of a big image is a few MB).
    pub max_message_bytes: usize,
    /// Store a mission's snapshot and derived state (elements, fine tasks, UAVs) every this many
    /// steps and at its end; detections and progress go in every step. A restarted U0 replays the
    /// steps since the last snapshot; 1 replays nothing and keeps every view current.
    pub snapshot_every: u32,
    /// What U0 screens fine views and uploads with.
    pub screener: ScreenerSource,
    /// The ONNX detector `screener` runs, if it runs one: evidence images draw its boxes; without
    /// one they show the planted defect and say their scores are the surrogate's.
    pub evidence_model: Option<PathBuf>,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            database: crate::store::Database::Sqlite(PathBuf::from("kestrel.db")),
            replica_id: None,
            advertise_grpc: None,
            mission_lease: Duration::from_secs(3),
            http: SocketAddr::from(([127, 0, 0, 1], 8080)),
            grpc: SocketAddr::from(([127, 0, 0, 1], 50051)),
            lease_ttl: Duration::from_secs(3),
            step_timeout: Duration::from_millis(200),
            step_interval: Duration::ZERO,
            answer_timeout: Duration::from_secs(10),
            http_timeouts: Default::default(),
            connections: Default::default(),
            tls: None,
            limits: Limits::default(),
            max_body_bytes: 4 * 1024 * 1024,
            max_message_bytes: 16 * 1024 * 1024,
            snapshot_every: 1,
            screener: ScreenerSource::default(),
            evidence_model: None,
        }
    }
}
