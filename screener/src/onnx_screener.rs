//! The real screener: each element in a frame is rendered as the camera saw it (its quality
//! and view) and run through the ONNX detector; an element's score for a class is the highest
//! confidence of any detection of that class (0 if none), so c_coarse (eq 10) is the detector's
//! best guess that the element is defective.

use std::path::Path;

use kestrel_core::defect::DefectClass;
use kestrel_core::screening::{ClassScores, ElementInView, Screener, ScreeningRng};
use rand::RngCore;

use crate::ScreenerError;
use crate::detector::{Detector, DetectorOptions};
use crate::render::{self, Scene, Shot};

/// The shipped FP32 model (see `screener/models/README.md`), embedded in the binary.
const SHIPPED_MODEL: kestrel_assets::File = ("kestrelnet-256.onnx", include_bytes!("../models/kestrelnet-256.onnx"));

/// Where the shipped detector is: unpacked from the binary into the cache on first use
/// ([`kestrel_assets::unpacked`]), so a copied or installed binary screens with it too.
pub fn shipped_model() -> std::path::PathBuf {
    static PATH: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();
    PATH.get_or_init(|| kestrel_assets::unpacked("model", &[SHIPPED_MODEL]).join(SHIPPED_MODEL.0)).clone()
}

/// The screener to use: the detector in `model`, or the calibrated surrogate when `None`.
pub fn load_or_surrogate(model: Option<&Path>) -> Result<Box<dyn Screener>, ScreenerError> {
    Ok(match model {
        Some(path) => Box::new(OnnxScreener::load(path, DetectorOptions::default())?),
        None => Box::new(kestrel_core::surrogate::CalibratedSurrogate::embedded()),
    })
}

/// A [`Screener`] backed by an ONNX detector and the renderer.
pub struct OnnxScreener {
    detector: Detector,
    /// For each of the model's classes, the defect class it scores (by name), if any.
    class_map: Vec<Option<usize>>,
    /// Side of the rendered element images (the detector's input size).
    size: u32,
    name: String,
}

/// Which of Kestrel's defect classes each of a model's classes scores, matched by name (any
/// order, case-insensitive; extra classes map to none). An error names the model's classes and
/// those of Kestrel's it lacks: pairing by index would read a foreign model's `person` as a crack.
pub fn defect_classes(names: &[String]) -> Result<Vec<Option<usize>>, String> {
    let class_map: Vec<Option<usize>> =
        names.iter().map(|n| DefectClass::ALL.iter().position(|c| c.name().eq_ignore_ascii_case(n.trim()))).collect();
    let missing: Vec<&str> =
        DefectClass::ALL.iter().filter(|c| !class_map.contains(&Some(c.index()))).map(|c| c.name()).collect();
    if missing.is_empty() { Ok(class_map) } else { Err(format!("classes are {names:?}; missing {missing:?}")) }
}

impl OnnxScreener {
    /// Loads a detector. Its classes are matched to Kestrel's four defect classes by name (any
    /// order, case-insensitive; extra classes are ignored); each of the four must be there.
    pub fn load(path: &Path, options: DetectorOptions) -> Result<OnnxScreener, ScreenerError> {
        let detector = Detector::load(path, options)?;
        let class_map = defect_classes(detector.names())
            .map_err(|reason| ScreenerError::Model { path: path.to_path_buf(), reason })?;
        let (h, w) = detector.input_size();
        let name = format!("onnx:{}", path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default());
        Ok(OnnxScreener { detector, class_map, size: h.min(w) as u32, name })
    }

    /// Per-class scores of one rendered image.
    pub fn score_image(&mut self, rgb: &[u8], size: u32) -> Result<ClassScores, ScreenerError> {
        let dets = self.detector.detect(rgb, size as usize, size as usize)?;
        let mut scores: ClassScores = [0.0; DefectClass::COUNT];
        for d in dets {
            if let Some(&Some(k)) = self.class_map.get(d.class) {
                scores[k] = scores[k].max(f64::from(d.score));
            }
        }
        Ok(scores)
    }

    /// Renders one element as shot and scores it.
    pub fn score_element<R: RngCore + ?Sized>(
        &mut self,
        e: &ElementInView,
        rng: &mut R,
    ) -> Result<ClassScores, ScreenerError> {
        let scene = Scene::for_element(e.task, e.element, e.defect.as_ref());
        let img = render::render(&scene, &Shot { quality: e.quality, view_local: e.view_local }, self.size, rng);
        self.score_image(&img.rgb, img.size)
    }
}

impl Screener for OnnxScreener {
    fn name(&self) -> &str {
        &self.name
    }

    fn screen(&mut self, frame: &[ElementInView], rng: &mut ScreeningRng, out: &mut Vec<ClassScores>) {
        out.clear();
        for e in frame {
            match self.score_element(e, rng) {
                Ok(s) => out.push(s),
                Err(err) => {
                    // The model loaded and checked its input at start, so this is a runtime fault;
                    // an element we could not screen reads as nothing detected, and says so.
                    tracing::error!(task = e.task, element = e.element, "screening failed: {err}");
                    out.push([0.0; DefectClass::COUNT]);
                }
            }
        }
    }
}
