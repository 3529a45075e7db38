//! Flying to a point without cutting through the task object in the way.

use crate::observation::LocalObservation;
use crate::vector::Vec3;

/// Velocity that brings the UAV to `target_offset` (relative to it) at full speed, arriving
/// exactly when within one step. When the straight line would pass through the task point the
/// UAV works on, it follows the sphere around the centre instead (great-circle arc, radius
/// interpolated between where it is and where it goes).
pub fn steer(o: &LocalObservation, target_offset: Vec3) -> Vec3 {
    let dt = if o.time_step > 0.0 { o.time_step } else { 1.0 };
    let reach = o.max_speed * dt;
    let mut goal = target_offset;
    if o.region_radius > 0.0 {
        let u = -o.region_offset; // UAV relative to the centre
        let w = target_offset - o.region_offset; // target relative to the centre
        let (ru, rw) = (u.norm(), w.norm());
        let d = target_offset;
        let t = if d.norm_squared() > 0.0 { (-u.dot(&d) / d.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
        let closest = (u + d * t).norm();
        let keep_out = ru.min(rw) * 0.98;
        if closest < keep_out && ru > 1e-9 && rw > 1e-9 {
            let (uh, wh) = (u / ru, w / rw);
            let cos = uh.dot(&wh).clamp(-1.0, 1.0);
            let angle = cos.acos();
            let axis = {
                let c = uh.cross(&wh);
                if c.norm() > 1e-9 {
                    c.normalize()
                } else {
                    uh.cross(&Vec3::z()).try_normalize(1e-9).unwrap_or_else(Vec3::x)
                }
            };
            let step = (reach / ru).min(angle);
            let f = if angle > 0.0 { step / angle } else { 1.0 };
            let rotated = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), step) * uh;
            let radius = ru + (rw - ru) * f;
            goal = o.region_offset + rotated * radius;
        }
    }
    let dist = goal.norm();
    if dist <= reach { goal / dt } else { goal * (o.max_speed / dist) }
}
