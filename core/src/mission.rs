//! The mission spec: the one JSON document that describes a mission, read by `kestrel eval --mission`
//! and (later) accepted by `POST /missions`. Plain data; [`crate::validation`] checks it.

use serde::{Deserialize, Serialize};

use crate::defect::DefectClass;
pub use crate::vector::Vec3;

/// A complete mission: the world, the fleet, the task points and every model parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionSpec {
    /// Human-readable name, e.g. `paper-default/seed-7`.
    pub name: String,
    /// The inspection space: the box from the origin to `size`.
    pub space: SpaceSpec,
    /// Position of U0, the data-collection UAV and coordinator (the base).
    pub base: Vec3,
    /// The inspection UAVs U1..Ui (eq 1).
    pub uavs: Vec<UavSpec>,
    /// The task points T1..Tj (eq 4).
    pub task_points: Vec<TaskPointSpec>,
    /// Importance weights of eq 6.
    pub weights: WeightSpec,
    /// Adaptive coarse-screening thresholds of eq 10.
    pub screening: ScreeningSpec,
    /// Uplink bandwidth model of eq 9 and eq 19.
    pub bandwidth: BandwidthSpec,
    /// Energy rates of eq 3 / eq 15.
    pub energy: EnergySpec,
    /// Fine-grained acquisition requirements (section 3.3 and 4.1).
    pub fine: FineSpec,
    /// Reward weights φ1..φ3 of eq 23.
    pub reward: RewardSpec,
    /// Distance within which a UAV hears its neighbours (state group 4).
    pub communication_range: f64,
    /// Minimum separation between flying UAVs and between generated entities (paper: 10).
    pub min_separation: f64,
    /// Duration of one environment step, Δt of eq 3 and eq 14.
    pub time_step: f64,
    /// Maximum number of steps in an episode (paper: T = 500).
    pub horizon: u32,
    /// Where the local frame's origin is on Earth (WGS84), if known: exports then carry
    /// latitude and longitude ([`crate::geo`]). The paper's missions have none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<crate::geo::GeoOrigin>,
    /// Mean wind and Dryden turbulence (`crate::wind`); none is calm air, the paper's world.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind: Option<WindSpec>,
    /// A line of sight that crosses another task point's sphere sees nothing behind it
    /// (`crate::occlusion`); `false`, the paper's world, lets every object be seen through.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub occlusion: bool,
}

/// Wind over the site: a mean wind growing with height and the MIL-F-8785C low-altitude Dryden
/// turbulence on top of it (docs/model.md, "Wind").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindSpec {
    /// W20: the mean wind speed 6.1 m (20 ft) above the ground, m/s. It sets the mean wind at
    /// every height (log law) and the turbulence intensities (σ_w = 0.1 W20).
    pub speed_20ft: f64,
    /// The direction the mean wind blows towards, degrees from +x (east) towards +y (north).
    pub direction_deg: f64,
    /// Time constant of the UAV's position hold, s: a gust of velocity g pushes a UAV g × this
    /// away from where it was commanded to be.
    pub position_lag: f64,
}

/// Motion blur of a camera: how far the UAV moves during the exposure, against what one pixel
/// covers on the object (docs/model.md, "Motion blur").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlurSpec {
    /// Exposure time, s.
    pub exposure: f64,
    /// What one pixel covers on the object, m, at the full-quality ratio f / d
    /// (`full_quality_ratio`); it grows with d / f.
    pub pixel_footprint: f64,
}

/// The axis-aligned inspection box `[0, size.x] x [0, size.y] x [0, size.z]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpaceSpec {
    /// Extent along x, y and z (paper: 1000 x 1000 x 200).
    pub size: Vec3,
}

/// One inspection UAV.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavSpec {
    /// Where the UAV starts.
    pub start: Vec3,
    /// Energy budget at the start of the mission.
    pub energy: f64,
    /// Speed limit, distance per unit time; a move action is clipped to it.
    pub max_speed: f64,
    /// The on-board camera.
    pub camera: CameraSpec,
}

/// A zoom camera on a gimbal that aims at the UAV's current target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Full field of view in degrees at the shortest focal length; it narrows as the focal length grows.
    pub fov_deg: f64,
    /// Shortest focal length, used for coarse screening.
    pub focal_min: f64,
    /// Longest focal length, used for fine-grained acquisition.
    pub focal_max: f64,
    /// The ratio f / d at which Q_fine (eq 11) reaches 1; it normalises eq 11 to [0, 1].
    pub full_quality_ratio: f64,
    /// Elements farther than this are not resolved in an image (part of F(p, d), eq 5).
    pub max_range: f64,
    /// Motion blur; none is the paper's camera, whose images are sharp at any speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blur: Option<BlurSpec>,
}

/// One task point T_j and its sphere mapping (section 3.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskPointSpec {
    /// Centre O_j.
    pub center: Vec3,
    /// Inspection radius r_j: the radius of the mapping sphere.
    pub radius: f64,
    /// Volume v_j of the object (informational; the paper gives it no role in the dynamics).
    pub volume: f64,
    /// Number m of elevation bands of the sphere grid.
    pub bands: u32,
    /// Number n of azimuth sectors of the sphere grid.
    pub sectors: u32,
    /// Elements `[band, sector]` in key areas (weight ω_major).
    #[serde(default)]
    pub key: Vec<[u32; 2]>,
    /// Elements `[band, sector]` that need no inspection (weight 0); all others are normal.
    #[serde(default)]
    pub uninspected: Vec<[u32; 2]>,
    /// Ground-truth defects planted on elements (what the screener should find).
    #[serde(default)]
    pub defects: Vec<DefectSpec>,
}

/// A planted ground-truth defect on one surface element.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DefectSpec {
    /// The element `[band, sector]` that carries it.
    pub element: [u32; 2],
    /// Its category.
    pub class: DefectClass,
    /// For cracks: direction of propagation in the element's tangent plane, degrees from the
    /// local "east" (azimuth) axis towards local "up". Ignored for other classes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation_deg: Option<f64>,
}

/// Importance weights of eq 6.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightSpec {
    /// ω_major for key areas (paper: 0.8).
    pub major: f64,
    /// ω_normal for normal areas (paper: 0.3).
    pub normal: f64,
}

/// Adaptive screening thresholds of eq 10.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScreeningSpec {
    /// ϑ_low, used for key elements.
    pub threshold_low: f64,
    /// ϑ_high, used for normal elements.
    pub threshold_high: f64,
}

/// Shared uplink to U0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BandwidthSpec {
    /// Total uplink rate shared by all UAVs (paper: 100).
    pub total: f64,
    /// band_req: rate needed to upload one fine image in one step without loss (paper: 25).
    pub fine_required: f64,
    /// Rate needed to send one screening report (confidences, not pixels) in one step.
    pub report_required: f64,
}

/// Energy rates of eq 3 / eq 15.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergySpec {
    /// e_fly: energy per unit of flight distance (paper: 0.5).
    pub per_distance: f64,
    /// e_shoot: energy per imaging operation (paper: 0.2).
    pub per_shot: f64,
    /// Energy per unit of time aloft (eq 3's Δt term: hovering).
    pub per_time: f64,
}

/// What a fine-grained task asks for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FineSpec {
    /// Q_th: a fine view counts only if its effective quality reaches this.
    pub quality_threshold: f64,
    /// Number of accepted views a fine task needs.
    pub views_required: u32,
    /// Views a fine task needs when its suspect looks directional (screened as a crack, the
    /// paper's example of a defect that needs several angles); 0 means `views_required`.
    #[serde(default)]
    pub directional_views: u32,
    /// Steps a UAV holds still on its viewpoint to take one fine image (the step it shoots in
    /// counts): the long focal length needs a steady platform (eq 3 charges the hover). 0 or 1
    /// means the image is taken in the step it is shot.
    #[serde(default)]
    pub hover_steps: u32,
    /// Least angle in degrees between any two accepted views of one element.
    pub min_view_angle_deg: f64,
    /// Steps from creation after which an unfinished fine task expires (t_deadline).
    pub deadline: u32,
    /// N_max of eq 21: the most UAVs that may cooperate on one fine task.
    pub max_cooperators: u32,
}

/// Reward weights of eq 23.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardSpec {
    /// φ1, weight of the imaging-quality reward (eq 20).
    pub quality: f64,
    /// φ2, weight of the cooperative-completion reward (eq 21).
    pub collab: f64,
    /// φ3, weight of the energy penalty (eq 22).
    pub energy: f64,
    /// Weight of the cost of time: every UAV pays it each step until the mission is complete,
    /// to the horizon for a mission that ends unfinished (not in the paper; docs/model.md says why).
    #[serde(default)]
    pub time: f64,
    /// Weight of the uplink cost: a UAV pays it per unit of data it sends (§1's "bandwidth
    /// consumption", which eq 22 leaves out).
    #[serde(default)]
    pub uplink: f64,
    /// Weight of the expiry penalty: the UAVs that keep or fly a fine task pay it once when the
    /// task passes its deadline, which fails the mission (not in the paper; docs/model.md says
    /// why).
    #[serde(default)]
    pub expiry: f64,
}

impl MissionSpec {
    /// Parses a mission from JSON and validates it, so every error names its field.
    pub fn from_json(text: &str) -> Result<Self, crate::spec_error::SpecError> {
        let spec: MissionSpec = crate::spec_error::parse_json(text)?;
        spec.validate()?;
        Ok(spec)
    }

    /// Number of elements m x n of task point `j`.
    pub fn elements_of(&self, j: usize) -> usize {
        let t = &self.task_points[j];
        (t.bands * t.sectors) as usize
    }
}
