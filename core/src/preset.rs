//! Seeded scenario generators: `small`, `medium` and `paper-default` (section 5.1). The same
//! preset and seed always give the same mission. Sizes of `small` and `medium`, and every value
//! the paper leaves open, are documented in docs/model.md.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::defect::DefectClass;
use crate::mission::*;

/// A named scenario scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// 10 task points, 3 UAVs, 500 x 500 x 200.
    Small,
    /// 20 task points, 5 UAVs, 750 x 750 x 200.
    Medium,
    /// The paper's scenario: 40 task points, 7 UAVs, 1000 x 1000 x 200.
    PaperDefault,
    /// `paper-default`'s sites and fleet (seed for seed) in the field's difficulties: wind with
    /// gusts, motion blur and occlusion (docs/model.md, "paper-hard").
    PaperHard,
}

/// The sizes that differ between presets.
struct Scale {
    task_points: usize,
    uavs: usize,
    extent: f64,
    horizon: u32,
    energy: f64,
}

/// Elevation bands m and azimuth sectors n of every generated task point.
const BANDS: u32 = 6;
const SECTORS: u32 = 12;
/// Share of elements in key areas (paper: 30%).
const KEY_SHARE: f64 = 0.3;
/// Chance that a key / normal element carries a planted defect.
const DEFECT_RATE_KEY: f64 = 0.08;
const DEFECT_RATE_NORMAL: f64 = 0.02;
/// Task radius range.
const RADIUS: (f64, f64) = (5.0, 15.0);
/// `paper-hard`'s W20, m/s (docs/model.md, "paper-hard", says why this level).
const HARD_WIND_20FT: f64 = 3.0;
/// `paper-hard`'s position-hold time constant, s.
const HARD_POSITION_LAG: f64 = 1.0;
/// `paper-hard`'s exposure, s: 1/1000, the shutter speed inspection flights are advised to keep.
const HARD_EXPOSURE: f64 = 1e-3;
/// `paper-hard`'s pixel footprint at the full-quality ratio, m (docs/model.md, "Motion blur").
const HARD_PIXEL_FOOTPRINT: f64 = 1.7e-3;
/// Least gap between two task spheres, so viewpoints around one do not sit inside another.
const TASK_GAP: f64 = 60.0;

impl Preset {
    /// All presets, smallest first, `paper-hard` last.
    pub const ALL: [Preset; 4] = [Preset::Small, Preset::Medium, Preset::PaperDefault, Preset::PaperHard];
    /// The paper's three scales (section 5.1): what a report covers unless asked otherwise.
    pub const PAPER: [Preset; 3] = [Preset::Small, Preset::Medium, Preset::PaperDefault];

    /// The preset's name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Small => "small",
            Preset::Medium => "medium",
            Preset::PaperDefault => "paper-default",
            Preset::PaperHard => "paper-hard",
        }
    }

    /// The preset whose learned policies fly this one: `paper-hard` has `paper-default`'s
    /// fleet and observation sizes, and its own policies only once they are trained.
    pub fn trained_on(self) -> Preset {
        match self {
            Preset::PaperHard => Preset::PaperDefault,
            p => p,
        }
    }

    /// Looks a preset up by name.
    pub fn from_name(name: &str) -> Option<Preset> {
        Preset::ALL.into_iter().find(|p| p.name() == name)
    }

    fn scale(self) -> Scale {
        match self {
            Preset::Small => Scale { task_points: 10, uavs: 3, extent: 500.0, horizon: 400, energy: 3000.0 },
            Preset::Medium => Scale { task_points: 20, uavs: 5, extent: 750.0, horizon: 450, energy: 3500.0 },
            Preset::PaperDefault | Preset::PaperHard => {
                Scale { task_points: 40, uavs: 7, extent: 1000.0, horizon: 500, energy: 4000.0 }
            }
        }
    }

    /// Generates the mission for `seed`.
    pub fn generate(self, seed: u64) -> MissionSpec {
        self.generate_with_fleet(seed, self.scale().uavs)
    }

    /// The mission for `seed` flown by `uavs` UAVs instead of the preset's fleet: the same task
    /// points, and the same first UAVs (starts are drawn after the task points, in order).
    pub fn generate_with_fleet(self, seed: u64, uavs: usize) -> MissionSpec {
        self.build(seed, uavs, None)
    }

    /// The preset's mission for `seed` on given task points instead of drawn ones (a survey's
    /// sites, e.g. imported from GeoJSON): each site gets its elements, key share and defects
    /// drawn as a preset's would, and the space grows past the preset's where a site needs room
    /// (three radii and the minimum separation around it). Fleet, energy and every model
    /// parameter are the preset's.
    pub fn generate_on_sites(self, seed: u64, sites: &[Site]) -> MissionSpec {
        let mut spec = self.build(seed, self.scale().uavs, Some(sites));
        spec.name = format!("{}/seed-{seed}/{}-sites", self.name(), sites.len());
        spec
    }

    fn build(self, seed: u64, uavs: usize, sites: Option<&[Site]>) -> MissionSpec {
        let scale = Scale { uavs, ..self.scale() };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let min_separation = 10.0;
        let mut size = Vec3::new(scale.extent, scale.extent, 200.0);
        for site in sites.unwrap_or_default() {
            size = size.sup(&site.center.add_scalar(3.0 * site.radius + min_separation));
        }
        let base = Vec3::new(scale.extent / 2.0, 20.0, 10.0);

        let mut task_points: Vec<TaskPointSpec> = match sites {
            Some(sites) => sites.iter().map(|s| task_point(&mut rng, s.center, s.radius)).collect(),
            None => Vec::with_capacity(scale.task_points),
        };
        while sites.is_none() && task_points.len() < scale.task_points {
            let radius = rng.random_range(RADIUS.0..RADIUS.1);
            let margin = 3.0 * radius + min_separation;
            let center = Vec3::new(
                rng.random_range(margin..size.x - margin),
                rng.random_range(margin..size.y - margin),
                rng.random_range(margin..size.z - margin),
            );
            let clear = task_points.iter().all(|t| (t.center - center).norm() - t.radius - radius >= TASK_GAP);
            let off_base = (center - base).norm() - radius >= TASK_GAP;
            if clear && off_base {
                task_points.push(task_point(&mut rng, center, radius));
            }
        }

        let camera = CameraSpec {
            fov_deg: 60.0,
            focal_min: 8.0,
            focal_max: 24.0,
            full_quality_ratio: 1.4,
            max_range: 150.0,
            blur: None,
        };
        let mut uavs: Vec<UavSpec> = Vec::with_capacity(scale.uavs);
        while uavs.len() < scale.uavs {
            let start = Vec3::new(
                rng.random_range(0.0..size.x),
                rng.random_range(0.0..size.y),
                rng.random_range(20.0..size.z - 20.0),
            );
            let apart = uavs.iter().all(|u| (u.start - start).norm() >= min_separation);
            let outside = task_points.iter().all(|t| (t.center - start).norm() >= t.radius + 2.0 * min_separation);
            if apart && outside {
                uavs.push(UavSpec { start, energy: scale.energy, max_speed: 15.0, camera: camera.clone() });
            }
        }

        // Drawn last, so `paper-hard` keeps `paper-default`'s sites and fleet seed for seed.
        let mut wind = None;
        if self == Preset::PaperHard {
            wind = Some(WindSpec {
                speed_20ft: HARD_WIND_20FT,
                direction_deg: rng.random_range(0.0..360.0),
                position_lag: HARD_POSITION_LAG,
            });
            for u in &mut uavs {
                u.camera.blur = Some(BlurSpec { exposure: HARD_EXPOSURE, pixel_footprint: HARD_PIXEL_FOOTPRINT });
            }
        }

        MissionSpec {
            name: format!("{}/seed-{seed}", self.name()),
            space: SpaceSpec { size },
            base,
            uavs,
            task_points,
            weights: WeightSpec { major: 0.8, normal: 0.3 },
            // Set from the shipped detector's calibration (docs/model.md, "Screening").
            screening: ScreeningSpec { threshold_low: 0.6, threshold_high: 0.8 },
            bandwidth: BandwidthSpec { total: 100.0, fine_required: 25.0, report_required: 0.5 },
            energy: EnergySpec { per_distance: 0.5, per_shot: 0.2, per_time: 0.1 },
            // Each value and its reason from the paper's text: docs/model.md, "Fine tasks".
            fine: FineSpec {
                quality_threshold: 0.7,
                views_required: 2,
                directional_views: 3,
                hover_steps: 2,
                min_view_angle_deg: 60.0,
                deadline: 40,
                max_cooperators: 3,
            },
            // docs/model.md, "Rewards": the time and uplink terms are not the paper's.
            // An expired task costs what serving it to its deadline would (40 steps at 0.075).
            reward: RewardSpec { quality: 1.0, collab: 1.0, energy: 0.01, time: 0.075, uplink: 0.003, expiry: 3.0 },
            communication_range: 300.0,
            min_separation,
            time_step: 1.0,
            horizon: scale.horizon,
            origin: None,
            wind,
            occlusion: self == Preset::PaperHard,
        }
    }
}

/// Where a task point is and how big, for [`Preset::generate_on_sites`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Site {
    /// Centre, local coordinates (metres).
    pub center: Vec3,
    /// Radius of its inspection sphere, metres.
    pub radius: f64,
}

/// One task point: the bottom band faces the ground and needs no inspection; 30% of all
/// elements are key; defects are planted with class and, for cracks, orientation.
fn task_point(rng: &mut ChaCha8Rng, center: Vec3, radius: f64) -> TaskPointSpec {
    let total = (BANDS * SECTORS) as usize;
    let uninspected: Vec<[u32; 2]> = (0..SECTORS).map(|b| [0, b]).collect();
    let mut candidates: Vec<[u32; 2]> = (1..BANDS).flat_map(|d| (0..SECTORS).map(move |b| [d, b])).collect();
    let key_count = (KEY_SHARE * total as f64).round() as usize;
    // Partial Fisher-Yates: the first key_count candidates become key.
    for k in 0..key_count.min(candidates.len()) {
        let pick = rng.random_range(k..candidates.len());
        candidates.swap(k, pick);
    }
    let mut key: Vec<[u32; 2]> = candidates[..key_count].to_vec();
    key.sort_unstable();
    let mut defects = Vec::new();
    for (k, e) in candidates.iter().enumerate() {
        let rate = if k < key_count { DEFECT_RATE_KEY } else { DEFECT_RATE_NORMAL };
        if rng.random_bool(rate) {
            let class = DefectClass::ALL[rng.random_range(0..DefectClass::COUNT)];
            let orientation_deg = (class == DefectClass::Crack).then(|| rng.random_range(0.0..180.0));
            defects.push(DefectSpec { element: *e, class, orientation_deg });
        }
    }
    defects.sort_by_key(|d| d.element);
    TaskPointSpec {
        center,
        radius,
        volume: 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3),
        bands: BANDS,
        sectors: SECTORS,
        key,
        uninspected,
        defects,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sites_become_the_task_points_and_widen_the_space_where_they_need_room() {
        let sites = [
            Site { center: Vec3::new(100.0, 100.0, 50.0), radius: 8.0 },
            Site { center: Vec3::new(1500.0, 90.0, 300.0), radius: 10.0 },
        ];
        let spec = Preset::Small.generate_on_sites(3, &sites);
        let centres: Vec<Vec3> = spec.task_points.iter().map(|t| t.center).collect();
        assert_eq!(centres, [sites[0].center, sites[1].center]);
        assert_eq!(spec.task_points[1].radius, 10.0);
        assert_eq!(spec.space.size.x, 1540.0);
        assert_eq!(spec.space.size.z, 340.0);
        assert_eq!(spec.uavs.len(), Preset::Small.generate(3).uavs.len());
        spec.validate().expect("a valid mission");
        // The same seed and sites give the same mission; drawn missions are not disturbed.
        assert_eq!(spec, Preset::Small.generate_on_sites(3, &sites));
        assert_eq!(Preset::Small.generate(3).task_points.len(), Preset::Small.scale().task_points);
    }
}
