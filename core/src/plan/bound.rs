//! A lower bound on a mission's completion time: no policy that faces the given fine tasks
//! completes the mission sooner. docs/model.md, "The ceiling", gives the proof; in short, every
//! accepted fine view is a shot in fine mode plus `hover_steps - 1` steps holding still, every
//! view is taken within reach of its element, every element is captured within the camera's
//! range, each UAV moves at most its speed limit a step, and that work cannot be spread over
//! the fleet better than evenly.
//!
//! Which fine tasks a mission raises depends on who shoots what and when (the screening of an
//! image is drawn from its step and UAV), so the bound takes them as given: those an episode
//! raised ([`crate::Environment::lower_bound`]), or none, which is valid for every policy whatever
//! the screener flags.

use serde::{Deserialize, Serialize};

use crate::mission::MissionSpec;
use crate::vector::Vec3;

/// One fine task a mission must serve: the element and how many views it needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FineWork {
    /// Task point index.
    pub task: u32,
    /// Element index in its sphere grid.
    pub element: u32,
    /// Views U0 must accept.
    pub views: u32,
}

/// The bound and the two arguments it is the larger of, in steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LowerBound {
    /// The bound in steps: `max(reach, work)`.
    pub steps: u32,
    /// The farthest work from the nearest UAV: the steps before it can be done at all.
    pub reach: u32,
    /// The fleet's unavoidable work, shared evenly: hold steps, and the larger of the steps of
    /// unavoidable flight and the shots and resolution changes.
    pub work: u32,
    /// Unavoidable flight of the whole fleet, metres: a spanning tree of the places it must go.
    pub travel: f64,
    /// Fine views the fleet must have accepted.
    pub views: u32,
}

impl LowerBound {
    /// The bound as a completion time (steps times Δt), comparable with `completion_time`.
    pub fn time(&self, spec: &MissionSpec) -> f64 {
        f64::from(self.steps) * spec.time_step
    }
}

/// Farthest distance from an element at which a shot can reach Q_th: Q_shot ≤ Q_fine =
/// f / (d · full_quality_ratio) (eq 8, 11) at the longest focal length of any UAV's camera, and
/// the uplink only lowers it (eq 9).
pub fn fine_reach(spec: &MissionSpec) -> f64 {
    spec.uavs
        .iter()
        .map(|u| u.camera.focal_max / (u.camera.full_quality_ratio * spec.fine.quality_threshold.max(1e-9)))
        .fold(0.0, f64::max)
}

/// The bound for `spec` when the fleet must serve `fine` (one entry per fine task).
pub fn lower_bound(spec: &MissionSpec, fine: &[FineWork]) -> LowerBound {
    let n = spec.uavs.len();
    if n == 0 || spec.task_points.is_empty() {
        return LowerBound::default();
    }
    let step_reach = spec.uavs.iter().map(|u| u.max_speed).fold(0.0, f64::max) * spec.time_step;
    let range = spec.uavs.iter().map(|u| u.camera.max_range).fold(0.0, f64::max);
    let reach = fine_reach(spec);
    let holds_per_view = spec.fine.hover_steps.max(1) - 1;
    let views: u32 = fine.iter().map(|f| f.views).sum();
    // Where the fleet must go, one ball per task point: within reach of one of its elements if
    // it has fine work (every view of it is taken there), else within camera range of one (its
    // elements must be captured).
    let mut has_fine = vec![false; spec.task_points.len()];
    for f in fine {
        if let Some(h) = has_fine.get_mut(f.task as usize) {
            *h = true;
        }
    }
    let balls: Vec<(Vec3, f64)> = spec
        .task_points
        .iter()
        .zip(&has_fine)
        .map(|(t, &fine)| (t.center, t.radius + if fine { reach } else { range }))
        .collect();
    let from_fleet = |(c, r): (Vec3, f64)| {
        spec.uavs.iter().map(|u| ((u.start - c).norm() - r).max(0.0)).fold(f64::INFINITY, f64::min)
    };
    let steps_to = |d: f64| if step_reach > 0.0 { (d / step_reach - 1e-9).ceil().max(1.0) as u32 } else { u32::MAX };

    // Reach: the farthest ball from the nearest UAV, and a fine view's hold on top.
    let reach_steps = balls
        .iter()
        .zip(&has_fine)
        .map(|(&b, &fine)| steps_to(from_fleet(b)) + if fine { holds_per_view } else { 0 })
        .max()
        .unwrap_or(0);

    // Work: every UAV's steps are its hold steps plus the others, in which it flies at most one
    // step's reach and takes at most one shoot action (a capture or a resolution change).
    let travel = spanning_tree(&balls, from_fleet);
    let switches = u32::from(views > 0);
    let moving = (travel / step_reach.max(1e-9)).max(f64::from(views + switches));
    let total = f64::from(holds_per_view * views) + moving;
    let work = (total / n as f64 - 1e-9).ceil().max(0.0) as u32;
    LowerBound { steps: reach_steps.max(work), reach: reach_steps, work, travel, views }
}

/// Length of a minimum spanning tree over the balls and the fleet's starts, the starts merged into
/// one root: the gap between two balls is the distance between their surfaces (0 where they
/// overlap), from the root to a ball the gap from the nearest start. Every UAV's path from its
/// start through the balls it visits is at least the sum of the gaps it crosses, and together the
/// paths connect every ball to the root, so the fleet flies at least this far.
fn spanning_tree(balls: &[(Vec3, f64)], from_root: impl Fn((Vec3, f64)) -> f64) -> f64 {
    let n = balls.len();
    // Prim's algorithm from the root: `best[k]` is the cheapest edge from the tree to ball k.
    let mut best: Vec<f64> = balls.iter().map(|&b| from_root(b)).collect();
    let mut in_tree = vec![false; n];
    let mut total = 0.0;
    for _ in 0..n {
        let Some(k) = (0..n).filter(|&k| !in_tree[k]).min_by(|&a, &b| best[a].total_cmp(&best[b])) else { break };
        in_tree[k] = true;
        total += best[k];
        let (ck, rk) = balls[k];
        for m in 0..n {
            if !in_tree[m] {
                let (cm, rm) = balls[m];
                let gap = ((cm - ck).norm() - rk - rm).max(0.0);
                if gap < best[m] {
                    best[m] = gap;
                }
            }
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::preset::Preset;

    #[test]
    fn a_lone_task_point_far_from_the_fleet_is_bounded_by_the_flight_to_it() {
        let mut spec = Preset::Small.generate(3);
        spec.task_points.truncate(1);
        spec.uavs.truncate(1);
        let t = &spec.task_points[0];
        let (c, r) = (t.center, t.radius);
        spec.uavs[0].start = c + Vec3::new(400.0, 0.0, 0.0);
        let reach = fine_reach(&spec);
        let b = lower_bound(&spec, &[FineWork { task: 0, element: 40, views: 3 }]);
        // 400 m less the ball's radius, at 15 m a step, then one hold step.
        let flight = ((400.0 - r - reach) / 15.0).ceil() as u32;
        assert_eq!(b.reach, flight + 1);
        // One UAV: three views (three shots and three holds), one resolution change, and the
        // flight, of which the shots can share steps: max(flight, 4) + 3.
        assert_eq!(b.work, flight.max(4) + 3);
        assert_eq!(b.steps, b.work);
        assert_eq!(b.views, 3);
        // Without fine work only the camera's range must be reached.
        let none = lower_bound(&spec, &[]);
        assert_eq!(none.steps, ((400.0 - r - 150.0) / 15.0).ceil() as u32);
    }

    #[test]
    fn more_fine_work_never_lowers_the_bound() {
        let spec = Preset::PaperDefault.generate(1000);
        let mut fine = Vec::new();
        let mut last = lower_bound(&spec, &fine).steps;
        for (j, t) in spec.task_points.iter().enumerate() {
            for d in &t.defects {
                let element = d.element[0] * t.sectors + d.element[1];
                fine.push(FineWork { task: j as u32, element, views: 2 });
                let b = lower_bound(&spec, &fine).steps;
                assert!(b >= last, "{b} < {last} after adding task point {j}'s defect");
                last = b;
            }
        }
        assert!(last > 0);
    }
}
