//! Rendering an evaluation: the terminal table, eval.json, episodes.csv and summary.csv (CSV
//! through the report's one writer).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use kestrel_core::eval::EvalReport;

/// Prints to standard output; a closed pipe (`kestrel eval | head`) is not an error.
pub fn print(text: &str) -> Result<()> {
    use std::io::Write as _;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

/// A progress bar of `len` steps (hidden with `quiet`) that redraws itself every 200 ms, so its
/// elapsed time and spinner move while one long step (an episode with the real detector) runs.
pub fn progress_bar(len: u64, quiet: bool) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    bar
}

/// An evaluation's progress on `bar`: a tick per episode and, on long episodes, the step the
/// running one is at (redrawn every 10 steps), so the bar is never frozen at 0.
pub struct EpisodeBar<'a>(pub &'a indicatif::ProgressBar);

impl kestrel_core::eval::EvalProgress for EpisodeBar<'_> {
    fn episode(&mut self, _k: u32, _metrics: &kestrel_core::metrics::EpisodeMetrics) -> bool {
        self.0.inc(1);
        self.0.set_message("");
        true
    }

    fn step(&mut self, k: u32, step: u32, horizon: u32) {
        if step % 10 == 0 {
            self.0.set_message(format!(" (episode {}: step {step}/{horizon})", k + 1));
        }
    }
}

/// The summary as an aligned text table.
pub fn table(report: &EvalReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} on {}, {} episodes (seeds {}..={}), screener {}",
        report.method,
        report.scenario,
        report.episodes.len(),
        report.seeds.first().copied().unwrap_or(0),
        report.seeds.last().copied().unwrap_or(0),
        report.screener
    );
    let _ = writeln!(s, "{:<26} {:>12} {:>12} {:>12} {:>12}", "metric", "mean", "± 95% CI", "min", "max");
    for m in &report.summary {
        let x = &m.summary;
        let _ = writeln!(s, "{:<26} {:>12.4} {:>12.4} {:>12.4} {:>12.4}", m.metric, x.mean, x.ci95, x.min, x.max);
    }
    s
}

/// Writes eval.json (everything), episodes.csv (one row per episode) and summary.csv.
pub fn write_all(report: &EvalReport, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let json = serde_json::to_string_pretty(report)?;
    std::fs::write(dir.join("eval.json"), json + "\n")?;

    let names: Vec<String> = report.summary.iter().map(|m| m.metric.clone()).collect();
    let header: Vec<&str> = std::iter::once("seed").chain(names.iter().map(String::as_str)).collect();
    let rows = report.seeds.iter().zip(&report.episodes).map(|(seed, m)| {
        let values = m.scalars();
        let mut row = vec![seed.to_string()];
        row.extend(
            names.iter().map(|n| values.iter().find(|(k, _)| k == n).map(|(_, v)| v.to_string()).unwrap_or_default()),
        );
        row
    });
    std::fs::write(dir.join("episodes.csv"), kestrel_report::table::csv(&header, rows))?;

    let header = ["metric", "n", "mean", "ci95", "std", "min", "max"];
    let rows = report.summary.iter().map(|m| {
        let x = &m.summary;
        [m.metric.clone(), x.n.to_string()]
            .into_iter()
            .chain([x.mean, x.ci95, x.std, x.min, x.max].map(|v| v.to_string()))
            .collect()
    });
    let summary = kestrel_report::table::csv(&header, rows);
    std::fs::write(dir.join("summary.csv"), summary)?;
    Ok(())
}
