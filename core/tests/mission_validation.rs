//! Bad mission files give one clear error that names the field; nothing panics.

use kestrel_core::{MissionSpec, Preset};
use proptest::prelude::*;
use serde_json::{Value, json};

fn valid() -> Value {
    serde_json::to_value(Preset::Small.generate(3)).unwrap()
}

/// Applies `edit` to a valid mission and returns the field the error names.
fn error_field(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = valid();
    edit(&mut v);
    match MissionSpec::from_json(&v.to_string()) {
        Ok(_) => panic!("the edited mission was accepted"),
        Err(e) => {
            assert!(!e.reason.is_empty());
            e.field
        }
    }
}

#[test]
fn presets_round_trip_through_json_and_validate() {
    for p in Preset::ALL {
        let spec = p.generate(11);
        let text = serde_json::to_string(&spec).unwrap();
        assert_eq!(MissionSpec::from_json(&text).unwrap(), spec);
    }
}

/// An edit that breaks one field.
type Edit = Box<dyn FnOnce(&mut Value)>;

#[test]
fn each_bad_field_is_named() {
    let cases: Vec<(&str, Edit)> = vec![
        ("task_points[2].radius", Box::new(|v| v["task_points"][2]["radius"] = json!(-1.0))),
        ("task_points[0].center.x", Box::new(|v| v["task_points"][0]["center"][0] = json!(1e9))),
        ("uavs[1].start.z", Box::new(|v| v["uavs"][1]["start"][2] = json!(-5.0))),
        ("uavs", Box::new(|v| v["uavs"] = json!([]))),
        // A task point whose sphere encloses the base, where U0 is.
        ("task_points[1].center", Box::new(|v| v["task_points"][1]["center"] = v["base"].clone())),
        ("origin.lat_deg", Box::new(|v| v["origin"] = json!({ "lat_deg": 91.0, "lon_deg": 8.5, "alt_m": 400.0 }))),
        ("screening.threshold_low", Box::new(|v| v["screening"]["threshold_low"] = json!(1.5))),
        ("screening.threshold_high", Box::new(|v| v["screening"]["threshold_high"] = json!(-0.1))),
        ("task_points[0].bands", Box::new(|v| v["task_points"][0]["bands"] = json!(0))),
        ("task_points[0].sectors", Box::new(|v| v["task_points"][0]["sectors"] = json!(0))),
        (
            "task_points[1].bands",
            Box::new(|v| {
                v["task_points"][1]["bands"] = json!(200);
                v["task_points"][1]["sectors"] = json!(200);
            }),
        ),
        ("task_points[0].key[0]", Box::new(|v| v["task_points"][0]["key"][0] = json!([99, 0]))),
        ("uavs[0].camera.focal_max", Box::new(|v| v["uavs"][0]["camera"]["focal_max"] = json!(1.0))),
        ("uavs[0].energy", Box::new(|v| v["uavs"][0]["energy"] = json!(0.0))),
        (
            "wind.speed_20ft",
            Box::new(|v| v["wind"] = json!({ "speed_20ft": -1.0, "direction_deg": 0.0, "position_lag": 1.0 })),
        ),
        (
            "wind.position_lag",
            Box::new(|v| v["wind"] = json!({ "speed_20ft": 3.0, "direction_deg": 0.0, "position_lag": 1e9 })),
        ),
        (
            "uavs[0].camera.blur.pixel_footprint",
            Box::new(|v| v["uavs"][0]["camera"]["blur"] = json!({ "exposure": 0.001, "pixel_footprint": 0.0 })),
        ),
        (
            "uavs[2].camera.blur.exposure",
            Box::new(|v| v["uavs"][2]["camera"]["blur"] = json!({ "exposure": 5.0, "pixel_footprint": 0.002 })),
        ),
        ("bandwidth.total", Box::new(|v| v["bandwidth"]["total"] = json!(0.0))),
        ("fine.quality_threshold", Box::new(|v| v["fine"]["quality_threshold"] = json!(2.0))),
        ("fine.views_required", Box::new(|v| v["fine"]["views_required"] = json!(0))),
        ("horizon", Box::new(|v| v["horizon"] = json!(0))),
        ("name", Box::new(|v| v["name"] = json!("ok\n2026-12-17T00:00:00Z INFO forged line"))),
        ("name", Box::new(|v| v["name"] = json!("x".repeat(201)))),
        ("name", Box::new(|v| v["name"] = json!("site \u{202E}1 tsil"))),
        ("name", Box::new(|v| v["name"] = json!("\u{2066}isolated"))),
        (
            "task_points",
            Box::new(|v| {
                // 30 points of 100 x 100 elements: every grid is allowed, their 300,000 in all are not.
                let mut t = v["task_points"][0].clone();
                t["bands"] = json!(100);
                t["sectors"] = json!(100);
                v["task_points"] = json!(vec![t; 30]);
            }),
        ),
        ("time_step", Box::new(|v| v["time_step"] = json!(0.0))),
        ("weights", Box::new(|v| v["weights"]["major"] = json!(0.1))),
        ("uavs[1].start", Box::new(|v| v["uavs"][1]["start"] = v["uavs"][0]["start"].clone())),
        ("task_points[1].center", Box::new(|v| v["task_points"][1]["center"] = v["task_points"][0]["center"].clone())),
        // Shape errors come from the parser, still with the path.
        ("task_points[0].radius", Box::new(|v| v["task_points"][0]["radius"] = json!("ten"))),
        (
            "uavs[0].camera",
            Box::new(|v| {
                v["uavs"][0]["camera"].as_object_mut().unwrap().remove("max_range");
            }),
        ),
        (
            "task_points[0].defects[0].class",
            Box::new(|v| {
                v["task_points"][0]["defects"] = json!([{ "element": [1, 1], "class": "rust" }]);
            }),
        ),
        ("space", Box::new(|v| v["space"]["colour"] = json!("blue"))),
    ];
    for (field, edit) in cases {
        let got = error_field(edit);
        assert!(got.starts_with(field), "expected an error at {field}, got one at {got}");
    }
}

#[test]
fn nan_and_infinity_are_refused() {
    // JSON has no NaN literal; a number too large to represent parses as infinity.
    let f = error_field(|v| v["base"][0] = json!(1e308 * 10.0));
    assert!(f.starts_with("base"), "{f}");
    let mut spec = Preset::Small.generate(1);
    spec.task_points[0].center.x = f64::NAN;
    assert_eq!(spec.validate().unwrap_err().field, "task_points[0].center.x");
    spec = Preset::Small.generate(1);
    spec.uavs[0].max_speed = f64::INFINITY;
    assert_eq!(spec.validate().unwrap_err().field, "uavs[0].max_speed");
}

#[test]
fn the_error_message_says_field_and_reason() {
    let mut v = valid();
    v["task_points"][2]["radius"] = json!(-1.0);
    let e = MissionSpec::from_json(&v.to_string()).unwrap_err();
    assert_eq!(e.to_string(), "task_points[2].radius: must be > 0, got -1");
}

proptest! {
    #[test]
    fn arbitrary_edits_never_panic(path in 0usize..64, value in prop_oneof![
        Just(json!(null)), Just(json!(-1)), Just(json!(0)), Just(json!(1e300)), Just(json!("x")),
        Just(json!([])), Just(json!({})), Just(json!([1, 2])), Just(json!(4294967296u64)),
    ]) {
        let mut v = valid();
        // Walk to the path-th leaf in a fixed order and replace it.
        let mut leaves = Vec::new();
        fn collect(v: &Value, at: String, out: &mut Vec<String>) {
            match v {
                Value::Object(m) => m.iter().for_each(|(k, c)| collect(c, format!("{at}/{k}"), out)),
                Value::Array(a) => a.iter().enumerate().for_each(|(i, c)| collect(c, format!("{at}/{i}"), out)),
                _ => out.push(at),
            }
        }
        collect(&v, String::new(), &mut leaves);
        let at = leaves[path % leaves.len()].clone();
        if let Some(slot) = v.pointer_mut(&at) {
            *slot = value;
        }
        let _ = MissionSpec::from_json(&v.to_string());
    }

    #[test]
    fn garbage_never_panics(text in "\\PC{0,200}") {
        prop_assert!(MissionSpec::from_json(&text).is_err());
    }
}
