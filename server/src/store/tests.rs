//! The store's own tests, and what the crate's other tests share: a fresh database holding one
//! `small` mission, id `m`.
//!
//! A mission resumed from an older snapshot replays the steps since: the store drops what the
//! crashed run stored for them, so the replayed steps' batches are stored, not ignored (issue 14:
//! with `--snapshot-every` > 1, 29 of 39 batches acknowledged for replayed steps were dropped).

use kestrel_core::env::{FineStatus, FineTaskReport};

use super::{DetectionRow, NewMission, Store};

/// A store in a fresh folder named after `name`, with mission `m` (the `small` preset, seed 1).
pub(crate) async fn store_with_a_mission(name: &str) -> Store {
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

fn rows(quality: f64) -> Vec<DetectionRow> {
    (0..5).map(|element| DetectionRow { task: 0, element, quality, scores: [0.1, 0.2, 0.3, 0.4] }).collect()
}

#[tokio::test]
async fn a_rewound_mission_stores_the_replayed_steps_batches() {
    let store = store_with_a_mission("rewind").await;
    // The crashed run stored steps 0..5, each one image of UAV 0, and raised fine tasks 0 and 1.
    let crashed = rows(0.25);
    let task = |id, element| FineTaskReport {
        id,
        task: 0,
        element,
        priority: 0.9,
        status: FineStatus::Queued,
        deadline: 150,
        views_done: 0,
        detector: 0,
        cooperators: vec![],
        views: vec![],
        offered_by: None,
    };
    for step in 0..5 {
        let fine = [task(0, 7), task(1, 8)];
        let fine: &[FineTaskReport] = if step == 4 { &fine } else { &[] };
        store.commit_step("m", step + 1, "{}", None, &[(step, 0, crashed.as_slice())], &[], fine, &[]).await.unwrap();
    }
    // Its last snapshot was taken with 3 steps done and one fine task: steps 3 and 4 are replayed.
    assert_eq!(store.rewind("m", 3, 1).await.unwrap(), 10);
    let fine = store.fine_tasks("m").await.unwrap();
    assert_eq!(fine.len(), 1, "a task the replayed run has not raised is gone");
    let replayed = rows(0.75);
    for step in 3..5 {
        store.commit_step("m", step + 1, "{}", None, &[(step, 0, replayed.as_slice())], &[], &[], &[]).await.unwrap();
    }
    let stored = store.detections("m", None, 0, 1000).await.unwrap();
    assert_eq!(stored.len(), 25, "each image once");
    // A task point's detections, and none of a task point that has none.
    let first = stored[0].task;
    let of_first = store.detections("m", Some(first), 0, 1000).await.unwrap();
    assert_eq!(of_first.len(), stored.iter().filter(|d| d.task == first).count());
    assert!(of_first.iter().all(|d| d.task == first));
    assert!(store.detections("m", Some(999), 0, 1000).await.unwrap().is_empty());
    for d in &stored {
        let want = if d.step >= 3 { 0.75 } else { 0.25 };
        assert_eq!(d.quality, want, "step {}: the replayed run's screening, not the crashed run's", d.step);
    }
    assert_eq!(store.mission("m").await.unwrap().unwrap().detections, 25, "the count follows the rows");
}
