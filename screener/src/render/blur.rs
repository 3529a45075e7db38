//! Blur and sensor noise: what the shot's quality takes away from the image.

use super::*;

/// Bits of a uniform draw that pick one of [`standard_normals`].
pub(super) const NORMAL_BITS: u32 = 12;

pub(super) const NORMAL_MASK: u64 = (1 << NORMAL_BITS) - 1;

/// The standard normal's quantiles at the midpoints of 2^12 equal-probability slices: a
/// uniform index into them is a standard normal draw to within the 8-bit output's precision
/// (tails cut at ±3.67σ, standard deviation 0.99984), and one 64-bit draw gives a pixel's four.
pub(super) fn standard_normals() -> &'static [f32; 1 << NORMAL_BITS] {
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
pub(super) fn blurred_rows(low: &[Rgb], n: usize, s: usize, sigma: f32, mut row: impl FnMut(usize, &[f32])) {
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
pub(super) fn blur_row(src: &[f32], dst: &mut [f32], s: usize, kernel: &[f32]) {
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
