//! What a mission has stored: shots, detections, elements, UAVs and fine tasks.

use super::*;

impl Store {
    /// The shot UAV `uav` took in step `step`, if it took one.
    pub async fn shot(&self, mission: &str, step: i64, uav: i64) -> Result<Option<ShotRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT step, uav, x, y, z, aim_x, aim_y, aim_z, fine, elements
                 FROM shots WHERE mission = (SELECT seq FROM missions WHERE id = ?) AND step = ? AND uav = ?",
            ))
            .bind(mission)
            .bind(step)
            .bind(uav)
            .fetch_optional(pool)
            .await?)
        })
    }

    /// The detection of an element with the highest c_coarse among survey (f_min) images, the
    /// earliest of equals: its coarse evidence; a close (f_max) image's only when no survey image
    /// saw it. Fine shots are screened on board too, so they are in `detections` as well.
    pub async fn best_detection(&self, mission: &str, task: i64, element: i64) -> Result<Option<DetectionRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT d.id, d.step, d.uav, d.task, d.element, d.quality, d.crack, d.corrosion, d.loosening,
                        d.deformation, d.c_coarse
                 FROM detections d
                 LEFT JOIN shots s ON s.mission = d.mission AND s.step = d.step AND s.uav = d.uav
                 WHERE d.mission = (SELECT seq FROM missions WHERE id = ?) AND d.task = ? AND d.element = ?
                 ORDER BY COALESCE(s.fine, FALSE), d.c_coarse DESC, d.id LIMIT 1",
            ))
            .bind(mission)
            .bind(task)
            .bind(element)
            .fetch_optional(pool)
            .await?)
        })
    }

    /// The detections of one image, (step, uav), in the order its elements were screened.
    pub async fn image_detections(&self, mission: &str, step: i64, uav: i64) -> Result<Vec<DetectionRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT id, step, uav, task, element, quality, crack, corrosion, loosening, deformation, c_coarse
                 FROM detections WHERE mission = (SELECT seq FROM missions WHERE id = ?) AND step = ? AND uav = ?
                 ORDER BY id",
            ))
            .bind(mission)
            .bind(step)
            .bind(uav)
            .fetch_all(pool)
            .await?)
        })
    }

    /// Every shot of a mission, in step then UAV order.
    pub async fn shots(&self, mission: &str) -> Result<Vec<ShotRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT step, uav, x, y, z, aim_x, aim_y, aim_z, fine, elements
                 FROM shots WHERE mission = (SELECT seq FROM missions WHERE id = ?) ORDER BY step, uav",
            ))
            .bind(mission)
            .fetch_all(pool)
            .await?)
        })
    }

    /// Detections after row id `after`, oldest first, at most `limit`.
    pub async fn detections(
        &self,
        mission: &str,
        task: Option<i64>,
        after: i64,
        limit: i64,
    ) -> Result<Vec<DetectionRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT id, step, uav, task, element, quality, crack, corrosion, loosening, deformation, c_coarse
                 FROM detections WHERE mission = (SELECT seq FROM missions WHERE id = ?1) AND (?2 IS NULL OR task = ?2)
                 AND id > ?3 ORDER BY id LIMIT ?4",
            ))
            .bind(mission)
            .bind(task)
            .bind(after)
            .bind(limit)
            .fetch_all(pool)
            .await?)
        })
    }

    /// Per screened element of a mission, the highest confidence of each class over its
    /// detections: `(task, element, [crack, corrosion, loosening, deformation])`.
    pub async fn element_scores(&self, mission: &str) -> Result<Vec<(i64, i64, [f64; 4])>> {
        on_backend!(self, pool, d, DB => {
            let rows: Vec<(i64, i64, f64, f64, f64, f64)> = sqlx::query_as(d.sql(
                "SELECT task, element, MAX(crack), MAX(corrosion), MAX(loosening), MAX(deformation) FROM detections
                 WHERE mission = (SELECT seq FROM missions WHERE id = ?) GROUP BY task, element ORDER BY task, element",
            ))
            .bind(mission)
            .fetch_all(pool)
            .await?;
            Ok(rows.into_iter().map(|(t, e, a, b, c, d)| (t, e, [a, b, c, d])).collect())
        })
    }

    /// Every element of a mission.
    pub async fn elements(&self, mission: &str) -> Result<Vec<ElementRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT task, element, class, weight, captured, c_coarse, q_final, suspected FROM elements WHERE mission_id = ? ORDER BY task, element",
            ))
            .bind(mission)
            .fetch_all(pool)
            .await?)
        })
    }

    /// Every UAV of a mission as last committed, with the worker holding its lease.
    pub async fn uavs(&self, mission: &str) -> Result<Vec<UavRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT uav, x, y, z, energy, assignment, worker_id FROM uavs WHERE mission_id = ? ORDER BY uav",
            ))
            .bind(mission)
            .fetch_all(pool)
            .await?)
        })
    }

    /// Whether the image UAV `uav` took in step `step` of a mission is stored (its screening
    /// committed).
    pub async fn image_stored(&self, mission: &str, step: u32, uav: u32) -> Result<bool> {
        on_backend!(self, pool, d, DB => {
            let n: i64 = sqlx::query_scalar(d.sql(
                "SELECT COUNT(*) FROM images WHERE mission = (SELECT seq FROM missions WHERE id = ?) AND step = ? AND uav = ?",
            ))
            .bind(mission)
            .bind(i64::from(step))
            .bind(i64::from(uav))
            .fetch_one(pool)
            .await?;
            Ok(n > 0)
        })
    }

    /// Every fine task of a mission, in creation order.
    pub async fn fine_tasks(&self, mission: &str) -> Result<Vec<FineTaskRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT id, task, element, priority, status, deadline, views_done, cooperators, views_json, offered_by FROM fine_tasks WHERE mission_id = ? ORDER BY id",
            ))
            .bind(mission)
            .fetch_all(pool)
            .await?)
        })
    }
}
