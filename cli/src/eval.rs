//! `kestrel eval`: run a method over seeds, print the table, write JSON and CSV.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::ProgressStyle;
use kestrel_core::eval::{self, Method, Scenario};
use kestrel_core::policy_name::{Learner, PolicyName};
use kestrel_core::{MissionSpec, Preset};

use crate::output;

/// Arguments of `kestrel eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Preset scenario: small, medium, paper-default or paper-hard (ignored with --mission).
    #[arg(long, default_value = "paper-default")]
    scenario: String,
    /// A mission spec JSON file to run instead of a preset.
    #[arg(long)]
    mission: Option<PathBuf>,
    /// Policy: greedy-fine (the paper's), greedy-coop (decentralised offers), greedy-u0 (U0's
    /// queue), auction (the SSI auction), planner (U0's planned routes), no-screening or
    /// no-feedback (the ablations), or a learned one: maddpg, iql, cddpg or mappo.
    #[arg(long, default_value_t = PolicyName::default())]
    policy: PolicyName,
    /// With a learned policy: its file (default: the shipped policy for the scenario).
    #[arg(long)]
    policy_file: Option<PathBuf>,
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

/// The scenario of `--scenario`, or the fixed mission of `--mission` when given.
pub fn parse_scenario(preset: &str, mission: Option<&Path>) -> Result<Scenario> {
    Ok(match mission {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read mission file {}", path.display()))?;
            let spec =
                MissionSpec::from_json(&text).with_context(|| format!("invalid mission file {}", path.display()))?;
            Scenario::Fixed(Box::new(spec))
        }
        None => Scenario::Preset(parse_preset(preset)?),
    })
}

/// A policy to evaluate: a rule-based method, or a learned policy from its file.
pub enum Contender {
    /// Greedy-Fine or an ablation.
    Rule(Method),
    /// A trained policy and the switches it runs under.
    Learned(Box<kestrel_learn::policy::LearnedPolicy>, kestrel_core::EnvOptions),
}

/// Resolves `--policy` (and `--policy-file`) for `scenario`.
pub fn parse_policy(policy: PolicyName, file: Option<&Path>, scenario: &str) -> Result<Contender> {
    let algo = match policy {
        PolicyName::Rule(m) if file.is_some() => {
            let learners: Vec<&str> = Learner::ALL.iter().map(|l| l.name()).collect();
            bail!("--policy-file goes with a learned policy ({}), not {m}", learners.join(", "), m = m.name())
        }
        PolicyName::Rule(m) => return Ok(Contender::Rule(m)),
        PolicyName::Learned(algo) => algo,
    };
    let name = algo.name();
    let path = match file {
        Some(p) => p.to_path_buf(),
        None => kestrel_learn::shipped::policy_path(name, scenario),
    };
    let policy = kestrel_learn::policy::LearnedPolicy::load_for_missions(&path).with_context(|| {
        format!("cannot load the {name} policy {} (train one with `kestrel train --algo {name} --scenario {scenario}` and pass --policy-file)", path.display())
    })?;
    if policy.info().algo != name {
        bail!("{} holds a {} policy, not {name}", path.display(), policy.info().algo);
    }
    Ok(Contender::Learned(Box::new(policy), algo.env_options()))
}

/// Runs `kestrel eval`.
pub fn run(args: EvalArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let scenario = parse_scenario(&args.scenario, args.mission.as_deref())?;
    let bar = output::progress_bar(u64::from(args.episodes), args.quiet);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} episodes{msg}, {elapsed} elapsed, eta {eta}")
            .context("progress bar template")?
            .progress_chars("=> "),
    );
    let contender = parse_policy(args.policy, args.policy_file.as_deref(), &scenario.name())?;
    bar.set_prefix(format!("{} on {}", args.policy, scenario.name()));
    let screener = args.screener.build()?;
    let progress = output::EpisodeBar(&bar);
    let report = match contender {
        Contender::Rule(method) => eval::evaluate(&scenario, method, args.episodes, args.seed, screener, progress)?,
        Contender::Learned(mut policy, options) => eval::evaluate_policy(
            &scenario,
            args.policy.name(),
            options,
            policy.as_mut(),
            args.episodes,
            args.seed,
            screener,
            progress,
        )?,
    };
    bar.finish_and_clear();
    output::write_all(&report, &args.out)?;
    let text = format!("{}wrote {}\n", output::table(&report), args.out.display());
    output::print(&text)
}
