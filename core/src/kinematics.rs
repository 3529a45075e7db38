//! UAV kinematics (eq 14): p(t+1) = p(t) + a_move · Δt under a speed limit, kept inside the space,
//! outside the task objects, and at least `min_separation` from every other UAV.

use crate::vector::Vec3;

/// Clips a desired velocity to the speed limit; non-finite input means "stay".
pub(crate) fn clip_speed(v: Vec3, max_speed: f64) -> Vec3 {
    if !v.iter().all(|x| x.is_finite()) {
        return Vec3::zeros();
    }
    let s = v.norm();
    if s > max_speed { v * (max_speed / s) } else { v }
}

/// A sphere no UAV may enter: a task object inflated by a clearance.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Obstacle {
    /// Centre of the object.
    pub center: Vec3,
    /// Object radius plus clearance.
    pub radius: f64,
}

/// Geometry every move must respect.
#[derive(Clone, Debug)]
pub(crate) struct Airspace {
    /// Upper corner of the inspection box (the lower is the origin).
    pub size: Vec3,
    /// Least distance between two UAVs.
    pub min_separation: f64,
    /// Task objects, inflated.
    pub obstacles: Vec<Obstacle>,
}

impl Airspace {
    fn clamp_to_box(&self, p: Vec3) -> Vec3 {
        Vec3::new(p.x.clamp(0.0, self.size.x), p.y.clamp(0.0, self.size.y), p.z.clamp(0.0, self.size.z))
    }

    /// Moves `p` radially out of any obstacle it lies in.
    fn push_out(&self, mut p: Vec3) -> Vec3 {
        for o in &self.obstacles {
            let v = p - o.center;
            let d2 = v.norm_squared();
            if d2 < o.radius * o.radius {
                let d = d2.sqrt();
                let dir = if d > 1e-12 { v / d } else { Vec3::z() };
                p = o.center + dir * o.radius;
            }
        }
        self.clamp_to_box(p)
    }

    fn in_obstacle(&self, p: &Vec3) -> bool {
        self.obstacles.iter().any(|o| (p - o.center).norm_squared() < o.radius * o.radius * (1.0 - 1e-9))
    }

    /// Applies proposed moves in UAV order. UAV i checks separation against the new positions of
    /// UAVs before it and the old positions of those after it, so standing still is always safe
    /// and a conflicting move is shortened (by bisection) to the longest safe fraction found;
    /// a move blocked outright is turned aside, so two UAVs cannot lock each other in place.
    /// Returns how many moves had to be shortened.
    pub(crate) fn resolve(&self, current: &[Vec3], proposed: &[Vec3], out: &mut Vec<Vec3>) -> u32 {
        out.clear();
        out.extend_from_slice(current);
        let mut shortened = 0;
        let sep2 = self.min_separation * self.min_separation;
        for i in 0..current.len() {
            let from = current[i];
            let to = self.push_out(self.clamp_to_box(proposed[i]));
            if to == from {
                continue;
            }
            let ok = |p: &Vec3, out: &[Vec3]| {
                (0..current.len()).all(|j| j == i || (p - out[j]).norm_squared() >= sep2) && !self.in_obstacle(p)
            };
            if ok(&to, out) {
                out[i] = to;
                continue;
            }
            shortened += 1;
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..12 {
                let mid = 0.5 * (lo + hi);
                if ok(&(from + (to - from) * mid), out) { lo = mid } else { hi = mid }
            }
            let candidate = from + (to - from) * lo;
            if lo > 0.0 && ok(&candidate, out) {
                out[i] = candidate;
                continue;
            }
            // Blocked outright: sidestep, trying the move turned by 60 and then 120 degrees
            // either way about the vertical, and straight up or down.
            let step = to - from;
            let turned = |deg: f64| nalgebra::Rotation3::from_axis_angle(&Vec3::z_axis(), deg.to_radians()) * step;
            let len = step.norm();
            let sidesteps =
                [turned(60.0), turned(-60.0), turned(120.0), turned(-120.0), Vec3::z() * len, -Vec3::z() * len];
            if let Some(p) = sidesteps.iter().map(|d| self.push_out(self.clamp_to_box(from + d))).find(|p| ok(p, out)) {
                out[i] = p;
            }
        }
        shortened
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn airspace() -> Airspace {
        Airspace {
            size: Vec3::new(100.0, 100.0, 100.0),
            min_separation: 10.0,
            obstacles: vec![Obstacle { center: Vec3::new(50.0, 80.0, 50.0), radius: 8.0 }],
        }
    }

    #[test]
    fn speed_is_clipped_and_nan_means_stay() {
        assert_eq!(clip_speed(Vec3::new(30.0, 40.0, 0.0), 10.0), Vec3::new(6.0, 8.0, 0.0));
        assert_eq!(clip_speed(Vec3::new(f64::NAN, 0.0, 0.0), 10.0), Vec3::zeros());
    }

    #[test]
    fn head_on_moves_stop_at_the_separation() {
        let a = airspace();
        let current = [Vec3::new(20.0, 20.0, 20.0), Vec3::new(40.0, 20.0, 20.0)];
        let proposed = [Vec3::new(35.0, 20.0, 20.0), Vec3::new(25.0, 20.0, 20.0)];
        let mut out = Vec::new();
        let shortened = a.resolve(&current, &proposed, &mut out);
        assert!(shortened >= 1);
        assert!((out[0] - out[1]).norm() >= 10.0 - 1e-9);
    }

    #[test]
    fn moves_stay_in_the_box_and_out_of_objects() {
        let a = airspace();
        let mut out = Vec::new();
        a.resolve(&[Vec3::new(5.0, 5.0, 5.0)], &[Vec3::new(-20.0, 5.0, 150.0)], &mut out);
        assert_eq!(out[0], Vec3::new(0.0, 5.0, 100.0));
        a.resolve(&[Vec3::new(50.0, 60.0, 50.0)], &[Vec3::new(50.0, 78.0, 50.0)], &mut out);
        assert!((out[0] - Vec3::new(50.0, 80.0, 50.0)).norm() >= 8.0 - 1e-9);
    }
}
