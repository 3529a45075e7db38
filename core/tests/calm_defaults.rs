//! The paper's world stays the paper's: with no wind, no blur and no occlusion (every preset but
//! `paper-hard`), every rule-based method ends every episode with exactly the metrics it had
//! before those difficulties were modelled. `data/calm_metrics.json` was written by this test on
//! the commit before them (`KESTREL_BLESS_CALM=1 cargo test -p kestrel-core --test calm_defaults`).

use kestrel_core::Preset;
use kestrel_core::eval::{self, Method, Scenario};
use kestrel_core::surrogate::CalibratedSurrogate;

/// The pinned metrics, one JSON document per (preset, method): each episode's metrics.
const PINNED: &str = include_str!("data/calm_metrics.json");
/// The held-out seed each preset is flown on.
const SEED: u64 = 1000;

fn fly_all() -> serde_json::Value {
    let mut out = serde_json::Map::new();
    for preset in [Preset::Small, Preset::Medium, Preset::PaperDefault] {
        for method in Method::ALL {
            let screener = Box::new(CalibratedSurrogate::embedded());
            let report =
                eval::evaluate(&Scenario::Preset(preset), method, 1, SEED, screener, ()).expect("valid preset");
            let key = format!("{}/{}", preset.name(), method.name());
            out.insert(key, serde_json::to_value(&report.episodes).expect("metrics serialise"));
        }
    }
    serde_json::Value::Object(out)
}

#[test]
fn at_their_defaults_every_preset_flies_bit_for_bit_as_before_the_difficulties() {
    let now = fly_all();
    if std::env::var_os("KESTREL_BLESS_CALM").is_some() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/calm_metrics.json");
        std::fs::write(path, serde_json::to_string_pretty(&now).expect("json") + "\n")
            .expect("write the pinned metrics");
        return;
    }
    // Compared as text: serde_json writes each f64 so that it reads back to the same bits.
    let text = serde_json::to_string_pretty(&now).expect("json") + "\n";
    if text != PINNED {
        let pinned: serde_json::Value = serde_json::from_str(PINNED).expect("pinned metrics are JSON");
        let differs: Vec<&String> = now
            .as_object()
            .expect("an object")
            .iter()
            .filter(|(key, value)| pinned.get(key.as_str()) != Some(value))
            .map(|(key, _)| key)
            .collect();
        panic!("metrics differ from their pinned values: {differs:?}");
    }
}
