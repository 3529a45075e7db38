//! The calibrated surrogate against the real detector, on fresh samples (seeds the table was not
//! measured with): per truth state, the two-sample Kolmogorov-Smirnov statistic of c_coarse, and
//! of the true class's score, must stay under the critical value at α = 0.001,
//! D_crit = c(α)·sqrt((n + m)/(n·m)) with c(0.001) = 1.949. Under the null hypothesis (the
//! surrogate draws from the detector's distribution) a comparison exceeds it with probability
//! 0.001, so the test fails when the surrogate is detectably off: a stale table (the model
//! changed), a sampler that ignores quality or class, or a renderer that drifted. The draws are
//! seeded, so the verdict is reproducible.

use kestrel_core::defect::DefectClass;
use kestrel_core::screening::{ClassScores, Screener, ScreeningRng, c_coarse};
use kestrel_core::surrogate::{CalibratedSurrogate, CalibrationTable, STATES};
use kestrel_screener::calibrate::{draw_element, score_many};
use kestrel_screener::onnx_screener::shipped_model;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

const PER_STATE: usize = 200;

fn ks(mut a: Vec<f64>, mut b: Vec<f64>) -> f64 {
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    let (mut i, mut j, mut d) = (0, 0, 0.0f64);
    while i < a.len() && j < b.len() {
        let x = a[i].min(b[j]);
        while i < a.len() && a[i] <= x {
            i += 1;
        }
        while j < b.len() && b[j] <= x {
            j += 1;
        }
        d = d.max((i as f64 / a.len() as f64 - j as f64 / b.len() as f64).abs());
    }
    d
}

#[test]
fn ks_statistic_detects_a_shift_and_accepts_a_copy() {
    let a: Vec<f64> = (0..200).map(|i| i as f64 / 200.0).collect();
    assert_eq!(ks(a.clone(), a.clone()), 0.0);
    let shifted: Vec<f64> = a.iter().map(|x| x + 0.3).collect();
    assert!((ks(a, shifted) - 0.3).abs() < 0.01);
}

#[test]
fn the_table_was_measured_on_the_shipped_model() {
    let table = CalibrationTable::embedded();
    let bytes = std::fs::read(shipped_model()).expect("shipped model");
    let sha: String = Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(table.model_sha256, sha, "re-run `kestrel screener calibrate` after changing the model");
}

#[test]
fn surrogate_matches_the_real_detector_by_ks() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_2026);
    let mut jobs = Vec::new();
    for state in 0..STATES {
        for _ in 0..PER_STATE {
            jobs.push((state, rng.random_range(0.0..1.0), rng.random::<u64>()));
        }
    }
    let real = score_many(&shipped_model(), &jobs, 2).expect("detector runs");
    let mut surrogate = CalibratedSurrogate::embedded();
    let mut sur: Vec<ClassScores> = Vec::new();
    let mut out = Vec::new();
    for &(state, q, seed) in &jobs {
        let e = draw_element(&mut ChaCha8Rng::seed_from_u64(seed), state, q);
        surrogate.screen(&[e], &mut ScreeningRng::new(seed ^ 0xabcd), &mut out);
        sur.push(out[0]);
    }
    let crit = 1.949 * (2.0 / PER_STATE as f64).sqrt();
    let mut report = String::new();
    let mut worst = 0.0f64;
    for state in 0..STATES {
        let range = state * PER_STATE..(state + 1) * PER_STATE;
        let d =
            ks(real[range.clone()].iter().map(c_coarse).collect(), sur[range.clone()].iter().map(c_coarse).collect());
        worst = worst.max(d);
        let name = DefectClass::ALL.get(state).map_or("clean", |c| c.name());
        report.push_str(&format!("{name}: D(c_coarse) = {d:.3}"));
        if state < DefectClass::COUNT {
            let dt = ks(
                real[range.clone()].iter().map(|s| s[state]).collect(),
                sur[range].iter().map(|s| s[state]).collect(),
            );
            worst = worst.max(dt);
            report.push_str(&format!(", D(true class) = {dt:.3}"));
        }
        report.push('\n');
    }
    eprintln!("KS statistics (critical value {crit:.3}):\n{report}");
    assert!(worst < crit, "surrogate differs from the detector (critical value {crit:.3}):\n{report}");
}
