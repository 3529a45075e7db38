//! `kestrel demo`: the main job on embedded defaults, end to end over the network. Starts U0 on
//! a local SQLite file (or `--replicas N` U0 replicas on a PostgreSQL `--db`), spawns worker
//! processes for the fleet, submits the mission over REST, shows its progress, and ends with the
//! metrics, a check against the in-process evaluation, and where the data is.

use std::path::PathBuf;
use std::process::Stdio;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::ProgressStyle;
use kestrel_client::Rest;
use kestrel_core::Environment;
use kestrel_core::eval::run_episode;
use kestrel_core::metrics::EpisodeMetrics;
use kestrel_core::policy_name::PolicyName;
use kestrel_server::tokens::{self, Role};
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};

use crate::children::Children;
use crate::{output, shutdown};

/// Arguments of `kestrel demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Folder for the database and the process logs (emptied first).
    #[arg(long, default_value = "out/demo")]
    dir: PathBuf,
    /// Scenario preset.
    #[arg(long, default_value = "paper-default")]
    scenario: String,
    /// Seed of the mission and of its episode.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Worker processes to spawn.
    #[arg(long, default_value_t = 3)]
    workers: u32,
    /// greedy-fine, greedy-coop, greedy-u0, auction, planner, an ablation (no-screening, no-feedback), or a shipped learned policy flown
    /// by the workers from local observations (maddpg, iql, mappo).
    #[arg(long, default_value_t = PolicyName::default())]
    policy: PolicyName,
    /// The workers' on-board screener, the real detector unless `--screener surrogate` (the
    /// in-process check uses the same).
    #[command(flatten)]
    screener: crate::screener::ScreenerChoice,
    /// Each mission step takes at least this long, in milliseconds, so the flight can be watched
    /// on the dashboard (0: as fast as the workers answer).
    #[arg(long, default_value_t = 0)]
    step_interval_ms: u64,
    /// Keep U0 up after the mission, with its dashboard, until Ctrl-C.
    #[arg(long)]
    keep: bool,
    /// U0's database (default: `kestrel.db` in --dir); a `postgres://` URL runs U0 on PostgreSQL.
    #[arg(long)]
    db: Option<kestrel_server::Database>,
    /// U0 replicas to start on the database (more than one needs a PostgreSQL --db); workers are
    /// told of the first and find the others, the mission is created on the first.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=16))]
    replicas: u32,
}

fn spawn(args: &[&str], env: &[(&str, &str)], log: &std::path::Path, stdout: Stdio) -> Result<Child> {
    let exe = std::env::current_exe().context("cannot find the kestrel executable")?;
    let log = std::fs::File::create(log).with_context(|| format!("cannot create {}", log.display()))?;
    Command::new(exe)
        .args(args)
        .envs(env.iter().copied())
        .env("RUST_LOG", std::env::var("RUST_LOG").unwrap_or_else(|_| "info".into()))
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(log)
        .kill_on_drop(true)
        .spawn()
        .context("cannot start a kestrel process")
}

/// Runs the demo.
pub async fn demo(args: DemoArgs) -> Result<()> {
    let preset = crate::eval::parse_preset(&args.scenario)?;
    let spec = preset.generate(args.seed);
    let options = args.policy.options();
    // The policy the workers will fly, picked as they pick it, for the in-process check.
    let local_policy: Box<dyn kestrel_core::policy::Policy> = match args.policy {
        PolicyName::Rule(method) => method.policy(),
        PolicyName::Learned(learner) => {
            let library = kestrel_learn::policy::PolicyLibrary::load(&kestrel_learn::shipped::dir());
            let (path, policy) = library.pick(learner, spec.uavs.len()).with_context(|| {
                format!("no shipped {} policy in {}", args.policy, kestrel_learn::shipped::dir().display())
            })?;
            anyhow::ensure!(
                policy.decentralised(),
                "{} needs every UAV's observation; workers fly decentralised policies only",
                args.policy
            );
            output::print(&format!("learned policy: {}\n", path.display()))?;
            Box::new(policy.clone())
        }
    };
    if args.workers == 0 {
        bail!("--workers must be at least 1");
    }
    let _ = std::fs::remove_dir_all(&args.dir);
    std::fs::create_dir_all(&args.dir).with_context(|| format!("cannot create {}", args.dir.display()))?;
    let db = args.db.clone().unwrap_or_else(|| kestrel_server::Database::Sqlite(args.dir.join("kestrel.db")));
    if args.replicas > 1 && !matches!(db, kestrel_server::Database::Postgres(_)) {
        bail!("--replicas {} needs a PostgreSQL --db (postgres://...): one SQLite file serves one U0", args.replicas);
    }
    let db_arg = match &db {
        kestrel_server::Database::Sqlite(path) => path.to_string_lossy().to_string(),
        kestrel_server::Database::Postgres(url) => url.clone(),
    };
    // The demo's own tokens: one operator for its REST calls, one token the workers share.
    let (_, operator) = tokens::create(&db, Role::Operator, "demo operator").await?;
    let (_, worker_token) = tokens::create(&db, Role::Worker, "demo workers").await?;
    let (_, viewer) = tokens::create(&db, Role::Viewer, "demo dashboard").await?;
    let model = args.screener.model_or_detector()?;
    let interval = args.step_interval_ms.to_string();
    let model_arg = model.as_ref().map(|m| m.to_str().context("a model path that is UTF-8")).transpose()?;

    // Every process the demo starts, stopped with it however it ends (SIGTERM and SIGINT included).
    let mut children = Children::default();
    let mut addresses = Vec::new();
    for k in 0..args.replicas {
        let replica = format!("u0-{k}");
        let mut serve_args = vec!["serve", "--db", &db_arg, "--http", "127.0.0.1:0", "--grpc", "127.0.0.1:0"];
        serve_args.extend(["--step-interval-ms", &interval]);
        if args.replicas > 1 {
            serve_args.extend(["--replica-id", &replica]);
        }
        if let Some(m) = model_arg {
            // U0 screens the fine views it receives with the same detector, as `kestrel eval --screener onnx` does.
            serve_args.extend(["--screener", "onnx", "--model", m]);
        }
        let log = if k == 0 { "server.log".to_string() } else { format!("server-{k}.log") };
        let mut server = spawn(&serve_args, &[], &args.dir.join(&log), Stdio::piped())?;
        let stdout = server.stdout.take().context("no stdout from the server")?;
        children.push(server);
        let mut line = String::new();
        tokio::time::timeout(Duration::from_secs(30), BufReader::new(stdout).read_line(&mut line))
            .await
            .with_context(|| format!("the server did not start within 30 s (see {log})"))??;
        let (http, grpc) =
            parse_listening(&line).with_context(|| format!("unexpected server output '{}'", line.trim()))?;
        let name = if args.replicas > 1 { format!("U0 replica {replica}") } else { "U0".to_string() };
        output::print(&format!("{name} listening: REST http://{http}, gRPC http://{grpc}, database {db}\n"))?;
        addresses.push((http, grpc));
    }
    let servers = addresses.len();
    let (http, grpc) = addresses[0].clone();

    let per_worker = spec.uavs.len().div_ceil(args.workers as usize).to_string();
    let grpc_url = format!("http://{grpc}");
    for k in 0..args.workers {
        let name = format!("worker-{k}");
        let log = args.dir.join(format!("{name}.log"));
        let mut worker_args = vec!["worker", "--server", &grpc_url, "--uavs", &per_worker, "--name", &name];
        if let Some(m) = model_arg {
            worker_args.extend(["--screener", "onnx", "--model", m]);
        }
        children.push(spawn(
            &worker_args,
            // In the environment, not the arguments, where `ps` would show it.
            &[("KESTREL_WORKER_TOKEN", &worker_token)],
            &log,
            Stdio::null(),
        )?);
    }
    output::print(&format!("{} workers for {} UAVs ({} each)\n", args.workers, spec.uavs.len(), per_worker))?;

    let flown =
        until_signal(fly(&args, &preset, &spec, &http, &operator, &viewer, options, local_policy, &model)).await;
    // The workers are done with the mission either way; U0 stays for --keep.
    children.stop_after(servers).await;
    let (done, text) = match flown {
        Ok(flown) => flown,
        Err(e) => {
            children.stop().await;
            return Err(e);
        }
    };
    // The document a person hands over, from U0 while it is up: HTML, PDF, pictures, exports.
    let report = Rest::new(format!("http://{http}")).with_token(&viewer);
    if let Err(e) = crate::mission_report::write(&report, &done.id, &args.dir.join("report"), true, model.clone()).await
    {
        children.stop().await;
        return Err(e.context("the mission report"));
    }
    let engine = if matches!(db, kestrel_server::Database::Postgres(_)) { "PostgreSQL" } else { "SQLite" };
    let text = text
        + &format!(
            "data: {db} ({engine}: missions, elements, fine_tasks, detections); logs in {}\n",
            args.dir.display()
        );
    output::print(&text)?;
    if args.keep {
        output::print(&format!(
            "U0 stays up for the dashboard at http://{http}/#/missions/{}?token={viewer} (Ctrl-C stops it)\n",
            done.id
        ))?;
        shutdown::signal().await;
    }
    children.stop().await;
    if done.status != kestrel_client::MissionStatus::Completed {
        bail!("the mission ended {}: {}", done.status, done.error.unwrap_or_default());
    }
    Ok(())
}

/// `fut`, unless SIGTERM or SIGINT comes first.
async fn until_signal<T>(fut: impl std::future::Future<Output = Result<T>>) -> Result<T> {
    tokio::select! {
        r = fut => r,
        _ = shutdown::signal() => bail!("stopped by a signal; U0 and the workers are stopped with the demo"),
    }
}

/// Submits the mission over REST, follows it to its end, and checks it against the in-process
/// run: the mission as it ended, and the text that reports it.
#[allow(clippy::too_many_arguments)]
async fn fly(
    args: &DemoArgs,
    preset: &kestrel_core::Preset,
    spec: &kestrel_core::MissionSpec,
    http: &str,
    operator: &str,
    viewer: &str,
    options: kestrel_core::EnvOptions,
    mut local_policy: Box<dyn kestrel_core::policy::Policy>,
    model: &Option<PathBuf>,
) -> Result<(kestrel_client::Mission, String)> {
    let rest = Rest::new(format!("http://{http}")).with_token(operator);
    let body = serde_json::json!({
        "preset": { "name": preset.name(), "seed": args.seed },
        "seed": args.seed,
        "policy": args.policy,
        "lockstep": true,
    });
    // Retries of this run's request are one mission; another run on the same database is another.
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let idempotency_key = format!("demo-{}-{}-{nanos}", args.seed, std::process::id());
    let mut submitted = None;
    for _ in 0..50 {
        match rest.create_mission(&body, Some(&idempotency_key)).await {
            Ok(m) => {
                submitted = Some(m);
                break;
            }
            Err(kestrel_client::ClientError::Http(_)) => tokio::time::sleep(Duration::from_millis(100)).await,
            Err(e) => return Err(e.into()),
        }
    }
    let mission = submitted.context("could not submit the mission")?;
    output::print(&format!("mission {} ({}) submitted over REST, lockstep\n", mission.id, mission.name))?;
    // The in-process run to check against flies meanwhile, on the CPU the lockstep fleet leaves
    // idle: with the real detector it takes as long as the mission. On a thread of its own, not
    // the runtime's blocking pool, so that a demo failing early exits without waiting for it.
    let (sender, in_process) = tokio::sync::oneshot::channel::<Result<EpisodeMetrics>>();
    {
        let (spec, model, seed) = (spec.clone(), model.clone(), args.seed);
        std::thread::spawn(move || {
            let run = || -> Result<EpisodeMetrics> {
                let screener = kestrel_screener::onnx_screener::load_or_surrogate(model.as_deref())?;
                let allocation = Box::new(kestrel_core::allocation::NearestFirst);
                let mut env = Environment::with_parts(spec, options, screener, allocation)?;
                Ok(run_episode(&mut env, local_policy.as_mut(), seed))
            };
            // The demo may have ended with an error already; then nobody is waiting.
            let _ = sender.send(run());
        });
    }
    // The token rides in the fragment, which the browser never sends; the page stores it for the tab.
    output::print(&format!("dashboard: http://{http}/#/missions/{}?token={viewer}\n", mission.id))?;

    let bar = output::progress_bar(mission.horizon, false);
    bar.set_style(ProgressStyle::with_template("{msg} [{bar:30}] step {pos}/{len} {elapsed}")?.progress_chars("=> "));
    let done = loop {
        let m = rest.mission(&mission.id).await?;
        bar.set_position(m.step);
        bar.set_message(format!("{} detections", m.detections));
        if m.status.is_terminal() {
            break m;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    bar.finish_and_clear();

    let metrics: EpisodeMetrics = serde_json::from_value(done.metrics.clone()).context("unreadable metrics")?;
    let mut text = format!(
        "mission {} {} after {} steps; {} detections stored\n",
        done.id, done.status, done.step, done.detections
    );
    text += &format!("{:<26} {:>14}\n", "metric", "value");
    for (name, value) in metrics.scalars() {
        text += &format!("{name:<26} {value:>14.4}\n");
    }
    let local = in_process.await.context("the in-process run stopped without a result")??;
    text += &format!(
        "equal to `kestrel eval{}` in-process on the same mission and seed: {}\n",
        if model.is_some() { " --screener onnx" } else { "" },
        if local == metrics { "yes" } else { "NO" }
    );
    Ok((done, text))
}

/// Parses `listening http=ADDR grpc=ADDR`.
pub fn parse_listening(line: &str) -> Option<(String, String)> {
    let mut http = None;
    let mut grpc = None;
    for part in line.split_whitespace() {
        if let Some(v) = part.strip_prefix("http=") {
            http = Some(v.to_string());
        }
        if let Some(v) = part.strip_prefix("grpc=") {
            grpc = Some(v.to_string());
        }
    }
    Some((http?, grpc?))
}

#[cfg(test)]
mod tests {
    #[test]
    fn reads_the_listening_line() {
        assert_eq!(
            super::parse_listening("listening http=127.0.0.1:1 grpc=127.0.0.1:2\n"),
            Some(("127.0.0.1:1".into(), "127.0.0.1:2".into()))
        );
        assert_eq!(super::parse_listening("garbage"), None);
    }
}
