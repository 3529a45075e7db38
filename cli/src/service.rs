//! `kestrel serve`, `kestrel worker`, `kestrel mission ...` and `kestrel job ...`.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use indicatif::ProgressStyle;
use kestrel_client::{Rest, grpc};
use kestrel_core::policy_name::PolicyName;
use tokio_stream::StreamExt;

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

/// Arguments of `kestrel worker`.
#[derive(Args, Debug)]
pub struct WorkerArgs {
    /// A TOML file of these settings, one key per flag (`uavs = 4`); flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// U0's gRPC address.
    #[arg(long, default_value = "http://127.0.0.1:50051")]
    server: String,
    /// Worker token (`kestrel token create --role worker`).
    #[arg(long, env = "KESTREL_WORKER_TOKEN", hide_env_values = true)]
    token: Option<String>,
    /// PEM certificate to verify an `https://` U0 against (default: the system's roots).
    #[arg(long, env = "KESTREL_CA_CERT")]
    ca_cert: Option<PathBuf>,
    /// This worker's client certificate (PEM) to present to U0 over TLS (with --tls-key), for a
    /// token bound to it (`kestrel token create --cert`).
    #[arg(long, requires = "tls_key")]
    tls_cert: Option<PathBuf>,
    /// The PEM private key of --tls-cert.
    #[arg(long, requires = "tls_cert")]
    tls_key: Option<PathBuf>,
    /// The most UAVs this worker flies.
    #[arg(long, default_value_t = 4)]
    uavs: u32,
    /// Name in U0's logs.
    #[arg(long, default_value = "worker")]
    name: String,
    /// Do not run jobs.
    #[arg(long)]
    no_jobs: bool,
    /// Folder for train jobs' run folders; workers that share it can take over each other's jobs.
    #[arg(long, default_value = "out/jobs")]
    runs_dir: PathBuf,
    /// Folder of learned policies (`<algo>-<scenario>.safetensors`) to fly missions with
    /// (default: the shipped ones).
    #[arg(long)]
    policies: Option<PathBuf>,
    /// The on-board screener.
    #[command(flatten)]
    screener: crate::screener::ScreenerChoice,
}

/// Runs a worker until interrupted.
pub async fn worker(args: WorkerArgs) -> Result<()> {
    // Train jobs' tensor kernels: one thread, the fastest on small networks (`kestrel train`).
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        crate::train::set_kernel_threads(1);
    }
    let config = kestrel_worker::WorkerConfig {
        server: args.server,
        token: args.token,
        ca_pem: read_ca(args.ca_cert.as_ref())?,
        client_identity: match (&args.tls_cert, &args.tls_key) {
            (Some(cert), Some(key)) => Some((
                std::fs::read(cert).with_context(|| format!("--tls-cert: cannot read {}", cert.display()))?,
                std::fs::read(key).with_context(|| format!("--tls-key: cannot read {}", key.display()))?,
            )),
            _ => None,
        },
        name: args.name,
        max_uavs: args.uavs,
        jobs: !args.no_jobs,
        screener_model: args.screener.model()?,
        runs_dir: args.runs_dir,
        policies_dir: args.policies.unwrap_or_else(kestrel_learn::shipped::dir),
        ..Default::default()
    };
    tokio::select! {
        r = kestrel_worker::run(config) => r?,
        _ = crate::shutdown::signal() => {}
    }
    Ok(())
}

/// Where U0 listens, for the client commands.
#[derive(Args, Debug, Clone)]
pub struct Endpoint {
    /// U0's REST address.
    #[arg(long, default_value = "http://127.0.0.1:8080", global = true)]
    http: String,
    /// U0's gRPC address.
    #[arg(long, default_value = "http://127.0.0.1:50051", global = true)]
    grpc: String,
    /// Operator or viewer token (`kestrel token create`).
    #[arg(long, env = "KESTREL_TOKEN", hide_env_values = true, global = true)]
    token: Option<String>,
    /// PEM certificate to verify an `https://` U0 against (default: the system's roots).
    #[arg(long, env = "KESTREL_CA_CERT", global = true)]
    ca_cert: Option<PathBuf>,
}

/// The certificate at `path`, if one is given.
fn read_ca(path: Option<&PathBuf>) -> Result<Option<Vec<u8>>> {
    path.map(|p| std::fs::read(p).with_context(|| format!("--ca-cert: cannot read {}", p.display()))).transpose()
}

impl Endpoint {
    /// The REST client, with the token and the CA.
    fn rest(&self) -> Result<Rest> {
        let mut rest = Rest::new(&self.http);
        if let Some(ca) = read_ca(self.ca_cert.as_ref())? {
            rest = rest.with_ca(&ca)?;
        }
        Ok(match &self.token {
            Some(t) => rest.with_token(t),
            None => rest,
        })
    }

    /// A gRPC channel to U0, with the CA.
    async fn channel(&self) -> Result<grpc::Authed> {
        let ca = read_ca(self.ca_cert.as_ref())?;
        let channel =
            grpc::channel(&self.grpc, ca.as_deref()).await.with_context(|| format!("cannot reach {}", self.grpc))?;
        Ok(tonic::service::interceptor::InterceptedService::new(channel, grpc::Bearer::new(self.token.as_deref())))
    }
}

/// `kestrel mission ...`.
#[derive(Subcommand, Debug)]
pub enum MissionCommand {
    /// Submit a mission (a preset or a spec file) over REST; prints its id.
    Submit {
        /// Preset to generate (ignored with --mission).
        #[arg(long, default_value = "paper-default")]
        preset: String,
        /// Preset seed.
        #[arg(long, default_value_t = 1000)]
        seed: u64,
        /// A mission spec JSON file instead of a preset.
        #[arg(long)]
        mission: Option<PathBuf>,
        /// greedy-fine, greedy-coop, greedy-u0, auction, planner, no-screening, no-feedback, or a learned policy the
        /// workers hold (maddpg, iql, mappo).
        #[arg(long, default_value_t = PolicyName::default())]
        policy: PolicyName,
        /// Wait for every action each step (metrics then equal `kestrel eval`'s).
        #[arg(long)]
        lockstep: bool,
        /// Makes a retry of this submission safe.
        #[arg(long)]
        idempotency_key: Option<String>,
    },
    /// Print a mission's status and metrics.
    Status {
        /// Mission id.
        id: String,
    },
    /// Follow a mission to its end (gRPC stream), with a progress bar.
    Watch {
        /// Mission id.
        id: String,
    },
    /// List missions.
    List,
    /// Cancel a running mission.
    Cancel {
        /// Mission id.
        id: String,
    },
    /// Write a mission's report (metrics, accuracy per category, flagged elements with their fine
    /// views, missed defects) as JSON and HTML, with each fine view re-rendered.
    Report {
        /// Mission id.
        id: String,
        /// Folder to write report.json, report.html, report.pdf, the GeoJSON and CSV exports and images/ into.
        #[arg(long, default_value = "out/mission-report")]
        out: PathBuf,
        /// Skip the pictures (the coarse images and the re-rendered fine views).
        #[arg(long)]
        no_images: bool,
        /// The ONNX detector whose detections are drawn on the views (default: the shipped one).
        #[arg(long)]
        model: Option<PathBuf>,
    },
    /// Export a mission's suspected defects and detections (GeoJSON, CSV) or its flown routes
    /// (QGroundControl .plan, QGC WPL 110, KML).
    Export {
        /// Mission id.
        id: String,
        /// geojson (RFC 7946 Points in WGS84), csv, or the flown routes: plan (QGroundControl),
        /// wpl (QGC WPL 110) or kml (Google Earth); all but csv need an origin.
        #[arg(long, value_enum)]
        format: crate::export::Format,
        /// Where it is placed and written.
        #[command(flatten)]
        to: crate::export::Placement,
    },
}

/// Builds the `POST /missions` body.
pub fn mission_body(
    preset: &str,
    seed: u64,
    mission: Option<&PathBuf>,
    policy: &str,
    lockstep: bool,
) -> Result<serde_json::Value> {
    let mut body = serde_json::json!({ "policy": policy, "lockstep": lockstep, "seed": seed });
    match mission {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
            body["spec"] = serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
        }
        None => body["preset"] = serde_json::json!({ "name": preset, "seed": seed }),
    }
    Ok(body)
}

/// Runs `kestrel mission ...`.
pub async fn mission(cmd: MissionCommand, ep: Endpoint) -> Result<()> {
    let rest = ep.rest()?;
    match cmd {
        MissionCommand::Submit { preset, seed, mission, policy, lockstep, idempotency_key } => {
            let body = mission_body(&preset, seed, mission.as_ref(), policy.name(), lockstep)?;
            let m = rest.create_mission(&body, idempotency_key.as_deref()).await?;
            output::print(&format!("{}\n", m.id))
        }
        MissionCommand::Status { id } => {
            let m = rest.mission(&id).await?;
            output::print(&(serde_json::to_string_pretty(&m)? + "\n"))
        }
        MissionCommand::List => {
            let mut text =
                format!("{:<34} {:<28} {:<10} {:>11} {:>11}\n", "id", "name", "status", "step", "detections");
            for m in rest.missions().await? {
                text += &format!(
                    "{:<34} {:<28} {:<10} {:>5}/{:<5} {:>11}\n",
                    m.id, m.name, m.status, m.step, m.horizon, m.detections
                );
            }
            output::print(&text)
        }
        MissionCommand::Cancel { id } => {
            let m = rest.cancel_mission(&id).await?;
            output::print(&format!("{} {}\n", m.id, m.status))
        }
        MissionCommand::Report { id, out, no_images, model } => {
            crate::mission_report::write(&rest, &id, &out, !no_images, model).await
        }
        MissionCommand::Export { id, format, to } => {
            crate::export::export(&rest, &id, format, to.origin, to.uav, to.out.as_deref()).await
        }
        MissionCommand::Watch { id } => {
            let mut client = grpc::MissionServiceClient::new(ep.channel().await?);
            let mut stream = client.watch_mission(grpc::WatchMissionRequest { id }).await?.into_inner();
            let bar = crate::output::progress_bar(0, false);
            bar.set_style(
                ProgressStyle::with_template("{msg} [{bar:30}] step {pos}/{len} {elapsed}")?.progress_chars("=> "),
            );
            let mut last = None;
            while let Some(m) = stream.next().await {
                let m = m?;
                bar.set_length(u64::from(m.horizon));
                bar.set_position(u64::from(m.step));
                bar.set_message(format!("{} ({} detections)", m.name, m.detections));
                last = Some(m);
            }
            bar.finish_and_clear();
            let Some(m) = last else { bail!("the stream ended without a mission") };
            let status = grpc::mission_status_name(m.status);
            output::print(&format!("{} {} after {} steps, {} detections\n", m.id, status, m.step, m.detections))
        }
    }
}

/// `kestrel job ...`.
#[derive(Subcommand, Debug)]
pub enum JobCommand {
    /// Submit a job; prints its id.
    Submit {
        /// eval, report or train.
        #[arg(long, default_value = "eval", value_parser = |s: &str| kestrel_core::job::JobKind::from_name(s).map_err(|e| e.reason))]
        kind: kestrel_core::job::JobKind,
        /// Scenario preset (train also takes simple_spread; report takes a comma-separated list,
        /// all three scales when left out).
        #[arg(long)]
        scenario: Option<String>,
        /// Method (eval).
        #[arg(long, default_value_t = PolicyName::default())]
        method: PolicyName,
        /// Learner (train): maddpg, iql, cddpg or mappo.
        #[arg(long, default_value = "maddpg")]
        algo: String,
        /// Episodes (eval: default 5; report: per method and scale, default 20; train: the
        /// learner's default, the paper's 2000).
        #[arg(long)]
        episodes: Option<u64>,
        /// Seed (eval: of the first episode, default 1000; train: of the run, default 1).
        #[arg(long)]
        seed: Option<u64>,
        /// Demonstration episodes of Greedy-Coop before learning (train; default 0, the paper's).
        #[arg(long, default_value_t = 0)]
        demo_episodes: u64,
        /// Learn a residual on Greedy-Coop (train, inspection scenarios; docs/model.md, "Residual
        /// learning").
        #[arg(long)]
        residual: bool,
    },
    /// Print a job.
    Status {
        /// Job id.
        id: String,
    },
    /// Print a job's metrics after a step.
    Metrics {
        /// Job id.
        id: String,
        /// Only metrics with a greater step.
        #[arg(long)]
        after: Option<i64>,
    },
    /// Cancel a job.
    Cancel {
        /// Job id.
        id: String,
    },
}

/// Runs `kestrel job ...`.
pub async fn job(cmd: JobCommand, ep: Endpoint) -> Result<()> {
    let rest = ep.rest()?;
    match cmd {
        JobCommand::Submit { kind, scenario, method, algo, episodes, seed, demo_episodes, residual } => {
            use kestrel_core::job::JobKind;
            let spec = match kind {
                JobKind::Train => {
                    let scenario = scenario.unwrap_or_else(|| "small".into());
                    serde_json::json!({ "algo": algo, "scenario": scenario, "seed": seed.unwrap_or(1), "episodes": episodes,
                        "demo_episodes": demo_episodes, "residual": residual })
                }
                JobKind::Report => {
                    let mut spec =
                        serde_json::json!({ "episodes": episodes.unwrap_or(20), "seed": seed.unwrap_or(1000) });
                    if let Some(list) = scenario {
                        spec["scenarios"] = list.split(',').map(str::trim).collect::<Vec<_>>().into();
                    }
                    spec
                }
                JobKind::Eval => {
                    let scenario = scenario.unwrap_or_else(|| "small".into());
                    serde_json::json!({ "scenario": scenario, "method": method, "episodes": episodes.unwrap_or(5), "seed": seed.unwrap_or(1000) })
                }
            };
            let body = serde_json::json!({ "kind": kind.name(), "spec": spec });
            let j = rest.post_json("/jobs", &body).await?;
            output::print(&format!("{}\n", j["id"].as_str().unwrap_or_default()))
        }
        JobCommand::Status { id } => {
            output::print(&(serde_json::to_string_pretty(&rest.get_json(&format!("/jobs/{id}")).await?)? + "\n"))
        }
        JobCommand::Metrics { id, after } => {
            let q = after.map(|a| format!("?after={a}")).unwrap_or_default();
            output::print(
                &(serde_json::to_string_pretty(&rest.get_json(&format!("/jobs/{id}/metrics{q}")).await?)? + "\n"),
            )
        }
        JobCommand::Cancel { id } => {
            let mut client = grpc::JobServiceClient::new(ep.channel().await?);
            let j = client.cancel_job(grpc::CancelJobRequest { id }).await?.into_inner();
            output::print(&format!("{} {}\n", j.id, grpc::job_status_name(j.status)))
        }
    }
}
