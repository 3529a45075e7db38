//! Measuring the real detector for the surrogate (see `kestrel_core::surrogate`): render
//! elements of each truth state across quality bins, run the detector, keep its score vectors.

use std::path::Path;

use kestrel_core::defect::DefectClass;
use kestrel_core::screening::{ClassScores, Defect, ElementInView};
use kestrel_core::surrogate::{CalibrationTable, STATES};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

use crate::ScreenerError;
use crate::dataset::random_view;
use crate::detector::DetectorOptions;
use crate::onnx_screener::OnnxScreener;

/// A random element of truth state `state` (class index, or [`DefectClass::COUNT`] for clean)
/// at quality `q`, seen from a direction whose incidence cosine is at least q (Q_shot ≤ cos ι).
pub fn draw_element(rng: &mut impl Rng, state: usize, q: f64) -> ElementInView {
    let view_local = random_view(rng, q.clamp(0.3, 1.0));
    let defect = (state < DefectClass::COUNT)
        .then(|| Defect { class: DefectClass::ALL[state], orientation: rng.random_range(0.0..std::f64::consts::PI) });
    ElementInView { task: rng.random(), element: rng.random(), quality: q, view_local, defect }
}

/// Scores `jobs` (state, quality, seed) with the model at `model` on `threads` threads, one
/// session each; results in job order.
pub fn score_many(model: &Path, jobs: &[(usize, f64, u64)], threads: usize) -> Result<Vec<ClassScores>, ScreenerError> {
    let threads = threads.max(1).min(jobs.len().max(1));
    let chunk = jobs.len().div_ceil(threads);
    let parts: Vec<Result<Vec<ClassScores>, ScreenerError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .chunks(chunk.max(1))
            .map(|part| {
                scope.spawn(move || {
                    let mut s = OnnxScreener::load(model, DetectorOptions::default())?;
                    part.iter()
                        .map(|&(state, q, seed)| {
                            let mut rng = ChaCha8Rng::seed_from_u64(seed);
                            let e = draw_element(&mut rng, state, q);
                            s.score_element(&e, &mut rng)
                        })
                        .collect()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err(ScreenerError::Runtime("a scoring thread panicked".into()))))
            .collect()
    });
    let mut out = Vec::with_capacity(jobs.len());
    for p in parts {
        out.extend(p?);
    }
    Ok(out)
}

/// Measures the table: `per_cell` elements per (state, quality bin), qualities uniform in the bin.
pub fn measure(
    model: &Path,
    bins: usize,
    per_cell: usize,
    seed: u64,
    threads: usize,
) -> Result<CalibrationTable, ScreenerError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut jobs = Vec::with_capacity(STATES * bins * per_cell);
    for state in 0..STATES {
        for bin in 0..bins {
            for _ in 0..per_cell {
                let q = (bin as f64 + rng.random_range(0.0..1.0)) / bins as f64;
                jobs.push((state, q, rng.random()));
            }
        }
    }
    let scores = score_many(model, &jobs, threads)?;
    let cells = scores
        .chunks(per_cell)
        .map(|c| c.iter().map(|s| s.map(|v| ((v * 1000.0).round() / 1000.0) as f32)).collect())
        .collect();
    let bytes =
        std::fs::read(model).map_err(|e| ScreenerError::Model { path: model.to_path_buf(), reason: e.to_string() })?;
    Ok(CalibrationTable {
        model: model.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        model_sha256: Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect(),
        method: format!(
            "kestrel screener calibrate --bins {bins} --per-cell {per_cell} --seed {seed}: elements rendered at the model's input size, incidence cos uniform in [max(q, 0.3), 1], scores rounded to 1e-3"
        ),
        bins,
        cells,
    })
}
