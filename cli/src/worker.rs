//! `kestrel worker`: a process that flies the UAVs U0 leases it and runs its jobs.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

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
        ca_pem: crate::endpoint::read_ca(args.ca_cert.as_ref())?,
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
