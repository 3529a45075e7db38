//! The sensitivity sweep: MADDPG-Fine's completion-time gain over each rival as the
//! required angle between a fine task's views and the fleet size vary, on `paper-default` layouts
//! and the report's held-out seeds, so a reader sees where cooperation pays and where it does not.
//!
//! A fleet other than the shipped one flies the shipped policy trained for that fleet size, else
//! the one for the largest fleet (UAV i on network i mod N), as workers do
//! ([`kestrel_learn::policy::PolicyLibrary::pick`]): 5 UAVs fly `medium`'s policy (trained on a
//! smaller field), 9 fly `paper-default`'s. Centralized-DDPG's joint actor fits one fleet size
//! only, so it is left out.

use std::path::PathBuf;

use kestrel_core::Preset;
use kestrel_core::eval::{Method, Scenario};
use kestrel_core::policy_name::{Learner, PolicyName};
use kestrel_core::screening::Screener;
use serde::Serialize;

use crate::contenders::Contenders;
use crate::{ReportConfig, ReportError};

/// Required angles between any two views of a fine task, in degrees (the presets use 60).
pub const ANGLES_DEG: [f64; 4] = [30.0, 45.0, 60.0, 75.0];
/// Fleet sizes (the preset flies 7).
pub const FLEETS: [usize; 3] = [5, 7, 9];
/// The preset whose layouts the sweep flies.
pub const PRESET: Preset = Preset::PaperDefault;
/// The learner whose gain is shown.
pub const LEARNER: PolicyName = PolicyName::Learned(Learner::Maddpg);
/// The methods it is compared with, in panel order.
pub const RIVALS: [PolicyName; 7] = [
    PolicyName::Rule(Method::GreedyFine),
    PolicyName::Rule(Method::GreedyCoop),
    PolicyName::Rule(Method::GreedyU0),
    PolicyName::Rule(Method::Auction),
    PolicyName::Rule(Method::Planner),
    PolicyName::Learned(Learner::Iql),
    PolicyName::Learned(Learner::Mappo),
];
/// Most episodes per method and setting: the sweep is 60 evaluations, so it is bounded on its
/// own whatever a report asks for.
pub const MAX_EPISODES: u32 = 20;

/// Episodes the sweep flies per method and setting for a report of `episodes`.
pub fn episodes(episodes: u32) -> u32 {
    episodes.min(MAX_EPISODES)
}

/// Every episode the sweep flies for a report of `episodes` (for progress bars).
pub fn total_episodes(episodes: u32) -> u64 {
    (ANGLES_DEG.len() * FLEETS.len() * (1 + RIVALS.len())) as u64 * u64::from(self::episodes(episodes))
}

/// One method at one setting.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    /// Required angle between views, degrees.
    pub min_view_angle_deg: f64,
    /// Fleet size.
    pub uavs: usize,
    /// The method, written as its name.
    pub method: PolicyName,
    /// The policy file a learned method flew.
    pub policy: Option<PathBuf>,
    /// Missions completed within the horizon.
    pub completed: u32,
    /// Missions flown.
    pub episodes: u32,
    /// Mean completion time (a mission not completed counts the horizon).
    pub completion_time: f64,
    /// Half-width of its 95% interval.
    pub completion_time_ci95: f64,
}

/// Every point of the sweep.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Sweep {
    /// The points, angle-major, then fleet, then method ([`LEARNER`] first).
    pub points: Vec<Point>,
    /// Methods that could not be flown, and why.
    pub missing: Vec<String>,
}

impl Sweep {
    /// The point of `method` at one setting.
    pub fn point(&self, angle: f64, uavs: usize, method: PolicyName) -> Option<&Point> {
        self.points.iter().find(|p| p.min_view_angle_deg == angle && p.uavs == uavs && p.method == method)
    }

    /// MADDPG-Fine's completion-time gain over `rival` at one setting, in percent of the rival's
    /// time (positive: MADDPG-Fine is faster); None where neither completed a mission, since both
    /// then count the whole horizon and a gain of 0 would say they tie.
    pub fn gain(&self, angle: f64, uavs: usize, rival: PolicyName) -> Option<f64> {
        let ours = self.point(angle, uavs, LEARNER)?;
        let theirs = self.point(angle, uavs, rival)?;
        if ours.completed == 0 && theirs.completed == 0 {
            return None;
        }
        Some(100.0 * (theirs.completion_time - ours.completion_time) / theirs.completion_time)
    }
}

/// Runs the sweep with `config`'s seeds, episodes and policies; `progress(setting, method,
/// episode)` as in [`crate::build`], a false answer stops it.
pub fn run(
    config: &ReportConfig,
    screener: &mut dyn FnMut() -> Result<Box<dyn Screener>, String>,
    progress: &mut dyn FnMut(&str, &str, u32) -> bool,
) -> Result<Sweep, ReportError> {
    let contenders = Contenders::new(config, episodes(config.episodes));
    let mut sweep = Sweep::default();
    let methods: Vec<PolicyName> = std::iter::once(LEARNER).chain(RIVALS).collect();
    for angle in ANGLES_DEG {
        for uavs in FLEETS {
            let scenario = Scenario::Varied { preset: PRESET, uavs, min_view_angle_deg: angle };
            for &method in &methods {
                let (summary, stopped) =
                    contenders.fly_point(method, uavs, &scenario, screener, progress, &mut sweep.missing)?;
                if let Some(f) = summary {
                    sweep.points.push(Point {
                        min_view_angle_deg: angle,
                        uavs,
                        method,
                        policy: f.policy,
                        completed: f.completed,
                        episodes: f.episodes,
                        completion_time: f.completion_time,
                        completion_time_ci95: f.completion_time_ci95,
                    });
                }
                if stopped {
                    return Ok(sweep);
                }
            }
        }
    }
    Ok(sweep)
}

/// `sensitivity.csv`: one row per setting and method, with MADDPG-Fine's gain over it.
pub fn csv(sweep: &Sweep) -> String {
    let header = [
        "min_view_angle_deg",
        "uavs",
        "method",
        "completed",
        "episodes",
        "completion_time_mean",
        "completion_time_ci95",
        "maddpg_gain_pct",
    ];
    let rows = sweep.points.iter().map(|p| {
        let gain = if p.method == LEARNER {
            String::new()
        } else {
            sweep.gain(p.min_view_angle_deg, p.uavs, p.method).map_or_else(String::new, |g| format!("{g:.2}"))
        };
        vec![
            p.min_view_angle_deg.to_string(),
            p.uavs.to_string(),
            p.method.to_string(),
            p.completed.to_string(),
            p.episodes.to_string(),
            p.completion_time.to_string(),
            p.completion_time_ci95.to_string(),
            gain,
        ]
    });
    crate::csv_text::csv(&header, rows)
}
