//! Image quality (section 3.2.3 and 3.3): Q_fine (eq 11), Q_shot (eq 8), the bandwidth factor g
//! and Q_eff (eq 9), and the cooperative Q_final (eq 12). All qualities lie in [0, 1].

use crate::mission::CameraSpec;

/// Q_fine = f / d (eq 11), normalised so that it reaches 1 at `camera.full_quality_ratio` and
/// saturates there: a closer or more zoomed shot cannot be better than perfect.
pub fn q_fine(camera: &CameraSpec, focal: f64, distance: f64) -> f64 {
    if distance <= 0.0 {
        return 1.0;
    }
    (focal / distance / camera.full_quality_ratio).clamp(0.0, 1.0)
}

/// Q_shot = f(p, θ, φ) (eq 8): Q_fine at this distance, scaled by the foreshortening of the
/// element, cos θ · cos φ, which equals the cosine of the angle between its normal and the camera.
pub fn q_shot(camera: &CameraSpec, focal: f64, distance: f64, incidence_cos: f64) -> f64 {
    q_fine(camera, focal, distance) * incidence_cos.clamp(0.0, 1.0)
}

/// The bandwidth factor g of eq 9: 1 when the allocated rate meets `band_req`, below 1 otherwise.
/// We use g(x) = sqrt(x) for x < 1: compressing an image to a fraction x of its bytes loses
/// detail more slowly than linearly, as with JPEG-style codecs.
pub fn bandwidth_factor(ratio: f64) -> f64 {
    if ratio >= 1.0 {
        1.0
    } else if ratio <= 0.0 {
        0.0
    } else {
        ratio.sqrt()
    }
}

/// Q_eff = Q_shot · g(band_i / band_req) (eq 9).
pub fn q_eff(q_shot: f64, band: f64, band_required: f64) -> f64 {
    if band_required <= 0.0 {
        return q_shot;
    }
    q_shot * bandwidth_factor(band / band_required)
}

/// Q_final = mean of the per-UAV fine qualities over U_coop (eq 12); 0 when nobody imaged it.
pub fn q_final(per_uav_quality: impl IntoIterator<Item = f64>) -> f64 {
    let (sum, n) = per_uav_quality.into_iter().fold((0.0, 0u32), |(s, n), q| (s + q, n + 1));
    if n == 0 { 0.0 } else { sum / f64::from(n) }
}

/// Distance at which a head-on shot at `focal` has exactly quality `q` (inverse of eq 11).
pub fn distance_for_quality(camera: &CameraSpec, focal: f64, q: f64) -> f64 {
    focal / (camera.full_quality_ratio * q.max(1e-9))
}
