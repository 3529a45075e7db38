//! Sharing the uplink among the UAVs that upload in the same step (eq 19): max-min fair
//! water-filling, so no UAV gets more than it asked for and the total never exceeds capacity.

/// Splits `total` among `demands`, writing each allocation to `out` (same length).
/// Small demands are met in full; what is left is shared equally by the larger ones.
pub fn allocate(total: f64, demands: &[f64], out: &mut [f64]) {
    debug_assert_eq!(demands.len(), out.len());
    out.iter_mut().for_each(|x| *x = 0.0);
    let mut order: Vec<usize> = (0..demands.len()).filter(|&i| demands[i] > 0.0).collect();
    order.sort_by(|&a, &b| demands[a].total_cmp(&demands[b]).then(a.cmp(&b)));
    let mut left = total.max(0.0);
    let mut n = order.len();
    for &i in &order {
        let share = left / n as f64;
        let give = demands[i].min(share);
        out[i] = give;
        left -= give;
        n -= 1;
    }
}
