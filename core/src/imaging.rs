//! Image quality (section 3.2.3 and 3.3): Q_fine (eq 11), Q_shot (eq 8), the bandwidth factor g
//! and Q_eff (eq 9), and the cooperative Q_final (eq 12). All qualities lie in [0, 1].

use crate::mission::{BlurSpec, CameraSpec};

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

/// Motion blur's factor on Q_shot (eq 8; not in the paper): the UAV moves s = speed × exposure during the exposure,
/// and a pixel covers g = pixel_footprint · full_quality_ratio · d / f on the object; the smear
/// and the pixel add in quadrature, so the detail resolved falls by g / √(g² + s²).
pub fn motion_blur(blur: &BlurSpec, camera: &CameraSpec, focal: f64, distance: f64, speed: f64) -> f64 {
    let smear = speed * blur.exposure;
    let pixel = blur.pixel_footprint * camera.full_quality_ratio * distance / focal;
    if smear <= 0.0 || pixel <= 0.0 {
        return 1.0;
    }
    1.0 / (1.0 + (smear / pixel).powi(2)).sqrt()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motion_blur_leaves_a_still_shot_sharp_and_halves_the_detail_at_a_smear_of_a_pixel_times_root_three() {
        let blur = BlurSpec { exposure: 1e-3, pixel_footprint: 1.7e-3 };
        let mut camera = crate::Preset::Small.generate(1).uavs[0].camera.clone();
        camera.blur = Some(blur.clone());
        assert_eq!(motion_blur(&blur, &camera, 24.0, 17.0, 0.0), 1.0);
        // At f / d = full_quality_ratio a pixel covers pixel_footprint.
        let d = 24.0 / 1.4;
        let speed = 3f64.sqrt() * 1.7e-3 / 1e-3;
        assert!((motion_blur(&blur, &camera, 24.0, d, speed) - 0.5).abs() < 1e-12);
        // Farther, a pixel covers more, and the same smear costs less.
        assert!(motion_blur(&blur, &camera, 24.0, 2.0 * d, speed) > 0.5);
    }
}
