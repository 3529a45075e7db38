//! Registered workers.

use super::*;

impl Store {
    /// Registers a worker of `token_id`, forgetting the token's oldest beyond `keep` (their
    /// sessions, if any are open, go on; a reconnect asks them to register again). Returns how
    /// many were forgotten.
    pub async fn insert_worker(
        &self,
        id: &str,
        name: &str,
        capabilities_json: &str,
        token_id: &str,
        keep: u32,
    ) -> Result<u64> {
        on_backend!(self, pool, d, DB => {
            let mut tx = begin!(pool, d);
            sqlx::query(d.sql("INSERT INTO workers (id, name, capabilities_json, token_id) VALUES (?, ?, ?, ?)"))
                .bind(id)
                .bind(name)
                .bind(capabilities_json)
                .bind(token_id)
                .execute(&mut *tx)
                .await?;
            let forgotten = sqlx::query(d.sql(
                "DELETE FROM workers WHERE token_id = ? AND id NOT IN \
                 (SELECT id FROM workers WHERE token_id = ? ORDER BY registered_at DESC, id DESC LIMIT ?)",
            ))
            .bind(token_id)
            .bind(token_id)
            .bind(i64::from(keep))
            .execute(&mut *tx)
            .await?
            .rows_affected();
            tx.commit().await?;
            Ok(forgotten)
        })
    }

    /// A registered worker: its capabilities and the token it belongs to.
    pub async fn worker(&self, id: &str) -> Result<Option<WorkerRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql("SELECT capabilities_json, token_id FROM workers WHERE id = ?"))
                .bind(id)
                .fetch_optional(pool)
                .await?)
        })
    }
}
