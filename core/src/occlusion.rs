//! Occlusion by other task objects: a line of sight that passes through another task point's
//! sphere sees nothing behind it (docs/model.md, "Occlusion"). A sphere never hides its own
//! elements this way: the facing test of eq 5 already keeps its far side out of view.

use crate::vector::Vec3;

/// The spheres that may stand in a line of sight: task point index, centre and radius.
#[derive(Clone, Debug, Default)]
pub(crate) struct Occluders {
    /// Task point, centre and radius of each sphere, in task order.
    spheres: Vec<(usize, Vec3, f64)>,
}

impl Occluders {
    /// The occluders of a mission's task points.
    pub(crate) fn new(spheres: impl IntoIterator<Item = (Vec3, f64)>) -> Self {
        Occluders { spheres: spheres.into_iter().enumerate().map(|(k, (c, r))| (k, c, r)).collect() }
    }

    /// Into `out`, the spheres that can stand between `eye` and a point within `reach` of it:
    /// one image's candidates, so each element in it is tested against a few, not all.
    pub(crate) fn within(&self, eye: Vec3, reach: f64, out: &mut Occluders) {
        out.spheres.clear();
        // A point of the segment is within `reach` of the eye; 1 unit of margin for rounding.
        out.spheres.extend(self.spheres.iter().copied().filter(|&(_, c, r)| (c - eye).norm() <= reach + r + 1.0));
    }

    /// True when the segment from `eye` to `target` (a point on task point `own`'s sphere)
    /// passes through any other task point's sphere.
    pub(crate) fn blocked(&self, eye: Vec3, target: Vec3, own: usize) -> bool {
        let seg = target - eye;
        let len2 = seg.norm_squared();
        self.spheres.iter().any(|&(k, c, r)| {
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
        // The candidates within reach of an eye keep the one that blocks.
        let mut near = Occluders::default();
        occ.within(Vec3::new(100.0, 0.0, 0.0), 150.0, &mut near);
        assert!(near.blocked(Vec3::new(100.0, 0.0, 0.0), far_side, 0), "sphere 1 is within reach");
        occ.within(Vec3::new(100.0, 0.0, 0.0), 40.0, &mut near);
        assert_eq!(near.spheres.len(), 1, "sphere 0 is out of a 40 m reach, sphere 1 within it");
    }
}
