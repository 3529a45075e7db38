//! The missions' rows in memory (`views.rs`): read once, then served from memory until the
//! runner publishes a newer one; what is served is what was committed.

mod common;

use kestrel_server::views::MissionViews;

#[tokio::test]
async fn a_mission_row_is_served_from_memory_until_a_commit_publishes_the_next() {
    let store = common::store_with_a_mission("views").await;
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
