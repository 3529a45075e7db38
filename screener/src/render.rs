//! The synthetic camera: what a UAV sees of one surface patch (a task point's element), with its
//! planted defects drawn so that each class looks like itself, degraded by the shot's image
//! quality. Deterministic from a seed: the same scene and shot give the same pixels.
//!
//! Geometry: the image shows the patch in normalised coordinates p ∈ [-0.5, 0.5]² (x right,
//! y down). A shot from off the normal foreshortens the surface along the tilt direction, so a
//! surface point s appears at p = s − (1 − cos ι)(s·u)u, u the tilt direction in the image.
//! Quality (Q_shot or Q_eff, in [0, 1]) sets the sampling resolution, the blur and the noise.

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

// ---------------------------------------------------------------------------------------------
// Noise

fn hash2(ix: i32, iy: i32, seed: u64) -> f32 {
    let mut x = seed ^ (ix as u32 as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ ((iy as u32 as u64) << 32);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^= x >> 31;
    (x >> 40) as f32 / (1u64 << 24) as f32
}

/// `x.floor() as i32` for |x| < 2^22 (every coordinate here), in plain float and integer
/// operations that vectorise: neither the libm call the baseline x86-64 target makes of
/// `floor` (no SSE4.1) nor the saturating scalar conversion of `as i32`. Adding 1.5·2^23 puts
/// x where floats are spaced by one, so the sum is x rounded to the nearest integer, readable
/// from its bits; one less where that rounded up.
#[inline]
fn floor_i32(x: f32) -> i32 {
    const MAGIC: f32 = 12_582_912.0;
    debug_assert!(x.abs() < 4_194_304.0, "floor_i32({x}) out of range");
    let shifted = x + MAGIC;
    let nearest = (shifted.to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32);
    nearest - i32::from(shifted - MAGIC > x)
}

/// A channel value x in [0, 255] to its byte, rounded half up: `(x + 0.5)` truncated, which
/// vectorises. The same as `x.round()` but where x + 0.5 rounds up to an integer in floating
/// point, which only x just under 0.5 can do (0.49999997 gives 1).
#[inline]
fn quantise(x: f32) -> u8 {
    (x + 0.5) as u8
}

/// One lattice cell of value noise: its lower corner and [`hash2`] at its four corners, in the
/// order (ix, iy), (ix + 1, iy), (ix, iy + 1), (ix + 1, iy + 1).
#[derive(Clone, Copy)]
struct Cell {
    /// Lower corner, x.
    ix: i32,
    /// Lower corner, y.
    iy: i32,
    /// The hash values at the corners.
    corners: [f32; 4],
}

impl Cell {
    /// No cell: i32::MIN is no cell a coordinate of the patch falls in.
    const NONE: Cell = Cell { ix: i32::MIN, iy: i32::MIN, corners: [0.0; 4] };

    /// Cell (ix, iy) of `seed`, where `self` is the cell of the same seed read last: itself when
    /// it is the same, its right corners reused as the left ones when it is the next along x
    /// (as a row of samples walks), hashed afresh otherwise. The values are `hash2`'s either way.
    #[inline]
    fn moved_to(self, ix: i32, iy: i32, seed: u64) -> Cell {
        if self.ix == ix && self.iy == iy {
            return self;
        }
        let [_, b, _, d] = self.corners;
        let (a, c) =
            if self.iy == iy && self.ix == ix - 1 { (b, d) } else { (hash2(ix, iy, seed), hash2(ix, iy + 1, seed)) };
        Cell { ix, iy, corners: [a, hash2(ix + 1, iy, seed), c, hash2(ix + 1, iy + 1, seed)] }
    }
}

/// The cell each noise seed read last, for noise evaluated point by point (the defects' noise):
/// neighbouring pixels mostly fall in the same cell, so this skips most [`hash2`] calls.
struct Lattice {
    /// Direct-mapped by seed: the seed and its last cell.
    slots: Box<[(u64, Cell); Lattice::SLOTS]>,
}

impl Lattice {
    /// Slots; a scene reads a few dozen seeds at most, so collisions are rare.
    const SLOTS: usize = 256;

    fn new() -> Lattice {
        Lattice { slots: Box::new([(0, Cell::NONE); Lattice::SLOTS]) }
    }

    /// The corner values of cell (ix, iy) of `seed`.
    #[inline]
    fn corners(&mut self, ix: i32, iy: i32, seed: u64) -> [f32; 4] {
        let slot = &mut self.slots[(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 56) as usize % Lattice::SLOTS];
        if slot.0 != seed {
            *slot = (seed, Cell::NONE);
        }
        slot.1 = slot.1.moved_to(ix, iy, seed);
        slot.1.corners
    }
}

/// Value noise in [0, 1], smooth at scale 1.
fn value_noise(lattice: &mut Lattice, x: f32, y: f32, seed: u64) -> f32 {
    let (ix, iy) = (floor_i32(x), floor_i32(y));
    let (fx, fy) = (ix as f32, iy as f32);
    lattice_lerp(lattice.corners(ix, iy, seed), x - fx, y - fy)
}

/// Fractal noise in [0, 1]: `octaves` of value noise, each twice the frequency, half the weight.
fn fbm(lattice: &mut Lattice, x: f32, y: f32, seed: u64, octaves: u32) -> f32 {
    let (mut sum, mut amp, mut freq, mut norm) = (0.0, 1.0, 1.0, 0.0);
    for o in 0..octaves {
        sum += amp * value_noise(lattice, x * freq, y * freq, seed.wrapping_add(u64::from(o) * 7919));
        norm += amp;
        amp *= 0.5;
        freq *= 2.0;
    }
    sum / norm
}

/// [`fbm`] of `(x·k[0], y·k[1])` at each of a row of points, into `out`: one octave at a time
/// over the row, each keeping the last lattice cell it read. Per point the same operations in
/// the same order as `fbm`, so the same values.
fn fbm_row(points: &[[f32; 2]], k: [f32; 2], seed: u64, octaves: u32, scratch: &mut NoiseRow, out: &mut [f32]) {
    out.fill(0.0);
    scratch.resize(points.len());
    let NoiseRow { corners, tx, ty, ix, iy } = scratch;
    let (mut amp, mut freq, mut norm) = (1.0f32, 1.0f32, 0.0f32);
    for o in 0..octaves {
        let seed = seed.wrapping_add(u64::from(o) * 7919);
        // Each point's lattice cell and its offset in it (vectorises)...
        for ((((p, fx), fy), cx), cy) in
            points.iter().zip(tx.iter_mut()).zip(ty.iter_mut()).zip(ix.iter_mut()).zip(iy.iter_mut())
        {
            let (x, y) = (p[0] * k[0] * freq, p[1] * k[1] * freq);
            (*cx, *cy) = (floor_i32(x), floor_i32(y));
            (*fx, *fy) = (x - *cx as f32, y - *cy as f32);
        }
        // ...the cells' corner values, walking the row (branchy, scalar)...
        let mut cell = Cell::NONE;
        for ((c, &cx), &cy) in corners.iter_mut().zip(ix.iter()).zip(iy.iter()) {
            cell = cell.moved_to(cx, cy, seed);
            *c = cell.corners;
        }
        // ...then the blend, the same arithmetic for every point, which vectorises.
        for (((sum, &c), &fx), &fy) in out.iter_mut().zip(corners.iter()).zip(tx.iter()).zip(ty.iter()) {
            *sum += amp * lattice_lerp(c, fx, fy);
        }
        norm += amp;
        amp *= 0.5;
        freq *= 2.0;
    }
    for v in out {
        *v /= norm;
    }
}

/// Working space of [`fbm_row`]: each point's lattice corners and offset in its cell.
#[derive(Default)]
struct NoiseRow {
    /// Corner values of each point's cell.
    corners: Vec<[f32; 4]>,
    /// Offset of each point from its cell's lower corner, along x.
    tx: Vec<f32>,
    /// The same along y.
    ty: Vec<f32>,
    /// Each point's cell, x.
    ix: Vec<i32>,
    /// Each point's cell, y.
    iy: Vec<i32>,
}

impl NoiseRow {
    fn resize(&mut self, n: usize) {
        self.corners.resize(n, [0.0; 4]);
        self.tx.resize(n, 0.0);
        self.ty.resize(n, 0.0);
        self.ix.resize(n, 0);
        self.iy.resize(n, 0);
    }
}

/// Value noise inside one lattice cell: the corner values blended with smoothstep weights at
/// the offset (tx, ty) from its lower corner.
#[inline]
fn lattice_lerp([a, b, c, d]: [f32; 4], tx: f32, ty: f32) -> f32 {
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn lerp3(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

fn scale3(a: Rgb, k: f32) -> Rgb {
    [a[0] * k, a[1] * k, a[2] * k]
}

fn dist_to_segment(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (abx, aby) = (b[0] - a[0], b[1] - a[1]);
    let (apx, apy) = (p[0] - a[0], p[1] - a[1]);
    let len2 = abx * abx + aby * aby;
    let t = if len2 > 0.0 { ((apx * abx + apy * aby) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let (dx, dy) = (apx - t * abx, apy - t * aby);
    (dx * dx + dy * dy).sqrt()
}

// ---------------------------------------------------------------------------------------------
// Scene construction

/// Paint and glaze colours; none of them rust-coloured, so corrosion stays its own class.
const PAINTS: [Rgb; 4] = [[0.22, 0.38, 0.26], [0.25, 0.34, 0.5], [0.5, 0.52, 0.55], [0.78, 0.68, 0.22]];
const GLAZES: [Rgb; 3] = [[0.42, 0.26, 0.16], [0.85, 0.84, 0.8], [0.3, 0.32, 0.36]];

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
type Segment = ([f32; 2], [f32; 2], f32);

/// Whether a crack segment can darken anything in the box [lo, hi] (a point when lo = hi): it
/// is drawn within 4w of its half width w, so nothing outside its own box grown by that (with
/// a margin for rounding) is ever darkened.
fn segment_reaches(&(a, b, w): &Segment, lo: [f32; 2], hi: [f32; 2]) -> bool {
    let reach = 4.0 * w * 1.001;
    !(hi[0] < a[0].min(b[0]) - reach
        || lo[0] > a[0].max(b[0]) + reach
        || hi[1] < a[1].min(b[1]) - reach
        || lo[1] > a[1].max(b[1]) + reach)
}

/// A crack: a jittered walk both ways from the centre along its orientation, with a few branches.
fn crack_segments(d: &PlacedDefect, rng: &mut dyn RngCore) -> Vec<Segment> {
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

// ---------------------------------------------------------------------------------------------
// Shading

impl Scene {
    /// The undamaged surface at the surface points `ws` (one row of samples) into `out`. Each
    /// fractal-noise term is worked out for the whole row before the next ([`fbm_row`]), which
    /// vectorises; every sample gets exactly the arithmetic of a sample-by-sample evaluation,
    /// so the pixels do not depend on it.
    fn texture_row(&self, ws: &[[f32; 2]], terms: &mut [Vec<f32>; 2], noise: &mut NoiseRow, out: &mut [Rgb]) {
        let seed = self.texture_seed;
        let [a, b] = terms;
        match self.material {
            Material::Metal => {
                fbm_row(ws, [3.0, 90.0], seed, 3, noise, a);
                fbm_row(ws, [6.0, 6.0], seed ^ 1, 3, noise, b);
                for ((&streak, &mottle), c) in a.iter().zip(b.iter()).zip(out.iter_mut()) {
                    *c = scale3(self.base, 1.0 + 0.16 * (streak - 0.5) + 0.12 * (mottle - 0.5));
                }
            }
            Material::Concrete => {
                fbm_row(ws, [9.0, 9.0], seed, 4, noise, a);
                for ((&[x, y], &mottle), c) in ws.iter().zip(a.iter()).zip(out.iter_mut()) {
                    let grain = hash2((x * 300.0) as i32, (y * 300.0) as i32, seed ^ 2);
                    let pit = if grain > 0.975 { 0.6 } else { 1.0 };
                    *c = scale3(self.base, (1.0 + 0.22 * (mottle - 0.5) + 0.08 * (grain - 0.5)) * pit);
                }
            }
            Material::PaintedSteel => {
                fbm_row(ws, [5.0, 5.0], seed, 3, noise, a);
                fbm_row(ws, [25.0, 25.0], seed ^ 3, 2, noise, b);
                for ((&mottle, &chip), c) in a.iter().zip(b.iter()).zip(out.iter_mut()) {
                    let base = scale3(self.base, 1.0 + 0.1 * (mottle - 0.5));
                    *c = if chip > 0.8 { lerp3(base, [0.75, 0.75, 0.75], 0.5) } else { base };
                }
            }
            Material::InsulatorGlaze => {
                fbm_row(ws, [2.0, 2.0], seed, 2, noise, a);
                for ((&[x, y], &f), c) in ws.iter().zip(a.iter()).zip(out.iter_mut()) {
                    let band = (y * 14.0 + 2.0 * f).sin();
                    let base = scale3(self.base, 1.0 + 0.08 * band);
                    // The highlight: past |0.5| its weight is below 1e-11, which leaves c as it is.
                    let off = (y + 0.2 * x) - 0.1;
                    *c = if off.abs() < 0.5 {
                        lerp3(base, [1.0, 1.0, 1.0], 0.35 * (-(off.powi(2)) / 0.01).exp())
                    } else {
                        base
                    };
                }
            }
        }
        if let Some((offset, angle)) = self.seam {
            let (sin, cos) = (angle.sin(), angle.cos());
            for (&[x, y], c) in ws.iter().zip(out.iter_mut()) {
                let d = x * sin + y * cos - offset;
                // Beyond 0.045 both terms are below 1e-14 and the factor rounds to exactly 1.
                if d.abs() < 0.045 {
                    let line = (-(d / 0.006).powi(2)).exp();
                    let shade = (-((d - 0.01) / 0.006).powi(2)).exp();
                    *c = scale3(*c, 1.0 - 0.3 * line + 0.15 * shade);
                }
            }
        }
    }

    /// Height relief of deformations at s (for the shading and the warp), and the warp offset.
    fn relief(&self, s: [f32; 2]) -> ([f32; 2], f32) {
        let mut warp = [0.0f32, 0.0];
        let mut shade = 0.0f32;
        for d in self.defects.iter().filter(|d| d.class == DefectClass::Deformation) {
            let (dx, dy) = (s[0] - d.centre[0], s[1] - d.centre[1]);
            let a = d.size * 0.5;
            // The dent (r2 <= 2.5 below) lies within sqrt(2.5)·a of its centre, b being under a.
            if dx.abs() > a * 1.5812 || dy.abs() > a * 1.5812 {
                continue;
            }
            let (ca, sa) = (d.orientation.cos(), d.orientation.sin());
            let b = a * (0.55 + 0.4 * d.variant);
            let (u, v) = ((dx * ca - dy * sa) / a, (dx * sa + dy * ca) / b);
            let r2 = u * u + v * v;
            if r2 > 2.5 {
                continue;
            }
            let g = (-r2 * 2.2).exp();
            // A dent: texture pulled towards the centre, lit on one side and shadowed on the other.
            warp[0] += dx * 0.35 * g;
            warp[1] += dy * 0.35 * g;
            let grad = [dx / (a * a) * g, dy / (b * b) * g];
            let slope = (grad[0] * self.light[0] + grad[1] * self.light[1]) * a;
            shade += 1.3 * slope;
            // A crease along the major axis.
            shade -= 0.25 * (-(v * v) / 0.01).exp() * g;
        }
        (warp, shade)
    }

    /// The surface colour at each of a row of surface points, with every defect and fastener
    /// drawn.
    fn shade_row(&self, lattice: &mut Lattice, points: &[[f32; 2]], row: &mut RowScratch, out: &mut [Rgb]) {
        if self.defects.iter().any(|d| d.class == DefectClass::Deformation) {
            for ((&s, w), r) in points.iter().zip(&mut row.warped).zip(&mut row.relief) {
                let (warp, relief) = self.relief(s);
                *w = [s[0] - warp[0], s[1] - warp[1]];
                *r = relief;
            }
        } else {
            // No warp and no relief: exactly what `relief` gives for such a scene.
            row.warped.copy_from_slice(points);
            row.relief.fill(0.0);
        }
        self.texture_row(&row.warped, &mut row.terms, &mut row.noise, out);
        // The crack segments that can reach any point of this row: the rest are skipped for
        // every point of it, as the per-point test below would skip them.
        let (lo, hi) = points.iter().fold(([f32::MAX; 2], [f32::MIN; 2]), |(lo, hi), p| {
            ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
        });
        row.segments.resize_with(self.defects.len(), Vec::new);
        for (d, near) in self.defects.iter().zip(&mut row.segments) {
            near.clear();
            near.extend(d.segments.iter().filter(|seg| segment_reaches(seg, lo, hi)));
        }
        for ((&s, &relief), c) in points.iter().zip(&row.relief).zip(out.iter_mut()) {
            *c = self.overlay(lattice, s, scale3(*c, (1.0 + relief).max(0.05)), &row.segments);
        }
    }

    /// The fasteners and defects drawn over the textured, relief-lit surface colour `c` at s;
    /// `segments` holds, per defect, the crack segments that can reach s.
    fn overlay(&self, lattice: &mut Lattice, s: [f32; 2], mut c: Rgb, segments: &[Vec<Segment>]) -> Rgb {
        for b in &self.bolts {
            c = draw_bolt(c, s, b.centre, b.radius, b.angle, self.light, None);
        }
        for (i, d) in self.defects.iter().enumerate() {
            let (dx, dy) = (s[0] - d.centre[0], s[1] - d.centre[1]);
            let reach = d.size * 0.75 + 0.02;
            if dx.abs() > reach || dy.abs() > reach {
                continue;
            }
            match d.class {
                DefectClass::Crack => {
                    let mut dark = 0.0f32;
                    for &(a, b, w) in segments[i].iter().filter(|seg| segment_reaches(seg, s, s)) {
                        let dist = dist_to_segment(s, a, b);
                        if dist < 4.0 * w {
                            dark = dark.max((-(dist / w).powi(2)).exp());
                        }
                    }
                    // Crack interiors are dark whatever the surface; a faint light lip beside them.
                    c = lerp3(c, [0.06, 0.05, 0.05], 0.88 * dark);
                }
                DefectClass::Corrosion => {
                    let r = d.size * 0.5;
                    let m = smoothstep(0.0, 0.12, corrosion_field(lattice, d, s));
                    if m > 0.0 {
                        let tone = fbm(lattice, s[0] * 40.0, s[1] * 40.0, d.seed ^ 5, 3);
                        let rust = lerp3([0.36, 0.15, 0.05], [0.72, 0.38, 0.12], tone);
                        let pit =
                            if hash2((s[0] * 220.0) as i32, (s[1] * 220.0) as i32, d.seed) > 0.9 { 0.55 } else { 1.0 };
                        c = lerp3(c, scale3(rust, pit), 0.92 * m);
                    }
                    // Rust stains run down from the blotch.
                    let below = s[1] - d.centre[1];
                    if below > 0.0 && below < r * 1.6 && dx.abs() < r * 0.5 {
                        let streak = fbm(lattice, s[0] * 60.0, 0.0, d.seed ^ 9, 2);
                        let k = 0.35 * smoothstep(0.55, 0.8, streak) * (1.0 - below / (r * 1.6)) * (1.0 - m);
                        c = lerp3(c, [0.55, 0.3, 0.12], k);
                    }
                }
                DefectClass::Loosening => {
                    let r = d.size * 0.3;
                    // Displaced: the head sits off its hole, showing a dark crescent; missing: a
                    // bare hole with a ring of unpainted metal.
                    let missing = d.variant < 0.4;
                    c = draw_bolt(c, s, d.centre, r, d.orientation, self.light, Some((missing, d.orientation)));
                }
                DefectClass::Deformation => {}
            }
        }
        scale3(c, self.exposure)
    }
}

/// Draws a fastener (washer ring and hexagonal head) of radius `r` at `centre`. `loose` is
/// `Some((missing, direction))` for a loosening defect.
fn draw_bolt(
    mut c: Rgb,
    s: [f32; 2],
    centre: [f32; 2],
    r: f32,
    angle: f32,
    light: [f32; 2],
    loose: Option<(bool, f32)>,
) -> Rgb {
    let (dx, dy) = (s[0] - centre[0], s[1] - centre[1]);
    // Outside the square around the reach no distance is within it; this skips the sqrt.
    if dx.abs() > r * 2.2 || dy.abs() > r * 2.2 {
        return c;
    }
    let dist = (dx * dx + dy * dy).sqrt();
    if dist > r * 2.2 {
        return c;
    }
    let washer = [0.62, 0.62, 0.6];
    let head = [0.5, 0.5, 0.48];
    // Washer ring.
    if dist < r * 1.35 {
        c = washer;
    }
    let (hx, hy) = match loose {
        Some((false, dir)) => (dx - 0.55 * r * dir.cos(), dy + 0.55 * r * dir.sin()),
        _ => (dx, dy),
    };
    if let Some((missing, _)) = loose {
        // The hole.
        if dist < r * 0.75 {
            c = [0.04, 0.04, 0.04];
        } else if missing && dist < r * 1.35 {
            c = [0.8, 0.78, 0.74];
        }
        if missing {
            return c;
        }
    }
    // Hexagonal head: distance in the hexagon metric.
    let a = hy.atan2(hx) - angle * std::f32::consts::TAU;
    let sector = std::f32::consts::PI / 3.0;
    let local = (a.rem_euclid(sector) - sector / 2.0).cos();
    let hd = (hx * hx + hy * hy).sqrt() * local;
    if hd < r * 0.85 {
        let lit = 1.0 + 0.35 * (hx * light[0] + hy * light[1]) / r;
        c = scale3(head, lit);
    } else if hd < r * 1.0 {
        c = scale3(head, 0.55);
    }
    // Cast shadow.
    let (sx, sy) = (hx + light[0] * r * 0.3, hy + light[1] * r * 0.3);
    if loose.is_none() && (sx * sx + sy * sy).sqrt() < r && hd >= r {
        c = scale3(c, 0.75);
    }
    c
}

// ---------------------------------------------------------------------------------------------
// The camera

/// The image-to-surface map of a tilted shot: returns (u, 1/cos ι − 1), u the tilt direction.
fn tilt(view_local: &Vec3) -> ([f32; 2], f32) {
    let cos = view_local.x.clamp(0.3, 1.0) as f32;
    let (ty, tz) = (view_local.y as f32, view_local.z as f32);
    let t = (ty * ty + tz * tz).sqrt();
    if t < 1e-6 {
        return ([1.0, 0.0], 0.0);
    }
    // Image x is local east, image y is down = -local up.
    ([ty / t, -tz / t], 1.0 / cos - 1.0)
}

fn image_to_surface(p: [f32; 2], u: [f32; 2], k: f32) -> [f32; 2] {
    let d = p[0] * u[0] + p[1] * u[1];
    [p[0] + k * d * u[0], p[1] + k * d * u[1]]
}

fn surface_to_image(s: [f32; 2], u: [f32; 2], k: f32) -> [f32; 2] {
    let d = s[0] * u[0] + s[1] * u[1];
    let f = k / (1.0 + k);
    [s[0] - f * d * u[0], s[1] - f * d * u[1]]
}

/// The corrosion blotch at surface point s: positive inside, a noisy-edged disc of radius size/2.
fn corrosion_field(lattice: &mut Lattice, d: &PlacedDefect, s: [f32; 2]) -> f32 {
    let (dx, dy) = (s[0] - d.centre[0], s[1] - d.centre[1]);
    let dist = (dx * dx + dy * dy).sqrt() / (d.size * 0.5);
    // The noisy edge moves it by at most 0.35 (fbm is in [0, 1]): beyond 1.36 radii the field
    // is negative whatever the noise, and the noise is not worked out.
    if dist > 1.36 {
        return -1.0;
    }
    let edge = fbm(lattice, s[0] * 14.0, s[1] * 14.0, d.seed, 4);
    1.0 - dist + 0.7 * (edge - 0.5)
}

/// Points on a defect's outline (surface coordinates), whose image gives its box.
fn outline(d: &PlacedDefect) -> Vec<[f32; 2]> {
    match d.class {
        DefectClass::Crack => d.segments.iter().flat_map(|&(a, b, _)| [a, b]).collect(),
        DefectClass::Corrosion => {
            let r = d.size * 0.5;
            let mut lattice = Lattice::new();
            let mut pts = Vec::new();
            for i in 0..48 {
                for j in 0..48 {
                    let s = [
                        d.centre[0] + r * 1.4 * (i as f32 / 23.5 - 1.0),
                        d.centre[1] + r * 1.4 * (j as f32 / 23.5 - 1.0),
                    ];
                    if corrosion_field(&mut lattice, d, s) > 0.06 {
                        pts.push(s);
                    }
                }
            }
            if pts.is_empty() {
                pts.push(d.centre);
            }
            pts
        }
        DefectClass::Loosening => {
            let r = d.size * 0.3 * 1.35;
            let mut pts: Vec<[f32; 2]> = (0..16)
                .map(|i| {
                    let a = i as f32 / 16.0 * std::f32::consts::TAU;
                    [d.centre[0] + r * a.cos(), d.centre[1] + r * a.sin()]
                })
                .collect();
            if d.variant >= 0.4 {
                let (ox, oy) = (0.55 * d.size * 0.3 * d.orientation.cos(), -0.55 * d.size * 0.3 * d.orientation.sin());
                let hr = d.size * 0.3;
                pts.extend((0..16).map(|i| {
                    let a = i as f32 / 16.0 * std::f32::consts::TAU;
                    [d.centre[0] + ox + hr * a.cos(), d.centre[1] + oy + hr * a.sin()]
                }));
            }
            pts
        }
        DefectClass::Deformation => {
            let a = d.size * 0.5;
            let b = a * (0.55 + 0.4 * d.variant);
            let (ca, sa) = (d.orientation.cos(), d.orientation.sin());
            (0..32)
                .map(|i| {
                    let t = i as f32 / 32.0 * std::f32::consts::TAU;
                    // Inverse of the rotation in `relief`.
                    let (u, v) = (a * 0.9 * t.cos(), b * 0.9 * t.sin());
                    [d.centre[0] + u * ca + v * sa, d.centre[1] - u * sa + v * ca]
                })
                .collect()
        }
    }
}

/// Per-row working space of the shading: warped points, relief and the texture's noise terms.
struct RowScratch {
    /// Each sample's surface point after the deformations' warp.
    warped: Vec<[f32; 2]>,
    /// Each sample's relief shading.
    relief: Vec<f32>,
    /// The texture's fractal-noise terms for the row.
    terms: [Vec<f32>; 2],
    /// Per defect, the crack segments that can reach the row.
    segments: Vec<Vec<Segment>>,
    /// Working space of the noise terms.
    noise: NoiseRow,
}

impl RowScratch {
    fn new(n: usize) -> RowScratch {
        RowScratch {
            warped: vec![[0.0; 2]; n],
            relief: vec![0.0; n],
            terms: [vec![0.0; n], vec![0.0; n]],
            noise: NoiseRow::default(),
            segments: Vec::new(),
        }
    }
}

/// Renders `scene` as photographed by `shot` into a `size`×`size` image. `rng` draws the
/// sensor noise; everything else follows from the scene.
pub fn render<R: RngCore + ?Sized>(scene: &Scene, shot: &Shot, size: u32, rng: &mut R) -> Rendered {
    let q = shot.quality.clamp(0.0, 1.0) as f32;
    let (u, k) = tilt(&shot.view_local);
    // Sampling resolution falls with quality: a poor shot has fewer pixels on the element.
    let n = ((size as f32) * (0.18 + 0.82 * q)).round().max(16.0) as usize;
    let mut lattice = Lattice::new();
    let mut row = RowScratch::new(n);
    let mut points = vec![[0.0f32; 2]; n];
    let mut low = vec![[0.0f32; 3]; n * n];
    for (j, out) in low.chunks_exact_mut(n).enumerate() {
        for (i, s) in points.iter_mut().enumerate() {
            *s = image_to_surface([(i as f32 + 0.5) / n as f32 - 0.5, (j as f32 + 0.5) / n as f32 - 0.5], u, k);
        }
        scene.shade_row(&mut lattice, &points, &mut row, out);
    }
    let s = size as usize;
    // Defocus and motion: a Gaussian blur that grows as quality falls. Then sensor noise: per
    // pixel a grain shared by the channels and a chroma term for each.
    let sigma = 1.6 * (1.0 - q) + 0.3;
    let noise = 0.012 + 0.055 * (1.0 - q);
    let normals = standard_normals();
    let mut rgb = vec![0u8; s * s * 3];
    let mut jitter = vec![0.0f32; s * 3];
    blurred_rows(&low, n, s, sigma, |y, row| {
        // The draws, in pixel order (the generator is sequential)...
        for px in jitter.chunks_exact_mut(3) {
            let z = rng.next_u64();
            let grain = normals[(z & NORMAL_MASK) as usize];
            for (c, j) in px.iter_mut().enumerate() {
                let chroma = normals[((z >> (NORMAL_BITS * (c as u32 + 1))) & NORMAL_MASK) as usize];
                *j = noise * (0.8 * grain + 0.35 * chroma);
            }
        }
        // ...then added and quantised, the same for every byte, which vectorises.
        for ((o, &ch), &j) in rgb[y * s * 3..(y + 1) * s * 3].iter_mut().zip(row).zip(&jitter) {
            *o = quantise((ch + j).clamp(0.0, 1.0) * 255.0);
        }
    });
    let labels = scene
        .defects
        .iter()
        .filter_map(|d| {
            let pts: Vec<[f32; 2]> = outline(d).into_iter().map(|s| surface_to_image(s, u, k)).collect();
            let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
            for p in pts {
                x0 = x0.min(p[0]);
                y0 = y0.min(p[1]);
                x1 = x1.max(p[0]);
                y1 = y1.max(p[1]);
            }
            // Pad by the line width so thin cracks get a box of at least a few pixels.
            let pad = 0.012;
            let (x0, y0) = ((x0 - pad + 0.5).clamp(0.0, 1.0), (y0 - pad + 0.5).clamp(0.0, 1.0));
            let (x1, y1) = ((x1 + pad + 0.5).clamp(0.0, 1.0), (y1 + pad + 0.5).clamp(0.0, 1.0));
            (x1 > x0 && y1 > y0).then(|| LabelBox {
                class: d.class,
                cx: (x0 + x1) / 2.0,
                cy: (y0 + y1) / 2.0,
                w: x1 - x0,
                h: y1 - y0,
            })
        })
        .collect();
    Rendered { size, rgb, labels }
}

/// Bits of a uniform draw that pick one of [`standard_normals`].
const NORMAL_BITS: u32 = 12;
const NORMAL_MASK: u64 = (1 << NORMAL_BITS) - 1;

/// The standard normal's quantiles at the midpoints of 2^12 equal-probability slices: a
/// uniform index into them is a standard normal draw to within the 8-bit output's precision
/// (tails cut at ±3.67σ, standard deviation 0.99984), and one 64-bit draw gives a pixel's four.
fn standard_normals() -> &'static [f32; 1 << NORMAL_BITS] {
    use statrs::distribution::{ContinuousCDF, Normal};
    static TABLE: std::sync::OnceLock<[f32; 1 << NORMAL_BITS]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let normal = Normal::standard();
        std::array::from_fn(|k| normal.inverse_cdf((k as f64 + 0.5) / (1u64 << NORMAL_BITS) as f64) as f32)
    })
}

/// The n×n interleaved RGB samples upsampled bilinearly to s×s and blurred by a separable
/// Gaussian of `sigma` output pixels (clamped at the edges), handed to `row` one output row at
/// a time, top to bottom. The image is never held whole: each upsampled row is blurred along x
/// into a ring of the 2r+1 rows the vertical taps reach. Every pixel sums its taps in kernel
/// order, as a whole-image two-pass blur does, so the values are the same.
fn blurred_rows(low: &[Rgb], n: usize, s: usize, sigma: f32, mut row: impl FnMut(usize, &[f32])) {
    let radius = (sigma * 2.5).ceil() as usize;
    let kernel: Vec<f32> =
        (-(radius as isize)..=radius as isize).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let total: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|w| w / total).collect();
    let width = s * 3;
    // Bilinear source of output coordinate x: the two samples and the weight of the second.
    let scale = n as f32 / s as f32;
    let source = |x: usize| {
        let f = ((x as f32 + 0.5) * scale - 0.5).clamp(0.0, (n - 1) as f32);
        let x0 = floor_i32(f) as usize;
        (x0, (x0 + 1).min(n - 1), f - x0 as f32)
    };
    let columns: Vec<(usize, usize, f32)> = (0..s).map(source).collect();
    let mut upsampled = vec![0.0f32; width];
    // The sample rows y0 and y1 (y0 + 1 or y0) interpolated along x, by row parity, tagged.
    let mut stretched: [(usize, Vec<Rgb>); 2] = [(usize::MAX, vec![[0.0; 3]; s]), (usize::MAX, vec![[0.0; 3]; s])];
    // Row j of the horizontally blurred image lives in slot j mod (2r+1), tagged with j.
    let mut ring: Vec<(usize, Vec<f32>)> = (0..kernel.len()).map(|_| (usize::MAX, vec![0.0f32; width])).collect();
    let mut out = vec![0.0f32; width];
    for y in 0..s {
        for ki in 0..kernel.len() {
            let j = (y + ki).saturating_sub(radius).min(s - 1);
            let slot = &mut ring[j % kernel.len()];
            if slot.0 == j {
                continue;
            }
            let (y0, y1, ty) = source(j);
            // Sample rows interpolated along x, each once for the output rows that read it.
            for y in [y0, y1] {
                let stretched = &mut stretched[y % 2];
                if stretched.0 != y {
                    let samples = &low[y * n..(y + 1) * n];
                    for (&(x0, x1, tx), px) in columns.iter().zip(stretched.1.iter_mut()) {
                        *px = lerp3(samples[x0], samples[x1], tx);
                    }
                    stretched.0 = y;
                }
            }
            let (top, bottom) = (&stretched[y0 % 2].1, &stretched[y1 % 2].1);
            for ((t, b), px) in top.iter().zip(bottom).zip(upsampled.chunks_exact_mut(3)) {
                let [r, g, b] = lerp3(*t, *b, ty);
                (px[0], px[1], px[2]) = (r, g, b);
            }
            blur_row(&upsampled, &mut slot.1, s, &kernel);
            slot.0 = j;
        }
        out.fill(0.0);
        for (ki, &w) in kernel.iter().enumerate() {
            let j = (y + ki).saturating_sub(radius).min(s - 1);
            for (d, p) in out.iter_mut().zip(&ring[j % kernel.len()].1) {
                *d += w * p;
            }
        }
        row(y, &out);
    }
}

/// One row of s interleaved RGB pixels blurred along x by `kernel` (odd length, centred),
/// clamped at the edges. The interior adds whole shifted rows, which vectorises.
fn blur_row(src: &[f32], dst: &mut [f32], s: usize, kernel: &[f32]) {
    let radius = kernel.len() / 2;
    dst.fill(0.0);
    let interior = radius.min(s)..s.saturating_sub(radius).max(radius.min(s));
    for (ki, &w) in kernel.iter().enumerate().filter(|_| !interior.is_empty()) {
        let from = &src[(interior.start + ki - radius) * 3..];
        for (d, p) in dst[interior.start * 3..interior.end * 3].iter_mut().zip(from) {
            *d += w * p;
        }
    }
    for i in (0..interior.start).chain(interior.end..s) {
        let mut acc = [0.0f32; 3];
        for (ki, &w) in kernel.iter().enumerate() {
            let j = (i + ki).saturating_sub(radius).min(s - 1);
            for c in 0..3 {
                acc[c] += w * src[j * 3 + c];
            }
        }
        (dst[i * 3], dst[i * 3 + 1], dst[i * 3 + 2]) = (acc[0], acc[1], acc[2]);
    }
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
