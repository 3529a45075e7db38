//! Where a learned method's artefacts are found in a policies folder: either the shipped layout
//! (`<algo>-<scenario>.safetensors` beside `<algo>-<scenario>.metrics.jsonl`) or run folders as
//! `kestrel train` writes them (`<algo>-<scenario>-seed<S>/policy.safetensors`,
//! `.../metrics.jsonl`); the shipped layout wins, then the lowest seed.

use std::path::{Path, PathBuf};

use kestrel_core::policy_name::Learner;
use kestrel_learn::policy::LearnedPolicy;
use kestrel_learn::run::EpisodeRecord;
use kestrel_learn::trainer::RunDir;
use serde::Serialize;

/// One training run's per-episode metrics.
#[derive(Clone, Debug, Serialize)]
pub struct Curve {
    /// Algorithm name.
    pub algo: String,
    /// Scenario name.
    pub scenario: String,
    /// The `metrics.jsonl` it was read from.
    pub source: PathBuf,
    /// Every episode's record, in order.
    pub episodes: Vec<EpisodeRecord>,
}

impl Curve {
    /// `(episode, value)` of `metric` over the run.
    pub fn series(&self, metric: &str) -> Vec<(f64, f64)> {
        self.episodes.iter().filter_map(|r| r.get(metric).map(|v| (r.episode as f64, v))).collect()
    }
}

/// Run folders `<algo>-<scenario>-seed<S>` in `dir`, lowest seed first.
fn run_dirs(dir: &Path, algo: Learner, scenario: &str) -> Vec<RunDir> {
    let prefix = format!("{}-{scenario}-seed", algo.name());
    let mut found: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let seed = name.strip_prefix(&prefix)?.parse().ok()?;
            Some((seed, e.path()))
        })
        .collect();
    found.sort();
    found.into_iter().map(|(_, dir)| RunDir { dir }).collect()
}

/// Candidate files for one artefact: the shipped name first, then each run folder's.
fn candidates(
    dir: &Path,
    algo: Learner,
    scenario: &str,
    shipped_ext: &str,
    in_run: fn(&RunDir) -> PathBuf,
) -> Vec<PathBuf> {
    let mut paths = vec![dir.join(format!("{}-{scenario}.{shipped_ext}", algo.name()))];
    paths.extend(run_dirs(dir, algo, scenario).iter().map(in_run));
    paths
}

/// The policy `algo` flies on `scenario`, with the file it came from; the error says what was
/// looked for and how to make one.
pub(crate) fn policy(dir: &Path, algo: Learner, scenario: &str) -> Result<(PathBuf, LearnedPolicy), String> {
    let paths = candidates(dir, algo, scenario, "safetensors", RunDir::policy);
    for path in &paths {
        if path.is_file() {
            return match LearnedPolicy::load_for_missions(path) {
                Ok(p) if p.info().algo == algo.name() => Ok((path.clone(), p)),
                Ok(p) => Err(format!("{} holds a {} policy, not {}", path.display(), p.info().algo, algo.name())),
                Err(e) => Err(format!("cannot load {}: {e}", path.display())),
            };
        }
    }
    Err(format!(
        "no trained policy in {} (looked for {}); train one with `kestrel train --algo {} --scenario {scenario}`",
        dir.display(),
        paths[0].file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        algo.name()
    ))
}

/// The training curve of `algo` on `scenario`, if a `metrics.jsonl` is there; unreadable lines
/// (a run killed mid-write) are skipped.
pub(crate) fn curve(dir: &Path, algo: Learner, scenario: &str) -> Option<Curve> {
    let source = candidates(dir, algo, scenario, "metrics.jsonl", RunDir::metrics).into_iter().find(|p| p.is_file())?;
    let text = std::fs::read_to_string(&source).ok()?;
    let episodes: Vec<EpisodeRecord> = text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect();
    (!episodes.is_empty()).then(|| Curve { algo: algo.name().into(), scenario: scenario.into(), source, episodes })
}
