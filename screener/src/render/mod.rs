//! The synthetic camera: what a UAV sees of one surface patch (a task point's element), with its
//! planted defects drawn so that each class looks like itself, degraded by the shot's image
//! quality. Deterministic from a seed: the same scene and shot give the same pixels.
//!
//! Geometry: the image shows the patch in normalised coordinates p ∈ [-0.5, 0.5]² (x right,
//! y down). A shot from off the normal foreshortens the surface along the tilt direction, so a
//! surface point s appears at p = s − (1 − cos ι)(s·u)u, u the tilt direction in the image.
//! Quality (Q_shot or Q_eff, in [0, 1]) sets the sampling resolution, the blur and the noise.

mod blur;
mod camera;
mod noise;
mod scene;
mod shading;

use blur::*;
pub use camera::render;
use camera::*;
use noise::*;
use scene::*;

use kestrel_core::defect::DefectClass;
use kestrel_core::mission::Vec3;
use rand::{Rng, RngCore};

/// An RGB colour, components in [0, 1].
type Rgb = [f32; 3];

/// The surface a patch is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Material {
    /// Brushed grey metal.
    Metal,
    /// Speckled concrete.
    Concrete,
    /// Painted steel (green, blue, grey or yellow paint).
    PaintedSteel,
    /// Glazed ceramic, as on insulators.
    InsulatorGlaze,
}

impl Material {
    /// All materials.
    pub const ALL: [Material; 4] =
        [Material::Metal, Material::Concrete, Material::PaintedSteel, Material::InsulatorGlaze];
}

/// One defect placed on the patch, in surface coordinates.
#[derive(Clone, Debug)]
pub struct PlacedDefect {
    /// Its class.
    pub class: DefectClass,
    /// Centre on the surface.
    pub centre: [f32; 2],
    /// Extent on the surface (fraction of the patch width).
    pub size: f32,
    /// Direction in the image plane (radians, x right, counter-clockwise with y up).
    pub orientation: f32,
    /// Per-defect seed for its shape.
    pub seed: u64,
    /// Crack polyline segments (surface coordinates, with their half width).
    segments: Vec<Segment>,
    /// Loosening: displaced (true) or missing (false) fastener; deformation: ellipse axis ratio.
    variant: f32,
}

/// A fastener that is as it should be: a distractor the detector must not flag.
#[derive(Clone, Copy, Debug)]
struct Bolt {
    centre: [f32; 2],
    radius: f32,
    angle: f32,
}

/// A surface patch: material, lighting, defects and distractors.
#[derive(Clone, Debug)]
pub struct Scene {
    /// What the surface is made of.
    pub material: Material,
    /// Seed of the texture.
    pub texture_seed: u64,
    /// Base colour (paint, glaze or stone tone).
    base: Rgb,
    /// Direction of the light in the image plane, for shading relief.
    light: [f32; 2],
    /// Overall exposure gain.
    exposure: f32,
    /// The planted defects.
    pub defects: Vec<PlacedDefect>,
    /// Intact fasteners.
    bolts: Vec<Bolt>,
    /// A panel seam (a straight line, another distractor): offset and angle.
    seam: Option<(f32, f32)>,
}

/// How a patch is photographed.
#[derive(Clone, Copy, Debug)]
pub struct Shot {
    /// Image quality in [0, 1] (Q_shot, or Q_eff after upload).
    pub quality: f64,
    /// Unit direction from the element to the camera in the element's tangent frame
    /// (x normal, y east, z up), as in [`kestrel_core::screening::ElementInView`].
    pub view_local: Vec3,
}

impl Shot {
    /// A head-on shot of the given quality.
    pub fn head_on(quality: f64) -> Self {
        Shot { quality, view_local: Vec3::x() }
    }
}

/// A ground-truth box in normalised image coordinates (YOLO convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelBox {
    /// The defect's class.
    pub class: DefectClass,
    /// Centre x in [0, 1].
    pub cx: f32,
    /// Centre y in [0, 1].
    pub cy: f32,
    /// Width in [0, 1].
    pub w: f32,
    /// Height in [0, 1].
    pub h: f32,
}

/// A rendered image: interleaved RGB bytes, row-major, and the boxes of the defects in it.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// Side in pixels (images are square).
    pub size: u32,
    /// `size * size * 3` bytes.
    pub rgb: Vec<u8>,
    /// One box per visible defect.
    pub labels: Vec<LabelBox>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn scene(seed: u64, defects: &[(DefectClass, f64)]) -> Scene {
        Scene::random(&mut ChaCha8Rng::seed_from_u64(seed), defects)
    }

    #[test]
    fn floor_i32_is_floor() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let edges = [0.0f32, -0.0, 0.5, -0.5, 1.0, -1.0, 0.99999994, -0.99999994, 2.5, -2.5, 4_194_303.5, -4_194_303.5];
        let random = (0..100_000).map(|_| rng.random_range(-5000.0f32..5000.0));
        for x in edges.into_iter().chain(random) {
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_pixels() {
        let s = scene(3, &[(DefectClass::Crack, 0.4)]);
        let a = render(&s, &Shot::head_on(0.8), 64, &mut ChaCha8Rng::seed_from_u64(1));
        let b = render(&s, &Shot::head_on(0.8), 64, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(a.rgb, b.rgb);
        assert_eq!(a.labels, b.labels);
    }

    #[test]
    fn every_defect_gets_a_box_inside_the_image() {
        for seed in 0..30 {
            let classes: Vec<(DefectClass, f64)> = DefectClass::ALL.iter().map(|&c| (c, seed as f64)).collect();
            let s = scene(seed, &classes);
            let view = Vec3::new(0.7, 0.5, 0.5).normalize();
            let r = render(&s, &Shot { quality: 0.7, view_local: view }, 32, &mut ChaCha8Rng::seed_from_u64(seed));
            assert_eq!(r.labels.len(), 4);
            for l in &r.labels {
                assert!(l.w > 0.02 && l.h > 0.02, "{l:?}");
                assert!(l.cx - l.w / 2.0 >= -1e-6 && l.cx + l.w / 2.0 <= 1.0 + 1e-6);
            }
        }
    }

    #[test]
    fn defects_change_the_pixels_inside_their_box() {
        let clean = scene(5, &[]);
        let mut damaged = clean.clone();
        let with = scene(5, &[(DefectClass::Corrosion, 0.0)]);
        damaged.defects = with.defects;
        let a = render(&clean, &Shot::head_on(1.0), 64, &mut ChaCha8Rng::seed_from_u64(2));
        let b = render(&damaged, &Shot::head_on(1.0), 64, &mut ChaCha8Rng::seed_from_u64(2));
        let diff: u32 = a.rgb.iter().zip(&b.rgb).map(|(x, y)| u32::from(x.abs_diff(*y))).sum();
        assert!(diff > 64 * 64 * 3, "corrosion barely changed the image: {diff}");
    }

    #[test]
    fn poorer_shots_wash_out_a_crack() {
        // The darkest pixel inside the crack's box is darker in a sharp shot than in a poor one
        // (averaged over sensor-noise draws, so that no single draw decides).
        let s = scene(7, &[(DefectClass::Crack, 1.0)]);
        let darkest = |q: f64| {
            let mut total = 0u32;
            for seed in 0..8 {
                let r = render(&s, &Shot::head_on(q), 96, &mut ChaCha8Rng::seed_from_u64(seed));
                let l = r.labels[0];
                let (x0, x1) = (((l.cx - l.w / 2.0) * 96.0) as usize, ((l.cx + l.w / 2.0) * 96.0) as usize);
                let (y0, y1) = (((l.cy - l.h / 2.0) * 96.0) as usize, ((l.cy + l.h / 2.0) * 96.0) as usize);
                let mut m = 255u8;
                for y in y0..y1.min(96) {
                    for x in x0..x1.min(96) {
                        m = m.min(r.rgb[(y * 96 + x) * 3]);
                    }
                }
                total += u32::from(m);
            }
            total / 8
        };
        assert!(darkest(1.0) + 40 < darkest(0.1), "sharp {} poor {}", darkest(1.0), darkest(0.1));
    }

    /// The pixels of a spread of scenes and shots (every material and class, tilted and head-on,
    /// poor to sharp, small and full size), hashed. A change to the renderer that moves a pixel
    /// fails here, so that it is made on purpose: whatever changes the renders must then pass
    /// the surrogate's check against the detector (`screener/tests/calibration.rs`) and the
    /// model's held-out mAP (`screener/models/README.md`), or re-calibrate.
    #[test]
    fn renders_are_pinned() {
        let mut hash = 0xcbf2_9ce4_8422_2325u64;
        let mut add = |s: &Scene, quality: f64, view_local: Vec3, size: u32, seed: u64| {
            let r =
                render(s, &Shot { quality, view_local }, size, &mut kestrel_core::screening::ScreeningRng::new(seed));
            for &b in &r.rgb {
                hash = (hash ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
            }
            hash
        };
        let mut last = 0;
        for seed in 0..24u64 {
            let class = DefectClass::ALL[(seed % 4) as usize];
            let defects: Vec<(DefectClass, f64)> = if seed % 5 == 0 {
                vec![]
            } else {
                vec![(class, seed as f64 * 0.3), (DefectClass::ALL[(seed as usize / 4) % 4], 1.0)]
            };
            let view = Vec3::new(1.0, 0.4 * (seed % 3) as f64, -0.3 * (seed % 2) as f64).normalize();
            let size = if seed % 3 == 0 { 256 } else { 96 };
            last = add(&scene(seed, &defects), (seed % 7) as f64 / 6.0, view, size, seed);
        }
        assert_eq!(last, 0x09f6_cbea_48ad_6046);
        // Small images (fewer samples than the blur reaches at the edges) and the steepest views.
        for seed in 24..36u64 {
            let s = scene(seed, &[(DefectClass::ALL[(seed % 4) as usize], 0.7)]);
            let view = Vec3::new(0.3, 0.7 * (seed % 2) as f64, 0.7).normalize();
            last = add(&s, (seed % 4) as f64 / 3.0, view, [16, 32, 48][(seed % 3) as usize], seed);
        }
        assert_eq!(last, 0x44a5_d150_3e3a_5e20);
    }
}
