//! The reward of section 4.1: r_i = φ1 r_quality + φ2 r_collab + φ3 r_energy (eq 20-23).

use crate::mission::RewardSpec;

/// Imaging-quality reward (eq 20): ω_{d,b} · Q of the shot, paid when the UAV shoots.
pub fn quality(weight: f64, q: f64) -> f64 {
    weight * q
}

/// Cooperative-completion reward (eq 21): |U_coop| / N_max, paid to every participant when the
/// fused quality Q_final reaches Q_th.
pub fn collab(cooperators: usize, max_cooperators: u32, q_final: f64, q_threshold: f64) -> f64 {
    if q_final >= q_threshold { cooperators as f64 / f64::from(max_cooperators.max(1)) } else { 0.0 }
}

/// Resource penalty (eq 22): minus the energy spent this step.
pub fn energy(spent: f64) -> f64 {
    -spent
}

/// The weighted sum of eq 23.
pub fn total(weights: &RewardSpec, quality: f64, collab: f64, energy: f64) -> f64 {
    weights.quality * quality + weights.collab * collab + weights.energy * energy
}
