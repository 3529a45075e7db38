//! The on-board screener (section 3.3): image in, per-class defect confidences out.
//!
//! # Layout
//!
//! - [`render`]: the synthetic camera, a surface patch with planted defects degraded by image quality.
//! - [`dataset`]: the YOLO-format data set written from the renderer.
//! - [`runtime`]: finds (or fetches, once) the ONNX Runtime library `ort` loads.
//! - [`detector`]: an ONNX YOLO model: letterbox, inference, decoding, NMS.
//! - `decode`: the YOLOv5 and YOLOv8 output layouts and NMS, pure functions.
//! - [`map`]: mAP@0.5 and mAP@0.5:0.95 as pycocotools computes them, per-class precision and recall.
//! - [`calibrate`]: measures the detector for the surrogate table in `kestrel_core::surrogate`.
//! - [`evidence`]: an element of a screened image re-drawn as screened, with its boxes and a caption, as PNG.
//! - [`onnx_screener`]: the real [`kestrel_core::screening::Screener`]: render each element, detect, score.

pub mod calibrate;
pub mod dataset;
mod decode;
pub mod detector;
pub mod evidence;
pub mod map;
pub mod onnx_screener;
pub mod render;
pub mod runtime;

use std::path::PathBuf;

/// What can go wrong in the screener.
#[derive(Debug, thiserror::Error)]
pub enum ScreenerError {
    /// ONNX Runtime could not be found, fetched, loaded or run.
    #[error("ONNX Runtime: {0}")]
    Runtime(String),
    /// The model file is missing or unusable.
    #[error("model {path}: {reason}")]
    Model {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// An input did not fit the model.
    #[error("input: {0}")]
    Input(String),
}
