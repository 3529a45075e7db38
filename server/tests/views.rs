//! The missions' rows in memory (`views.rs`): read once, then served from memory until the
//! runner publishes a newer one; what is served is what was committed.

use kestrel_server::store::{NewMission, Store};
use kestrel_server::views::MissionViews;

#[tokio::test]
async fn a_mission_row_is_served_from_memory_until_a_commit_publishes_the_next() {
    let dir = std::env::temp_dir().join(format!("kestrel-views-{}", std::process::id()));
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
    let views = MissionViews::default();
    assert!(views.get(&store, "nope").await.unwrap().is_none());
    assert_eq!(views.get(&store, "m").await.unwrap().unwrap().step, 0);

    store.commit_step("m", 1, "{}", None, &[], &[], &[], &[]).await.unwrap();
    // Not yet published: the row read before is served, not a new SQLite read.
    assert_eq!(views.get(&store, "m").await.unwrap().unwrap().step, 0);
    views.refresh(&store, "m").await.unwrap();
    assert_eq!(views.get(&store, "m").await.unwrap().unwrap().step, 1);

    store.finish_mission("m", "completed", "{}", None).await.unwrap();
    views.refresh(&store, "m").await.unwrap();
    let done = views.get(&store, "m").await.unwrap().unwrap();
    assert_eq!((done.status.as_str(), done.step), ("completed", 1));
}
