//! Sharing the uplink among the UAVs that upload in the same step (eq 19): max-min fair
//! water-filling, so no UAV gets more than it asked for and the total never exceeds capacity.

/// Splits `total` among `demands`, writing each allocation to `out` (same length).
/// Small demands are met in full; what is left is shared equally by the larger ones.
pub(crate) fn allocate(total: f64, demands: &[f64], out: &mut [f64]) {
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

#[cfg(test)]
mod tests {
    use super::allocate;
    use proptest::prelude::*;

    #[test]
    fn four_fine_uploads_fit_a_hundred_and_seven_do_not() {
        let mut out = [0.0; 7];
        allocate(100.0, &[25.0; 7], &mut out);
        assert!(out.iter().all(|&b| (b - 100.0 / 7.0).abs() < 1e-12));
        let mut out = [0.0; 4];
        allocate(100.0, &[25.0; 4], &mut out);
        assert_eq!(out, [25.0; 4]);
    }

    #[test]
    fn small_demands_are_met_and_the_rest_is_shared() {
        let mut out = [0.0; 3];
        allocate(10.0, &[1.0, 25.0, 25.0], &mut out);
        assert_eq!(out, [1.0, 4.5, 4.5]);
    }

    proptest! {
        #[test]
        fn never_more_than_asked_or_than_capacity(total in 0.0f64..200.0, demands in prop::collection::vec(0.0f64..60.0, 0..12)) {
            let mut out = vec![0.0; demands.len()];
            allocate(total, &demands, &mut out);
            prop_assert!(out.iter().sum::<f64>() <= total + 1e-9);
            for (o, d) in out.iter().zip(&demands) {
                prop_assert!(*o >= 0.0 && *o <= d + 1e-12);
            }
            if demands.iter().sum::<f64>() <= total {
                prop_assert!(out.iter().zip(&demands).all(|(o, d)| (o - d).abs() < 1e-9), "all demands fit");
            }
        }
    }
}
