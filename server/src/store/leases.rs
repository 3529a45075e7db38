//! Replicas and mission leases: who flies which mission, renewed while it lives.

use super::*;

impl Store {
    /// Records replica `id` as alive now, reachable by workers at `grpc_url`.
    pub async fn register_replica(&self, id: &str, grpc_url: &str) -> Result<()> {
        on_backend!(self, pool, d, DB => {
            sqlx::query(d.sql(
                "INSERT INTO replicas (id, grpc_url, heartbeat_ms) VALUES (?, ?, {now_ms})
                 ON CONFLICT (id) DO UPDATE SET grpc_url = excluded.grpc_url, heartbeat_ms = excluded.heartbeat_ms",
            ))
            .bind(id)
            .bind(grpc_url)
            .execute(pool)
            .await?;
            Ok(())
        })
    }

    /// Replica `replica` is alive: records its heartbeat and renews its lease on each mission of
    /// `flying` (`(mission, token)`: the runners it has), each only if the lease is still that
    /// token's and the mission still runs. Returns the missions it still holds; a mission of
    /// `flying` not among them was taken over, or ended, elsewhere. A lease this replica holds but
    /// flies nothing under is not renewed, so it lapses and is taken over.
    pub async fn renew_leases(
        &self,
        replica: &str,
        flying: &[(String, i64)],
    ) -> Result<std::collections::HashSet<String>> {
        on_backend!(self, pool, d, DB => {
            // One transaction: on SQLite one write lock and one sync a round, not one per mission.
            let mut tx = begin!(pool, d);
            sqlx::query(d.sql("UPDATE replicas SET heartbeat_ms = {now_ms} WHERE id = ?")).bind(replica).execute(&mut *tx).await?;
            let mut held = std::collections::HashSet::with_capacity(flying.len());
            for (mission, token) in flying {
                let renewed = sqlx::query(d.sql(
                    "UPDATE mission_leases SET expires_ms = {now_ms} + ? WHERE mission_id = ? AND owner = ? AND token = ?
                     AND mission_id IN (SELECT id FROM missions WHERE status = 'running')",
                ))
                .bind(self.lease_ms)
                .bind(mission)
                .bind(replica)
                .bind(token)
                .execute(&mut *tx)
                .await?
                .rows_affected();
                if renewed == 1 {
                    held.insert(mission.clone());
                }
            }
            tx.commit().await?;
            Ok(held)
        })
    }

    /// The replicas heard from within `within`, in id order: `(id, gRPC address)`, leaving out
    /// those that advertise no address.
    pub async fn live_replicas(&self, within: Duration) -> Result<Vec<(String, String)>> {
        on_backend!(self, pool, d, DB => {
            let rows = sqlx::query(d.sql(
                "SELECT id, grpc_url FROM replicas WHERE heartbeat_ms > {now_ms} - ? AND grpc_url <> '' ORDER BY id",
            ))
            .bind(within.as_millis() as i64)
            .fetch_all(pool)
            .await?;
            Ok(rows.iter().map(|r| (r.get::<String, _>(0), r.get::<String, _>(1))).collect())
        })
    }

    /// Takes over running missions whose lease has expired (and, with `own`, those whose lease
    /// is `replica`'s own, as a restarted replica does), at most `limit`: each lease passes to
    /// `replica` with its token one higher, which fences the previous owner out. Rows another
    /// replica is claiming at the same moment are skipped, not waited for.
    pub async fn claim_missions(&self, replica: &str, own: bool, limit: i64) -> Result<Vec<(String, Fence)>> {
        on_backend!(self, pool, d, DB => {
            let mut tx = begin!(pool, d);
            // Missions from before leases existed get an expired one.
            sqlx::query(d.sql(
                "INSERT INTO mission_leases (mission_id, owner, token, expires_ms)
                 SELECT id, '', 0, 0 FROM missions WHERE status = 'running'
                 AND id NOT IN (SELECT mission_id FROM mission_leases) ON CONFLICT DO NOTHING",
            ))
            .execute(&mut *tx)
            .await?;
            let ids: Vec<String> = sqlx::query(d.sql(
                "SELECT mission_id FROM mission_leases WHERE (expires_ms < {now_ms} OR (?1 AND owner = ?2))
                 AND mission_id IN (SELECT id FROM missions WHERE status = 'running')
                 ORDER BY mission_id LIMIT ?3 {skip_locked}",
            ))
            .bind(own)
            .bind(replica)
            .bind(limit)
            .fetch_all(&mut *tx)
            .await?
            .iter()
            .map(|r| r.get(0))
            .collect();
            let mut claimed = Vec::with_capacity(ids.len());
            for id in ids {
                let token: i64 = sqlx::query(d.sql(
                    "UPDATE mission_leases SET owner = ?, token = token + 1, expires_ms = {now_ms} + ? WHERE mission_id = ? RETURNING token",
                ))
                .bind(replica)
                .bind(self.lease_ms)
                .bind(&id)
                .fetch_one(&mut *tx)
                .await?
                .get(0);
                claimed.push((id, Fence { replica: replica.to_string(), token }));
            }
            tx.commit().await?;
            Ok(claimed)
        })
    }

    /// Cancels a running mission that another replica flies: takes its lease (fencing the owner
    /// out, whose runner stops at its next commit) and records the end, in one transaction.
    /// False if it was not running.
    pub async fn cancel_elsewhere(&self, id: &str, replica: &str) -> Result<bool> {
        on_backend!(self, pool, d, DB => {
            let mut tx = begin!(pool, d);
            let done = sqlx::query(d.sql("UPDATE missions SET status = 'cancelled' WHERE id = ? AND status = 'running'"))
                .bind(id)
                .execute(&mut *tx)
                .await?
                .rows_affected();
            if done == 1 {
                sqlx::query(d.sql("UPDATE mission_leases SET owner = ?, token = token + 1 WHERE mission_id = ?"))
                    .bind(replica)
                    .bind(id)
                    .execute(&mut *tx)
                    .await?;
            }
            tx.commit().await?;
            Ok(done == 1)
        })
    }
}
