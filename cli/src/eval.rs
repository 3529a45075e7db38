//! `kestrel eval`: run a method over seeds, print the table, write JSON and CSV.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use kestrel_core::eval::{self, Method, Scenario};
use kestrel_core::{MissionSpec, Preset};

use crate::output;

/// Arguments of `kestrel eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Preset scenario: small, medium or paper-default (ignored with --mission).
    #[arg(long, default_value = "paper-default")]
    scenario: String,
    /// A mission spec JSON file to run instead of a preset.
    #[arg(long)]
    mission: Option<PathBuf>,
    /// Policy: greedy-fine, or no-screening (the ablation).
    #[arg(long, default_value = "greedy-fine")]
    policy: String,
    /// Number of episodes.
    #[arg(long, default_value_t = 20)]
    episodes: u32,
    /// Seed of the first episode; episode k uses seed + k.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Folder for eval.json and the CSV files.
    #[arg(long, default_value = "out/eval")]
    out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// The screener.
    #[command(flatten)]
    screener: crate::screener::ScreenerChoice,
}

/// Parses a preset name with an error that lists the choices.
pub fn parse_preset(name: &str) -> Result<Preset> {
    Preset::from_name(name).with_context(|| {
        let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
        format!("unknown scenario preset '{name}'; choose one of {}", names.join(", "))
    })
}

fn parse_method(name: &str) -> Result<Method> {
    Method::from_name(name).with_context(|| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        format!("unknown policy '{name}'; choose one of {}", names.join(", "))
    })
}

/// Runs `kestrel eval`.
pub fn run(args: EvalArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let method = parse_method(&args.policy)?;
    let scenario = match &args.mission {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read mission file {}", path.display()))?;
            let spec =
                MissionSpec::from_json(&text).with_context(|| format!("invalid mission file {}", path.display()))?;
            Scenario::Fixed(Box::new(spec))
        }
        None => Scenario::Preset(parse_preset(&args.scenario)?),
    };
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(u64::from(args.episodes)) };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} episodes, {elapsed} elapsed, eta {eta}")
            .context("progress bar template")?
            .progress_chars("=> "),
    );
    bar.set_message(format!("{} on {}", method.name(), scenario.name()));
    let screener = args.screener.build()?;
    let report = eval::evaluate(&scenario, method, args.episodes, args.seed, screener, |_, _| {
        bar.inc(1);
        true
    })?;
    bar.finish_and_clear();
    output::write_all(&report, &args.out)?;
    let text = format!("{}wrote {}\n", output::table(&report), args.out.display());
    output::print(&text)
}
