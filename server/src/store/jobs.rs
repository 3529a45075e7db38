//! Jobs: queued, claimed by a worker, updated, and their metrics.

use super::*;

/// Why a job was not queued.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NotQueued {
    /// The token has this many jobs queued or running, its quota.
    OverQuota(u32),
    /// The token used this idempotency key before, for job `id`: for the same request (kind and
    /// spec) or not.
    Earlier {
        /// The earlier job.
        id: String,
        /// Whether it was the same request.
        same_request: bool,
    },
}

impl Store {
    /// Creates a queued job; with `key` used by `owner` before, creates nothing and names the
    /// earlier job; with `owner` at its quota of queued and running jobs (counted in the same
    /// transaction), creates nothing and returns the quota.
    pub async fn insert_job(
        &self,
        id: &str,
        kind: JobKind,
        spec_json: &str,
        owner: Option<(&str, u32)>,
        key: Option<&str>,
    ) -> Result<std::result::Result<(), NotQueued>> {
        match self.try_insert_job(id, kind, spec_json, owner, key).await {
            // Two first uses of one key raced: see `insert_mission`.
            Err(e) if key.is_some() && e.is_unique_violation() => {
                self.try_insert_job(id, kind, spec_json, owner, key).await
            }
            answer => answer,
        }
    }

    async fn try_insert_job(
        &self,
        id: &str,
        kind: JobKind,
        spec_json: &str,
        owner: Option<(&str, u32)>,
        key: Option<&str>,
    ) -> Result<std::result::Result<(), NotQueued>> {
        on_backend!(self, pool, d, DB => {
            let mut tx = begin!(pool, d);
            if let Some(key) = key {
                let existing = sqlx::query(d.sql("SELECT id, kind, spec_json FROM jobs WHERE COALESCE(token_id, '') = COALESCE(?, '') AND request_key = ?"))
                    .bind(owner.map(|(o, _)| o))
                    .bind(key)
                    .fetch_optional(&mut *tx)
                    .await?;
                if let Some(row) = existing {
                    let same_request = row.get::<String, _>(1) == kind.name() && row.get::<String, _>(2) == spec_json;
                    return Ok(Err(NotQueued::Earlier { id: row.get(0), same_request }));
                }
            }
            if let Some((owner, quota)) = owner {
                let waiting: i64 =
                    sqlx::query(d.sql("SELECT COUNT(*) FROM jobs WHERE token_id = ? AND status IN ('queued', 'running')"))
                        .bind(owner)
                        .fetch_one(&mut *tx)
                        .await?
                        .get(0);
                if waiting >= i64::from(quota) {
                    return Ok(Err(NotQueued::OverQuota(quota)));
                }
            }
            sqlx::query(d.sql(
                "INSERT INTO jobs (id, kind, spec_json, status, token_id, request_key) VALUES (?, ?, ?, 'queued', ?, ?)",
            ))
            .bind(id)
            .bind(kind.name())
            .bind(spec_json)
            .bind(owner.map(|(o, _)| o))
            .bind(key)
            .execute(&mut *tx)
            .await?;
            tx.commit().await?;
            Ok(Ok(()))
        })
    }

    /// One job.
    pub async fn job(&self, id: &str) -> Result<Option<JobRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql("SELECT id, kind, spec_json, status, worker_id, result_json, error, token_id FROM jobs WHERE id = ?"))
                .bind(id)
                .fetch_optional(pool)
                .await?)
        })
    }

    /// Jobs newest first (by insertion), at most `limit`, those inserted before the job with key
    /// `before` when given, only those of token `owner` when given; each with its key, for the
    /// next page.
    pub async fn jobs_page(
        &self,
        before: Option<i64>,
        limit: i64,
        owner: Option<&str>,
    ) -> Result<Vec<(i64, JobRecord)>> {
        on_backend!(self, pool, d, DB => {
            let sql = "SELECT {job_seq} AS seq, id, kind, spec_json, status, worker_id, result_json, error, token_id
                       FROM jobs WHERE (?1 IS NULL OR {job_seq} < ?1) AND (?3 IS NULL OR token_id = ?3) ORDER BY {job_seq} DESC LIMIT ?2";
            let rows: Vec<Keyed<JobRecord>> =
                sqlx::query_as(d.sql(sql)).bind(before).bind(limit).bind(owner).fetch_all(pool).await?;
            Ok(rows.into_iter().map(|k| (k.key, k.row)).collect())
        })
    }

    /// Jobs `replica` handed to a worker that still run.
    pub async fn jobs_running_on(&self, replica: &str) -> Result<Vec<JobRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT id, kind, spec_json, status, worker_id, result_json, error, token_id FROM jobs WHERE status = 'running' AND replica = ? ORDER BY id",
            ))
            .bind(replica)
            .fetch_all(pool)
            .await?)
        })
    }

    /// Puts back in the queue the running jobs whose replica has not been heard from within
    /// `within` (its workers' sessions ended with it); returns how many.
    pub async fn requeue_orphaned_jobs(&self, within: Duration) -> Result<u64> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query(d.sql(
                "UPDATE jobs SET status = 'queued', worker_id = NULL, replica = NULL WHERE status = 'running'
                 AND (replica IS NULL OR replica NOT IN (SELECT id FROM replicas WHERE heartbeat_ms > {now_ms} - ?))",
            ))
            .bind(within.as_millis() as i64)
            .execute(pool)
            .await?
            .rows_affected())
        })
    }

    /// Claims the oldest queued job for `worker`, connected to `replica`: marks it running there
    /// and returns it; `None` when none is queued. A job another replica is claiming at the same
    /// moment is skipped, not waited for (`FOR UPDATE SKIP LOCKED`), so no job starts twice.
    pub async fn claim_job(&self, replica: &str, worker: &str) -> Result<Option<JobRecord>> {
        on_backend!(self, pool, d, DB => {
            // A plain read first: with nothing queued, no write lock (SQLite's is the database's).
            let any = sqlx::query(d.sql("SELECT 1 FROM jobs WHERE status = 'queued' LIMIT 1")).fetch_optional(pool).await?;
            if any.is_none() {
                return Ok(None);
            }
            let mut tx = begin!(pool, d);
            let id: Option<String> = sqlx::query(d.sql(
                "SELECT id FROM jobs WHERE status = 'queued' ORDER BY {job_seq} LIMIT 1 {skip_locked}",
            ))
            .fetch_optional(&mut *tx)
            .await?
            .map(|r| r.get(0));
            let Some(id) = id else { return Ok(None) };
            let job: JobRecord = sqlx::query_as(d.sql(
                "UPDATE jobs SET status = 'running', worker_id = ?, replica = ? WHERE id = ?
                 RETURNING id, kind, spec_json, status, worker_id, result_json, error, token_id",
            ))
            .bind(worker)
            .bind(replica)
            .bind(&id)
            .fetch_one(&mut *tx)
            .await?;
            tx.commit().await?;
            Ok(Some(job))
        })
    }

    /// Sets a job's status, worker, result and error.
    pub async fn update_job(
        &self,
        id: &str,
        status: JobStatus,
        worker: Option<&str>,
        result: Option<&str>,
        error: Option<&str>,
    ) -> Result<()> {
        on_backend!(self, pool, d, DB => {
            sqlx::query(d.sql(
                "UPDATE jobs SET status = ?, worker_id = ?, result_json = COALESCE(?, result_json), error = ? WHERE id = ?",
            ))
            .bind(status.name())
            .bind(worker)
            .bind(result)
            .bind(error)
            .bind(id)
            .execute(pool)
            .await?;
            Ok(())
        })
    }

    /// Stores job metrics; a metric sent twice is stored once.
    pub async fn insert_job_metrics(&self, job: &str, metrics: &[(u64, String, f64)]) -> Result<()> {
        on_backend!(self, pool, d, DB => {
            let mut tx = begin!(pool, d);
            for (step, name, value) in metrics {
                sqlx::query(d.sql(
                    "INSERT INTO job_metrics (job_id, step, name, value) VALUES (?, ?, ?, ?)
                     ON CONFLICT (job_id, step, name) DO UPDATE SET value = excluded.value",
                ))
                .bind(job)
                .bind(*step as i64)
                .bind(name)
                .bind(value)
                .execute(&mut *tx)
                .await?;
            }
            tx.commit().await?;
            Ok(())
        })
    }

    /// A job's metrics with step greater than `after` (all when `None`), in step order.
    pub async fn job_metrics(&self, job: &str, after: Option<i64>, limit: i64) -> Result<Vec<JobMetricRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT step, name, value FROM job_metrics WHERE job_id = ? AND step > ? ORDER BY step, name LIMIT ?",
            ))
            .bind(job)
            .bind(after.unwrap_or(-1))
            .bind(limit)
            .fetch_all(pool)
            .await?)
        })
    }
}
