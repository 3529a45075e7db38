//! A YOLO detector in an ONNX file, run by ONNX Runtime through `ort`: letterbox
//! pre-processing, either output layout (see `crate::decode`), NMS, boxes mapped back to the
//! original image.
//!
//! Class names and input size come from the model's metadata (`names`, `imgsz`, as Ultralytics
//! and our exporter write them), else from a sidecar `<model>.json` (`{"names": [...],
//! "imgsz": [h, w]}`), else from the input's static shape (names then default to `class0...`).

use std::path::Path;

use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use ort::value::TensorRef;

use crate::ScreenerError;
use crate::decode::{self, Detection, Layout};

/// How a detector runs and filters.
#[derive(Clone, Copy, Debug)]
pub struct DetectorOptions {
    /// ONNX Runtime intra-op threads (1 on a UAV's companion computer).
    pub intra_threads: usize,
    /// Lowest confidence kept.
    pub conf: f32,
    /// NMS IoU threshold.
    pub iou: f32,
    /// Most detections kept per image.
    pub max_det: usize,
}

impl Default for DetectorOptions {
    fn default() -> Self {
        DetectorOptions { intra_threads: 1, conf: 0.001, iou: 0.6, max_det: 100 }
    }
}

/// A loaded model and its run options.
pub struct Detector {
    session: Session,
    input_name: String,
    /// Input height and width in pixels.
    input_hw: (usize, usize),
    /// Class names, in output order.
    names: Vec<String>,
    layout: Option<Layout>,
    options: DetectorOptions,
    /// Reused input buffer (NCHW f32).
    input: Vec<f32>,
}

/// What the model says about itself, from metadata or sidecar.
#[derive(Default, serde::Deserialize)]
struct ModelInfo {
    names: Option<Vec<String>>,
    imgsz: Option<Vec<usize>>,
}

/// Parses Ultralytics' `names` metadata (`{0: 'crack', 1: 'rust'}`) or a JSON list.
fn parse_names(text: &str) -> Option<Vec<String>> {
    if let Ok(list) = serde_json::from_str::<Vec<String>>(text) {
        return Some(list);
    }
    let inner = text.trim().strip_prefix('{')?.strip_suffix('}')?;
    let mut pairs: Vec<(usize, String)> = Vec::new();
    for part in inner.split(',') {
        let (k, v) = part.split_once(':')?;
        let v = v.trim().trim_matches(|c| c == '\'' || c == '"');
        pairs.push((k.trim().parse().ok()?, v.to_string()));
    }
    pairs.sort();
    pairs.iter().enumerate().all(|(i, (k, _))| i == *k).then(|| pairs.into_iter().map(|(_, v)| v).collect())
}

fn parse_imgsz(text: &str) -> Option<Vec<usize>> {
    serde_json::from_str::<Vec<usize>>(text).ok().or_else(|| text.trim().parse::<usize>().ok().map(|s| vec![s, s]))
}

impl Detector {
    /// Loads `path`. Errors name the file and what is wrong with it.
    pub fn load(path: &Path, options: DetectorOptions) -> Result<Detector, ScreenerError> {
        let bad = |reason: String| ScreenerError::Model { path: path.to_path_buf(), reason };
        if !path.is_file() {
            return Err(bad("no such file".into()));
        }
        let env = crate::runtime::environment()?;
        let opt = |e: &dyn std::fmt::Display| ScreenerError::Runtime(format!("session options: {e}"));
        let session = Session::builder(env)
            .map_err(|e| opt(&e))?
            .with_optimization_level(GraphOptimizationLevel::Level3)
            .map_err(|e| opt(&e))?
            .with_intra_threads(options.intra_threads.max(1))
            .map_err(|e| opt(&e))?
            .with_inter_threads(1)
            .map_err(|e| opt(&e))?
            .commit_from_file(path)
            .map_err(|e| bad(format!("not a loadable ONNX model: {e}")))?;
        if session.inputs().len() != 1 || session.outputs().is_empty() {
            return Err(bad(format!(
                "expected one image input and an output, found {} inputs and {} outputs",
                session.inputs().len(),
                session.outputs().len()
            )));
        }
        let input = &session.inputs()[0];
        let input_name = input.name().to_string();
        let shape: Vec<i64> = input.dtype().tensor_shape().map(|s| s.iter().copied().collect()).unwrap_or_default();
        if shape.len() != 4 || (shape[1] != 3 && shape[1] != -1) {
            return Err(bad(format!("input '{input_name}' must be NCHW with 3 channels, has shape {shape:?}")));
        }
        let mut info = ModelInfo::default();
        if let Ok(meta) = session.metadata() {
            info.names = meta.custom("names").and_then(|t| parse_names(t.as_ref()));
            info.imgsz = meta.custom("imgsz").and_then(|t| parse_imgsz(t.as_ref()));
        }
        let sidecar = path.with_extension("json");
        if (info.names.is_none() || info.imgsz.is_none()) && sidecar.is_file() {
            let text = std::fs::read_to_string(&sidecar).map_err(|e| bad(format!("{}: {e}", sidecar.display())))?;
            let side: ModelInfo =
                serde_json::from_str(&text).map_err(|e| bad(format!("{}: {e}", sidecar.display())))?;
            info.names = info.names.or(side.names);
            info.imgsz = info.imgsz.or(side.imgsz);
        }
        let input_hw = if shape[2] > 0 && shape[3] > 0 {
            (shape[2] as usize, shape[3] as usize)
        } else {
            match info.imgsz.as_deref() {
                Some([h, w]) => (*h, *w),
                Some([s]) => (*s, *s),
                _ => return Err(bad("dynamic input size and no imgsz in metadata or sidecar".into())),
            }
        };
        let out_shape: Option<Vec<i64>> =
            session.outputs()[0].dtype().tensor_shape().map(|s| s.iter().copied().collect());
        let layout = match out_shape {
            Some(s) if s.iter().all(|&d| d > 0) => {
                Some(Layout::from_shape(&s, info.names.as_ref().map(Vec::len)).map_err(bad)?)
            }
            _ => None,
        };
        let names = match (info.names, layout) {
            (Some(n), _) => n,
            (None, Some(l)) => (0..l.classes()).map(|i| format!("class{i}")).collect(),
            (None, None) => return Err(bad("dynamic output shape and no class names in metadata or sidecar".into())),
        };
        Ok(Detector { session, input_name, input_hw, names, layout, options, input: Vec::new() })
    }

    /// Class names in output order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Input (height, width).
    pub fn input_size(&self) -> (usize, usize) {
        self.input_hw
    }

    /// Runs the network on a ready NCHW tensor; returns the first output's shape and data.
    pub fn run_raw(&mut self, tensor: &[f32]) -> Result<(Vec<i64>, Vec<f32>), ScreenerError> {
        let (h, w) = self.input_hw;
        if tensor.len() != 3 * h * w {
            return Err(ScreenerError::Input(format!(
                "tensor has {} values, the model takes 1x3x{h}x{w}",
                tensor.len()
            )));
        }
        let run = |e: ort::Error| ScreenerError::Runtime(format!("inference: {e}"));
        let input = TensorRef::from_array_view(([1usize, 3, h, w], tensor)).map_err(run)?;
        let outputs = self.session.run(ort::inputs![self.input_name.as_str() => input]).map_err(run)?;
        let (shape, data) = outputs[0].try_extract_tensor::<f32>().map_err(run)?;
        Ok((shape.iter().copied().collect(), data.to_vec()))
    }

    /// Detects defects in an RGB image (`width`×`height`, interleaved bytes). Boxes are in the
    /// image's own pixels.
    pub fn detect(&mut self, rgb: &[u8], width: usize, height: usize) -> Result<Vec<Detection>, ScreenerError> {
        if rgb.len() != width * height * 3 || width == 0 || height == 0 {
            return Err(ScreenerError::Input(format!(
                "image of {width}x{height} needs {} RGB bytes, got {}",
                width * height * 3,
                rgb.len()
            )));
        }
        let (h, w) = self.input_hw;
        let mut input = std::mem::take(&mut self.input);
        let lb = letterbox(rgb, width, height, w, h, &mut input);
        let result = self.run_raw(&input);
        self.input = input;
        let (shape, data) = result?;
        let layout = match self.layout {
            Some(l) => l,
            None => Layout::from_shape(&shape, Some(self.names.len())).map_err(ScreenerError::Input)?,
        };
        let dets =
            decode::nms(decode::candidates(layout, &data, self.options.conf), self.options.iou, self.options.max_det);
        Ok(dets
            .into_iter()
            .map(|d| Detection {
                x0: ((d.x0 - lb.pad_x) / lb.scale).clamp(0.0, width as f32),
                y0: ((d.y0 - lb.pad_y) / lb.scale).clamp(0.0, height as f32),
                x1: ((d.x1 - lb.pad_x) / lb.scale).clamp(0.0, width as f32),
                y1: ((d.y1 - lb.pad_y) / lb.scale).clamp(0.0, height as f32),
                ..d
            })
            .collect())
    }
}

/// Where the image landed in the network input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Letterbox {
    /// Resize factor applied to the image.
    pub scale: f32,
    /// Left padding in input pixels.
    pub pad_x: f32,
    /// Top padding in input pixels.
    pub pad_y: f32,
}

/// Letterbox pre-processing as YOLO exporters expect it: keep the aspect ratio, resize
/// (bilinear) to fit `dst_w`×`dst_h`, centre, pad with grey 114, scale to [0, 1], NCHW.
pub fn letterbox(rgb: &[u8], w: usize, h: usize, dst_w: usize, dst_h: usize, out: &mut Vec<f32>) -> Letterbox {
    let scale = (dst_w as f32 / w as f32).min(dst_h as f32 / h as f32);
    let (nw, nh) = (((w as f32 * scale).round() as usize).max(1), ((h as f32 * scale).round() as usize).max(1));
    let (px, py) = ((dst_w - nw.min(dst_w)) / 2, (dst_h - nh.min(dst_h)) / 2);
    out.clear();
    out.resize(3 * dst_w * dst_h, 114.0 / 255.0);
    let plane = dst_w * dst_h;
    let identity = nw == w && nh == h;
    for y in 0..nh.min(dst_h) {
        let fy = ((y as f32 + 0.5) * h as f32 / nh as f32 - 0.5).clamp(0.0, (h - 1) as f32);
        let (y0, ty) = (fy.floor() as usize, fy - fy.floor());
        let y1 = (y0 + 1).min(h - 1);
        for x in 0..nw.min(dst_w) {
            let o = (y + py) * dst_w + x + px;
            if identity {
                let i = (y * w + x) * 3;
                for c in 0..3 {
                    out[c * plane + o] = f32::from(rgb[i + c]) / 255.0;
                }
                continue;
            }
            let fx = ((x as f32 + 0.5) * w as f32 / nw as f32 - 0.5).clamp(0.0, (w - 1) as f32);
            let (x0, tx) = (fx.floor() as usize, fx - fx.floor());
            let x1 = (x0 + 1).min(w - 1);
            for c in 0..3 {
                let p = |xx: usize, yy: usize| f32::from(rgb[(yy * w + xx) * 3 + c]);
                let top = p(x0, y0) + (p(x1, y0) - p(x0, y0)) * tx;
                let bottom = p(x0, y1) + (p(x1, y1) - p(x0, y1)) * tx;
                out[c * plane + o] = (top + (bottom - top) * ty) / 255.0;
            }
        }
    }
    Letterbox { scale, pad_x: px as f32, pad_y: py as f32 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ultralytics_and_json_names_parse() {
        assert_eq!(parse_names("{0: 'crack', 1: 'corrosion'}"), Some(vec!["crack".into(), "corrosion".into()]));
        assert_eq!(parse_names("[\"a\", \"b\"]"), Some(vec!["a".into(), "b".into()]));
        assert_eq!(parse_names("{0: 'a', 2: 'b'}"), None);
        assert_eq!(parse_imgsz("[256, 320]"), Some(vec![256, 320]));
        assert_eq!(parse_imgsz("640"), Some(vec![640, 640]));
    }

    #[test]
    fn letterbox_centres_a_wide_image_and_maps_back() {
        let (w, h) = (200, 100);
        let rgb = vec![255u8; w * h * 3];
        let mut out = Vec::new();
        let lb = letterbox(&rgb, w, h, 256, 256, &mut out);
        assert_eq!(lb.scale, 1.28);
        assert_eq!((lb.pad_x, lb.pad_y), (0.0, 64.0));
        // Padding rows are grey, the image rows white.
        assert!((out[0] - 114.0 / 255.0).abs() < 1e-6);
        assert!((out[128 * 256 + 10] - 1.0).abs() < 1e-6);
        assert_eq!(out.len(), 3 * 256 * 256);
    }
}
