//! The missions as last committed, served from memory: a mission's row is kept once read, and
//! its runner publishes the row again after every step it commits and at its end (the only
//! writers of a mission row after its creation, with resumption, which publishes too). `GET /missions/{id}` and `GetMission` read here, so dashboards polling a
//! mission do not queue behind the runners' writes on SQLite.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use crate::store::{MissionRecord, Store, StoreError};

/// Most ended missions kept; past it, one is dropped (and read again when asked for).
const MAX_ENDED: usize = 4096;

/// Mission rows by id.
#[derive(Debug, Default)]
pub(crate) struct MissionCache {
    /// The latest row of each mission held.
    rows: Mutex<HashMap<String, Arc<MissionRecord>>>,
}

impl MissionCache {
    fn rows(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<MissionRecord>>> {
        self.rows.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A runner committed: `record` is the mission's row now.
    pub(crate) fn publish(&self, record: MissionRecord) {
        let mut rows = self.rows();
        if rows.len() >= MAX_ENDED && !rows.contains_key(&record.id) {
            let ended = rows.iter().find(|(_, r)| r.status.is_terminal()).map(|(id, _)| id.clone());
            if let Some(id) = ended {
                rows.remove(&id);
            }
        }
        rows.insert(record.id.clone(), Arc::new(record));
    }

    /// Reads the row of mission `id` from the store and publishes it (a runner calls this after
    /// each commit and at its end).
    pub(crate) async fn refresh(&self, store: &Store, id: &str) -> Result<(), StoreError> {
        if let Some(record) = store.mission(id).await? {
            self.publish(record);
        }
        Ok(())
    }

    /// A runner here stopped flying mission `id` without ending it (another replica took it
    /// over): its row is read from the store from now on.
    pub(crate) fn forget(&self, id: &str) {
        self.rows().remove(id);
    }

    /// Mission `id`: from memory when held, else from the store, and kept if it has ended (a
    /// running mission read from the store is flown by another replica, whose commits this one
    /// does not see).
    pub(crate) async fn get(&self, store: &Store, id: &str) -> Result<Option<Arc<MissionRecord>>, StoreError> {
        if let Some(r) = self.rows().get(id) {
            return Ok(Some(r.clone()));
        }
        let Some(record) = store.mission(id).await? else { return Ok(None) };
        let record = Arc::new(record);
        let mut rows = self.rows();
        if rows.len() < MAX_ENDED && record.status.is_terminal() {
            // A runner may have published a newer row meanwhile: keep that one.
            return Ok(Some(rows.entry(id.to_string()).or_insert(record).clone()));
        }
        Ok(Some(record))
    }
}

#[cfg(test)]
mod tests {
    //! The missions' rows in memory (`mission_cache.rs`): read once, then served from memory until the
    //! runner publishes a newer one; what is served is what was committed.

    use super::MissionCache;

    #[tokio::test]
    async fn a_mission_row_is_served_from_memory_until_a_commit_publishes_the_next() {
        let store = crate::store::tests::store_with_a_mission("views").await;
        let views = MissionCache::default();
        assert!(views.get(&store, "nope").await.unwrap().is_none());
        views.refresh(&store, "m").await.unwrap();
        assert_eq!(views.get(&store, "m").await.unwrap().unwrap().step, 0);

        store.commit_step(&crate::store::tests::fence(), "m", 1, "{}", None, &[], &[], &[], &[], &[]).await.unwrap();
        // Not yet published: the row read before is served, not a new SQLite read.
        assert_eq!(views.get(&store, "m").await.unwrap().unwrap().step, 0);
        views.refresh(&store, "m").await.unwrap();
        assert_eq!(views.get(&store, "m").await.unwrap().unwrap().step, 1);

        store
            .finish_mission(&crate::store::tests::fence(), "m", crate::store::MissionStatus::Completed, "{}", None)
            .await
            .unwrap();
        views.refresh(&store, "m").await.unwrap();
        let done = views.get(&store, "m").await.unwrap().unwrap();
        assert_eq!((done.status, done.step), (crate::store::MissionStatus::Completed, 1));
    }
}
