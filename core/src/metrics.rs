//! Episode metrics (figures 7-10 and section 5): what one episode achieved and what it cost.

use serde::{Deserialize, Serialize};

use crate::defect::DefectClass;

/// The outcome of one episode. Field names are the stable metric names of tables and files.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// Whether the mission was completed within the horizon: every inspected element captured and
    /// every fine task done with its views at Q_th. A fine task that expired makes it a failure.
    pub completed: bool,
    /// Task completion time: steps x Δt until the mission was completed; a mission not completed
    /// (horizon reached, batteries empty, or a fine task expired) counts the whole horizon.
    pub completion_time: f64,
    /// Total uplink data: allocated rate x Δt summed over UAVs and steps.
    pub total_bandwidth: f64,
    /// Average movement distance per UAV.
    pub avg_movement_distance: f64,
    /// Image quality score: mean over defective elements of the quality U0 holds for them
    /// (Q_final of eq 12 for fine-imaged ones, the best uploaded Q_eff otherwise, 0 if none).
    pub image_quality: f64,
    /// Per-category detection accuracy: the share of planted defects of each class that ended
    /// flagged (c_coarse above ϑ) with the right class; `None` when the mission had none.
    pub detection_accuracy: [Option<f64>; DefectClass::COUNT],
    /// Energy used by the whole fleet.
    pub energy_used: f64,
    /// Fraction of key elements captured at least once.
    pub key_coverage: f64,
    /// Fraction of all inspected elements captured at least once.
    pub coverage: f64,
    /// Fine tasks created by the closed loop.
    pub fine_tasks: u32,
    /// Fine tasks completed with all their views.
    pub fine_completed: u32,
    /// Fine tasks that expired unfinished.
    pub fine_expired: u32,
    /// Fine views U0 rejected (short of Q_th, or too close to an earlier view) that were shot
    /// from their slot's viewpoint: each is retaken from closer.
    #[serde(default)]
    pub fine_retakes: u32,
    /// Defect-free inspected elements flagged as suspected.
    pub false_alarms: u32,
    /// Images taken by the fleet.
    pub shots: u32,
    /// Moves shortened to keep separation or stay out of objects.
    pub separation_interventions: u32,
    /// Mean over UAVs of the summed reward (eq 23).
    pub episode_return: f64,
    /// Steps run.
    pub steps: u32,
    /// A lower bound on the completion time for any policy facing the fine tasks this episode
    /// raised ([`crate::plan::bound`]): `completion_time` over it is how far the episode is from
    /// the best mission that could have been flown.
    #[serde(default)]
    pub lower_bound: f64,
}

impl EpisodeMetrics {
    /// Every scalar metric as (stable name, value), in table order; skips classes with no defects.
    pub fn scalars(&self) -> Vec<(String, f64)> {
        let mut v = vec![
            ("completion_time".to_string(), self.completion_time),
            ("completed".to_string(), if self.completed { 1.0 } else { 0.0 }),
            ("total_bandwidth".to_string(), self.total_bandwidth),
            ("avg_movement_distance".to_string(), self.avg_movement_distance),
            ("image_quality".to_string(), self.image_quality),
        ];
        for class in DefectClass::ALL {
            if let Some(a) = self.detection_accuracy[class.index()] {
                v.push((format!("accuracy_{}", class.name()), a));
            }
        }
        v.extend([
            ("energy_used".to_string(), self.energy_used),
            ("key_coverage".to_string(), self.key_coverage),
            ("coverage".to_string(), self.coverage),
            ("fine_tasks".to_string(), f64::from(self.fine_tasks)),
            ("fine_completed".to_string(), f64::from(self.fine_completed)),
            ("fine_expired".to_string(), f64::from(self.fine_expired)),
            ("fine_retakes".to_string(), f64::from(self.fine_retakes)),
            ("false_alarms".to_string(), f64::from(self.false_alarms)),
            ("shots".to_string(), f64::from(self.shots)),
            ("separation_interventions".to_string(), f64::from(self.separation_interventions)),
            ("episode_return".to_string(), self.episode_return),
            ("steps".to_string(), f64::from(self.steps)),
            ("lower_bound".to_string(), self.lower_bound),
        ]);
        v
    }
}
