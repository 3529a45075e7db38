//! The store's own tests, and what the crate's other tests share: a fresh database holding one
//! `small` mission, id `m`, whose lease [`fence`] holds.
//!
//! A mission resumed from an older snapshot replays the steps since: the store drops what the
//! crashed run stored for them, so the replayed steps' batches are stored, not ignored.
//!
//! Every test here runs on SQLite, and on PostgreSQL too when `KESTREL_TEST_POSTGRES` names a
//! server (`.ci/run` starts one; each test gets a database of its own).

use std::time::Duration;

use kestrel_core::env::{FineStatus, FineTaskReport};

use super::{Database, DetectionRow, Fence, NewMission, NotQueued, Store, StoreError};

/// The lease that [`store_with_a_mission`] gives replica `test` on mission `m`.
pub(crate) fn fence() -> Fence {
    Fence { replica: "test".into(), token: 1 }
}

/// A fresh, empty PostgreSQL database on the server `KESTREL_TEST_POSTGRES` names, or `None`
/// without one; its URL.
pub(crate) async fn fresh_postgres(name: &str) -> Option<String> {
    let admin = std::env::var("KESTREL_TEST_POSTGRES").ok()?;
    let db = format!("k_{name}_{}", uuid::Uuid::new_v4().simple());
    let mut conn = <sqlx::PgConnection as sqlx::Connection>::connect(&admin).await.expect("KESTREL_TEST_POSTGRES");
    sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE {db}")))
        .execute(&mut conn)
        .await
        .expect("create database");
    let base = admin.rsplit_once('/').map_or(admin.as_str(), |(base, _)| base);
    Some(format!("{base}/{db}"))
}

/// Fresh databases to run a test on: a SQLite file in a folder named after `name`, and a
/// PostgreSQL database when there is a server to test against.
pub(crate) async fn fresh_databases(name: &str) -> Vec<Database> {
    let dir = std::env::temp_dir().join(format!("kestrel-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut out = vec![Database::Sqlite(dir.join("k.db"))];
    out.extend(fresh_postgres(name).await.map(Database::Postgres));
    out
}

/// Mission `m` (the `small` preset, seed 1) in `store`, leased to replica `test`.
async fn insert_m(store: &Store) {
    let spec = kestrel_core::Preset::Small.generate(1);
    let env = kestrel_core::Environment::new(spec.clone(), Default::default()).unwrap();
    let elements: Vec<_> = env.element_reports().collect();
    let uavs: Vec<_> = env.uav_reports().collect();
    let new = NewMission {
        id: "m",
        name: "m",
        spec_json: "{}",
        seed: 1,
        policy: kestrel_core::policy_name::PolicyName::default(),
        lockstep: false,
        horizon: 10,
        metrics_json: "{}",
        idempotency_key: None,
        owner: None,
    };
    assert_eq!(store.insert_mission(&new, &spec, &elements, &uavs, "test").await.unwrap().unwrap(), fence());
}

/// A SQLite store in a fresh folder named after `name`, with mission `m`.
pub(crate) async fn store_with_a_mission(name: &str) -> Store {
    let store = Store::open(&fresh_databases(name).await[0], Duration::from_secs(3)).await.unwrap();
    insert_m(&store).await;
    store
}

/// Each engine's store with mission `m`, its lease lasting `lease`.
async fn stores_with_a_mission(name: &str, lease: Duration) -> Vec<Store> {
    let mut out = Vec::new();
    for db in fresh_databases(name).await {
        let store = Store::open(&db, lease).await.unwrap();
        insert_m(&store).await;
        out.push(store);
    }
    out
}

fn rows(quality: f64) -> Vec<DetectionRow> {
    (0..5).map(|element| DetectionRow { task: 0, element, quality, scores: [0.1, 0.2, 0.3, 0.4] }).collect()
}

#[tokio::test]
async fn a_rewound_mission_stores_the_replayed_steps_batches() {
    for store in stores_with_a_mission("rewind", Duration::from_secs(3)).await {
        rewound_mission_stores_the_replayed_steps_batches(&store).await;
    }
}

async fn rewound_mission_stores_the_replayed_steps_batches(store: &Store) {
    let f = fence();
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
    let shot = |step, x| kestrel_core::env::ShotReport {
        uav: 0,
        step,
        position: kestrel_core::Vec3::new(x, 2.0, 30.0),
        aim: kestrel_core::Vec3::new(0.0, 0.0, 20.0),
        fine: step % 2 == 1,
        elements: 5,
    };
    for step in 0..5 {
        let fine = [task(0, 7), task(1, 8)];
        let fine: &[FineTaskReport] = if step == 4 { &fine } else { &[] };
        let shots = [shot(step, 1.0)];
        store
            .commit_step(&f, "m", step + 1, "{}", None, &[(step, 0, crashed.as_slice())], &[], fine, &[], &shots)
            .await
            .unwrap();
    }
    // Its last snapshot was taken with 3 steps done and one fine task: steps 3 and 4 are replayed.
    assert_eq!(store.rewind(&f, "m", 3, 1).await.unwrap(), 10);
    let fine = store.fine_tasks("m").await.unwrap();
    assert_eq!(fine.len(), 1, "a task the replayed run has not raised is gone");
    let replayed = rows(0.75);
    for step in 3..5 {
        store
            .commit_step(
                &f,
                "m",
                step + 1,
                "{}",
                None,
                &[(step, 0, replayed.as_slice())],
                &[],
                &[],
                &[],
                &[shot(step, 9.0)],
            )
            .await
            .unwrap();
    }
    // The shots too: the crashed run's first three, then the replayed run's, each step once.
    let shots = store.shots("m").await.unwrap();
    let got: Vec<(i64, f64, bool)> = shots.iter().map(|s| (s.step, s.x, s.fine)).collect();
    assert_eq!(got, [(0, 1.0, false), (1, 1.0, true), (2, 1.0, false), (3, 9.0, true), (4, 9.0, false)]);
    assert!(shots.iter().all(|s| s.uav == 0 && s.z == 30.0 && s.aim_z == 20.0 && s.elements == 5));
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
    // An element's coarse evidence is its best survey image, not a close one that scored higher;
    // a close image only for an element no survey image saw. Step 5 is a close (fine) shot.
    let sharp = [
        DetectionRow { task: 0, element: 0, quality: 0.9, scores: [0.95, 0.0, 0.0, 0.0] },
        DetectionRow { task: 0, element: 6, quality: 0.9, scores: [0.6, 0.0, 0.0, 0.0] },
    ];
    store
        .commit_step(&f, "m", 6, "{}", None, &[(5, 0, sharp.as_slice())], &[], &[], &[], &[shot(5, 9.0)])
        .await
        .unwrap();
    let best = store.best_detection("m", 0, 0).await.unwrap().unwrap();
    assert!(best.step % 2 == 0 && best.step < 5, "a survey image's detection, not step {}'s", best.step);
    assert_eq!(store.best_detection("m", 0, 6).await.unwrap().unwrap().step, 5);
    assert!(store.best_detection("m", 0, 9).await.unwrap().is_none());
}

#[tokio::test]
async fn a_replica_that_lost_its_lease_commits_nothing() {
    for store in stores_with_a_mission("fence", Duration::from_millis(300)).await {
        let engine = store.engine();
        let first = fence();
        store.commit_step(&first, "m", 1, "{}", None, &[], &[], &[], &[], &[]).await.unwrap();
        // While the lease is live nobody else can take it, and its owner's renewal keeps it.
        assert!(store.claim_missions("other", false, 10).await.unwrap().is_empty(), "{engine}");
        let flying = [("m".to_string(), 1)];
        assert!(store.renew_leases("test", &flying).await.unwrap().contains("m"), "{engine}");
        // A lease held without a runner under it is not renewed (nothing flies it).
        assert!(store.renew_leases("test", &[]).await.unwrap().is_empty(), "{engine}");
        tokio::time::sleep(Duration::from_millis(400)).await;
        let taken = store.claim_missions("other", false, 10).await.unwrap();
        assert_eq!(taken, vec![("m".to_string(), Fence { replica: "other".into(), token: 2 })], "{engine}");
        // The old owner's step, snapshot and end are all refused, and change nothing.
        let rows = rows(0.5);
        let stale =
            store.commit_step(&first, "m", 2, "{}", Some("{}"), &[(1, 0, rows.as_slice())], &[], &[], &[], &[]).await;
        assert!(matches!(stale, Err(StoreError::Fenced { .. })), "{engine}: {stale:?}");
        let end = store.finish_mission(&first, "m", super::MissionStatus::Completed, "{}", None).await;
        assert!(matches!(end, Err(StoreError::Fenced { .. })), "{engine}: {end:?}");
        assert!(matches!(store.rewind(&first, "m", 0, 0).await, Err(StoreError::Fenced { .. })), "{engine}");
        let m = store.mission("m").await.unwrap().unwrap();
        assert_eq!((m.step, m.detections, m.status), (1, 0, super::MissionStatus::Running), "{engine}");
        assert!(store.renew_leases("test", &flying).await.unwrap().is_empty(), "{engine}: the old owner holds nothing");
        // The new owner commits.
        store
            .commit_step(&taken[0].1, "m", 2, "{}", None, &[(1, 0, rows.as_slice())], &[], &[], &[], &[])
            .await
            .unwrap();
        assert_eq!(store.mission("m").await.unwrap().unwrap().detections, 5, "{engine}");
        // A restarted replica takes its own live leases back at once (and fences its old self).
        let back = store.claim_missions("other", true, 10).await.unwrap();
        assert_eq!(back[0].1.token, 3, "{engine}");
        assert!(matches!(
            store.commit_step(&taken[0].1, "m", 3, "{}", None, &[], &[], &[], &[], &[]).await,
            Err(StoreError::Fenced { .. })
        ));
    }
}

#[tokio::test]
async fn a_queued_job_is_claimed_once() {
    for db in fresh_databases("jobs").await {
        let store = Store::open(&db, Duration::from_secs(3)).await.unwrap();
        let engine = store.engine();
        store.insert_job("j1", super::JobKind::Eval, "{}", None, None).await.unwrap().unwrap();
        store.insert_job("j2", super::JobKind::Eval, "{}", None, None).await.unwrap().unwrap();
        let (a, b, c) =
            tokio::join!(store.claim_job("r1", "w1"), store.claim_job("r2", "w2"), store.claim_job("r1", "w3"));
        let mut got: Vec<String> = [a, b, c].into_iter().filter_map(|j| j.unwrap()).map(|j| j.id).collect();
        got.sort();
        assert_eq!(got, ["j1", "j2"], "{engine}: each job once, and the third claim finds none");
        // Jobs of a replica that never heartbeats go back to the queue.
        store.register_replica("r1", "http://r1").await.unwrap();
        let requeued = store.requeue_orphaned_jobs(Duration::from_secs(60)).await.unwrap();
        let left: Vec<String> = store.jobs_running_on("r1").await.unwrap().into_iter().map(|j| j.id).collect();
        assert_eq!((requeued as usize, left.len()), (2 - left.len(), left.len()), "{engine}");
        assert!(store.jobs_running_on("r2").await.unwrap().is_empty(), "{engine}");
    }
}

#[tokio::test]
async fn an_idempotency_key_is_its_tokens_own_and_a_race_for_it_queues_one_job() {
    for db in fresh_databases("keys").await {
        let store = Store::open(&db, Duration::from_secs(3)).await.unwrap();
        let engine = store.engine();
        let (a, b) = (Some(("tok-a", 10)), Some(("tok-b", 10)));
        // Two first uses at once: one queues, the other finds it (on PostgreSQL through the
        // unique index, since both may look before either inserts).
        let (one, two) = tokio::join!(
            store.insert_job("j1", super::JobKind::Eval, "{}", a, Some("k")),
            store.insert_job("j2", super::JobKind::Eval, "{}", a, Some("k"))
        );
        let mut answers = [one.unwrap(), two.unwrap()];
        answers.sort_by_key(|r| r.is_err());
        let earlier = match &answers {
            [Ok(()), Err(NotQueued::Earlier { id, same_request: true })] => id.clone(),
            other => panic!("{engine}: {other:?}"),
        };
        assert!(earlier == "j1" || earlier == "j2", "{engine}");
        assert_eq!(
            store.insert_job("j3", super::JobKind::Eval, "{\"x\":1}", a, Some("k")).await.unwrap(),
            Err(NotQueued::Earlier { id: earlier, same_request: false }),
            "{engine}"
        );
        assert_eq!(store.insert_job("j4", super::JobKind::Eval, "{}", b, Some("k")).await.unwrap(), Ok(()), "{engine}");
    }
}

#[test]
fn a_database_is_named_by_its_url_and_shown_without_its_password() {
    assert_eq!("k.db".parse::<Database>().unwrap(), Database::Sqlite("k.db".into()));
    assert_eq!("sqlite:///tmp/k.db".parse::<Database>().unwrap(), Database::Sqlite("/tmp/k.db".into()));
    let pg: Database = "postgres://u:secret@h:5432/k?sslmode=disable&password=other".parse().unwrap();
    assert!(matches!(pg, Database::Postgres(_)));
    assert_eq!(pg.to_string(), "postgres://u:***@h:5432/k?sslmode=disable&password=***");
    let at_in_query: Database = "postgres://h:5432/k?application_name=a@b&password=x&password=y".parse().unwrap();
    assert_eq!(at_in_query.to_string(), "postgres://h:5432/k?application_name=a@b&password=***&password=***");
    let at_in_password: Database = "postgres://u:p@ss@h/k".parse().unwrap();
    assert_eq!(at_in_password.to_string(), "postgres://u:***@h/k");
    // No scheme separator before the '@': shown as given, without a panic.
    assert!(!"postgres:u:p@h/k?sslrootcert=file:///x".parse::<Database>().unwrap().to_string().is_empty());
    // A typo after the scheme is PostgreSQL's to refuse, not a SQLite file of that name.
    assert!(matches!("postgres:/h/k".parse::<Database>().unwrap(), Database::Postgres(_)));
}

#[tokio::test]
async fn registrations_past_a_tokens_cap_forget_its_oldest_workers_and_no_one_elses() {
    for db in fresh_databases("workers_cap").await {
        let store = Store::open(&db, Duration::from_secs(3)).await.unwrap();
        let engine = store.engine();
        for token in ["tok-a", "tok-b"] {
            store.insert_token(token, token, crate::role::Role::Worker, "hash", None).await.unwrap();
        }
        store.insert_worker("b-0", "other", "{}", "tok-b", 3).await.unwrap();
        let mut forgotten = Vec::new();
        for i in 0..6 {
            forgotten.push(store.insert_worker(&format!("a-{i}"), "w", "{}", "tok-a", 3).await.unwrap());
            // registered_at has millisecond resolution: keep the order of age unambiguous.
            tokio::time::sleep(Duration::from_millis(3)).await;
        }
        assert_eq!(forgotten, [0, 0, 0, 1, 1, 1], "{engine}");
        for i in 0..6 {
            let kept = store.worker(&format!("a-{i}")).await.unwrap().is_some();
            assert_eq!(kept, i >= 3, "{engine}: worker a-{i}");
        }
        assert!(store.worker("b-0").await.unwrap().is_some(), "{engine}: another token's worker was forgotten");
    }
}
