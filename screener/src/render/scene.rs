//! Scene construction: the surface's materials, its bolts and where each planted defect lies.

use super::*;

/// Paint and glaze colours; none of them rust-coloured, so corrosion stays its own class.
pub(super) const PAINTS: [Rgb; 4] = [[0.22, 0.38, 0.26], [0.25, 0.34, 0.5], [0.5, 0.52, 0.55], [0.78, 0.68, 0.22]];

pub(super) const GLAZES: [Rgb; 3] = [[0.42, 0.26, 0.16], [0.85, 0.84, 0.8], [0.3, 0.32, 0.36]];

impl Scene {
    /// A random patch of a random material with the given defects (class and crack orientation
    /// in radians), placed so that they do not overlap and lie inside the image.
    pub fn random(rng: &mut dyn RngCore, defects: &[(DefectClass, f64)]) -> Scene {
        let material = Material::ALL[rng.random_range(0..Material::ALL.len())];
        let base = match material {
            Material::Metal => {
                let g = rng.random_range(0.5..0.68);
                [g, g, g * 1.02]
            }
            Material::Concrete => {
                let g = rng.random_range(0.55..0.7);
                [g, g * 0.98, g * 0.93]
            }
            Material::PaintedSteel => PAINTS[rng.random_range(0..PAINTS.len())],
            Material::InsulatorGlaze => GLAZES[rng.random_range(0..GLAZES.len())],
        };
        let la: f32 = rng.random_range(0.0..std::f32::consts::TAU);
        let mut scene = Scene {
            material,
            texture_seed: rng.next_u64(),
            base,
            light: [la.cos(), la.sin()],
            exposure: rng.random_range(0.85..1.15),
            defects: Vec::new(),
            bolts: Vec::new(),
            seam: None,
        };
        let mut occupied: Vec<([f32; 2], f32)> = Vec::new();
        for &(class, orientation) in defects {
            let size: f32 = match class {
                DefectClass::Crack => rng.random_range(0.22..0.42),
                DefectClass::Corrosion => rng.random_range(0.16..0.34),
                DefectClass::Loosening => rng.random_range(0.13..0.2),
                DefectClass::Deformation => rng.random_range(0.2..0.36),
            };
            let reach = size * 0.55 + 0.02;
            let mut centre = [0.0, 0.0];
            for _ in 0..40 {
                let limit = (0.5f32 - reach).max(0.0);
                centre = [rng.random_range(-limit..=limit), rng.random_range(-limit..=limit)];
                if occupied
                    .iter()
                    .all(|(c, r)| ((c[0] - centre[0]).powi(2) + (c[1] - centre[1]).powi(2)).sqrt() > r + reach)
                {
                    break;
                }
            }
            occupied.push((centre, reach));
            let mut d = PlacedDefect {
                class,
                centre,
                size,
                orientation: orientation as f32,
                seed: rng.next_u64(),
                segments: Vec::new(),
                variant: rng.random_range(0.0..1.0),
            };
            if class == DefectClass::Crack {
                d.segments = crack_segments(&d, rng);
            }
            scene.defects.push(d);
        }
        // Distractors: intact fasteners on metal and painted steel, a seam anywhere.
        if matches!(material, Material::Metal | Material::PaintedSteel) && rng.random_bool(0.5) {
            let n = rng.random_range(1..=4);
            for _ in 0..n {
                let radius = rng.random_range(0.035..0.055);
                let reach = radius * 1.6;
                let limit = 0.5 - reach;
                let centre = [rng.random_range(-limit..=limit), rng.random_range(-limit..=limit)];
                let free = occupied
                    .iter()
                    .all(|(c, r)| ((c[0] - centre[0]).powi(2) + (c[1] - centre[1]).powi(2)).sqrt() > r + reach);
                if free {
                    occupied.push((centre, reach));
                    scene.bolts.push(Bolt { centre, radius, angle: rng.random_range(0.0..1.0) });
                }
            }
        }
        if rng.random_bool(0.3) {
            scene.seam = Some((rng.random_range(-0.45..0.45), rng.random_range(0.0..std::f32::consts::PI)));
        }
        scene
    }
}

impl Scene {
    /// The patch of one mission element: the same (task, element, defect) always gives the same
    /// surface and defect shape, so every view of an element shows the same thing.
    pub fn for_element(task: u32, element: u32, defect: Option<&kestrel_core::screening::Defect>) -> Scene {
        use rand::SeedableRng;
        let seed = (u64::from(task) << 32 | u64::from(element)) ^ 0x6b65_7374_7265_6c73;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let defects: Vec<(DefectClass, f64)> = defect.iter().map(|d| (d.class, d.orientation)).collect();
        Scene::random(&mut rng, &defects)
    }
}

/// A crack's piece: its ends on the surface and its half width.
pub(super) type Segment = ([f32; 2], [f32; 2], f32);

/// Whether a crack segment can darken anything in the box [lo, hi] (a point when lo = hi): it
/// is drawn within 4w of its half width w, so nothing outside its own box grown by that (with
/// a margin for rounding) is ever darkened.
pub(super) fn segment_reaches(&(a, b, w): &Segment, lo: [f32; 2], hi: [f32; 2]) -> bool {
    let reach = 4.0 * w * 1.001;
    !(hi[0] < a[0].min(b[0]) - reach
        || lo[0] > a[0].max(b[0]) + reach
        || hi[1] < a[1].min(b[1]) - reach
        || lo[1] > a[1].max(b[1]) + reach)
}

/// A crack: a jittered walk both ways from the centre along its orientation, with a few branches.
pub(super) fn crack_segments(d: &PlacedDefect, rng: &mut dyn RngCore) -> Vec<Segment> {
    let mut segs = Vec::new();
    let half = d.size * 0.5;
    let width = rng.random_range(0.0045..0.009f32);
    let steps = 10;
    let step_len = half / steps as f32;
    let mut trunk = Vec::new();
    for sign in [1.0f32, -1.0] {
        let mut p = d.centre;
        let mut a = d.orientation + if sign < 0.0 { std::f32::consts::PI } else { 0.0 };
        for i in 0..steps {
            a += rng.random_range(-0.35..0.35);
            // Pull back towards the main direction so the crack keeps its orientation.
            let main = d.orientation + if sign < 0.0 { std::f32::consts::PI } else { 0.0 };
            a = main + (a - main) * 0.7;
            let q = [p[0] + step_len * a.cos(), p[1] - step_len * a.sin()];
            let taper = 1.0 - 0.7 * (i as f32 / steps as f32);
            segs.push((p, q, width * taper));
            trunk.push((q, a, taper));
            p = q;
        }
    }
    let branches = rng.random_range(1..=3);
    for _ in 0..branches {
        let (start, a0, taper) = trunk[rng.random_range(0..trunk.len())];
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let mut a = a0 + side * rng.random_range(0.4..1.0f32);
        let mut p = start;
        let n = rng.random_range(3..7);
        for i in 0..n {
            a += rng.random_range(-0.3..0.3);
            let q = [p[0] + step_len * 0.8 * a.cos(), p[1] - step_len * 0.8 * a.sin()];
            segs.push((p, q, width * taper * 0.6 * (1.0 - 0.5 * i as f32 / n as f32)));
            p = q;
        }
    }
    segs
}
