//! `kestrel bound`: how good any fleet could be on a mission. For each seed, the lower bound on
//! its completion time (for every policy, and for every policy facing the fine tasks the planner
//! met), the clairvoyant plan's time, and the planner's, as a table, `bound.json` and `bound.csv`.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::ProgressStyle;
use kestrel_core::eval;
use kestrel_core::plan;
use serde::Serialize;

use crate::output;

/// Arguments of `kestrel bound`.
#[derive(Args, Debug)]
pub struct BoundArgs {
    /// Preset scenario: small, medium, paper-default or paper-hard (ignored with --mission).
    #[arg(long, default_value = "paper-default")]
    scenario: String,
    /// A mission spec JSON file to bound instead of a preset.
    #[arg(long)]
    mission: Option<PathBuf>,
    /// Number of seeds.
    #[arg(long, default_value_t = 5)]
    episodes: u32,
    /// First seed; episode k uses seed + k.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Folder for bound.json and bound.csv.
    #[arg(long, default_value = "out/bound")]
    out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// The screener.
    #[command(flatten)]
    screener: crate::screener::ScreenerChoice,
}

/// One seed's ceiling.
#[derive(Clone, Debug, Serialize)]
struct Row {
    /// The seed.
    seed: u64,
    /// Lower bound for every policy, whatever the screener flags: surveys only.
    bound_any: f64,
    /// Lower bound for every policy facing the fine tasks the planner's run raised.
    bound: f64,
    /// Fine tasks the planner's run raised.
    fine_tasks: u32,
    /// The clairvoyant plan's completion time (the horizon if it did not complete).
    clairvoyant: f64,
    /// Whether it completed.
    clairvoyant_completed: bool,
    /// The planner's completion time.
    planner: f64,
    /// Whether it completed.
    planner_completed: bool,
}

/// Runs `kestrel bound`.
pub fn run(args: BoundArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let scenario = crate::eval::parse_scenario(&args.scenario, args.mission.as_deref())?;
    let bar = output::progress_bar(u64::from(args.episodes), args.quiet);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} seeds{msg}, {elapsed} elapsed, eta {eta}")
            .context("progress bar template")?
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("planner and clairvoyant plan on {}", scenario.name()));
    let screener = args.screener.build()?;
    let (planner, clairvoyant) =
        eval::evaluate_clairvoyant(&scenario, args.episodes, args.seed, screener, output::EpisodeBar(&bar))?;
    bar.finish_and_clear();
    let rows: Vec<Row> = planner
        .seeds
        .iter()
        .zip(planner.episodes.iter().zip(&clairvoyant.episodes))
        .map(|(&seed, (p, c))| {
            let spec = scenario.mission(seed);
            Row {
                seed,
                bound_any: plan::lower_bound(&spec, &[]).time(&spec),
                bound: p.lower_bound,
                fine_tasks: p.fine_tasks,
                clairvoyant: c.completion_time,
                clairvoyant_completed: c.completed,
                planner: p.completion_time,
                planner_completed: p.completed,
            }
        })
        .collect();
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    std::fs::write(args.out.join("bound.json"), serde_json::to_string_pretty(&rows)? + "\n")?;
    let header = [
        "seed",
        "bound_any",
        "bound",
        "fine_tasks",
        "clairvoyant",
        "clairvoyant_completed",
        "planner",
        "planner_completed",
    ];
    let csv = kestrel_report::table::csv(
        &header,
        rows.iter().map(|r| {
            vec![
                r.seed.to_string(),
                r.bound_any.to_string(),
                r.bound.to_string(),
                r.fine_tasks.to_string(),
                r.clairvoyant.to_string(),
                r.clairvoyant_completed.to_string(),
                r.planner.to_string(),
                r.planner_completed.to_string(),
            ]
        }),
    );
    std::fs::write(args.out.join("bound.csv"), csv)?;

    let mut text = String::new();
    let _ =
        writeln!(text, "{} (completion time in steps; a mission not completed counts the horizon)", scenario.name());
    let _ = writeln!(
        text,
        "{:>8} {:>10} {:>10} {:>12} {:>10} {:>12} {:>10}",
        "seed", "bound_any", "bound", "clairvoyant", "planner", "planner/bnd", "planner/cv"
    );
    for r in &rows {
        let _ = writeln!(
            text,
            "{:>8} {:>10.0} {:>10.0} {:>11.0}{} {:>9.0}{} {:>12.2} {:>10.2}",
            r.seed,
            r.bound_any,
            r.bound,
            r.clairvoyant,
            if r.clairvoyant_completed { " " } else { "*" },
            r.planner,
            if r.planner_completed { " " } else { "*" },
            r.planner / r.bound.max(1e-9),
            r.planner / r.clairvoyant.max(1e-9),
        );
    }
    let mean = |f: fn(&Row) -> f64| rows.iter().map(f).sum::<f64>() / rows.len() as f64;
    let _ = writeln!(
        text,
        "{:>8} {:>10.1} {:>10.1} {:>12.1} {:>10.1}",
        "mean",
        mean(|r| r.bound_any),
        mean(|r| r.bound),
        mean(|r| r.clairvoyant),
        mean(|r| r.planner)
    );
    let _ = writeln!(
        text,
        "* not completed. bound_any holds for every policy; bound for every policy facing the fine tasks the \
         planner met (docs/model.md, \"The ceiling\").\nwrote {}",
        args.out.display()
    );
    output::print(&text)
}
