//! The wind sweep: every method's completion time and missions completed, with 95% intervals, as
//! the mean wind grows, on `paper-hard`'s missions (its sites, fleet, blur, occlusion and wind
//! direction) and the report's held-out seeds. It answers where, if anywhere, cooperation learned
//! or planned pays more as the wind gets up. Run when a report covers `paper-hard`.

use kestrel_core::Preset;
use kestrel_core::eval::{Method, Scenario};
use kestrel_core::policy_name::{Learner, PolicyName};
use kestrel_core::screening::Screener;
use serde::Serialize;

use crate::contenders::Contenders;
use crate::{ReportConfig, ReportError};

/// Mean wind speeds at 20 ft, m/s: calm, `paper-hard`'s 3, and two stronger (6 m/s at 20 ft is
/// 13 m/s at 100 m, near the presets' 15 m/s speed limit).
pub const SPEEDS_20FT: [f64; 4] = [0.0, 3.0, 4.5, 6.0];
/// The preset whose missions the sweep flies.
pub const PRESET: Preset = Preset::PaperHard;
/// Its fleet size (the learners fly the policies trained for it).
const UAVS: usize = 7;
/// Every method on the figure, in legend order: the learners, then the rules.
pub const METHODS: [PolicyName; 9] = [
    PolicyName::Learned(Learner::Maddpg),
    PolicyName::Learned(Learner::Iql),
    PolicyName::Learned(Learner::Cddpg),
    PolicyName::Learned(Learner::Mappo),
    PolicyName::Rule(Method::GreedyFine),
    PolicyName::Rule(Method::GreedyCoop),
    PolicyName::Rule(Method::GreedyU0),
    PolicyName::Rule(Method::Auction),
    PolicyName::Rule(Method::Planner),
];
/// Most episodes per method and speed, whatever a report asks for (36 evaluations).
pub const MAX_EPISODES: u32 = 20;
/// z for a two-sided 95% interval.
const Z95: f64 = 1.959_964;

/// Episodes the sweep flies per method and speed for a report of `episodes`.
pub fn episodes(episodes: u32) -> u32 {
    episodes.min(MAX_EPISODES)
}

/// Every episode the sweep flies for a report of `episodes` (for progress bars).
pub fn total_episodes(episodes: u32) -> u64 {
    (SPEEDS_20FT.len() * METHODS.len()) as u64 * u64::from(self::episodes(episodes))
}

/// One method at one wind speed.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    /// W20, m/s.
    pub speed_20ft: f64,
    /// The method, written as its name.
    pub method: PolicyName,
    /// The policy file a learned method flew.
    pub policy: Option<std::path::PathBuf>,
    /// Missions completed within the horizon.
    pub completed: u32,
    /// Missions flown.
    pub episodes: u32,
    /// Wilson 95% interval of the share of missions completed, (low, high).
    pub completed_ci95: (f64, f64),
    /// Mean completion time (a mission not completed counts the horizon).
    pub completion_time: f64,
    /// Half-width of its 95% interval.
    pub completion_time_ci95: f64,
}

/// Every point of the sweep.
#[derive(Clone, Debug, Default, Serialize)]
pub struct WindSweep {
    /// The points, speed-major, then method in [`METHODS`] order.
    pub points: Vec<Point>,
    /// Methods that could not be flown, and why.
    pub missing: Vec<String>,
}

impl WindSweep {
    /// The point of `method` at one speed.
    pub fn point(&self, speed_20ft: f64, method: PolicyName) -> Option<&Point> {
        self.points.iter().find(|p| p.speed_20ft == speed_20ft && p.method == method)
    }
}

/// The Wilson score interval of `k` successes in `n` trials at 95%: it stays inside [0, 1] and is
/// not empty at 0 of n or n of n, where the normal approximation is.
pub fn wilson(k: u32, n: u32) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (f64::from(k), f64::from(n));
    let p = k / n;
    let z2 = Z95 * Z95;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Runs the sweep with `config`'s seeds, episodes and policies; `progress(setting, method,
/// episode)` as in [`crate::build`], a false answer stops it.
pub fn run(
    config: &ReportConfig,
    screener: &mut dyn FnMut() -> Result<Box<dyn Screener>, String>,
    progress: &mut dyn FnMut(&str, &str, u32) -> bool,
) -> Result<WindSweep, ReportError> {
    let contenders = Contenders::new(config, episodes(config.episodes));
    let mut sweep = WindSweep::default();
    for speed_20ft in SPEEDS_20FT {
        let scenario = Scenario::Windy { preset: PRESET, speed_20ft };
        for method in METHODS {
            let (summary, stopped) =
                contenders.fly_point(method, UAVS, &scenario, screener, progress, &mut sweep.missing)?;
            if let Some(f) = summary {
                sweep.points.push(Point {
                    speed_20ft,
                    method,
                    policy: f.policy,
                    completed: f.completed,
                    episodes: f.episodes,
                    completed_ci95: wilson(f.completed, f.episodes),
                    completion_time: f.completion_time,
                    completion_time_ci95: f.completion_time_ci95,
                });
            }
            if stopped {
                return Ok(sweep);
            }
        }
    }
    Ok(sweep)
}

/// `wind_sensitivity.csv`: one row per speed and method.
pub fn csv(sweep: &WindSweep) -> String {
    let header = [
        "speed_20ft",
        "method",
        "completed",
        "episodes",
        "completed_ci95_low",
        "completed_ci95_high",
        "completion_time_mean",
        "completion_time_ci95",
    ];
    let rows = sweep.points.iter().map(|p| {
        vec![
            p.speed_20ft.to_string(),
            p.method.to_string(),
            p.completed.to_string(),
            p.episodes.to_string(),
            format!("{:.4}", p.completed_ci95.0),
            format!("{:.4}", p.completed_ci95.1),
            p.completion_time.to_string(),
            p.completion_time_ci95.to_string(),
        ]
    });
    crate::csv_text::csv(&header, rows)
}

/// The sweep as a markdown table: each method's completion time and missions completed per speed.
pub fn markdown(sweep: &WindSweep) -> String {
    let mut out = format!(
        "\n## Wind ({} missions, same seeds)\n\nEach method's completion time (mean ± 95% half-width) and \
         missions completed as the mean wind at 20 ft grows (`wind_sensitivity.csv`, `fig12_wind.png`). \
         Learners fly the policies trained on `{}`.\n\n| method |",
        PRESET.name(),
        PRESET.trained_on().name()
    );
    for s in SPEEDS_20FT {
        out.push_str(&format!(" W20 {s} m/s |"));
    }
    out.push_str(&format!("\n|---|{}\n", "---|".repeat(SPEEDS_20FT.len())));
    for method in METHODS {
        if !sweep.points.iter().any(|p| p.method == method) {
            continue;
        }
        out.push_str(&format!("| {method} |"));
        for s in SPEEDS_20FT {
            match sweep.point(s, method) {
                Some(p) => out.push_str(&format!(
                    " {:.0} ± {:.0}, {}/{} |",
                    p.completion_time, p.completion_time_ci95, p.completed, p.episodes
                )),
                None => out.push_str(" — |"),
            }
        }
        out.push('\n');
    }
    for why in &sweep.missing {
        out.push_str(&format!("\n- not flown: {why}"));
    }
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wilson_interval_holds_its_share_and_stays_in_the_unit_interval() {
        let (lo, hi) = wilson(20, 20);
        assert!(hi == 1.0 && lo > 0.8 && lo < 0.9, "({lo}, {hi})");
        let (lo, hi) = wilson(0, 20);
        assert!(lo == 0.0 && hi > 0.1 && hi < 0.2, "({lo}, {hi})");
        let (lo, hi) = wilson(10, 20);
        assert!(lo < 0.5 && hi > 0.5 && (0.5 - lo - (hi - 0.5)).abs() < 1e-12, "symmetric at one half");
    }
}
