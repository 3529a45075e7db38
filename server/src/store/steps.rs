//! A step's commit, in one fenced transaction, and the rewind of a resumed mission.

use super::*;

impl Store {
    /// Commits one step under `fence`: the mission's progress, the snapshot to resume from (when
    /// one is due), and every element, fine task and UAV that changed, all or nothing, and only
    /// if this replica still holds the mission's lease ([`StoreError::Fenced`] otherwise).
    /// The step's detection batches (`(step, uav, rows)`) go in the same transaction: one
    /// durable commit for the whole step, after which every batch can be acknowledged.
    #[allow(clippy::too_many_arguments)]
    pub async fn commit_step(
        &self,
        fence: &Fence,
        id: &str,
        step: u32,
        metrics_json: &str,
        snapshot_json: Option<&str>,
        detections: &[(u32, u32, &[DetectionRow])],
        elements: &[ElementReport],
        fine: &[FineTaskReport],
        uavs: &[(usize, UavReport, Option<String>)],
        shots: &[ShotReport],
    ) -> Result<()> {
        on_backend!(self, pool, d, DB => {
            let mut tx = begin!(pool, d);
            check_fence!(tx, d, id, fence, self.lease_ms);
            if !shots.is_empty() {
                let seq: i64 =
                    sqlx::query(d.sql("SELECT seq FROM missions WHERE id = ?")).bind(id).fetch_one(&mut *tx).await?.get(0);
                let mut qb = sqlx::QueryBuilder::<DB>::new(
                    "INSERT INTO shots (mission, step, uav, x, y, z, aim_x, aim_y, aim_z, fine, elements) ",
                );
                qb.push_values(shots, |mut b, s| {
                    b.push_bind(seq)
                        .push_bind(i64::from(s.step))
                        .push_bind(i64::from(s.uav))
                        .push_bind(s.position.x)
                        .push_bind(s.position.y)
                        .push_bind(s.position.z)
                        .push_bind(s.aim.x)
                        .push_bind(s.aim.y)
                        .push_bind(s.aim.z)
                        .push_bind(s.fine)
                        .push_bind(i64::from(s.elements));
                });
                qb.push(" ON CONFLICT DO NOTHING");
                qb.build().persistent(false).execute(&mut *tx).await?;
            }
            let flat: Vec<(u32, u32, &DetectionRow)> =
                detections.iter().flat_map(|(step, uav, rows)| rows.iter().map(move |r| (*step, *uav, r))).collect();
            let inserted = insert_detections_flat!(tx, d, DB, id, &flat);
            sqlx::query(d.sql("UPDATE missions SET step = ?, metrics_json = ?, detections = detections + ? WHERE id = ?"))
                .bind(i64::from(step))
                .bind(metrics_json)
                .bind(inserted as i64)
                .bind(id)
                .execute(&mut *tx)
                .await?;
            if let Some(snapshot) = snapshot_json {
                sqlx::query(d.sql(
                    "INSERT INTO snapshots (mission_id, step, state_json) VALUES (?, ?, ?)
                     ON CONFLICT (mission_id) DO UPDATE SET step = excluded.step, state_json = excluded.state_json",
                ))
                .bind(id)
                .bind(i64::from(step))
                .bind(snapshot)
                .execute(&mut *tx)
                .await?;
            }
            upsert_elements!(tx, DB, id, elements);
            upsert_fine_tasks!(tx, DB, id, fine);
            for (i, u, worker) in uavs {
                upsert_uav!(tx, d, id, *i, u, worker.as_deref());
            }
            tx.commit().await?;
            Ok(())
        })
    }

    /// Before a resumed mission's first step, under `fence`: forgets what was stored for steps
    /// `step` and later and for fine tasks created since: the images and detections of steps
    /// `step` and later, and fine tasks created since, belong to the run that crashed, which the
    /// resumed run replays, so they go, and the replayed steps store their own. Kept, an image of
    /// the abandoned run would hold its (step, uav) key and the replayed step's batch,
    /// acknowledged, would be ignored. Returns the detections dropped.
    pub async fn rewind(&self, fence: &Fence, id: &str, step: u32, fine_tasks: u32) -> Result<u64> {
        on_backend!(self, pool, d, DB => {
            let mut tx = begin!(pool, d);
            check_fence!(tx, d, id, fence, self.lease_ms);
            let seq: i64 = sqlx::query(d.sql("SELECT seq FROM missions WHERE id = ?")).bind(id).fetch_one(&mut *tx).await?.get(0);
            let gone = sqlx::query(d.sql("DELETE FROM detections WHERE mission = ? AND step >= ?"))
                .bind(seq)
                .bind(i64::from(step))
                .execute(&mut *tx)
                .await?
                .rows_affected();
            sqlx::query(d.sql("DELETE FROM images WHERE mission = ? AND step >= ?"))
                .bind(seq)
                .bind(i64::from(step))
                .execute(&mut *tx)
                .await?;
            sqlx::query(d.sql("DELETE FROM shots WHERE mission = ? AND step >= ?"))
                .bind(seq)
                .bind(i64::from(step))
                .execute(&mut *tx)
                .await?;
            sqlx::query(d.sql("DELETE FROM fine_tasks WHERE mission_id = ? AND id >= ?"))
                .bind(id)
                .bind(i64::from(fine_tasks))
                .execute(&mut *tx)
                .await?;
            sqlx::query(d.sql("UPDATE missions SET step = ?, detections = detections - ? WHERE id = ?"))
                .bind(i64::from(step))
                .bind(gone as i64)
                .bind(id)
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(gone)
        })
    }

    /// Stores one image's detections as a group; a batch stored before is ignored row by row.
    /// Returns how many rows were new. U0 stores a step's images in its commit
    /// ([`Store::commit_step`]); this one-transaction-per-image path is the benchmark's rival.
    #[cfg(feature = "bench-store")]
    pub async fn insert_detections(&self, mission: &str, step: u32, uav: u32, rows: &[DetectionRow]) -> Result<u64> {
        on_backend!(self, pool, d, DB => {
            let mut tx = begin!(pool, d);
            let flat: Vec<(u32, u32, &DetectionRow)> = rows.iter().map(|r| (step, uav, r)).collect();
            let n = insert_detections_flat!(tx, d, DB, mission, &flat);
            sqlx::query(d.sql("UPDATE missions SET detections = detections + ? WHERE id = ?"))
                .bind(n as i64)
                .bind(mission)
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(n)
        })
    }
}
