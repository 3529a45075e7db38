//! The reward of section 4.1: r_i = φ1 r_quality + φ2 r_collab + φ3 r_energy (eq 20-23), plus
//! three terms the paper's objective implies but eq 23 leaves out: the cost of time, of the
//! uplink and of a fine task left to expire (docs/model.md, "Rewards").

use crate::mission::RewardSpec;

/// Imaging-quality reward (eq 20): ω_{d,b} · Q of the shot, paid when the UAV shoots.
pub(crate) fn quality(weight: f64, q: f64) -> f64 {
    weight * q
}

/// Cooperative-completion reward (eq 21): |U_coop| / N_max, paid to every participant when the
/// fused quality Q_final reaches Q_th (the environment pays it only when the helpers made the
/// task finish sooner than the offering UAV could have alone).
pub(crate) fn collab(cooperators: usize, max_cooperators: u32, q_final: f64, q_threshold: f64) -> f64 {
    if q_final >= q_threshold { cooperators as f64 / f64::from(max_cooperators.max(1)) } else { 0.0 }
}

/// Resource penalty (eq 22): minus the energy spent this step.
pub(crate) fn energy(spent: f64) -> f64 {
    -spent
}

/// One UAV's reward terms of one step, before weighting.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Terms {
    /// r_quality (eq 20).
    pub quality: f64,
    /// r_collab (eq 21).
    pub collab: f64,
    /// r_energy (eq 22).
    pub energy: f64,
    /// −1 for every UAV in a step of an unfinished mission, minus the steps left to the horizon
    /// when the mission ends unfinished before it.
    pub time: f64,
    /// Minus the data it uploaded this step.
    pub uplink: f64,
    /// Minus the fine tasks it kept or flew that expired this step.
    pub expiry: f64,
}

/// The weighted sum of eq 23, with the time, uplink and expiry terms.
pub(crate) fn total(weights: &RewardSpec, t: &Terms) -> f64 {
    weights.quality * t.quality
        + weights.collab * t.collab
        + weights.energy * t.energy
        + weights.time * t.time
        + weights.uplink * t.uplink
        + weights.expiry * t.expiry
}
