//! The calibrated surrogate: the training-time screener. Running the real detector on every
//! rendered frame costs milliseconds; training needs millions of screenings. So we measured the
//! real detector (`kestrel screener calibrate`) on rendered elements of every truth state
//! (each defect class, or clean) across image quality, and store what it returned: per state
//! and quality bin, a set of its per-class score vectors. The surrogate screens an element by
//! drawing one of the measured vectors of its state and bin, so it reproduces the detector's
//! joint score distribution (and so c_coarse, eq 10) without running it.
//! `screener/tests/calibration.rs` checks it against the real detector with a KS test.

use std::sync::{Arc, OnceLock};

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::defect::DefectClass;
use crate::screening::{ClassScores, ElementInView, Screener, ScreeningRng};

/// Number of truth states: each defect class, then clean.
pub const STATES: usize = DefectClass::COUNT + 1;

/// The measured score table.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CalibrationTable {
    /// The model measured (file name) and its SHA-256, so a stale table is visible.
    pub model: String,
    /// SHA-256 of the model file.
    pub model_sha256: String,
    /// How it was measured (command, seed, render size).
    pub method: String,
    /// Quality bins, equal width over [0, 1].
    pub bins: usize,
    /// Score vectors, `cells[state * bins + bin]`; states in [`DefectClass::ALL`] order, clean last.
    pub cells: Vec<Vec<[f32; DefectClass::COUNT]>>,
}

/// A table that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The JSON did not parse.
    #[error("calibration table: {0}")]
    Parse(#[from] serde_json::Error),
    /// The shape is wrong.
    #[error("calibration table: {0}")]
    Shape(String),
}

impl CalibrationTable {
    /// Parses and checks a table.
    pub fn from_json(text: &str) -> Result<CalibrationTable, TableError> {
        let t: CalibrationTable = serde_json::from_str(text)?;
        if t.bins == 0 {
            return Err(TableError::Shape("bins: must be > 0".into()));
        }
        if t.cells.len() != STATES * t.bins {
            return Err(TableError::Shape(format!(
                "cells: expected {} (states x bins), got {}",
                STATES * t.bins,
                t.cells.len()
            )));
        }
        if let Some(i) = t.cells.iter().position(Vec::is_empty) {
            return Err(TableError::Shape(format!("cells[{i}]: empty")));
        }
        Ok(t)
    }

    /// The table measured on the shipped model (`core/data/screener_calibration.json`).
    pub fn embedded() -> Arc<CalibrationTable> {
        static TABLE: OnceLock<Arc<CalibrationTable>> = OnceLock::new();
        TABLE
            .get_or_init(|| {
                // Checked by a unit test, so a broken embedded table fails CI rather than a run.
                Arc::new(
                    CalibrationTable::from_json(include_str!("../data/screener_calibration.json"))
                        .expect("embedded calibration table is valid"),
                )
            })
            .clone()
    }

    /// The truth state of an element: its defect class index, or clean.
    pub fn state(e: &ElementInView) -> usize {
        e.defect.map_or(DefectClass::COUNT, |d| d.class.index())
    }

    /// The quality bin of `q`.
    pub fn bin(&self, q: f64) -> usize {
        ((q.clamp(0.0, 1.0) * self.bins as f64) as usize).min(self.bins - 1)
    }

    /// The measured vectors for a state and quality.
    pub fn cell(&self, state: usize, q: f64) -> &[[f32; DefectClass::COUNT]] {
        &self.cells[state * self.bins + self.bin(q)]
    }
}

/// The training-time screener: samples the real detector's measured scores.
#[derive(Clone, Debug)]
pub struct CalibratedSurrogate {
    table: Arc<CalibrationTable>,
}

impl CalibratedSurrogate {
    /// A surrogate over `table`.
    pub fn new(table: Arc<CalibrationTable>) -> Self {
        CalibratedSurrogate { table }
    }

    /// The surrogate of the shipped model.
    pub fn embedded() -> Self {
        CalibratedSurrogate::new(CalibrationTable::embedded())
    }
}

impl Default for CalibratedSurrogate {
    fn default() -> Self {
        CalibratedSurrogate::embedded()
    }
}

impl Screener for CalibratedSurrogate {
    fn name(&self) -> &str {
        "calibrated-surrogate"
    }

    fn screen(&mut self, frame: &[ElementInView], rng: &mut ScreeningRng, out: &mut Vec<ClassScores>) {
        out.clear();
        for e in frame {
            let cell = self.table.cell(CalibrationTable::state(e), e.quality);
            let v = cell[rng.random_range(0..cell.len())];
            out.push(v.map(f64::from));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::screening::{Defect, c_coarse};
    use crate::vector::Vec3;

    #[test]
    fn the_embedded_table_is_valid() {
        let t = CalibrationTable::embedded();
        assert_eq!(t.cells.len(), STATES * t.bins);
    }

    #[test]
    fn the_detector_is_surer_of_sharp_defects_than_of_clean_elements() {
        let mut s = CalibratedSurrogate::embedded();
        let mut rng = crate::screening::ScreeningRng::new(3);
        let element = |defect, q| ElementInView { task: 0, element: 0, quality: q, view_local: Vec3::x(), defect };
        let mean = |s: &mut CalibratedSurrogate, e: ElementInView, rng: &mut crate::screening::ScreeningRng| {
            let mut out = Vec::new();
            s.screen(&vec![e; 400], rng, &mut out);
            out.iter().map(c_coarse).sum::<f64>() / 400.0
        };
        let crack = Some(Defect { class: DefectClass::Crack, orientation: 0.0 });
        let sharp = mean(&mut s, element(crack, 0.95), &mut rng);
        let clean = mean(&mut s, element(None, 0.95), &mut rng);
        assert!(sharp > 0.6 && clean < 0.3, "sharp crack {sharp}, clean {clean}");
    }

    #[test]
    fn bad_tables_are_refused_with_the_field() {
        let err = CalibrationTable::from_json(r#"{"model":"m","model_sha256":"","method":"","bins":2,"cells":[]}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("cells"), "{err}");
    }
}
