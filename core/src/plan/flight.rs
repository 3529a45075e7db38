//! How long a UAV takes from one point to another, as the greedy flight rule flies
//! ([`crate::policy::steer`]): straight, unless the straight line would cut into the task
//! object it works on, in which case it follows the sphere round the object's centre.

use crate::vector::Vec3;

/// Metres flown from `a` to `b` by a UAV working on the object centred at `around` (if any):
/// the straight line, or, where that line comes closer to the centre than the steering allows
/// (0.98 of the nearer end's distance), the arc round the centre with the radius changing
/// evenly from one end's to the other's.
pub fn distance(a: Vec3, b: Vec3, around: Option<Vec3>) -> f64 {
    let straight = (b - a).norm();
    let Some(c) = around else { return straight };
    let (u, w) = (a - c, b - c);
    let (ru, rw) = (u.norm(), w.norm());
    let d = b - a;
    if ru <= 1e-9 || rw <= 1e-9 || d.norm_squared() <= 0.0 {
        return straight;
    }
    let t = (-u.dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
    let closest = (u + d * t).norm();
    if closest >= ru.min(rw) * 0.98 {
        return straight;
    }
    let angle = (u.dot(&w) / (ru * rw)).clamp(-1.0, 1.0).acos();
    let mean = 0.5 * (ru + rw);
    ((angle * mean).powi(2) + (rw - ru).powi(2)).sqrt()
}

/// Steps to cover `metres` at `reach` metres a step: at least one for any move at all (the
/// flight lands within a step of arriving and shoots in that step).
pub fn steps(metres: f64, reach: f64) -> u32 {
    if metres <= 1e-9 {
        0
    } else if reach <= 0.0 {
        u32::MAX
    } else {
        (metres / reach - 1e-9).ceil().max(1.0) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_clear_of_the_object_is_flown_straight_and_one_through_it_round_it() {
        let c = Vec3::zeros();
        let (a, b) = (Vec3::new(20.0, 0.0, 0.0), Vec3::new(-20.0, 0.0, 0.0));
        assert_eq!(distance(a, b, None), 40.0);
        let round = distance(a, b, Some(c));
        assert!((round - std::f64::consts::PI * 20.0).abs() < 1e-9, "{round}");
        let near = Vec3::new(20.0, 3.0, 0.0);
        assert!((distance(a, near, Some(c)) - 3.0).abs() < 1e-9);
        assert_eq!(steps(0.0, 15.0), 0);
        assert_eq!(steps(0.1, 15.0), 1);
        assert_eq!(steps(15.0, 15.0), 1);
        assert_eq!(steps(15.01, 15.0), 2);
    }
}
