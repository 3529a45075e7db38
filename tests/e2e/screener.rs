//! The screener from outside: the data set on disk, `kestrel screener eval` on it, the ONNX
//! screener inside `kestrel eval`, and the errors a user meets with a bad model or runtime.

use std::process::Output;

use crate::harness::{kestrel, temp_dir};

fn run(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut cmd = kestrel();
    cmd.args(args);
    for (k, v) in envs {
        cmd.env(k, v);
    }
    cmd.output().expect("run kestrel")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn dataset_is_yolo_layout_and_screener_eval_scores_it() {
    let dir = temp_dir("dataset");
    let data = dir.join("ds");
    let o = run(&["dataset", "--out", data.to_str().unwrap(), "--images", "20", "--seed", "9"], &[]);
    assert!(o.status.success(), "{}", text(&o));
    let yaml = std::fs::read_to_string(data.join("data.yaml")).unwrap();
    assert!(yaml.contains("names: [crack, corrosion, loosening, deformation]") && yaml.contains("nc: 4"), "{yaml}");
    let count = |p: &str| std::fs::read_dir(data.join(p)).unwrap().count();
    assert_eq!((count("images/train"), count("images/val")), (16, 4));
    assert_eq!((count("labels/train"), count("labels/val")), (16, 4));
    let mut boxes = 0;
    for e in std::fs::read_dir(data.join("labels/train")).unwrap() {
        for line in std::fs::read_to_string(e.unwrap().path()).unwrap().lines() {
            let v: Vec<f64> = line.split_whitespace().map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 5, "{line}");
            assert!(v[0] == v[0].round() && (0.0..4.0).contains(&v[0]), "{line}");
            assert!(v[1..].iter().all(|x| (0.0..=1.0).contains(x)), "{line}");
            boxes += 1;
        }
    }
    assert!(boxes > 10, "only {boxes} boxes in 16 images");

    let o = run(&["screener", "eval", "--data", data.to_str().unwrap(), "--split", "all"], &[]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    let map50: f64 = out
        .lines()
        .find_map(|l| l.strip_prefix("mAP@0.5 ").map(|v| v.trim().parse().unwrap()))
        .unwrap_or_else(|| panic!("no mAP@0.5 line in {out}"));
    assert!(map50 > 0.5, "the shipped model scores {map50} mAP@0.5 on fresh renders:\n{out}");

    // A missing runtime is a clear error naming how to fix it, not a panic.
    let o = run(
        &["screener", "eval", "--data", data.to_str().unwrap()],
        &[("ORT_DYLIB_PATH", "/nonexistent/libonnxruntime.so")],
    );
    let out = text(&o);
    assert!(!o.status.success() && out.contains("ORT_DYLIB_PATH=/nonexistent") && !out.contains("panicked"), "{out}");
    // So is a data folder without images.
    let o = run(&["screener", "eval", "--data", dir.join("nothing").to_str().unwrap()], &[]);
    assert!(!o.status.success() && text(&o).contains("--data"), "{}", text(&o));
    // And a model whose classes are not Kestrel's: refused by name, not paired by index.
    let fixtures = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../screener/tests/fixtures");
    let foreign = dir.join("foreign.onnx");
    std::fs::copy(fixtures.join("kestrelnet-256-nometa.onnx"), &foreign).unwrap();
    std::fs::write(
        dir.join("foreign.json"),
        r#"{"names": ["person", "bicycle", "car", "crack"], "imgsz": [256, 256]}"#,
    )
    .unwrap();
    let o = run(&["screener", "eval", "--data", data.to_str().unwrap(), "--model", foreign.to_str().unwrap()], &[]);
    let out = text(&o);
    assert!(!o.status.success(), "{out}");
    assert!(out.contains("--model") && out.contains("missing") && out.contains("corrosion"), "{out}");
}

#[test]
fn eval_with_the_onnx_screener_runs_a_mission_to_its_end() {
    let dir = temp_dir("eval-onnx");
    let o = run(
        &[
            "eval",
            "--scenario",
            "small",
            "--episodes",
            "1",
            "--screener",
            "onnx",
            "--quiet",
            "--out",
            dir.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("eval.json")).unwrap()).unwrap();
    assert_eq!(report["screener"], "onnx:kestrelnet-256.onnx");
    assert!(report["episodes"][0]["steps"].as_u64().unwrap() > 0);
}

#[test]
fn bad_screener_choices_are_refused_by_name() {
    let dir = temp_dir("bad-screener");
    let o = run(
        &["eval", "--scenario", "small", "--episodes", "1", "--screener", "yolo", "--out", dir.to_str().unwrap()],
        &[],
    );
    assert!(!o.status.success() && text(&o).contains("--screener"), "{}", text(&o));
    let o =
        run(&["worker", "--server", "http://127.0.0.1:1", "--screener", "onnx", "--model", "/nonexistent/m.onnx"], &[]);
    let out = text(&o);
    assert!(!o.status.success() && out.contains("/nonexistent/m.onnx") && out.contains("no such file"), "{out}");
}
