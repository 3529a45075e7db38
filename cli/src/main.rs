//! The `kestrel` command line: parses arguments and calls the library crates, nothing more.
//!
//! Layout: one file per subcommand, named as the command is (`serve`, `worker`, `demo`, `eval`,
//! `train`, `report`, `bound`, `plan`, `mission` with `mission_report`, `export`, `flight_plan`
//! and `handover` for what a mission hands over, `job`, `token`, `screener`, `sites` for
//! `scenario --sites`); beside them what several share: `endpoint` (where U0 is and how to reach
//! it), `config_file` (`--config`), `output` (an evaluation's table and files), `errors` (how a
//! failure is told), `children` (processes started together) and `shutdown` (the ending signal).

mod bound;
mod children;
mod config_file;
mod demo;
mod endpoint;
mod errors;
mod eval;
mod export;
mod flight_plan;
mod handover;
mod job;
mod mission;
mod mission_report;
mod output;
mod plan;
mod report;
mod screener;
mod serve;
mod shutdown;
mod sites;
mod token;
mod train;
mod worker;

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::path::PathBuf;

use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{CommandFactory, Parser, Subcommand};

/// Kestrel: cooperative multi-UAV inspection, coarse screening first, fine-grained acquisition later.
#[derive(Parser, Debug)]
#[command(name = "kestrel", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// More detail: -v logs at info and shows an error's full report, -vv logs at debug.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The main job: U0, workers and a paper-default mission over the network, end to end.
    Demo(demo::DemoArgs),
    /// Run U0, the coordinator (REST and gRPC).
    #[command(args_override_self = true)]
    Serve(serve::ServeArgs),
    /// Run a worker that flies UAV agents and runs jobs for U0.
    #[command(args_override_self = true)]
    Worker(worker::WorkerArgs),
    /// Submit, follow, list or cancel missions.
    Mission {
        #[command(subcommand)]
        command: mission::MissionCommand,
        #[command(flatten)]
        endpoint: endpoint::Endpoint,
    },
    /// Submit, follow or cancel jobs.
    Job {
        #[command(subcommand)]
        command: job::JobCommand,
        #[command(flatten)]
        endpoint: endpoint::Endpoint,
    },
    /// Mint, list or revoke the bearer tokens U0 accepts.
    Token(token::TokenArgs),
    /// Evaluate a policy over episodes and print every metric as mean and 95% interval.
    Eval(eval::EvalArgs),
    /// Evaluate every method and ablation on held-out seeds at each scale: figures 4-10, CSV, summary.
    Report(report::ReportArgs),
    /// How good any fleet could be: the lower bound, the clairvoyant plan and the planner, per seed.
    Bound(bound::BoundArgs),
    /// The planner's survey tours before take-off, as flight plans (QGroundControl .plan, WPL, KML).
    Plan(plan::PlanArgs),
    /// Train a learner (MADDPG-Fine) in-process; resumes from the run folder's checkpoint.
    Train(train::TrainArgs),
    /// Write a YOLO-format data set of rendered defect images.
    Dataset(screener::DatasetArgs),
    /// The screener's tools: evaluate a detector, calibrate the surrogate.
    Screener {
        #[command(subcommand)]
        command: screener::ScreenerCommand,
    },
    /// Print the mission spec (JSON) a preset generates for a seed.
    Scenario {
        /// Preset: small, medium, paper-default or paper-hard.
        #[arg(long, default_value = "paper-default")]
        preset: String,
        /// Seed of the generator.
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// Task points from a GeoJSON FeatureCollection of Points (lon, lat[, height]; optional
        /// `radius_m` property) instead of drawn ones.
        #[arg(long)]
        sites: Option<PathBuf>,
        /// WGS84 origin of the local frame, LAT,LON,ALT (default with --sites: south-west of and
        /// below the sites, with room around them).
        #[arg(long, value_parser = export::parse_origin, allow_hyphen_values = true)]
        origin: Option<kestrel_core::geo::GeoOrigin>,
        /// Write to this file instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) to standard output.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}

#[tokio::main]
async fn main() -> ExitCode {
    // `serve` and `worker` take their settings from a --config file too, flags overriding it.
    let args = match config_file::expand(std::env::args_os().collect(), long_flags) {
        Ok(args) => args,
        Err(e) => {
            errors::report(&e, false);
            return ExitCode::FAILURE;
        }
    };
    let cli = Cli::parse_from(args);
    let default_level = match cli.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| default_level.into()))
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let verbose = cli.verbose;
    match run(cli.command).await {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            errors::report(&e, verbose > 0);
            ExitCode::FAILURE
        }
    }
}

/// Each long flag of `subcommand` and whether it takes a value, for the config file's keys.
fn long_flags(subcommand: &str) -> Option<Vec<(String, bool)>> {
    let command = Cli::command();
    let sub = command.find_subcommand(subcommand)?;
    Some(
        sub.get_arguments()
            .filter_map(|a| a.get_long().map(|l| (l.to_string(), a.get_action().takes_values())))
            .collect(),
    )
}

/// Runs one command.
async fn run(command: Command) -> Result<()> {
    match command {
        Command::Demo(args) => demo::demo(args).await,
        Command::Serve(args) => serve::serve(args).await,
        Command::Worker(args) => worker::worker(args).await,
        Command::Mission { command, endpoint } => mission::mission(command, endpoint).await,
        Command::Job { command, endpoint } => job::job(command, endpoint).await,
        Command::Token(args) => token::run(args).await,
        Command::Dataset(args) => tokio::task::block_in_place(|| screener::dataset(args)),
        Command::Screener { command } => tokio::task::block_in_place(|| screener::screener(command)),
        Command::Eval(args) => tokio::task::block_in_place(|| eval::run(args)),
        Command::Report(args) => tokio::task::block_in_place(|| report::run(args)),
        Command::Bound(args) => tokio::task::block_in_place(|| bound::run(args)),
        Command::Plan(args) => tokio::task::block_in_place(|| plan::run(args)),
        Command::Train(args) => tokio::task::block_in_place(|| train::run(args)),
        Command::Scenario { preset, seed, sites, origin, out } => {
            let preset = eval::parse_preset(&preset)?;
            let spec = match &sites {
                Some(path) => {
                    let text = std::fs::read_to_string(path)
                        .with_context(|| format!("--sites: cannot read {}", path.display()))?;
                    sites::mission(preset, seed, &text, origin)
                        .with_context(|| format!("--sites {}", path.display()))?
                }
                None => kestrel_core::MissionSpec { origin, ..preset.generate(seed) },
            };
            let json = serde_json::to_string_pretty(&spec)?;
            match out {
                Some(path) => std::fs::write(&path, json + "\n")?,
                None => output::print(&(json + "\n"))?,
            }
            Ok(())
        }
        Command::Completions { shell } => {
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "kestrel", &mut script);
            output::print(&String::from_utf8_lossy(&script))
        }
    }
}
