//! The local state s_i(t) of one UAV (section 4.1), in the paper's five groups, and its flat
//! feature vector for learned actors. The joint state S(t) for critics is the concatenation.

use serde::Serialize;

use crate::vector::Vec3;

/// How many neighbours within communication range a UAV hears about (the nearest first).
pub const MAX_NEIGHBOURS: usize = 3;

/// What a UAV is working on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AssignmentKind {
    /// Nothing: heading back to base.
    #[default]
    Idle,
    /// Surveying a task point (coarse screening).
    Coarse,
    /// Imaging a suspected element (fine-grained acquisition).
    Fine,
}

/// Group 4: one neighbour heard over the local link.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Neighbour {
    /// False for an empty slot (fewer neighbours in range).
    pub present: bool,
    /// Its position relative to this UAV.
    pub offset: Vec3,
    /// What it is working on.
    pub assignment: AssignmentKind,
    /// Views it has completed on its fine task.
    pub views_done: u32,
}

/// s_i(t): everything one UAV's actor may see.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LocalObservation {
    // Group 1: fine-grained task information.
    /// Kind of the current assignment.
    pub assignment: AssignmentKind,
    /// The next viewpoint to fly to, relative to the UAV.
    pub target_offset: Vec3,
    /// Where the gimbal aims (the target element or task point centre), relative to the UAV.
    pub aim_offset: Vec3,
    /// Whether the current task calls for the fine (longest) focal length.
    pub wants_fine_resolution: bool,
    /// Task priority p (fine: the updated weight; coarse: the task point's mean weight).
    pub priority: f64,
    /// Fraction of the deadline left (1 for non-fine assignments).
    pub deadline_left: f64,
    /// Completed imaging angles Φ_done: accepted views so far.
    pub views_done: u32,
    /// Views the fine task needs.
    pub views_required: u32,
    /// Unit direction of the latest accepted view (zero if none).
    pub last_view_dir: Vec3,
    /// Open view slots of the fine tasks it keeps, not counting the one it flies: its backlog,
    /// what it may offer neighbours (a_coop = 1).
    pub pending_views: u32,
    /// Offset to the viewpoint of the nearest of those open slots, if any: where to fly to serve
    /// another of its own fine tasks next (flying nearer to it than to the target switches).
    pub own_alternative: Option<Vec3>,
    // Group 2: target region information.
    /// Centre of the task point in work, relative to the UAV (zero when idle).
    pub region_offset: Vec3,
    /// Its radius (0 when idle).
    pub region_radius: f64,
    /// Outward normal of the target element (zero unless fine).
    pub element_normal: Vec3,
    /// |U_coop| of the fine task.
    pub cooperators: u32,
    // Group 3: self state.
    /// Position p_i(t).
    pub position: Vec3,
    /// The base, relative to the UAV.
    pub base_offset: Vec3,
    /// Remaining energy B_i.
    pub energy: f64,
    /// Remaining energy as a fraction of the start budget.
    pub energy_fraction: f64,
    /// Speed limit.
    pub max_speed: f64,
    /// Δt, the duration of one step (a constant, not a feature).
    pub time_step: f64,
    /// The least separation between UAVs (a constant, not a feature).
    pub min_separation: f64,
    /// The largest extent of the space, the unit of [`LocalObservation::write_features`]
    /// (a constant, not a feature; an on-board actor needs it to scale its inputs).
    pub space_scale: f64,
    /// band_i: the share of the uplink it would get now, as a fraction of band_req.
    pub bandwidth_available: f64,
    /// Whether the camera is at the fine (longest) focal length.
    pub fine_mode: bool,
    /// False once the battery is empty.
    pub active: bool,
    /// Holding still while a fine image is exposed (`FineSpec::hover_steps`): its moves and
    /// shots are ignored until the image is taken.
    pub exposing: bool,
    // Group 4: neighbours.
    /// The nearest UAVs within communication range.
    pub neighbours: [Neighbour; MAX_NEIGHBOURS],
    /// Offset to the viewpoint of the nearest view slot offered by a UAV in communication range
    /// (a_coop = 1), if any: what a_coop = 2 would take.
    pub help_request: Option<Vec3>,
    // Group 5: environment state.
    /// Fraction of inspected elements captured so far.
    pub coarse_progress: f64,
    /// Fraction of created fine tasks resolved (completed or expired); 1 when none exist.
    pub fine_progress: f64,
    /// Uplink utilisation in the last step.
    pub bandwidth_utilisation: f64,
    /// Energy used by the fleet over its total budget.
    pub energy_used_fraction: f64,
    /// Elapsed fraction of the horizon.
    pub time_fraction: f64,
}

/// Length of [`LocalObservation::write_features`]' output.
pub const FEATURES: usize =
    3 + 1 + 3 + 2 + 3 + 1 + 1 + 1 + 1 + 5 + 3 + 3 + 1 + 3 + 1 + 3 + 3 + 1 + 1 + 1 + 1 + 1 + MAX_NEIGHBOURS * 6 + 5 + 5;

/// Backlog (open view slots kept) at which the `pending_views` feature saturates: two tasks of
/// three directional views.
const BACKLOG_SATURATION: f64 = 6.0;

/// Steps of flight beyond which [`LocalObservation::write_features`]' distance feature saturates.
const REACH_STEPS: f64 = 20.0;

fn one_hot(kind: AssignmentKind) -> [f32; 3] {
    match kind {
        AssignmentKind::Idle => [1.0, 0.0, 0.0],
        AssignmentKind::Coarse => [0.0, 1.0, 0.0],
        AssignmentKind::Fine => [0.0, 0.0, 1.0],
    }
}

/// How close to a viewpoint (metres) counts as on it: a survey shot taken this close uses the
/// viewpoint up, and [`LocalObservation::at_target`] says so.
pub const ARRIVAL_TOLERANCE: f64 = 0.5;

impl LocalObservation {
    /// Whether the UAV is on its viewpoint: within [`ARRIVAL_TOLERANCE`], where a shot uses the
    /// viewpoint up (a learned actor's noisy move lands close, not exactly).
    pub fn at_target(&self) -> bool {
        self.target_offset.norm() <= ARRIVAL_TOLERANCE
    }

    /// Whether the UAV has landed exactly on its viewpoint, where steering brings it: Greedy-Fine
    /// shoots from there (from up to [`ARRIVAL_TOLERANCE`] off, it completed fewer
    /// `paper-default` missions: 11 of 20 validation seeds 5000.. against 13).
    pub fn landed(&self) -> bool {
        self.target_offset.norm() <= 1e-6
    }

    /// Writes the flat, roughly unit-scaled feature vector (positions divided by `scale`, the
    /// largest extent of the space) into `out[..FEATURES]`.
    pub fn write_features(&self, scale: f64, out: &mut [f32]) {
        let mut k = 0;
        let mut put = |x: f64| {
            out[k] = x as f32;
            k += 1;
        };
        let s = 1.0 / scale;
        for x in one_hot(self.assignment) {
            put(f64::from(x));
        }
        put(if self.wants_fine_resolution { 1.0 } else { 0.0 });
        self.target_offset.iter().for_each(|x| put(x * s));
        // Offsets over the space's extent are ~0.01 near a viewpoint; the steps still to fly
        // (saturating) and an arrival flag say what capture decisions need at a usable scale.
        let step = (self.max_speed * self.time_step).max(1e-9);
        let reach = move |offset: Vec3| (offset.norm() / step).min(REACH_STEPS) / REACH_STEPS;
        put(reach(self.target_offset));
        // An optional viewpoint: present, its offset, the steps of flight to it.
        let put_offset = move |put: &mut dyn FnMut(f64), o: Option<Vec3>| match o {
            Some(o) => {
                put(1.0);
                o.iter().for_each(|x| put(x * s));
                put(reach(o));
            }
            None => (0..5).for_each(|_| put(0.0)),
        };
        put(if self.at_target() { 1.0 } else { 0.0 });
        self.aim_offset.iter().for_each(|x| put(x * s));
        put(self.priority);
        put(self.deadline_left);
        put(f64::from(self.views_done) / f64::from(self.views_required.max(1)));
        put(f64::from(self.pending_views).min(BACKLOG_SATURATION) / BACKLOG_SATURATION);
        put_offset(&mut put, self.own_alternative);
        self.last_view_dir.iter().for_each(|&x| put(x));
        self.region_offset.iter().for_each(|x| put(x * s));
        put(self.region_radius * s);
        self.element_normal.iter().for_each(|&x| put(x));
        put(f64::from(self.cooperators));
        self.position.iter().for_each(|x| put(x * s));
        self.base_offset.iter().for_each(|x| put(x * s));
        put(self.energy_fraction);
        put(self.bandwidth_available);
        put(if self.fine_mode { 1.0 } else { 0.0 });
        put(if self.active { 1.0 } else { 0.0 });
        put(if self.exposing { 1.0 } else { 0.0 });
        for n in &self.neighbours {
            put(if n.present { 1.0 } else { 0.0 });
            n.offset.iter().for_each(|x| put(x * s));
            put(if n.assignment == AssignmentKind::Fine { 1.0 } else { 0.0 });
            put(f64::from(n.views_done));
        }
        put_offset(&mut put, self.help_request);
        put(self.coarse_progress);
        put(self.fine_progress);
        put(self.bandwidth_utilisation);
        put(self.energy_used_fraction);
        put(self.time_fraction);
        debug_assert_eq!(k, FEATURES);
    }
}
