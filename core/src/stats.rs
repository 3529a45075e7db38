//! Summary statistics for evaluation tables: mean and a 95% confidence interval (Student's t).

use serde::Serialize;

/// One metric over a set of episodes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (n - 1 in the denominator; 0 for one value).
    pub std: f64,
    /// Half-width of the 95% confidence interval of the mean: t_{0.975, n-1} · std / sqrt(n).
    pub ci95: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

/// t_{0.975, df}, the 97.5% quantile of Student's t with `df` degrees of freedom (statrs);
/// infinite for none.
pub fn t975(df: usize) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    match StudentsT::new(0.0, 1.0, df as f64) {
        Ok(t) if df > 0 => t.inverse_cdf(0.975),
        _ => f64::INFINITY,
    }
}

/// Summarises `values`; `None` when empty.
pub fn summarize(values: &[f64]) -> Option<Summary> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let std =
        if n > 1 { (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() } else { 0.0 };
    let ci95 = if n > 1 { t975(n - 1) * std / (n as f64).sqrt() } else { 0.0 };
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some(Summary { n, mean, std, ci95, min, max })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interval_of_a_known_sample() {
        let s = summarize(&[1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!(s.mean, 3.0);
        assert!((s.std - 2.5f64.sqrt()).abs() < 1e-12);
        // t_{0.975, 4} = 2.7764451 (printed tables: 2.776).
        assert!((s.ci95 - 2.776_445_1 * 2.5f64.sqrt() / 5f64.sqrt()).abs() < 1e-6);
        assert_eq!((s.min, s.max), (1.0, 5.0));
        assert_eq!(summarize(&[7.0]).unwrap().ci95, 0.0);
        assert!(summarize(&[]).is_none());
    }

    #[test]
    fn quantiles_of_students_t_are_the_printed_tables() {
        for (df, printed) in [(1, 12.706), (9, 2.262), (19, 2.093), (30, 2.042), (120, 1.980)] {
            assert!((t975(df) - printed).abs() < 5e-4, "df {df}: {} against {printed}", t975(df));
        }
        assert_eq!(t975(0), f64::INFINITY);
    }
}
