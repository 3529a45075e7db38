//! The report's numbers as text: `summary.csv` (one row per scenario, method and metric),
//! `episodes.csv` (one row per held-out episode), `curves.csv` (training curves) and
//! `summary.md` (the tables a reader looks at).

use std::fmt::Write;

pub use crate::csv_text::csv;
use kestrel_core::eval::Method;
use kestrel_core::policy_name::{Learner, PolicyName};

use crate::{COMPARISONS, CURVES, Cell, Report, Row, TRAINING};

/// The paper's method, the one the headline and the comparisons are of.
const MADDPG: PolicyName = PolicyName::Learned(Learner::Maddpg);

/// Metrics of `episodes.csv`, after the figures' four.
const EXTRA: [&str; 5] = ["completed", "energy_used", "coverage", "key_coverage", "episode_return"];

/// Every metric summary: `scenario,method,metric,n,mean,std,ci95,min,max`.
pub fn summary_csv(report: &Report) -> String {
    let header = ["scenario", "method", "metric", "n", "mean", "std", "ci95", "min", "max"];
    let rows = report.cells.iter().filter_map(|cell| cell.eval.as_ref().map(|e| (cell, e))).flat_map(|(cell, eval)| {
        eval.summary.iter().map(move |m| {
            let s = &m.summary;
            vec![
                cell.scenario.clone(),
                cell.method.to_string(),
                m.metric.clone(),
                s.n.to_string(),
                s.mean.to_string(),
                s.std.to_string(),
                s.ci95.to_string(),
                s.min.to_string(),
                s.max.to_string(),
            ]
        })
    });
    csv(&header, rows)
}

/// Every held-out episode: `scenario,method,seed,<metrics>`.
pub fn episodes_csv(report: &Report) -> String {
    let metrics: Vec<&str> = COMPARISONS.iter().map(|c| c.1).chain(EXTRA).collect();
    let header: Vec<&str> = ["scenario", "method", "seed"].into_iter().chain(metrics.iter().copied()).collect();
    let mut rows = Vec::new();
    for cell in &report.cells {
        let Some(eval) = &cell.eval else { continue };
        for (seed, episode) in eval.seeds.iter().zip(&eval.episodes) {
            let scalars = episode.scalars();
            let mut row = vec![cell.scenario.clone(), cell.method.to_string(), seed.to_string()];
            row.extend(
                metrics
                    .iter()
                    .map(|m| scalars.iter().find(|(k, _)| k == m).map_or_else(String::new, |(_, v)| v.to_string())),
            );
            rows.push(row);
        }
    }
    csv(&header, rows)
}

/// Training curves: `algo,scenario,episode,<curve metrics>`.
pub fn curves_csv(report: &Report) -> String {
    let names: Vec<&str> = CURVES.iter().map(|c| c.1).chain(TRAINING.iter().map(|c| c.1)).collect();
    let header: Vec<&str> = ["algo", "scenario", "episode"].into_iter().chain(names.iter().copied()).collect();
    let mut rows = Vec::new();
    for curve in &report.curves {
        for r in &curve.episodes {
            let mut row = vec![curve.algo.to_string(), curve.scenario.clone(), r.episode.to_string()];
            row.extend(names.iter().map(|m| r.get(m).map_or_else(String::new, |v| v.to_string())));
            rows.push(row);
        }
    }
    csv(&header, rows)
}

/// Per held-out episode of `cell`, its completion time over its own lower bound
/// (`lower_bound`, for the fine tasks it met).
fn to_bound(cell: &Cell) -> Vec<f64> {
    cell.eval
        .iter()
        .flat_map(|e| &e.episodes)
        .filter(|m| m.lower_bound > 0.0)
        .map(|m| m.completion_time / m.lower_bound)
        .collect()
}

/// Per held-out seed, `cell`'s completion time over the clairvoyant plan's on the same seed.
fn to_clairvoyant(cell: &Cell, clairvoyant: Option<&Cell>) -> Vec<f64> {
    let (Some(eval), Some(cv)) = (&cell.eval, clairvoyant.and_then(|c| c.eval.as_ref())) else { return Vec::new() };
    eval.seeds
        .iter()
        .zip(&eval.episodes)
        .filter_map(|(seed, m)| {
            let k = cv.seeds.iter().position(|s| s == seed)?;
            let c = cv.episodes[k].completion_time;
            (c > 0.0).then(|| m.completion_time / c)
        })
        .collect()
}

/// Mean and 95% half-width of some ratios.
fn ratio(values: &[f64]) -> Option<(f64, f64)> {
    kestrel_core::stats::summarize(values).map(|s| (s.mean, s.ci95))
}

/// `ceiling.csv`: per scenario and method, completion time as a ratio to the lower bound and to
/// the clairvoyant plan (mean over the held-out seeds and the 95% half-width).
pub fn ceiling_csv(report: &Report) -> String {
    let header = ["scenario", "method", "to_bound_mean", "to_bound_ci95", "to_clairvoyant_mean", "to_clairvoyant_ci95"];
    let rows = report.cells.iter().filter(|c| c.eval.is_some()).map(|cell| {
        let cv = report.cells.iter().find(|c| c.scenario == cell.scenario && c.method == Row::Clairvoyant);
        let f =
            |x: Option<(f64, f64)>| x.map_or((String::new(), String::new()), |(m, c)| (m.to_string(), c.to_string()));
        let (bm, bc) = f(ratio(&to_bound(cell)));
        let (cm, cc) = f(ratio(&to_clairvoyant(cell, cv)));
        vec![cell.scenario.clone(), cell.method.to_string(), bm, bc, cm, cc]
    });
    csv(&header, rows)
}

/// Each scenario's methods against the ceiling: completion time over the lower bound and over
/// the clairvoyant plan.
fn ceiling_markdown(report: &Report, scenario: &str) -> String {
    let cells: Vec<&Cell> = report.cells.iter().filter(|c| c.scenario == scenario && c.eval.is_some()).collect();
    let cv = cells.iter().copied().find(|c| c.method == Row::Clairvoyant);
    let mut out = String::from(
        "| method | completion time / lower bound | completion time / clairvoyant plan |\n|---|---|---|\n",
    );
    for cell in &cells {
        let r = |x: Option<(f64, f64)>| x.map_or_else(|| "—".to_string(), |(m, c)| format!("{m:.2} ± {c:.2}"));
        let _ = writeln!(
            out,
            "| {} | {} | {} |",
            cell.label,
            r(ratio(&to_bound(cell))),
            r(ratio(&to_clairvoyant(cell, cv)))
        );
    }
    out.push_str(
        "\nThe lower bound holds for every policy that meets the fine tasks the episode met (docs/model.md, \
         \"The ceiling\"); the clairvoyant plan is the planner knowing them all at take-off, with their deadlines \
         relaxed. A mission not completed counts the horizon.\n\n",
    );
    out
}

/// `mean ± ci95` with a precision that suits the magnitude.
fn pm(stat: Option<(f64, f64)>) -> String {
    match stat {
        None => "—".into(),
        Some((mean, ci)) => {
            let digits = if mean.abs() >= 100.0 {
                0
            } else if mean.abs() >= 1.0 {
                1
            } else {
                3
            };
            format!("{mean:.digits$} ± {ci:.digits$}")
        }
    }
}

/// Missions finished within the horizon, as `k/n`.
fn completed(cell: &Cell) -> String {
    let n = cell.eval.as_ref().map_or(0, |e| e.episodes.len());
    let k = cell.eval.as_ref().map_or(0, |e| e.episodes.iter().filter(|m| m.completed).count());
    format!("{k}/{n}")
}

/// Mean time to complete over the missions that were completed (`—` when none was), kept apart
/// from the completion time, which counts a mission not completed as the whole horizon.
fn time_when_completed(cell: &Cell) -> String {
    let Some(eval) = &cell.eval else { return "—".into() };
    let times: Vec<f64> = eval.episodes.iter().filter(|m| m.completed).map(|m| m.completion_time).collect();
    pm(kestrel_core::stats::summarize(&times).map(|s| (s.mean, s.ci95)))
}

/// Whether `a`'s 95% interval lies wholly below `b`'s.
fn below(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 + a.1 < b.0 - b.1
}

/// Whether a larger value of `metric` is better (image quality) or a smaller one (the rest).
fn higher_is_better(metric: &str) -> bool {
    metric == "image_quality"
}

/// One scenario's comparison of MADDPG-Fine with Greedy-Fine's completion time, in words.
fn headline(cells: &[&Cell]) -> Option<String> {
    let find = |m: PolicyName| cells.iter().find(|c| c.method == Row::Policy(m)).copied();
    let ours = find(MADDPG)?.stat("completion_time")?;
    let greedy = find(PolicyName::Rule(Method::GreedyFine))?.stat("completion_time")?;
    let change = 100.0 * (ours.0 - greedy.0) / greedy.0;
    let apart = if below(ours, greedy) || below(greedy, ours) { "intervals apart" } else { "intervals overlap" };
    let side = if change < 0.0 { "shorter" } else { "longer" };
    Some(format!(
        "MADDPG-Fine's completion time is {:.1}% {side} than Greedy-Fine's ({apart}; the paper's headline is at least 25% shorter).",
        change.abs()
    ))
}

/// MADDPG-Fine against each of the other three methods on each figure's metric: "better",
/// "better, apart" (95% intervals do not overlap), "equal", "worse" or "—".
fn versus(cells: &[&Cell]) -> Option<String> {
    let ours = cells.iter().find(|c| c.method == Row::Policy(MADDPG) && c.eval.is_some())?;
    let mut out = String::from("| MADDPG-Fine vs | ");
    out.push_str(&COMPARISONS.iter().map(|c| c.1).collect::<Vec<_>>().join(" | "));
    out.push_str(" |\n|---|");
    out.push_str(&"---|".repeat(COMPARISONS.len()));
    out.push('\n');
    let rivals = [
        PolicyName::Rule(Method::GreedyFine),
        PolicyName::Learned(Learner::Iql),
        PolicyName::Learned(Learner::Cddpg),
        PolicyName::Learned(Learner::Mappo),
        PolicyName::Rule(Method::GreedyU0),
        PolicyName::Rule(Method::Auction),
        PolicyName::Rule(Method::Planner),
    ];
    for rival in rivals {
        let Some(other) = cells.iter().find(|c| c.method == Row::Policy(rival) && c.eval.is_some()) else { continue };
        let verdicts: Vec<String> = COMPARISONS
            .iter()
            .map(|(_, metric, _)| match (ours.stat(metric), other.stat(metric)) {
                (Some(a), Some(b)) => {
                    let (good, bad) = if higher_is_better(metric) { (b, a) } else { (a, b) };
                    if below(good, bad) {
                        "better, apart".to_string()
                    } else if (good.0 - bad.0).abs() <= 1e-9 * bad.0.abs().max(1.0) {
                        "equal".to_string()
                    } else if good.0 < bad.0 {
                        "better".to_string()
                    } else {
                        "worse".to_string()
                    }
                }
                _ => "—".to_string(),
            })
            .collect();
        let _ = writeln!(out, "| {} | {} |", other.label, verdicts.join(" | "));
    }
    Some(out)
}

/// The sensitivity sweep as a table: MADDPG-Fine's completion-time gain over each rival (%).
fn sensitivity_markdown(sweep: &crate::sensitivity::Sweep) -> String {
    use crate::sensitivity::{ANGLES_DEG, FLEETS, PRESET, RIVALS};
    let mut out = format!(
        "## Sensitivity ({} layouts, same seeds)\n\nMADDPG-Fine's completion-time gain over each rival, in % of \
         the rival's time (positive: MADDPG-Fine is faster), as the required angle between a fine task's views \
         and the fleet size vary (`sensitivity.csv`, `fig11_sensitivity.png`).\n\n| angle | UAVs | {} |\n|---|---|{}\n",
        PRESET.name(),
        RIVALS.map(PolicyName::name).join(" | "),
        "---|".repeat(RIVALS.len())
    );
    for angle in ANGLES_DEG {
        for uavs in FLEETS {
            let cells: Vec<String> = RIVALS
                .iter()
                .map(|&r| sweep.gain(angle, uavs, r).map_or_else(|| "—".to_string(), |g| format!("{g:+.1}")))
                .collect();
            let _ = writeln!(out, "| {angle}° | {uavs} | {} |", cells.join(" | "));
        }
    }
    out.push_str("\n— : no gain to show: neither completed a mission there (both count the whole horizon).\n");
    for why in &sweep.missing {
        let _ = writeln!(out, "\n- not flown: {why}");
    }
    out.push('\n');
    out
}

/// The markdown summary: settings, one table per scenario, what could not run.
pub fn markdown(report: &Report) -> String {
    let c = &report.config;
    let mut out = String::from("# Kestrel report\n\n");
    let _ = writeln!(
        out,
        "Held-out seeds {}..{} ({} episodes per method and scenario; training seeds start at 2^32), \
         screener `{}`. Each cell: mean ± half-width of the 95% interval (Student's t). A mission is \
         completed when every inspected element is captured and every fine task has its views at Q_th \
         within the horizon; an expired fine task makes it a failure, and completion time counts a \
         mission not completed as the whole horizon (the column beside it averages completed ones only).\n",
        c.seed,
        c.seed + u64::from(c.episodes) - 1,
        c.episodes,
        report.screener
    );
    let mut scenarios: Vec<&str> = Vec::new();
    for cell in &report.cells {
        if !scenarios.contains(&cell.scenario.as_str()) {
            scenarios.push(&cell.scenario);
        }
    }
    for scenario in scenarios {
        let cells: Vec<&Cell> = report.cells.iter().filter(|c| c.scenario == scenario).collect();
        let _ = writeln!(out, "## {scenario}\n");
        out.push_str(
            "| method | completed | completion time | time to complete (completed only) | fine tasks expired \
             | total bandwidth | movement per UAV | image quality |\n",
        );
        out.push_str("|---|---|---|---|---|---|---|---|\n");
        for cell in &cells {
            if cell.eval.is_none() {
                continue;
            }
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                cell.label,
                completed(cell),
                pm(cell.stat("completion_time")),
                time_when_completed(cell),
                pm(cell.stat("fine_expired")),
                pm(cell.stat("total_bandwidth")),
                pm(cell.stat("avg_movement_distance")),
                pm(cell.stat("image_quality")),
            );
        }
        out.push('\n');
        let _ = writeln!(out, "### {scenario}: against the ceiling\n");
        out.push_str(&ceiling_markdown(report, scenario));
        if let Some(line) = headline(&cells) {
            let _ = writeln!(out, "{line}\n");
        }
        if let Some(table) = versus(&cells) {
            let _ = writeln!(out, "{table}");
        }
        for cell in cells.iter().filter(|c| c.eval.is_none()) {
            let _ = writeln!(out, "- {} not evaluated: {}", cell.label, cell.missing.as_deref().unwrap_or("unknown"));
        }
        for cell in cells.iter().filter(|c| c.policy.is_some()) {
            if let Some(p) = &cell.policy {
                let _ = writeln!(out, "- {} policy: `{}`", cell.label, p.display());
            }
        }
        out.push('\n');
    }
    if let Some(sweep) = &report.sensitivity {
        out.push_str(&sensitivity_markdown(sweep));
    }
    if let Some(sweep) = &report.wind {
        out.push_str(&crate::wind_sweep::markdown(sweep));
    }
    out.push_str(&figures_and_words(report));
    if report.curves.is_empty() {
        out.push_str("No MADDPG-Fine training curve was found: figures 4-6 are empty.\n");
    } else {
        out.push_str("Training curves (figures 4-6):\n\n");
        for curve in &report.curves {
            let _ = writeln!(
                out,
                "- {} on {}: {} episodes, `{}`",
                curve.algo,
                curve.scenario,
                curve.episodes.len(),
                curve.source.display()
            );
        }
    }
    out
}

/// The figures the report writes, each with what its axis shows, and the words and
/// abbreviations the tables and figures use.
fn figures_and_words(report: &Report) -> String {
    let mut out = String::from("## Figures\n\nEach is a PNG with an SVG of the same drawing beside it (`.svg`).\n\n");
    for (file, _, label) in CURVES {
        let _ = writeln!(out, "- `{file}`: MADDPG-Fine's {label} over training episodes.");
    }
    for (file, _, _, label) in TRAINING {
        let _ = writeln!(
            out,
            "- `{file}`: {label} of the learners' training episodes, with Greedy-Fine's held-out mean as a line."
        );
    }
    for (file, _, label) in COMPARISONS {
        let _ = writeln!(out, "- `{file}`: {label}, one bar per method and a panel per scale.");
    }
    if report.sensitivity.is_some() {
        out.push_str("- `fig11_sensitivity.png`: MADDPG-Fine's completion-time gain over each rival (%) as the view angle and the fleet vary.\n");
    }
    if report.wind.is_some() {
        out.push_str("- `fig12_wind.png`: every method's completion time and missions completed (95% intervals) as the wind at 20 ft grows, on `paper-hard`.\n");
    }
    out.push_str("\n## Words\n\n");
    for c in crate::Row::ALL {
        let _ = writeln!(out, "- **{}** ({}): {}", c.label(), c.short_label(), c.description());
    }
    out.push_str(
        "- **completed**: every inspected element captured and every fine task given its views at Q_th within the horizon.\n\
         - **completion time**: steps to complete; a mission not completed counts the whole horizon.\n\
         - **bandwidth**: data sent over the uplink, in uplink units (the uplink carries 100 a step; a fine image is 25).\n\
         - **movement**: distance flown per UAV, in metres.\n\
         - **image quality**: mean Q_final of the defects' fine images, 0 to 1.\n\
         - **planned surveys**: only the planner and the clairvoyant plan fly survey routes planned before take-off \
         and each survey's shortest tour of viewpoints; every other row surveys nearest first, as the environment \
         assigns.\n\
         - **lower bound**: no policy facing an episode's fine tasks completes it sooner (docs/model.md, \"The ceiling\").\n\
         - **95% interval**: mean ± t_{0.975, n-1} · s / √n over the held-out episodes.\n\n",
    );
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_field_with_a_comma_or_a_quote_is_quoted() {
        let text = super::csv(&["name", "value"], [vec!["a, b".to_string(), "say \"hi\"".to_string()]]);
        assert_eq!(text, "name,value\n\"a, b\",\"say \"\"hi\"\"\"\n");
    }

    use super::*;

    #[test]
    fn intervals_are_apart_only_when_they_do_not_touch() {
        assert!(below((10.0, 1.0), (13.0, 1.5)));
        assert!(!below((10.0, 2.0), (13.0, 1.5)));
        assert!(!below((13.0, 0.1), (10.0, 0.1)));
    }

    #[test]
    fn numbers_keep_a_precision_that_suits_them() {
        assert_eq!(pm(Some((473.72, 14.04))), "474 ± 14");
        assert_eq!(pm(Some((0.7641, 0.0123))), "0.764 ± 0.012");
        assert_eq!(pm(None), "—");
    }
}
