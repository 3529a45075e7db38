//! Wind: the mean wind at a height (the MIL-F-8785C log law) and the Dryden turbulence a UAV
//! flies through (MIL-F-8785C low-altitude intensities and scales), discretised exactly as a
//! first-order Gauss-Markov process per axis. docs/model.md, "Wind", gives the model and sources.
//!
//! The gusts are a pure function of (episode seed, step, UAV) and the previous gust, so a
//! restarted U0 that kept the gusts draws the same ones, and a networked mission equals the
//! in-process one.

use crate::mission::WindSpec;
use crate::screening::splitmix64;
use crate::vector::Vec3;

/// Metres in a foot: MIL-F-8785C states its formulas in feet.
const FOOT: f64 = 0.3048;
/// Surface roughness z0 of the log law for flight phases other than terminal (MIL-F-8785C), ft.
const ROUGHNESS_FT: f64 = 2.0;
/// Lowest height the low-altitude model is used at (its formulas degenerate at the ground), ft.
const MIN_HEIGHT_FT: f64 = 10.0;
/// Highest height of the low-altitude model, ft.
const MAX_HEIGHT_FT: f64 = 1000.0;

/// The wind over one mission: its spec and the frame of its mean direction.
#[derive(Clone, Debug)]
pub(crate) struct WindField {
    /// The spec's parameters.
    spec: WindSpec,
    /// Unit vector the mean wind blows towards (horizontal).
    along: Vec3,
    /// Horizontal unit vector across the mean wind.
    across: Vec3,
}

/// Turbulence intensities σ (m/s) and scale lengths L (m) at one height: along, across, vertical.
struct Dryden {
    /// σ_u, σ_v, σ_w, m/s.
    sigma: [f64; 3],
    /// L_u, L_v, L_w, m.
    length: [f64; 3],
}

impl WindField {
    /// The wind a spec describes.
    pub(crate) fn new(spec: &WindSpec) -> Self {
        let a = spec.direction_deg.to_radians();
        WindField {
            spec: spec.clone(),
            along: Vec3::new(a.cos(), a.sin(), 0.0),
            across: Vec3::new(-a.sin(), a.cos(), 0.0),
        }
    }

    /// The spec's position-hold time constant, s.
    pub(crate) fn position_lag(&self) -> f64 {
        self.spec.position_lag
    }

    /// Height in feet, clamped to the low-altitude model's range.
    fn height_ft(height_m: f64) -> f64 {
        (height_m / FOOT).clamp(MIN_HEIGHT_FT, MAX_HEIGHT_FT)
    }

    /// Mean wind at `height_m` above the ground: W20 · ln(h / z0) / ln(20 / z0), world frame.
    pub(crate) fn mean_at(&self, height_m: f64) -> Vec3 {
        let h = Self::height_ft(height_m);
        let speed = self.spec.speed_20ft * (h / ROUGHNESS_FT).ln() / (20.0 / ROUGHNESS_FT).ln();
        self.along * speed
    }

    /// MIL-F-8785C low altitude: σ_w = 0.1 W20, σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4,
    /// L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 (h in ft).
    fn dryden(&self, height_m: f64) -> Dryden {
        let h = Self::height_ft(height_m);
        let k = 0.177 + 0.000823 * h;
        let sigma_w = 0.1 * self.spec.speed_20ft;
        let sigma_uv = sigma_w / k.powf(0.4);
        let l_uv = h / k.powf(1.2) * FOOT;
        Dryden { sigma: [sigma_uv, sigma_uv, sigma_w], length: [l_uv, l_uv, h * FOOT] }
    }

    /// A gust drawn from the stationary distribution at `height_m` with standard normals `n`:
    /// where an episode starts.
    pub(crate) fn initial_gust(&self, height_m: f64, n: [f64; 3]) -> Vec3 {
        let d = self.dryden(height_m);
        self.to_world([d.sigma[0] * n[0], d.sigma[1] * n[1], d.sigma[2] * n[2]])
    }

    /// The gust one step of `dt` later: per axis g ← a g + σ √(1 − a²) η with a = exp(−V Δt / L),
    /// the exact discretisation of the first-order Dryden filter, V the UAV's airspeed (Taylor's
    /// frozen turbulence: the air carries the gusts past the UAV), η the standard normals `n`.
    pub(crate) fn next_gust(&self, gust: Vec3, height_m: f64, airspeed: f64, dt: f64, n: [f64; 3]) -> Vec3 {
        let d = self.dryden(height_m);
        let local = [gust.dot(&self.along), gust.dot(&self.across), gust.z];
        let mut next = [0.0; 3];
        for k in 0..3 {
            let a = (-airspeed * dt / d.length[k]).exp();
            next[k] = a * local[k] + d.sigma[k] * (1.0 - a * a).max(0.0).sqrt() * n[k];
        }
        self.to_world(next)
    }

    /// A vector given along, across and up in the mean wind's frame, in the world frame.
    fn to_world(&self, local: [f64; 3]) -> Vec3 {
        self.along * local[0] + self.across * local[1] + Vec3::z() * local[2]
    }
}

/// Three standard normal numbers from (seed, step, UAV): SplitMix64 then Box-Muller. The
/// episode's first gusts use step `u32::MAX`.
pub(crate) fn normals(seed: u64, step: u32, uav: usize) -> [f64; 3] {
    let mut x = seed ^ 0x7769_6e64_0000_0000;
    for v in [u64::from(step), uav as u64] {
        x = splitmix64(x.wrapping_add(v));
    }
    let mut uniform = || {
        x = splitmix64(x);
        // (0, 1]: never 0, so the logarithm is finite.
        ((x >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    };
    let (u1, u2, u3, u4) = (uniform(), uniform(), uniform(), uniform());
    let r1 = (-2.0 * u1.ln()).sqrt();
    let r2 = (-2.0 * u3.ln()).sqrt();
    let tau = std::f64::consts::TAU;
    [r1 * (tau * u2).cos(), r1 * (tau * u2).sin(), r2 * (tau * u4).cos()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field() -> WindField {
        WindField::new(&WindSpec { speed_20ft: 5.0, direction_deg: 90.0, position_lag: 1.0 })
    }

    #[test]
    fn the_mean_wind_is_w20_at_20_ft_grows_with_height_and_blows_where_the_spec_says() {
        let w = field();
        let at_20ft = w.mean_at(20.0 * FOOT);
        assert!((at_20ft.norm() - 5.0).abs() < 1e-9, "{at_20ft}");
        assert!(at_20ft.x.abs() < 1e-9 && at_20ft.y > 0.0, "90 degrees blows towards +y: {at_20ft}");
        assert!(w.mean_at(100.0).norm() > w.mean_at(30.0).norm());
    }

    #[test]
    fn gusts_keep_the_dryden_intensities_and_each_uav_draws_its_own() {
        let w = field();
        let h = 100.0;
        let d = w.dryden(h);
        let airspeed = w.mean_at(h).norm();
        let mut g = w.initial_gust(h, normals(7, u32::MAX, 0));
        let (mut sum, mut sq) = (Vec3::zeros(), Vec3::zeros());
        let steps = 200_000;
        for step in 0..steps {
            g = w.next_gust(g, h, airspeed, 1.0, normals(7, step, 0));
            // Along is +y here, across is -x.
            let local = Vec3::new(g.y, -g.x, g.z);
            sum += local;
            sq += local.component_mul(&local);
        }
        for k in 0..3 {
            let mean = sum[k] / f64::from(steps);
            let sd = (sq[k] / f64::from(steps) - mean * mean).sqrt();
            assert!((sd / d.sigma[k] - 1.0).abs() < 0.08, "axis {k}: sd {sd} against sigma {}", d.sigma[k]);
        }
        let first = w.next_gust(w.initial_gust(h, normals(7, u32::MAX, 0)), h, airspeed, 1.0, normals(7, 0, 0));
        assert_ne!(
            first,
            w.next_gust(w.initial_gust(h, normals(7, u32::MAX, 1)), h, airspeed, 1.0, normals(7, 0, 1)),
            "UAVs draw apart"
        );
    }

    #[test]
    fn calm_air_has_no_gusts() {
        let w = WindField::new(&WindSpec { speed_20ft: 0.0, direction_deg: 0.0, position_lag: 1.0 });
        let g = w.next_gust(w.initial_gust(50.0, normals(1, u32::MAX, 0)), 50.0, 0.0, 1.0, normals(1, 0, 0));
        assert_eq!(g, Vec3::zeros());
        assert_eq!(w.mean_at(50.0), Vec3::zeros());
    }
}
