//! What the store tests share: a fresh database holding one `small` mission, id `m`.

use kestrel_server::store::{NewMission, Store};

/// A store in a fresh folder named after `name`, with mission `m` (the `small` preset, seed 1).
pub async fn store_with_a_mission(name: &str) -> Store {
    let dir = std::env::temp_dir().join(format!("kestrel-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let store = Store::open(&dir.join("k.db")).await.unwrap();
    let spec = kestrel_core::Preset::Small.generate(1);
    let env = kestrel_core::Environment::new(spec.clone(), Default::default()).unwrap();
    let elements: Vec<_> = env.element_reports().collect();
    let uavs: Vec<_> = env.uav_reports().collect();
    let new = NewMission {
        id: "m",
        name: "m",
        spec_json: "{}",
        seed: 1,
        policy: "greedy-fine",
        lockstep: false,
        horizon: 10,
        metrics_json: "{}",
        idempotency_key: None,
        owner: None,
    };
    store.insert_mission(&new, &spec, &elements, &uavs).await.unwrap().unwrap();
    store
}
