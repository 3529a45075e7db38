//! Rendering an evaluation: the terminal table, eval.json, episodes.csv and summary.csv.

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
    let mut episodes = format!("seed,{}\n", names.join(","));
    for (seed, m) in report.seeds.iter().zip(&report.episodes) {
        let values = m.scalars();
        let row: Vec<String> = names
            .iter()
            .map(|n| values.iter().find(|(k, _)| k == n).map(|(_, v)| v.to_string()).unwrap_or_default())
            .collect();
        let _ = writeln!(episodes, "{seed},{}", row.join(","));
    }
    std::fs::write(dir.join("episodes.csv"), episodes)?;

    let mut summary = String::from("metric,n,mean,ci95,std,min,max\n");
    for m in &report.summary {
        let x = &m.summary;
        let _ = writeln!(summary, "{},{},{},{},{},{},{}", m.metric, x.n, x.mean, x.ci95, x.std, x.min, x.max);
    }
    std::fs::write(dir.join("summary.csv"), summary)?;
    Ok(())
}
