//! Single-frame latency of the screener, one intra-op thread, FP32 and INT8, beside a
//! YOLOv8n-architecture reference at the same input size, run by the same ONNX Runtime in the
//! same process. Prints medians and ratios to the reference.
//!
//! `cargo bench -p kestrel-screener --bench latency` (the reference models come from
//! `screener/train/reference.py`, see docs/benchmarks.md).

use std::path::{Path, PathBuf};
use std::time::Instant;

use kestrel_screener::detector::{Detector, DetectorOptions, letterbox};
use kestrel_screener::render::{self, Scene, Shot};
use rand::SeedableRng;

const RUNS: usize = 300;

fn median_and_p90(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[v.len() * 9 / 10])
}

fn time_model(path: &Path, input: &[f32]) -> Option<(f64, f64)> {
    let mut det = match Detector::load(path, DetectorOptions { intra_threads: 1, ..Default::default() }) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("skipping {}: {e}", path.display());
            return None;
        }
    };
    for _ in 0..30 {
        if let Err(e) = det.run_raw(input) {
            eprintln!("skipping {}: {e}", path.display());
            return None;
        }
    }
    let mut times = Vec::with_capacity(RUNS);
    for _ in 0..RUNS {
        let t = Instant::now();
        det.run_raw(input).ok()?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Some(median_and_p90(times))
}

fn main() {
    let models = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let scene = Scene::random(&mut rng, &[(kestrel_core::defect::DefectClass::Crack, 0.5)]);
    let img = render::render(&scene, &Shot::head_on(0.9), 256, &mut rng);
    // Rendering as a worker renders: a fresh scene per element (a fifth clean, the rest with
    // one defect of each class in turn), shot at qualities 0.5..1.0, noise from the per-image
    // SplitMix64 the screeners draw from.
    let scenes: Vec<Scene> = (0..60)
        .map(|k| {
            let defect = [(kestrel_core::defect::DefectClass::ALL[k % 5 % 4], 0.5)];
            Scene::random(&mut rng, if k % 5 == 4 { &[] } else { &defect })
        })
        .collect();
    let mut renders = Vec::with_capacity(RUNS);
    for r in 0..RUNS {
        let quality = 0.5 + 0.05 * (r % 11) as f64;
        let mut noise = kestrel_core::screening::ScreeningRng::new(r as u64);
        let t = Instant::now();
        let out = render::render(&scenes[r % scenes.len()], &Shot::head_on(quality), 256, &mut noise);
        renders.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(out);
    }
    let (render_ms, render_p90) = median_and_p90(renders);
    let mut input = Vec::new();
    letterbox(&img.rgb, 256, 256, 256, 256, &mut input);

    let rows = [
        ("YOLOv8n-arch reference FP32", models.join("reference/yolov8n-arch-256.onnx")),
        ("YOLOv8n-arch reference INT8", models.join("reference/yolov8n-arch-256-int8.onnx")),
        ("KestrelNet FP32", models.join("kestrelnet-256.onnx")),
        ("KestrelNet INT8 (QDQ u8/s8)", models.join("kestrelnet-256-int8.onnx")),
        ("KestrelNet INT8 (QDQ s8/s8)", models.join("reference/kestrelnet-256-int8-s8s8.onnx")),
    ];
    let mut results = Vec::new();
    for (name, path) in &rows {
        if let Some(r) = time_model(path, &input) {
            results.push((*name, r));
        }
    }
    let reference = results.iter().find(|(n, _)| n.ends_with("reference FP32")).map(|(_, r)| r.0);
    println!("single frame 1x3x256x256, 1 intra-op thread, {RUNS} runs after 30 warm-up");
    println!("{:<30} {:>10} {:>10} {:>14}", "model", "median ms", "p90 ms", "vs ref FP32");
    for (name, (med, p90)) in &results {
        let ratio = reference.map_or("-".to_string(), |r| format!("{:.3}", med / r));
        println!("{name:<30} {med:>10.3} {p90:>10.3} {ratio:>14}");
    }
    let fp32 = results.iter().find(|(n, _)| *n == "KestrelNet FP32").map(|(_, r)| r.0);
    let vs = fp32.map_or("-".to_string(), |d| format!("{:.2}", render_ms / d));
    println!(
        "rendering one 256x256 element: median {render_ms:.3} ms, p90 {render_p90:.3} ms ({RUNS} renders); render / KestrelNet FP32 detect: {vs}"
    );
}
