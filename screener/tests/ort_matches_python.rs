//! The Rust detector's raw outputs equal Python onnxruntime's on the same input tensor (to 1e-5),
//! for the shipped FP32 and INT8 models (`screener/train/make_ort_fixture.py`). FP32 against the
//! committed fixture; INT8 against Python onnxruntime run here, in a virtual environment under
//! target/ made on first use, because ONNX Runtime's integer kernels differ between CPUs.

use std::path::{Path, PathBuf};
use std::process::Command;

use kestrel_screener::detector::{Detector, DetectorOptions, letterbox};

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

/// Pinned Python packages of the live reference.
const REQUIREMENTS: &str = "tests/ort-python-requirements.txt";

/// A folder holding `make_ort_fixture.py`'s outputs computed on this machine by Python
/// onnxruntime, from a virtual environment created (once per requirements) under target/.
fn python_reference() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let venv = tmp.join("ort-python-venv");
    let marker = venv.join(".installed");
    let want = std::fs::read_to_string(manifest.join(REQUIREMENTS)).expect("requirements");
    if std::fs::read_to_string(&marker).ok().as_deref() != Some(want.as_str()) {
        let ok = Command::new("python3").args(["-m", "venv"]).arg(&venv).status().expect("python3 -m venv").success();
        assert!(ok, "could not create {}", venv.display());
        let ok = Command::new(venv.join("bin/pip"))
            .args(["install", "--quiet", "--disable-pip-version-check", "-r"])
            .arg(manifest.join(REQUIREMENTS))
            .status()
            .expect("pip")
            .success();
        assert!(ok, "pip install -r {REQUIREMENTS} failed");
        std::fs::write(&marker, want).expect("marker");
    }
    let out = tmp.join(format!("ort-reference-{}", std::process::id()));
    std::fs::create_dir_all(&out).expect("reference folder");
    let run = Command::new(venv.join("bin/python"))
        .arg(manifest.join("train/make_ort_fixture.py"))
        .arg(&out)
        .output()
        .expect("python");
    assert!(run.status.success(), "make_ort_fixture.py: {}", String::from_utf8_lossy(&run.stderr));
    out
}

/// Compare `model`'s raw outputs with the reference outputs in `reference` (a folder laid out
/// as tests/fixtures: `ort_outputs.json` and the raw files it names).
fn check(model: &str, reference: &Path) {
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(reference.join("ort_outputs.json")).expect("reference outputs"))
            .expect("json");
    let entry = &meta["outputs"][model];
    let want_shape: Vec<i64> = entry["shape"].as_array().expect("shape").iter().filter_map(|v| v.as_i64()).collect();
    let bytes = std::fs::read(reference.join(entry["file"].as_str().expect("file"))).expect("output file");
    let want: Vec<f32> = bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();

    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models").join(model);
    let mut det = Detector::load(&path, DetectorOptions::default()).expect("model loads");
    let (w, h, rgb) = kestrel_screener::dataset::read_png(&fixture("sample.png")).expect("sample image");
    let (ih, iw) = det.input_size();
    let mut input = Vec::new();
    letterbox(&rgb, w as usize, h as usize, iw, ih, &mut input);
    let (shape, got) = det.run_raw(&input).expect("inference");
    assert_eq!(shape, want_shape);
    let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    // Box coordinates are in pixels (up to 256), scores in [0, 1]: compare relative to magnitude.
    let worst_rel = got.iter().zip(&want).map(|(a, b)| (a - b).abs() / b.abs().max(1.0)).fold(0.0f32, f32::max);
    assert!(worst_rel <= 1e-5, "{model}: largest difference {worst} (relative {worst_rel})");
}

#[test]
fn fp32_outputs_equal_python_onnxruntime() {
    check("kestrelnet-256.onnx", &fixture(""));
}

#[test]
fn int8_outputs_equal_python_onnxruntime() {
    let reference = python_reference();
    check("kestrelnet-256-int8.onnx", &reference);
    std::fs::remove_dir_all(reference).ok();
}

#[test]
fn a_missing_or_corrupt_model_is_a_clear_error() {
    let missing =
        Detector::load(Path::new("/nonexistent/model.onnx"), DetectorOptions::default()).err().expect("error");
    assert!(missing.to_string().contains("no such file"), "{missing}");
    let dir = std::env::temp_dir().join(format!("kestrel-corrupt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let bad = dir.join("bad.onnx");
    std::fs::write(&bad, b"not an onnx model").expect("write");
    let err = Detector::load(&bad, DetectorOptions::default()).err().expect("error");
    assert!(err.to_string().contains("bad.onnx") && err.to_string().contains("not a loadable ONNX model"), "{err}");
}

#[test]
fn a_wrong_input_size_is_a_clear_error() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/kestrelnet-256.onnx");
    let mut det = Detector::load(&path, DetectorOptions::default()).expect("model loads");
    let err = det.run_raw(&[0.0; 10]).expect_err("error").to_string();
    assert!(err.contains("1x3x256x256"), "{err}");
    let err = det.detect(&[0; 5], 2, 2).expect_err("error").to_string();
    assert!(err.contains("12 RGB bytes"), "{err}");
}

#[test]
fn a_yolov5_layout_export_gives_the_same_detections() {
    // The same network exported as [1, N, 5 + nc] with objectness 1 (export.py --layout v5):
    // the layout is told from the shape and decoding must agree with the YOLOv8 reading.
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let (w, h, rgb) = kestrel_screener::dataset::read_png(&fixture("sample.png")).expect("sample image");
    let mut v8 = Detector::load(&models.join("kestrelnet-256.onnx"), DetectorOptions::default()).expect("v8");
    let mut v5 = Detector::load(&fixture("kestrelnet-256-v5.onnx"), DetectorOptions::default()).expect("v5");
    let a = v8.detect(&rgb, w as usize, h as usize).expect("v8 detects");
    let b = v5.detect(&rgb, w as usize, h as usize).expect("v5 detects");
    assert!(!a.is_empty());
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.class, y.class);
        assert!(
            (x.score - y.score).abs() < 1e-5 && (x.x0 - y.x0).abs() < 1e-3 && (x.y1 - y.y1).abs() < 1e-3,
            "{x:?} vs {y:?}"
        );
    }
}

#[test]
fn class_names_come_from_a_sidecar_when_the_model_has_no_metadata() {
    // The shipped model with its metadata stripped, beside `<model>.json` naming the classes.
    let with_sidecar = fixture("kestrelnet-256-nometa.onnx");
    let det = Detector::load(&with_sidecar, DetectorOptions::default()).expect("loads");
    assert_eq!(det.names(), ["crack", "corrosion", "loosening", "deformation"]);
    assert_eq!(det.input_size(), (256, 256));
    // Without metadata or sidecar the classes are unnamed, and the screener says which it misses.
    let dir = std::env::temp_dir().join(format!("kestrel-nometa-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let bare = dir.join("bare.onnx");
    std::fs::copy(&with_sidecar, &bare).expect("copy");
    let det = Detector::load(&bare, DetectorOptions::default()).expect("loads");
    assert_eq!(det.names(), ["class0", "class1", "class2", "class3"]);
    let err = kestrel_screener::onnx_screener::OnnxScreener::load(&bare, DetectorOptions::default())
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(err.contains("missing") && err.contains("crack"), "{err}");
}
