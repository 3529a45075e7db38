//! Shading: the colour of a surface point, defects drawn so that each class looks like itself.

use super::*;

impl Scene {
    /// The undamaged surface at the surface points `ws` (one row of samples) into `out`. Each
    /// fractal-noise term is worked out for the whole row before the next ([`fbm_row`]), which
    /// vectorises; every sample gets exactly the arithmetic of a sample-by-sample evaluation,
    /// so the pixels do not depend on it.
    pub(super) fn texture_row(
        &self,
        ws: &[[f32; 2]],
        terms: &mut [Vec<f32>; 2],
        noise: &mut NoiseRow,
        out: &mut [Rgb],
    ) {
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
    pub(super) fn relief(&self, s: [f32; 2]) -> ([f32; 2], f32) {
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
    pub(super) fn shade_row(&self, lattice: &mut Lattice, points: &[[f32; 2]], row: &mut RowScratch, out: &mut [Rgb]) {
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
    pub(super) fn overlay(&self, lattice: &mut Lattice, s: [f32; 2], mut c: Rgb, segments: &[Vec<Segment>]) -> Rgb {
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
pub(super) fn draw_bolt(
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
