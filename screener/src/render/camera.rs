//! The camera: a shot's foreshortening and sampling resolution, pixel by pixel.

use super::*;

/// The image-to-surface map of a tilted shot: returns (u, 1/cos ι − 1), u the tilt direction.
pub(super) fn tilt(view_local: &Vec3) -> ([f32; 2], f32) {
    let cos = view_local.x.clamp(0.3, 1.0) as f32;
    let (ty, tz) = (view_local.y as f32, view_local.z as f32);
    let t = (ty * ty + tz * tz).sqrt();
    if t < 1e-6 {
        return ([1.0, 0.0], 0.0);
    }
    // Image x is local east, image y is down = -local up.
    ([ty / t, -tz / t], 1.0 / cos - 1.0)
}

pub(super) fn image_to_surface(p: [f32; 2], u: [f32; 2], k: f32) -> [f32; 2] {
    let d = p[0] * u[0] + p[1] * u[1];
    [p[0] + k * d * u[0], p[1] + k * d * u[1]]
}

pub(super) fn surface_to_image(s: [f32; 2], u: [f32; 2], k: f32) -> [f32; 2] {
    let d = s[0] * u[0] + s[1] * u[1];
    let f = k / (1.0 + k);
    [s[0] - f * d * u[0], s[1] - f * d * u[1]]
}

/// The corrosion blotch at surface point s: positive inside, a noisy-edged disc of radius size/2.
pub(super) fn corrosion_field(lattice: &mut Lattice, d: &PlacedDefect, s: [f32; 2]) -> f32 {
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
pub(super) fn outline(d: &PlacedDefect) -> Vec<[f32; 2]> {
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
pub(super) struct RowScratch {
    /// Each sample's surface point after the deformations' warp.
    pub(super) warped: Vec<[f32; 2]>,
    /// Each sample's relief shading.
    pub(super) relief: Vec<f32>,
    /// The texture's fractal-noise terms for the row.
    pub(super) terms: [Vec<f32>; 2],
    /// Per defect, the crack segments that can reach the row.
    pub(super) segments: Vec<Vec<Segment>>,
    /// Working space of the noise terms.
    pub(super) noise: NoiseRow,
}

impl RowScratch {
    pub(super) fn new(n: usize) -> RowScratch {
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
