//! Occlusion by other task objects: a line of sight that passes through another task point's
//! sphere sees nothing behind it (docs/model.md, "Occlusion"). A sphere never hides its own
//! elements this way: the facing test of eq 5 already keeps its far side out of view.

use crate::vector::Vec3;

/// The spheres that may stand in a line of sight: each task point's centre and radius.
#[derive(Clone, Debug)]
pub(crate) struct Occluders {
    /// Centre and radius of each task point's sphere, in task order.
    spheres: Vec<(Vec3, f64)>,
}

impl Occluders {
    /// The occluders of a mission's task points.
    pub(crate) fn new(spheres: impl IntoIterator<Item = (Vec3, f64)>) -> Self {
        Occluders { spheres: spheres.into_iter().collect() }
    }

    /// True when the segment from `eye` to `target` (a point on task point `own`'s sphere)
    /// passes through any other task point's sphere.
    pub(crate) fn blocked(&self, eye: Vec3, target: Vec3, own: usize) -> bool {
        let seg = target - eye;
        let len2 = seg.norm_squared();
        self.spheres.iter().enumerate().any(|(k, &(c, r))| {
            if k == own {
                return false;
            }
            let t = if len2 > 0.0 { ((c - eye).dot(&seg) / len2).clamp(0.0, 1.0) } else { 0.0 };
            (eye + seg * t - c).norm_squared() < r * r
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_between_the_eye_and_the_target_blocks_and_one_beside_or_behind_does_not() {
        let occ = Occluders::new([(Vec3::new(0.0, 0.0, 0.0), 5.0), (Vec3::new(50.0, 0.0, 0.0), 10.0)]);
        let target = Vec3::new(-5.0, 0.0, 0.0); // on sphere 0, facing -x
        assert!(!occ.blocked(Vec3::new(-40.0, 0.0, 0.0), target, 0), "nothing in between");
        let far_side = Vec3::new(5.0, 0.0, 0.0);
        assert!(occ.blocked(Vec3::new(100.0, 0.0, 0.0), far_side, 0), "sphere 1 stands in the way");
        assert!(!occ.blocked(Vec3::new(100.0, 30.0, 0.0), Vec3::new(0.0, 5.0, 0.0), 0), "the line passes beside");
        assert!(!occ.blocked(Vec3::new(20.0, 0.0, 0.0), far_side, 0), "sphere 1 is behind the eye");
    }
}
