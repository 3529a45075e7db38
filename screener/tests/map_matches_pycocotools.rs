//! Our mAP equals pycocotools' on the same detections (fixture from
//! `screener/train/make_map_fixture.py`).

use kestrel_screener::map::{self, CocoBox};

#[derive(serde::Deserialize)]
struct Expected {
    map50: f64,
    map50_95: f64,
    ap50: Vec<f64>,
    ap50_95: Vec<f64>,
}

#[derive(serde::Deserialize)]
struct Fixture {
    classes: usize,
    ground_truth: Vec<CocoBox>,
    detections: Vec<CocoBox>,
    expected: Expected,
}

#[test]
fn map_equals_pycocotools_to_1e_4() {
    let text = include_str!("fixtures/coco_map.json");
    let f: Fixture = serde_json::from_str(text).expect("fixture parses");
    let r = map::evaluate(&f.ground_truth, &f.detections, f.classes, 100, 0.25);
    assert!((r.map50 - f.expected.map50).abs() < 1e-4, "mAP@0.5 {} vs pycocotools {}", r.map50, f.expected.map50);
    assert!(
        (r.map50_95 - f.expected.map50_95).abs() < 1e-4,
        "mAP@0.5:0.95 {} vs pycocotools {}",
        r.map50_95,
        f.expected.map50_95
    );
    for c in 0..f.classes {
        let (a, b) = (r.ap50[c].unwrap_or(-1.0), r.ap50_95[c].unwrap_or(-1.0));
        assert!((a - f.expected.ap50[c]).abs() < 1e-4, "class {c} AP50 {a} vs {}", f.expected.ap50[c]);
        assert!((b - f.expected.ap50_95[c]).abs() < 1e-4, "class {c} AP {b} vs {}", f.expected.ap50_95[c]);
    }
}
