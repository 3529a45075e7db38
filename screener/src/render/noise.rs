//! Value noise: hashed lattices, fBm rows and the small interpolation helpers the scene and the shading share.

use super::*;

pub(super) fn hash2(ix: i32, iy: i32, seed: u64) -> f32 {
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
pub(super) fn floor_i32(x: f32) -> i32 {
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
pub(super) fn quantise(x: f32) -> u8 {
    (x + 0.5) as u8
}

/// One lattice cell of value noise: its lower corner and [`hash2`] at its four corners, in the
/// order (ix, iy), (ix + 1, iy), (ix, iy + 1), (ix + 1, iy + 1).
#[derive(Clone, Copy)]
pub(super) struct Cell {
    /// Lower corner, x.
    pub(super) ix: i32,
    /// Lower corner, y.
    pub(super) iy: i32,
    /// The hash values at the corners.
    pub(super) corners: [f32; 4],
}

impl Cell {
    /// No cell: i32::MIN is no cell a coordinate of the patch falls in.
    pub(super) const NONE: Cell = Cell { ix: i32::MIN, iy: i32::MIN, corners: [0.0; 4] };

    /// Cell (ix, iy) of `seed`, where `self` is the cell of the same seed read last: itself when
    /// it is the same, its right corners reused as the left ones when it is the next along x
    /// (as a row of samples walks), hashed afresh otherwise. The values are `hash2`'s either way.
    #[inline]
    pub(super) fn moved_to(self, ix: i32, iy: i32, seed: u64) -> Cell {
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
pub(super) struct Lattice {
    /// Direct-mapped by seed: the seed and its last cell.
    pub(super) slots: Box<[(u64, Cell); Lattice::SLOTS]>,
}

impl Lattice {
    /// Slots; a scene reads a few dozen seeds at most, so collisions are rare.
    pub(super) const SLOTS: usize = 256;

    pub(super) fn new() -> Lattice {
        Lattice { slots: Box::new([(0, Cell::NONE); Lattice::SLOTS]) }
    }

    /// The corner values of cell (ix, iy) of `seed`.
    #[inline]
    pub(super) fn corners(&mut self, ix: i32, iy: i32, seed: u64) -> [f32; 4] {
        let slot = &mut self.slots[(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 56) as usize % Lattice::SLOTS];
        if slot.0 != seed {
            *slot = (seed, Cell::NONE);
        }
        slot.1 = slot.1.moved_to(ix, iy, seed);
        slot.1.corners
    }
}

/// Value noise in [0, 1], smooth at scale 1.
pub(super) fn value_noise(lattice: &mut Lattice, x: f32, y: f32, seed: u64) -> f32 {
    let (ix, iy) = (floor_i32(x), floor_i32(y));
    let (fx, fy) = (ix as f32, iy as f32);
    lattice_lerp(lattice.corners(ix, iy, seed), x - fx, y - fy)
}

/// Fractal noise in [0, 1]: `octaves` of value noise, each twice the frequency, half the weight.
pub(super) fn fbm(lattice: &mut Lattice, x: f32, y: f32, seed: u64, octaves: u32) -> f32 {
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
pub(super) fn fbm_row(
    points: &[[f32; 2]],
    k: [f32; 2],
    seed: u64,
    octaves: u32,
    scratch: &mut NoiseRow,
    out: &mut [f32],
) {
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
pub(super) struct NoiseRow {
    /// Corner values of each point's cell.
    pub(super) corners: Vec<[f32; 4]>,
    /// Offset of each point from its cell's lower corner, along x.
    pub(super) tx: Vec<f32>,
    /// The same along y.
    pub(super) ty: Vec<f32>,
    /// Each point's cell, x.
    pub(super) ix: Vec<i32>,
    /// Each point's cell, y.
    pub(super) iy: Vec<i32>,
}

impl NoiseRow {
    pub(super) fn resize(&mut self, n: usize) {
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
pub(super) fn lattice_lerp([a, b, c, d]: [f32; 4], tx: f32, ty: f32) -> f32 {
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

pub(super) fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

pub(super) fn lerp3(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

pub(super) fn scale3(a: Rgb, k: f32) -> Rgb {
    [a[0] * k, a[1] * k, a[2] * k]
}

pub(super) fn dist_to_segment(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (abx, aby) = (b[0] - a[0], b[1] - a[1]);
    let (apx, apy) = (p[0] - a[0], p[1] - a[1]);
    let len2 = abx * abx + aby * aby;
    let t = if len2 > 0.0 { ((apx * abx + apy * aby) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let (dx, dy) = (apx - t * abx, apy - t * aby);
    (dx * dx + dy * dy).sqrt()
}
