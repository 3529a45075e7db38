//! Coarse screening (section 3.3, eq 10): a [`Screener`] turns one captured frame into per-class
//! defect confidences for each element in view; c_coarse is their maximum and a fine task is
//! triggered above an adaptive threshold. The real YOLO screener (`kestrel_screener`) and its
//! calibrated surrogate ([`crate::surrogate`]) implement the same trait.

use rand::RngCore;

use crate::defect::DefectClass;
use crate::mission::{DefectSpec, MissionSpec, ScreeningSpec};
use crate::sphere::SphereGrid;
use crate::vector::Vec3;

/// Per-class confidences P_i^k(t), in [`DefectClass::ALL`] order.
pub type ClassScores = [f64; DefectClass::COUNT];

/// How important an element is (eq 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ElementClass {
    /// Key area: weight ω_major, screened against ϑ_low.
    Key,
    /// Normal area: weight ω_normal, screened against ϑ_high.
    Normal,
    /// Needs no inspection: weight 0.
    Uninspected,
}

/// A planted defect as the renderer and the screeners see it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Defect {
    /// Its category.
    pub class: DefectClass,
    /// For cracks, the propagation direction in the tangent plane (radians from local east).
    pub orientation: f64,
}

/// One element as it appears in one frame.
#[derive(Clone, Copy, Debug)]
pub struct ElementInView {
    /// Task point index.
    pub task: u32,
    /// Element index within the task point's grid.
    pub element: u32,
    /// Image quality of this element in this frame (Q_shot, or Q_eff after upload), in [0, 1].
    pub quality: f64,
    /// Unit direction from the element to the camera, in the element's tangent frame
    /// (x along the normal, y local east, z local up).
    pub view_local: Vec3,
    /// The ground truth, if the element carries a defect.
    pub defect: Option<Defect>,
}

/// Image in, per-class defect confidences per element out.
pub trait Screener: Send {
    /// Short name for logs and tables.
    fn name(&self) -> &str;
    /// Screens one frame: writes one [`ClassScores`] per element of `frame` into `out`, in order,
    /// drawing from the frame's own generator (a concrete type, so per-pixel draws inline).
    fn screen(&mut self, frame: &[ElementInView], rng: &mut ScreeningRng, out: &mut Vec<ClassScores>);
}

/// The random numbers a screener draws for one image: SplitMix64 from the image's seed (see
/// `env::screening_seed`). Small and fast to seed, since every image gets its own, and fixed
/// by this definition, so a worker and U0 draw the same numbers for the same image.
#[derive(Clone, Debug)]
pub struct ScreeningRng(u64);

impl ScreeningRng {
    /// The generator for an image's seed.
    pub fn new(seed: u64) -> Self {
        ScreeningRng(seed)
    }
}

/// One SplitMix64 output for state `x` (the state then advances by the golden gamma): the mixer
/// behind every seed and draw of the model's own randomness (screening seeds, [`ScreeningRng`],
/// the wind's gusts).
pub(crate) fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl RngCore for ScreeningRng {
    fn next_u64(&mut self) -> u64 {
        let z = splitmix64(self.0);
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z
    }

    fn next_u32(&mut self) -> u32 {
        (self.next_u64() >> 32) as u32
    }

    fn fill_bytes(&mut self, dest: &mut [u8]) {
        for chunk in dest.chunks_mut(8) {
            let v = self.next_u64().to_le_bytes();
            chunk.copy_from_slice(&v[..chunk.len()]);
        }
    }
}

/// c_coarse = max_k P^k (eq 10), bounded to [0, 1]; 0 when nothing was detected.
pub fn c_coarse(scores: &ClassScores) -> f64 {
    scores.iter().copied().fold(0.0, f64::max).clamp(0.0, 1.0)
}

/// The class with the highest confidence.
pub fn top_class(scores: &ClassScores) -> DefectClass {
    let mut best = 0;
    for k in 1..DefectClass::COUNT {
        if scores[k] > scores[best] {
            best = k;
        }
    }
    DefectClass::ALL[best]
}

/// The adaptive threshold ϑ of eq 10: ϑ_low for key elements, ϑ_high for normal ones; elements
/// that need no inspection never trigger.
pub fn threshold(class: ElementClass, spec: &ScreeningSpec) -> f64 {
    match class {
        ElementClass::Key => spec.threshold_low,
        ElementClass::Normal => spec.threshold_high,
        ElementClass::Uninspected => f64::INFINITY,
    }
}

/// The trigger of eq 10: is this element a suspected defect?
pub fn is_suspected(scores: &ClassScores, class: ElementClass, spec: &ScreeningSpec) -> bool {
    c_coarse(scores) > threshold(class, spec)
}

impl DefectSpec {
    /// The defect as the screeners see it: its class, and a crack's orientation in radians.
    pub fn screened(&self) -> Defect {
        Defect { class: self.class, orientation: self.orientation_deg.unwrap_or(0.0).to_radians() }
    }
}

impl MissionSpec {
    /// The defect planted on element `element` of task point `task` (`grids[task]` its sphere
    /// grid), as the screeners see it; none when the element is sound or off the grids.
    pub fn planted_defect(&self, grids: &[SphereGrid], task: u32, element: u32) -> Option<Defect> {
        let grid = grids.get(task as usize)?;
        if element as usize >= grid.len() {
            return None;
        }
        let id = grid.id(element as usize);
        self.task_points
            .get(task as usize)?
            .defects
            .iter()
            .find(|d| d.element == [id.band, id.sector])
            .map(DefectSpec::screened)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn c_coarse_is_the_maximum_and_bounded() {
        assert_eq!(c_coarse(&[0.1, 0.7, 0.3, 0.2]), 0.7);
        assert_eq!(c_coarse(&[0.0; 4]), 0.0);
        assert_eq!(top_class(&[0.1, 0.7, 0.3, 0.2]), DefectClass::Corrosion);
    }

    #[test]
    fn key_elements_trigger_at_the_lower_threshold() {
        let spec = ScreeningSpec { threshold_low: 0.3, threshold_high: 0.6 };
        let s = [0.45, 0.0, 0.0, 0.0];
        assert!(is_suspected(&s, ElementClass::Key, &spec));
        assert!(!is_suspected(&s, ElementClass::Normal, &spec));
        assert!(!is_suspected(&[1.0; 4], ElementClass::Uninspected, &spec));
    }
}
