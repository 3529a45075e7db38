//! Missions: created (at most once per idempotency key), read, listed and finished.

use super::*;
use kestrel_core::policy_name::PolicyName;

/// Why a mission was not created.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum NotCreated {
    /// Its idempotency key was used before.
    Earlier(EarlierMission),
    /// Its owner already has this many missions running, its quota.
    OverQuota(u32),
}

/// The mission an idempotency key was first used for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EarlierMission {
    /// Its id.
    pub id: String,
    /// Whether it was asked for with the same spec, seed, policy and lockstep.
    pub same_request: bool,
}

/// What creating a mission needs.
#[derive(Clone, Debug)]
pub struct NewMission<'a> {
    /// New id.
    pub id: &'a str,
    /// Mission name.
    pub name: &'a str,
    /// The validated spec, as JSON.
    pub spec_json: &'a str,
    /// Episode seed.
    pub seed: u64,
    /// The policy the workers fly.
    pub policy: PolicyName,
    /// Lockstep stepping.
    pub lockstep: bool,
    /// Horizon in steps.
    pub horizon: u32,
    /// Initial metrics as JSON.
    pub metrics_json: &'a str,
    /// The client's idempotency key, if it sent one.
    pub idempotency_key: Option<&'a str>,
    /// The token that asks for it, and how many running missions that token may have.
    pub owner: Option<(&'a str, u32)>,
}

impl Store {
    /// Creates a mission with its task points, elements and UAVs in one transaction, its lease
    /// held by `replica`. With an idempotency key already used, creates nothing and returns the
    /// earlier mission; with its owner at its quota of running missions (counted in the same
    /// transaction), nothing either.
    pub async fn insert_mission(
        &self,
        m: &NewMission<'_>,
        spec: &kestrel_core::MissionSpec,
        elements: &[ElementReport],
        uavs: &[UavReport],
        replica: &str,
    ) -> Result<std::result::Result<Fence, NotCreated>> {
        match self.try_insert_mission(m, spec, elements, uavs, replica).await {
            // Two first uses of one key raced (PostgreSQL's default isolation lets both look): the
            // loser's insert hit the unique index, and a second look finds the winner's mission.
            Err(e) if m.idempotency_key.is_some() && e.is_unique_violation() => {
                self.try_insert_mission(m, spec, elements, uavs, replica).await
            }
            answer => answer,
        }
    }

    async fn try_insert_mission(
        &self,
        m: &NewMission<'_>,
        spec: &kestrel_core::MissionSpec,
        elements: &[ElementReport],
        uavs: &[UavReport],
        replica: &str,
    ) -> Result<std::result::Result<Fence, NotCreated>> {
        on_backend!(self, pool, d, DB => {
            let mut tx = begin!(pool, d);
            // A key is the token's own (the IETF Idempotency-Key draft): another token's use of the
            // same key is another request.
            if let Some(key) = m.idempotency_key {
                let existing = sqlx::query(d.sql(
                    "SELECT id, spec_json, seed, policy, lockstep FROM missions WHERE COALESCE(token_id, '') = COALESCE(?, '') AND request_key = ?",
                ))
                .bind(m.owner.map(|(o, _)| o))
                .bind(key)
                .fetch_optional(&mut *tx)
                .await?;
                if let Some(row) = existing {
                    let same_request = row.get::<String, _>(1) == m.spec_json
                        && row.get::<i64, _>(2) == m.seed as i64
                        && row.get::<String, _>(3) == m.policy.name()
                        && row.get::<bool, _>(4) == m.lockstep;
                    return Ok(Err(NotCreated::Earlier(EarlierMission { id: row.get(0), same_request })));
                }
            }
            if let Some((owner, quota)) = m.owner {
                let running: i64 =
                    sqlx::query(d.sql("SELECT COUNT(*) FROM missions WHERE token_id = ? AND status = 'running'"))
                        .bind(owner)
                        .fetch_one(&mut *tx)
                        .await?
                        .get(0);
                if running >= i64::from(quota) {
                    return Ok(Err(NotCreated::OverQuota(quota)));
                }
            }
            sqlx::query(d.sql(
                "INSERT INTO missions (id, name, spec_json, seed, policy, lockstep, status, step, horizon, uavs, task_points, metrics_json, request_key, token_id)
                 VALUES (?, ?, ?, ?, ?, ?, 'running', 0, ?, ?, ?, ?, ?, ?)",
            ))
            .bind(m.id)
            .bind(m.name)
            .bind(m.spec_json)
            .bind(m.seed as i64)
            .bind(m.policy.name())
            .bind(m.lockstep)
            .bind(i64::from(m.horizon))
            .bind(spec.uavs.len() as i64)
            .bind(spec.task_points.len() as i64)
            .bind(m.metrics_json)
            .bind(m.idempotency_key)
            .bind(m.owner.map(|(o, _)| o))
            .execute(&mut *tx)
            .await?;
            for (j, t) in spec.task_points.iter().enumerate() {
                sqlx::query(d.sql(
                    "INSERT INTO task_points (mission_id, task, x, y, z, radius, bands, sectors) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                ))
                .bind(m.id)
                .bind(j as i64)
                .bind(t.center.x)
                .bind(t.center.y)
                .bind(t.center.z)
                .bind(t.radius)
                .bind(i64::from(t.bands))
                .bind(i64::from(t.sectors))
                .execute(&mut *tx)
                .await?;
            }
            upsert_elements!(tx, DB, m.id, elements);
            for (i, u) in uavs.iter().enumerate() {
                upsert_uav!(tx, d, m.id, i, u, None::<&str>);
            }
            sqlx::query(d.sql(
                "INSERT INTO mission_leases (mission_id, owner, token, expires_ms) VALUES (?, ?, 1, {now_ms} + ?)",
            ))
            .bind(m.id)
            .bind(replica)
            .bind(self.lease_ms)
            .execute(&mut *tx)
            .await?;
            tx.commit().await?;
            Ok(Ok(Fence { replica: replica.to_string(), token: 1 }))
        })
    }

    /// One mission.
    pub async fn mission(&self, id: &str) -> Result<Option<MissionRecord>> {
        on_backend!(self, pool, d, DB => {
            let sql = "SELECT id, name, seed, policy, lockstep, status, step, horizon, uavs, task_points, metrics_json, detections, error, created_at, token_id FROM missions WHERE id = ?";
            Ok(sqlx::query_as(d.sql(sql)).bind(id).fetch_optional(pool).await?)
        })
    }

    /// Missions newest first, at most `limit`, those created before the mission with key `before`
    /// when given, only those of token `owner` when given; each with its key, for the next page.
    pub async fn missions(
        &self,
        before: Option<i64>,
        limit: i64,
        owner: Option<&str>,
    ) -> Result<Vec<(i64, MissionRecord)>> {
        on_backend!(self, pool, d, DB => {
            let sql = "SELECT seq, id, name, seed, policy, lockstep, status, step, horizon, uavs, task_points, metrics_json, detections, error, created_at, token_id
                       FROM missions WHERE (?1 IS NULL OR seq < ?1) AND (?3 IS NULL OR token_id = ?3) ORDER BY seq DESC LIMIT ?2";
            let rows: Vec<Keyed<MissionRecord>> =
                sqlx::query_as(d.sql(sql)).bind(before).bind(limit).bind(owner).fetch_all(pool).await?;
            Ok(rows.into_iter().map(|k| (k.key, k.row)).collect())
        })
    }

    /// A mission's validated spec, as the JSON it was stored as; `None` for an unknown id.
    pub async fn mission_spec(&self, id: &str) -> Result<Option<String>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query(d.sql("SELECT spec_json FROM missions WHERE id = ?"))
                .bind(id)
                .fetch_optional(pool)
                .await?
                .map(|row| row.get(0)))
        })
    }

    /// A running mission with its spec and latest snapshot: what a replica that takes it over
    /// resumes from. `None` if it is not running.
    pub async fn running_mission(&self, id: &str) -> Result<Option<(MissionRecord, String, Option<String>)>> {
        let Some(record) = self.mission(id).await?.filter(|r| r.status == MissionStatus::Running) else {
            return Ok(None);
        };
        on_backend!(self, pool, d, DB => {
            let spec: String =
                sqlx::query(d.sql("SELECT spec_json FROM missions WHERE id = ?")).bind(id).fetch_one(pool).await?.get(0);
            let snap: Option<String> = sqlx::query(d.sql("SELECT state_json FROM snapshots WHERE mission_id = ?"))
                .bind(id)
                .fetch_optional(pool)
                .await?
                .map(|row| row.get(0));
            Ok(Some((record, spec, snap)))
        })
    }

    /// Marks a mission ended (completed, cancelled or failed), under `fence`.
    pub async fn finish_mission(
        &self,
        fence: &Fence,
        id: &str,
        status: MissionStatus,
        metrics_json: &str,
        error: Option<&str>,
    ) -> Result<()> {
        on_backend!(self, pool, d, DB => {
            let mut tx = begin!(pool, d);
            check_fence!(tx, d, id, fence, self.lease_ms);
            sqlx::query(d.sql("UPDATE missions SET status = ?, metrics_json = ?, error = ? WHERE id = ?"))
                .bind(status.name())
                .bind(metrics_json)
                .bind(error)
                .bind(id)
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(())
        })
    }
}
