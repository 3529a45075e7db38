//! `kestrel report`: every method and both ablations on held-out seeds at each scale, written as
//! the paper's figures 4-10, CSV and a markdown summary (kestrel-report does the work).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::ProgressStyle;
use kestrel_report::{ReportConfig, Row};

use crate::output;

/// Arguments of `kestrel report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Folder for the figures, CSV files, summary.md and report.json.
    #[arg(long, default_value = "out/report")]
    out: PathBuf,
    /// Held-out episodes per method and scenario (at least 2, for an interval).
    #[arg(long, default_value_t = 20)]
    episodes: u32,
    /// Seed of the first held-out episode (training seeds start at 2^32).
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Scenarios, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "small,medium,paper-default")]
    scenarios: Vec<String>,
    /// Folder of learned policies and training curves: the shipped layout
    /// (`maddpg-small.safetensors`, `maddpg-small.metrics.jsonl`) or `kestrel train` run folders
    /// (`out/train`). Default: the shipped policies.
    #[arg(long)]
    policies: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// The screener.
    #[command(flatten)]
    screener: crate::screener::ScreenerChoice,
}

/// Runs `kestrel report`.
pub fn run(args: ReportArgs) -> Result<()> {
    let mut config = ReportConfig::paper();
    config.episodes = args.episodes;
    config.seed = args.seed;
    config.scenarios = args.scenarios.iter().map(|s| crate::eval::parse_preset(s)).collect::<Result<_>>()?;
    if let Some(dir) = args.policies {
        config.policies = dir;
    }
    config.validate()?;
    let sweep = if config.scenarios.contains(&kestrel_report::sensitivity::PRESET) {
        kestrel_report::sensitivity::total_episodes(config.episodes)
    } else {
        0
    };
    let wind = if config.scenarios.contains(&kestrel_report::wind_sweep::PRESET) {
        kestrel_report::wind_sweep::total_episodes(config.episodes)
    } else {
        0
    };
    let total = config.scenarios.len() as u64 * Row::ALL.len() as u64 * u64::from(config.episodes) + sweep + wind;
    let bar = output::progress_bar(total, args.quiet);
    bar.set_style(
        ProgressStyle::with_template("{msg:32} [{bar:30}] {pos}/{len} episodes, {elapsed} elapsed, eta {eta}")
            .context("progress bar template")?
            .progress_chars("=> "),
    );
    let mut screener = || args.screener.build().map_err(|e| format!("{e:#}"));
    let mut progress = |scenario: &str, method: &str, _: u32| {
        bar.set_message(format!("{method} on {scenario}"));
        bar.inc(1);
        true
    };
    let report = kestrel_report::build(&config, &mut screener, &mut progress)?;
    bar.finish_and_clear();
    let files = report.write(&args.out)?;
    let summary = kestrel_report::table::markdown(&report);
    output::print(&format!("{summary}\nwrote {} files to {}\n", files.len(), args.out.display()))
}
