//! Allocation of coarse tasks (task points to survey) from U0's queue to idle UAVs. A named,
//! replaceable strategy: the environment asks it whenever a UAV has nothing to do.

use crate::vector::Vec3;

/// Chooses which open task point an idle UAV surveys next.
pub trait Allocator: Send {
    /// Short name for logs and tables.
    fn name(&self) -> &str;
    /// Picks one of `open` (task point indices with their centres) for a UAV at `position`.
    fn next_coarse(&self, position: &Vec3, open: &mut dyn Iterator<Item = (usize, Vec3)>) -> Option<usize>;
}

/// The nearest open task point first (ties to the lower index), the usual greedy rule.
#[derive(Clone, Copy, Debug, Default)]
pub struct NearestFirst;

impl Allocator for NearestFirst {
    fn name(&self) -> &str {
        "nearest-first"
    }

    fn next_coarse(&self, position: &Vec3, open: &mut dyn Iterator<Item = (usize, Vec3)>) -> Option<usize> {
        let mut best: Option<(f64, usize)> = None;
        for (j, c) in open {
            let d = (c - position).norm_squared();
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, j));
            }
        }
        best.map(|(_, j)| j)
    }
}
