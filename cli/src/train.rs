//! `kestrel train`: one training run in-process, with a progress bar; the run folder holds the
//! checkpoint (a rerun resumes from it), metrics.jsonl, policy.safetensors and summary.json.

use std::ops::ControlFlow;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::ProgressStyle;
use kestrel_core::policy_name::Learner;
use kestrel_learn::run::{ACTOR_LOSS, CRITIC_LOSS, EPISODIC_RETURN, EpisodeRecord};
use kestrel_learn::trainer::{self, TrainSpec};

/// Arguments of `kestrel train`.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Learner: maddpg, iql, cddpg or mappo.
    #[arg(long, default_value = "maddpg")]
    algo: String,
    /// Scenario: simple_spread (the peer benchmark), small, medium, paper-default or paper-hard.
    #[arg(long, default_value = "paper-default")]
    scenario: String,
    /// Seed of networks, exploration, replay sampling and training missions.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Episodes (default: the algorithm's setting for the scenario, e.g. the paper's 2000).
    #[arg(long)]
    episodes: Option<u64>,
    /// Episodes between checkpoints.
    #[arg(long, default_value_t = 50)]
    checkpoint_every: u64,
    /// Episodes played by the demonstrator (Greedy-Coop) first to fill the replay buffer, followed by behaviour
    /// cloning (0, the paper's setting: learn from exploration alone).
    #[arg(long, default_value_t = 0)]
    demo_episodes: u64,
    /// Episodes between validations: the policy is flown on the validation missions and the
    /// best so far is the run's policy (inspection scenarios; 0 keeps the last policy).
    #[arg(long, default_value_t = kestrel_core::train::DEFAULT_VALIDATE_EVERY)]
    validate_every: u64,
    /// Learn a residual on Greedy-Coop: the network's output is added to the rule's action and
    /// starts at zero, so training starts at the teacher (inspection scenarios; docs/model.md,
    /// "Residual learning").
    #[arg(long)]
    residual: bool,
    /// Run folder (default `out/train/<algo>-<scenario>-seed<seed>`); a checkpoint in it is resumed.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Threads for the tensor kernels. One is fastest for these small networks on 2 cores
    /// (simple_spread: 83 s on one thread, 133 s on two; docs/benchmarks.md).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// candle and its matrix kernels read their thread count from `RAYON_NUM_THREADS` (each call,
/// and rayon's pool when it first starts, which training has not done yet).
pub(crate) fn set_kernel_threads(n: usize) {
    // SAFETY: called before training starts any thread that reads the environment; the tokio
    // workers that exist are idle and read no variables.
    unsafe { std::env::set_var("RAYON_NUM_THREADS", n.to_string()) };
}

/// Runs `kestrel train`.
pub fn run(args: TrainArgs) -> Result<()> {
    let algo = Learner::from_name(&args.algo).with_context(|| {
        let names: Vec<&str> = Learner::ALL.iter().map(|a| a.name()).collect();
        format!("unknown --algo '{}'; choose one of {}", args.algo, names.join(", "))
    })?;
    if args.episodes == Some(0) {
        bail!("--episodes must be at least 1");
    }
    if args.checkpoint_every == 0 {
        bail!("--checkpoint-every must be at least 1");
    }
    if args.threads == 0 {
        bail!("--threads must be at least 1");
    }
    set_kernel_threads(args.threads);
    let spec = TrainSpec {
        algo,
        scenario: args.scenario.clone(),
        seed: args.seed,
        episodes: args.episodes,
        checkpoint_every: args.checkpoint_every,
        demo_episodes: args.demo_episodes,
        validate_every: args.validate_every,
        residual: args.residual,
    };
    let dir =
        args.out.unwrap_or_else(|| format!("out/train/{}-{}-seed{}", algo.name(), args.scenario, args.seed).into());
    let total = spec.episodes.unwrap_or_else(|| kestrel_learn::trainer::default_episodes(spec.algo, &spec.scenario));
    let bar = crate::output::progress_bar(total, args.quiet);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} episodes, {elapsed} elapsed, eta {eta}")
            .context("progress bar template")?
            .progress_chars("=> "),
    );
    let mut on_episode = |r: &EpisodeRecord| {
        bar.set_position(r.episode + 1);
        let metric = |name: &str| r.get(name).map_or_else(|| "-".to_string(), |v| format!("{v:.3}"));
        bar.set_message(format!(
            "{} on {}: return {} actor {} critic {}",
            algo.name(),
            spec.scenario,
            metric(EPISODIC_RETURN),
            metric(ACTOR_LOSS),
            metric(CRITIC_LOSS)
        ));
        ControlFlow::Continue(())
    };
    let summary = trainer::run(&spec, &dir, &mut on_episode)?;
    bar.finish_and_clear();
    let mut text = format!(
        "{} on {}, seed {}: {} episodes, {} environment steps, {:.1} s{}\n",
        algo.name(),
        spec.scenario,
        spec.seed,
        summary.episodes,
        summary.steps,
        summary.wall_s,
        summary.resumed_from.map_or_else(String::new, |e| format!(" (resumed at episode {e})"))
    );
    if let (Some(episode), Some(v)) = (summary.selected_episode, summary.validation) {
        text += &format!(
            "policy kept from episode {episode} by validation: completion time {:.1}, {:.0}% completed, coverage {:.3}\n",
            v.completion_time,
            100.0 * v.completed,
            v.coverage
        );
    }
    if let Some(ret) = summary.eval_return {
        text += &format!("held-out evaluation, 100 episodes: team-sum return {ret:.2}\n");
    }
    text += &format!(
        "run folder {}: policy.safetensors, metrics.jsonl, checkpoint.safetensors, summary.json\n",
        dir.display()
    );
    crate::output::print(&text)
}
