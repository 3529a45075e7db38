//! kestrel-worker: the UAV agent runtime and job runner.
//!
//! A worker registers with U0, opens a session stream, and then does what U0 asks: for each
//! UAV it holds a lease on, it chooses the action from the UAV's local observation with the
//! mission's policy (decentralised execution) and screens the UAV's images; it streams the
//! detections back and keeps each batch until U0 acknowledges it, so nothing is lost when the
//! connection drops. It renews its leases with heartbeats, reconnects with backoff, and runs
//! jobs (evaluations, reports, training) when it offers to.
//!
//! With several U0 replicas, each flies its own missions and leases their UAVs only to workers
//! connected to it. The replica a worker first registers with tells it the others (the
//! registration's `replicas`), and the worker keeps a session with each, so the replica that
//! takes a mission over from one that died already has the fleet's workers.
//!
//! # Layout
//!
//! - [`WorkerConfig`]: what `kestrel worker` is told.
//! - [`run`]: a session with every U0 replica, each in its reconnect loop.
//! - `session`: one session: leases, actions, screenings, acks, heartbeats.
//! - `job`: running one job on a blocking thread and reporting its metrics.

mod job;
mod session;

use std::time::Duration;

/// Configuration of one worker process.
#[derive(Clone, Debug)]
pub struct WorkerConfig {
    /// U0's gRPC address, e.g. `http://127.0.0.1:50051`.
    pub server: String,
    /// Worker token (`kestrel token create --role worker`); U0 refuses a worker without one.
    pub token: Option<String>,
    /// PEM certificate to verify an `https://` U0 against (else the system's roots).
    pub ca_pem: Option<Vec<u8>>,
    /// Client certificate and key (PEM) to present to U0 over TLS, for a token bound to it.
    pub client_identity: Option<(Vec<u8>, Vec<u8>)>,
    /// Name shown in U0's logs.
    pub name: String,
    /// The most UAVs this worker flies at once.
    pub max_uavs: u32,
    /// Whether it also runs jobs.
    pub jobs: bool,
    /// First wait before reconnecting; doubles up to `max_backoff`.
    pub initial_backoff: Duration,
    /// Longest wait between reconnection attempts.
    pub max_backoff: Duration,
    /// Screen with this ONNX detector (rendering each element as shot); `None` uses the
    /// calibrated surrogate, as U0 and training do.
    pub screener_model: Option<std::path::PathBuf>,
    /// Folder of train jobs' run folders (`<runs_dir>/<job id>`): checkpoints live there, so a
    /// job restarted on any worker that shares the folder resumes from its last checkpoint.
    pub runs_dir: std::path::PathBuf,
    /// Folder of learned policies (`<algo>-<scenario>.safetensors`) the worker can fly
    /// missions with, besides the rule-based methods; by default the shipped ones.
    pub policies_dir: std::path::PathBuf,
}

impl Default for WorkerConfig {
    fn default() -> Self {
        WorkerConfig {
            server: "http://127.0.0.1:50051".into(),
            token: None,
            ca_pem: None,
            client_identity: None,
            name: "worker".into(),
            max_uavs: 4,
            jobs: true,
            initial_backoff: Duration::from_millis(100),
            max_backoff: Duration::from_secs(5),
            screener_model: None,
            runs_dir: "out/jobs".into(),
            policies_dir: kestrel_learn::shipped::dir(),
        }
    }
}

/// Why a session ended.
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    /// Could not reach U0.
    #[error("cannot connect to {server}: {source}")]
    Connect {
        /// Address.
        server: String,
        /// Why.
        source: tonic::transport::Error,
    },
    /// U0 answered with an error.
    #[error("U0 said: {0}")]
    Status(#[from] tonic::Status),
    /// The session stream closed.
    #[error("the session closed")]
    Closed,
    /// U0 refused the token: none, unknown, revoked, not a worker's, or another's worker id.
    #[error("U0 refused this worker: {0}")]
    Refused(tonic::Status),
    /// The screener could not be loaded.
    #[error("screener: {0}")]
    Screener(#[from] kestrel_screener::ScreenerError),
    /// A replica's session task stopped unexpectedly.
    #[error("session task: {0}")]
    Task(String),
}

/// The screener a worker's UAVs use on board.
pub fn screener(config: &WorkerConfig) -> Result<Box<dyn kestrel_core::screening::Screener>, WorkerError> {
    Ok(kestrel_screener::onnx_screener::load_or_surrogate(config.screener_model.as_deref())?)
}

/// What a replica's registration told a worker: the id of the replica that answered, and every
/// live replica as `(id, gRPC address)`.
pub(crate) type Found = (String, Vec<(String, String)>);

/// Serves U0 until the process is stopped: a session with `config.server` and with every other
/// replica it names (told apart by id, whatever address reached them), each reconnecting with
/// backoff whenever it ends. Fails only if the screener cannot be loaded or `config.server`
/// refuses the token (retrying cannot help); another replica refusing it ends only that session.
pub async fn run(config: WorkerConfig) -> Result<(), WorkerError> {
    let (found_tx, mut found) = tokio::sync::mpsc::unbounded_channel::<Found>();
    let mut known = std::collections::BTreeSet::new();
    // Read once; each replica's session flies from its own copy.
    let library = kestrel_learn::policy::PolicyLibrary::load(&config.policies_dir);
    tracing::info!(dir = %config.policies_dir.display(), learned = ?library.decentralised_algos(), "learned policies");
    let mut replicas = tokio::task::JoinSet::new();
    let primary = replicas.spawn(serve_replica(config.clone(), library.clone(), found_tx.clone())).id();
    loop {
        tokio::select! {
            Some((answered, live)) = found.recv() => {
                known.insert(answered);
                for (id, url) in live {
                    if known.insert(id.clone()) {
                        tracing::info!(replica = %id, %url, "another U0 replica; keeping a session with it too");
                        let config = WorkerConfig { server: url, ..config.clone() };
                        replicas.spawn(serve_replica(config, library.clone(), found_tx.clone()));
                    }
                }
            }
            Some(ended) = replicas.join_next_with_id() => match ended {
                Ok((task, result)) if task == primary => return result,
                Ok((_, result)) => {
                    if let Err(e) = result {
                        tracing::warn!(error = %e, "a session with another U0 replica ended for good");
                    }
                }
                Err(e) if e.id() == primary => return Err(WorkerError::Task(e.to_string())),
                Err(e) => tracing::error!(error = %e, "a session with another U0 replica stopped"),
            },
        }
    }
}

/// Serves one U0 replica (`config.server`) with the policies of `library` until the process is
/// stopped, reconnecting with backoff; the replicas its registration names go to `found`.
async fn serve_replica(
    config: WorkerConfig,
    library: kestrel_learn::policy::PolicyLibrary,
    found: tokio::sync::mpsc::UnboundedSender<Found>,
) -> Result<(), WorkerError> {
    // Each session screens on its own (a screener is used mutably).
    let mut screener = screener(&config)?;
    tracing::info!(screener = screener.name(), "on-board screener");
    let mut state = session::State::default();
    let mut backoff = config.initial_backoff;
    // Said once at the default log level, so a worker started before U0 does not look hung.
    let mut said_waiting = false;
    loop {
        match session::run_session(&config, &library, &mut state, screener.as_mut(), &found).await {
            Ok(()) => backoff = config.initial_backoff,
            Err(WorkerError::Status(s))
                if matches!(s.code(), tonic::Code::Unauthenticated | tonic::Code::PermissionDenied) =>
            {
                return Err(WorkerError::Refused(s));
            }
            Err(e) => {
                if state.connected_once {
                    tracing::warn!(error = %e, retry_in = ?backoff, "session ended; reconnecting");
                } else if !said_waiting {
                    tracing::warn!(server = %config.server, error = %e, "waiting for U0 at {}", config.server);
                    said_waiting = true;
                } else {
                    tracing::info!(error = %e, retry_in = ?backoff, "U0 not reachable yet");
                }
                if state.session_was_up {
                    backoff = config.initial_backoff;
                    state.session_was_up = false;
                }
            }
        }
        tokio::time::sleep(backoff).await;
        backoff = (backoff * 2).min(config.max_backoff);
    }
}
