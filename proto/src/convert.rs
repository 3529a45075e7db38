//! Conversions between the `kestrel.v1` messages and kestrel-core's types, shared by the server
//! and the workers so both sides read the wire the same way. Floats cross unchanged, which is
//! what makes a lockstep mission's metrics equal the in-process ones.

use kestrel_core::action::{Action, Coop, Shoot};
use kestrel_core::defect::DefectClass;
use kestrel_core::metrics::EpisodeMetrics;
use kestrel_core::observation::{AssignmentKind, LocalObservation, MAX_NEIGHBOURS, Neighbour};
use kestrel_core::screening::{ClassScores, Defect, ElementInView};

use crate::v1;

/// A message field that does not hold what it should.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireError {
    /// The field at fault, e.g. `detections[3].scores`.
    pub field: String,
    /// Why.
    pub reason: String,
}

impl std::fmt::Display for WireError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.reason)
    }
}

impl std::error::Error for WireError {}

fn err(field: impl Into<String>, reason: impl Into<String>) -> WireError {
    WireError { field: field.into(), reason: reason.into() }
}

/// To the wire.
pub fn vec3(v: &kestrel_core::Vec3) -> v1::Vec3 {
    v1::Vec3 { x: v.x, y: v.y, z: v.z }
}

/// From the wire; a missing vector is zero.
pub fn from_vec3(v: Option<&v1::Vec3>) -> kestrel_core::Vec3 {
    v.map_or_else(kestrel_core::Vec3::zeros, |v| kestrel_core::Vec3::new(v.x, v.y, v.z))
}

fn kind_code(k: AssignmentKind) -> u32 {
    match k {
        AssignmentKind::Idle => 0,
        AssignmentKind::Coarse => 1,
        AssignmentKind::Fine => 2,
    }
}

fn kind_from(code: u32) -> AssignmentKind {
    match code {
        1 => AssignmentKind::Coarse,
        2 => AssignmentKind::Fine,
        _ => AssignmentKind::Idle,
    }
}

/// Assignment kind to its wire code (0 idle, 1 survey, 2 fine).
pub fn assignment_code(k: AssignmentKind) -> u32 {
    kind_code(k)
}

/// A local observation to the wire.
pub fn observation(o: &LocalObservation) -> v1::Observation {
    v1::Observation {
        assignment: kind_code(o.assignment),
        wants_fine_resolution: o.wants_fine_resolution,
        target_offset: Some(vec3(&o.target_offset)),
        aim_offset: Some(vec3(&o.aim_offset)),
        priority: o.priority,
        deadline_left: o.deadline_left,
        views_done: o.views_done,
        views_required: o.views_required,
        last_view_dir: Some(vec3(&o.last_view_dir)),
        region_offset: Some(vec3(&o.region_offset)),
        region_radius: o.region_radius,
        element_normal: Some(vec3(&o.element_normal)),
        cooperators: o.cooperators,
        position: Some(vec3(&o.position)),
        base_offset: Some(vec3(&o.base_offset)),
        energy: o.energy,
        energy_fraction: o.energy_fraction,
        max_speed: o.max_speed,
        time_step: o.time_step,
        min_separation: o.min_separation,
        space_scale: o.space_scale,
        bandwidth_available: o.bandwidth_available,
        fine_mode: o.fine_mode,
        active: o.active,
        neighbours: o
            .neighbours
            .iter()
            .filter(|n| n.present)
            .map(|n| v1::Neighbour {
                offset: Some(vec3(&n.offset)),
                assignment: kind_code(n.assignment),
                views_done: n.views_done,
            })
            .collect(),
        help_request: o.help_request.as_ref().map(vec3),
        coarse_progress: o.coarse_progress,
        fine_progress: o.fine_progress,
        bandwidth_utilisation: o.bandwidth_utilisation,
        energy_used_fraction: o.energy_used_fraction,
        time_fraction: o.time_fraction,
        pending_views: o.pending_views,
        exposing: o.exposing,
        own_alternative: o.own_alternative.as_ref().map(vec3),
    }
}

/// A local observation from the wire (extra neighbours beyond the model's slots are dropped).
pub fn from_observation(o: &v1::Observation) -> LocalObservation {
    let mut neighbours = [Neighbour::default(); MAX_NEIGHBOURS];
    for (slot, n) in neighbours.iter_mut().zip(&o.neighbours) {
        *slot = Neighbour {
            present: true,
            offset: from_vec3(n.offset.as_ref()),
            assignment: kind_from(n.assignment),
            views_done: n.views_done,
        };
    }
    LocalObservation {
        assignment: kind_from(o.assignment),
        wants_fine_resolution: o.wants_fine_resolution,
        target_offset: from_vec3(o.target_offset.as_ref()),
        aim_offset: from_vec3(o.aim_offset.as_ref()),
        priority: o.priority,
        deadline_left: o.deadline_left,
        views_done: o.views_done,
        views_required: o.views_required,
        last_view_dir: from_vec3(o.last_view_dir.as_ref()),
        region_offset: from_vec3(o.region_offset.as_ref()),
        region_radius: o.region_radius,
        element_normal: from_vec3(o.element_normal.as_ref()),
        cooperators: o.cooperators,
        position: from_vec3(o.position.as_ref()),
        base_offset: from_vec3(o.base_offset.as_ref()),
        energy: o.energy,
        energy_fraction: o.energy_fraction,
        max_speed: o.max_speed,
        time_step: o.time_step,
        min_separation: o.min_separation,
        space_scale: o.space_scale,
        bandwidth_available: o.bandwidth_available,
        fine_mode: o.fine_mode,
        active: o.active,
        neighbours,
        help_request: o.help_request.as_ref().map(|v| from_vec3(Some(v))),
        coarse_progress: o.coarse_progress,
        fine_progress: o.fine_progress,
        bandwidth_utilisation: o.bandwidth_utilisation,
        energy_used_fraction: o.energy_used_fraction,
        time_fraction: o.time_fraction,
        pending_views: o.pending_views,
        exposing: o.exposing,
        own_alternative: o.own_alternative.as_ref().map(|v| from_vec3(Some(v))),
    }
}

/// An action to the wire.
pub fn action(uav: u32, a: &Action) -> v1::UavAction {
    v1::UavAction { uav, shoot: a.shoot as u32, coop: a.coop as u32, movement: Some(vec3(&a.movement)) }
}

/// An action from the wire, checked: codes in range, movement finite.
pub fn from_action(a: &v1::UavAction, field: &str) -> Result<Action, WireError> {
    if a.shoot > 2 {
        return Err(err(format!("{field}.shoot"), format!("must be 0, 1 or 2, got {}", a.shoot)));
    }
    if a.coop > 2 {
        return Err(err(format!("{field}.coop"), format!("must be 0, 1 or 2, got {}", a.coop)));
    }
    let movement = from_vec3(a.movement.as_ref());
    if !movement.iter().all(|x| x.is_finite()) {
        return Err(err(format!("{field}.movement"), "must be finite"));
    }
    Ok(Action { shoot: Shoot::from_index(a.shoot as usize), coop: Coop::from_index(a.coop as usize), movement })
}

/// An element in view to the wire.
pub fn element_view(e: &ElementInView) -> v1::ElementView {
    v1::ElementView {
        task: e.task,
        element: e.element,
        quality: e.quality,
        view_local: Some(vec3(&e.view_local)),
        defect: e.defect.map(|d| v1::PlantedDefect { class: d.class.name().to_string(), orientation: d.orientation }),
    }
}

/// An element in view from the wire.
pub fn from_element_view(e: &v1::ElementView, field: &str) -> Result<ElementInView, WireError> {
    let defect = match &e.defect {
        None => None,
        Some(d) => {
            let class = DefectClass::ALL
                .into_iter()
                .find(|c| c.name() == d.class)
                .ok_or_else(|| err(format!("{field}.defect.class"), format!("unknown class '{}'", d.class)))?;
            Some(Defect { class, orientation: d.orientation })
        }
    };
    Ok(ElementInView {
        task: e.task,
        element: e.element,
        quality: e.quality,
        view_local: from_vec3(e.view_local.as_ref()),
        defect,
    })
}

/// The detections of one screened image to the wire: one entry per element in view, in order.
pub fn detections(frame: &[ElementInView], scores: &[ClassScores]) -> Vec<v1::Detection> {
    frame
        .iter()
        .zip(scores)
        .map(|(e, s)| v1::Detection { task: e.task, element: e.element, quality: e.quality, scores: s.to_vec() })
        .collect()
}

/// Per-class confidences from the wire: exactly one per class, each a number in [0, 1].
pub fn scores(values: &[f64], field: &str) -> Result<ClassScores, WireError> {
    let s: ClassScores = values.try_into().map_err(|_| {
        err(
            field,
            format!(
                "needs {} confidences (crack, corrosion, loosening, deformation), got {}",
                DefectClass::COUNT,
                values.len()
            ),
        )
    })?;
    if s.iter().any(|c| !c.is_finite() || !(0.0..=1.0).contains(c)) {
        return Err(err(field, "confidences must be numbers in [0, 1]"));
    }
    Ok(s)
}

/// Episode metrics to the wire.
pub fn metrics(m: &EpisodeMetrics) -> v1::Metrics {
    v1::Metrics {
        completed: m.completed,
        completion_time: m.completion_time,
        total_bandwidth: m.total_bandwidth,
        avg_movement_distance: m.avg_movement_distance,
        image_quality: m.image_quality,
        detection_accuracy: DefectClass::ALL
            .into_iter()
            .filter_map(|c| m.detection_accuracy[c.index()].map(|a| (c.name().to_string(), a)))
            .collect(),
        energy_used: m.energy_used,
        key_coverage: m.key_coverage,
        coverage: m.coverage,
        fine_tasks: m.fine_tasks,
        fine_completed: m.fine_completed,
        fine_expired: m.fine_expired,
        false_alarms: m.false_alarms,
        shots: m.shots,
        separation_interventions: m.separation_interventions,
        episode_return: m.episode_return,
        steps: m.steps,
        fine_retakes: m.fine_retakes,
        lower_bound: m.lower_bound,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use kestrel_core::{EnvOptions, Environment, Preset};

    #[test]
    fn observations_cross_the_wire_unchanged() {
        let env = Environment::new(Preset::Small.generate(2), EnvOptions::default()).unwrap();
        for o in env.observations() {
            assert_eq!(&from_observation(&observation(o)), o);
        }
    }

    #[test]
    fn bad_actions_and_scores_name_the_field() {
        let bad = v1::UavAction { uav: 0, shoot: 7, coop: 0, movement: None };
        assert_eq!(from_action(&bad, "actions[0]").unwrap_err().field, "actions[0].shoot");
        let nan = v1::UavAction { uav: 0, shoot: 0, coop: 0, movement: Some(v1::Vec3 { x: f64::NAN, y: 0.0, z: 0.0 }) };
        assert_eq!(from_action(&nan, "a").unwrap_err().field, "a.movement");
        assert!(scores(&[0.1, 0.2], "s").is_err());
        assert!(scores(&[0.1, 0.2, 0.3, 1.5], "s").is_err());
        assert_eq!(scores(&[0.1, 0.2, 0.3, 0.4], "s").unwrap(), [0.1, 0.2, 0.3, 0.4]);
    }
}
