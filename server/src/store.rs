//! The store: every SQL statement Kestrel runs, behind one type, so that moving to another
//! database (PostgreSQL for several U0 replicas) changes this file and little else.
//! SQLite in WAL mode with a busy timeout; writes that must not be lost run in transactions,
//! and `synchronous = FULL` makes a commit durable before anything is acknowledged.

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use kestrel_core::env::{ElementReport, FineTaskReport, UavReport};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{FromRow, Row};

/// A database failure.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// A query or connection failed.
    #[error("database: {0}")]
    Db(#[from] sqlx::Error),
    /// The schema could not be brought up to date.
    #[error("database migration: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
}

type Result<T> = std::result::Result<T, StoreError>;

/// Handle to the database; cheap to clone.
#[derive(Clone, Debug)]
pub struct Store {
    /// Connection pool.
    pool: SqlitePool,
}

/// What [`Store::status_counts`] found: (status, count) of missions and of jobs.
#[derive(Clone, Debug, Default)]
pub struct StatusCounts {
    /// Missions by status.
    pub missions: Vec<(String, u64)>,
    /// Jobs by status.
    pub jobs: Vec<(String, u64)>,
}

/// What [`Store::readiness`] found.
#[derive(Clone, Debug)]
pub struct Readiness {
    /// The write lock could be taken, or why not.
    pub writable: std::result::Result<(), String>,
    /// Migrations applied to the database, or why they could not be read.
    pub applied: std::result::Result<usize, String>,
    /// Migrations this build carries.
    pub known: usize,
}

/// A bearer token as stored: never the secret, only its hash.
#[derive(Clone, Debug, FromRow)]
pub struct TokenRecord {
    /// Public id, the `<id>` of `kst_<id>_<secret>`.
    pub id: String,
    /// Who or what it is for.
    pub name: String,
    /// viewer, operator or worker.
    pub role: String,
    /// Hex SHA-256 of the secret.
    pub secret_hash: String,
    /// Creation time, UTC.
    pub created_at: String,
    /// Revocation time, UTC, once revoked.
    pub revoked_at: Option<String>,
}

/// A registered worker as stored.
#[derive(Clone, Debug, FromRow)]
pub struct WorkerRecord {
    /// Its capabilities, as JSON.
    pub capabilities_json: String,
    /// The token that registered it (none for workers registered before tokens existed).
    pub token_id: Option<String>,
}

/// A mission as stored.
#[derive(Clone, Debug, FromRow)]
pub struct MissionRecord {
    /// Mission id.
    pub id: String,
    /// Mission name.
    pub name: String,
    /// Episode seed.
    pub seed: i64,
    /// Policy the workers run.
    pub policy: String,
    /// Whether steps wait for every action.
    pub lockstep: bool,
    /// running | completed | cancelled | failed.
    pub status: String,
    /// Steps committed.
    pub step: i64,
    /// Most steps the mission may take.
    pub horizon: i64,
    /// Number of UAVs.
    pub uavs: i64,
    /// Number of task points.
    pub task_points: i64,
    /// Metrics after the last committed step, as JSON.
    pub metrics_json: String,
    /// Detections stored.
    pub detections: i64,
    /// Why it failed, if it did.
    pub error: Option<String>,
    /// When it was created (UTC, ISO 8601).
    pub created_at: String,
}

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
    /// Policy name.
    pub policy: &'a str,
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

/// A stored detection.
#[derive(Clone, Debug, FromRow)]
pub struct DetectionRecord {
    /// Row id, also the pagination cursor.
    pub id: i64,
    /// Step of the image.
    pub step: i64,
    /// UAV that took it.
    pub uav: i64,
    /// Task point.
    pub task: i64,
    /// Element.
    pub element: i64,
    /// Image quality of the element.
    pub quality: f64,
    /// Crack confidence.
    pub crack: f64,
    /// Corrosion confidence.
    pub corrosion: f64,
    /// Loosening confidence.
    pub loosening: f64,
    /// Deformation confidence.
    pub deformation: f64,
    /// c_coarse (eq 10).
    pub c_coarse: f64,
}

/// One detection to store: an element in an image, the image's quality there, and what the
/// screener said of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectionRow {
    /// Task point.
    pub task: u32,
    /// Element of the task point's grid.
    pub element: u32,
    /// The image's quality at the element.
    pub quality: f64,
    /// Confidences: crack, corrosion, loosening, deformation.
    pub scores: kestrel_core::screening::ClassScores,
}

impl DetectionRow {
    /// c_coarse (eq 10), as core computes it.
    pub fn c_coarse(&self) -> f64 {
        kestrel_core::screening::c_coarse(&self.scores)
    }
}

/// A row with the integer key that orders its list (`crate::paging`).
#[derive(FromRow)]
struct Keyed<T> {
    /// The key.
    #[sqlx(rename = "seq")]
    key: i64,
    /// The row.
    #[sqlx(flatten)]
    row: T,
}

/// A stored UAV: where it was at the last commit.
#[derive(Clone, Debug, FromRow)]
pub struct UavRecord {
    /// UAV index.
    pub uav: i64,
    /// Position, metres (local frame).
    pub x: f64,
    /// Position.
    pub y: f64,
    /// Position.
    pub z: f64,
    /// Remaining energy.
    pub energy: f64,
    /// What it works on (survey, fine, ...).
    pub assignment: String,
    /// The worker whose lease it is under, if any.
    pub worker_id: Option<String>,
}

/// A stored element.
#[derive(Clone, Debug, FromRow)]
pub struct ElementRecord {
    /// Task point.
    pub task: i64,
    /// Element.
    pub element: i64,
    /// key | normal | uninspected.
    pub class: String,
    /// Importance weight.
    pub weight: f64,
    /// Capture state.
    pub captured: bool,
    /// Highest c_coarse.
    pub c_coarse: f64,
    /// Quality U0 holds.
    pub q_final: f64,
    /// Flagged as suspect.
    pub suspected: bool,
}

/// A stored fine task.
#[derive(Clone, Debug, FromRow)]
pub struct FineTaskRecord {
    /// Id within the mission.
    pub id: i64,
    /// Task point.
    pub task: i64,
    /// Element.
    pub element: i64,
    /// Queue priority.
    pub priority: f64,
    /// queued | active | done | expired.
    pub status: String,
    /// Deadline step.
    pub deadline: i64,
    /// Accepted views.
    pub views_done: i64,
    /// U_coop as a JSON array.
    pub cooperators: String,
    /// The accepted views as a JSON array (`kestrel_core::env::AcceptedView`).
    pub views_json: String,
    /// The UAV whose offer of its open views stands.
    pub offered_by: Option<i64>,
}

/// A stored job.
#[derive(Clone, Debug, FromRow)]
pub struct JobRecord {
    /// Job id.
    pub id: String,
    /// Kind (eval).
    pub kind: String,
    /// Parameters as JSON.
    pub spec_json: String,
    /// queued | running | succeeded | failed | cancelled.
    pub status: String,
    /// Worker running it.
    pub worker_id: Option<String>,
    /// Result as JSON when done.
    pub result_json: Option<String>,
    /// Error when failed.
    pub error: Option<String>,
}

/// One job metric.
#[derive(Clone, Debug, FromRow)]
pub struct JobMetricRecord {
    /// Step (for evaluation jobs: the episode index).
    pub step: i64,
    /// Stable metric name.
    pub name: String,
    /// Value.
    pub value: f64,
}

fn class_name(c: kestrel_core::screening::ElementClass) -> &'static str {
    match c {
        kestrel_core::screening::ElementClass::Key => "key",
        kestrel_core::screening::ElementClass::Normal => "normal",
        kestrel_core::screening::ElementClass::Uninspected => "uninspected",
    }
}

/// Stable name of a fine-task status.
pub fn fine_status_name(s: kestrel_core::env::FineStatus) -> &'static str {
    match s {
        kestrel_core::env::FineStatus::Queued => "queued",
        kestrel_core::env::FineStatus::Active => "active",
        kestrel_core::env::FineStatus::Done => "done",
        kestrel_core::env::FineStatus::Expired => "expired",
    }
}

fn assignment_name(k: kestrel_core::observation::AssignmentKind) -> &'static str {
    match k {
        kestrel_core::observation::AssignmentKind::Idle => "idle",
        kestrel_core::observation::AssignmentKind::Coarse => "survey",
        kestrel_core::observation::AssignmentKind::Fine => "fine",
    }
}

impl Store {
    /// Opens (creating if needed) the database file and brings its schema up to date.
    pub async fn open(path: &Path) -> Result<Self> {
        let url = format!("sqlite://{}", path.display());
        let options = SqliteConnectOptions::from_str(&url)?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Full)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true);
        let pool = SqlitePoolOptions::new().max_connections(4).connect_with(options).await?;
        sqlx::migrate!("../migrations").run(&pool).await?;
        Ok(Store { pool })
    }

    /// What readiness checks: whether U0 can take the database's write lock now (taken and
    /// released, nothing written), and the migrations applied against those this build knows.
    pub async fn readiness(&self) -> Readiness {
        let writable = match self.write().await {
            Ok(tx) => tx.rollback().await.map_err(|e| e.to_string()),
            Err(e) => Err(e.to_string()),
        };
        let known = sqlx::migrate!("../migrations").iter().filter(|m| m.migration_type.is_up_migration()).count();
        let applied = sqlx::query("SELECT COUNT(*) FROM _sqlx_migrations WHERE success")
            .fetch_one(&self.pool)
            .await
            .map(|r| r.get::<i64, _>(0) as usize)
            .map_err(|e| e.to_string());
        Readiness { writable, applied, known }
    }

    /// How many missions and jobs there are in each status, for `/metrics`.
    pub async fn status_counts(&self) -> Result<StatusCounts> {
        let count = |sql: &'static str| async move {
            let rows = sqlx::query(sql).fetch_all(&self.pool).await?;
            Ok::<_, sqlx::Error>(
                rows.iter().map(|r| (r.get::<String, _>(0), r.get::<i64, _>(1).max(0) as u64)).collect(),
            )
        };
        Ok(StatusCounts {
            missions: count("SELECT status, COUNT(*) FROM missions GROUP BY status").await?,
            jobs: count("SELECT status, COUNT(*) FROM jobs GROUP BY status").await?,
        })
    }

    /// A write transaction, taking the write lock up front (BEGIN IMMEDIATE): a deferred one that
    /// reads first and writes later can fail at once with SQLITE_BUSY instead of waiting.
    async fn write(&self) -> Result<sqlx::Transaction<'static, sqlx::Sqlite>> {
        Ok(self.pool.begin_with("BEGIN IMMEDIATE").await?)
    }

    /// Creates a mission with its task points, elements and UAVs in one transaction. With an
    /// idempotency key already used, creates nothing and returns the earlier mission; with its
    /// owner at its quota of running missions (counted in the same transaction), nothing either.
    pub async fn insert_mission(
        &self,
        m: &NewMission<'_>,
        spec: &kestrel_core::MissionSpec,
        elements: &[ElementReport],
        uavs: &[UavReport],
    ) -> Result<std::result::Result<(), NotCreated>> {
        let mut tx = self.write().await?;
        if let Some(key) = m.idempotency_key {
            let existing =
                sqlx::query("SELECT id, spec_json, seed, policy, lockstep FROM missions WHERE idempotency_key = ?")
                    .bind(key)
                    .fetch_optional(&mut *tx)
                    .await?;
            if let Some(row) = existing {
                let same_request = row.get::<String, _>(1) == m.spec_json
                    && row.get::<i64, _>(2) == m.seed as i64
                    && row.get::<String, _>(3) == m.policy
                    && row.get::<bool, _>(4) == m.lockstep;
                return Ok(Err(NotCreated::Earlier(EarlierMission { id: row.get(0), same_request })));
            }
        }
        if let Some((owner, quota)) = m.owner {
            let running: i64 = sqlx::query("SELECT COUNT(*) FROM missions WHERE token_id = ? AND status = 'running'")
                .bind(owner)
                .fetch_one(&mut *tx)
                .await?
                .get(0);
            if running >= i64::from(quota) {
                return Ok(Err(NotCreated::OverQuota(quota)));
            }
        }
        sqlx::query(
            "INSERT INTO missions (id, name, spec_json, seed, policy, lockstep, status, step, horizon, uavs, task_points, metrics_json, idempotency_key, token_id)
             VALUES (?, ?, ?, ?, ?, ?, 'running', 0, ?, ?, ?, ?, ?, ?)",
        )
        .bind(m.id)
        .bind(m.name)
        .bind(m.spec_json)
        .bind(m.seed as i64)
        .bind(m.policy)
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
            sqlx::query("INSERT INTO task_points (mission_id, task, x, y, z, radius, bands, sectors) VALUES (?, ?, ?, ?, ?, ?, ?, ?)")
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
        upsert_elements(&mut tx, m.id, elements).await?;
        for (i, u) in uavs.iter().enumerate() {
            upsert_uav(&mut tx, m.id, i, u, None).await?;
        }
        tx.commit().await?;
        Ok(Ok(()))
    }

    /// One mission.
    pub async fn mission(&self, id: &str) -> Result<Option<MissionRecord>> {
        let sql = "SELECT id, name, seed, policy, lockstep, status, step, horizon, uavs, task_points, metrics_json, detections, error, created_at FROM missions WHERE id = ?";
        Ok(sqlx::query_as(sql).bind(id).fetch_optional(&self.pool).await?)
    }

    /// Missions newest first, at most `limit`, those created before the mission with key `before`
    /// when given; each with its key, for the next page.
    pub async fn missions(&self, before: Option<i64>, limit: i64) -> Result<Vec<(i64, MissionRecord)>> {
        let sql = "SELECT seq, id, name, seed, policy, lockstep, status, step, horizon, uavs, task_points, metrics_json, detections, error, created_at
                   FROM missions WHERE ?1 IS NULL OR seq < ?1 ORDER BY seq DESC LIMIT ?2";
        let rows: Vec<Keyed<MissionRecord>> =
            sqlx::query_as(sql).bind(before).bind(limit).fetch_all(&self.pool).await?;
        Ok(rows.into_iter().map(|k| (k.key, k.row)).collect())
    }

    /// A mission's validated spec, as the JSON it was stored as; `None` for an unknown id.
    pub async fn mission_spec(&self, id: &str) -> Result<Option<String>> {
        Ok(sqlx::query("SELECT spec_json FROM missions WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .map(|row| row.get(0)))
    }

    /// Missions still running, with their spec and latest snapshot: what a restart resumes.
    pub async fn running_missions(&self) -> Result<Vec<(MissionRecord, String, Option<String>)>> {
        let sql = "SELECT id, name, seed, policy, lockstep, status, step, horizon, uavs, task_points, metrics_json, detections, error, created_at FROM missions WHERE status = 'running' ORDER BY created_at, id";
        let records: Vec<MissionRecord> = sqlx::query_as(sql).fetch_all(&self.pool).await?;
        let mut out = Vec::with_capacity(records.len());
        for r in records {
            let spec: String = sqlx::query("SELECT spec_json FROM missions WHERE id = ?")
                .bind(&r.id)
                .fetch_one(&self.pool)
                .await?
                .get(0);
            let snap: Option<String> = sqlx::query("SELECT state_json FROM snapshots WHERE mission_id = ?")
                .bind(&r.id)
                .fetch_optional(&self.pool)
                .await?
                .map(|row| row.get(0));
            out.push((r, spec, snap));
        }
        Ok(out)
    }

    /// Commits one step: the mission's progress, the snapshot to resume from (when one is due),
    /// and every element, fine task and UAV that changed, all or nothing.
    /// The step's detection batches (`(step, uav, rows)`) go in the same transaction: one
    /// durable commit for the whole step, after which every batch can be acknowledged.
    #[allow(clippy::too_many_arguments)]
    pub async fn commit_step(
        &self,
        id: &str,
        step: u32,
        metrics_json: &str,
        snapshot_json: Option<&str>,
        detections: &[(u32, u32, &[DetectionRow])],
        elements: &[ElementReport],
        fine: &[FineTaskReport],
        uavs: &[(usize, UavReport, Option<String>)],
    ) -> Result<()> {
        let mut tx = self.write().await?;
        let flat: Vec<(u32, u32, &DetectionRow)> =
            detections.iter().flat_map(|(step, uav, rows)| rows.iter().map(move |r| (*step, *uav, r))).collect();
        let inserted = insert_detections_flat(&mut tx, id, &flat).await?;
        sqlx::query("UPDATE missions SET step = ?, metrics_json = ?, detections = detections + ? WHERE id = ?")
            .bind(i64::from(step))
            .bind(metrics_json)
            .bind(inserted as i64)
            .bind(id)
            .execute(&mut *tx)
            .await?;
        if let Some(snapshot) = snapshot_json {
            sqlx::query("INSERT INTO snapshots (mission_id, step, state_json) VALUES (?, ?, ?) ON CONFLICT (mission_id) DO UPDATE SET step = excluded.step, state_json = excluded.state_json")
                .bind(id)
                .bind(i64::from(step))
                .bind(snapshot)
                .execute(&mut *tx)
                .await?;
        }
        upsert_elements(&mut tx, id, elements).await?;
        upsert_fine_tasks(&mut tx, id, fine).await?;
        for (i, u, worker) in uavs {
            upsert_uav(&mut tx, id, *i, u, worker.as_deref()).await?;
        }
        tx.commit().await?;
        Ok(())
    }

    /// Rewinds a mission to the snapshot it resumes from, `step` steps done and `fine_tasks`
    /// fine tasks created: the images and detections of steps `step` and later, and fine tasks
    /// created since, belong to the run that crashed, which the resumed run replays, so they go,
    /// and the replayed steps store their own. Kept, an image of the abandoned run would hold its
    /// (step, uav) key and the replayed step's batch, acknowledged, would be ignored. Returns the
    /// detections dropped.
    pub async fn rewind(&self, id: &str, step: u32, fine_tasks: u32) -> Result<u64> {
        let mut tx = self.write().await?;
        let seq: i64 = sqlx::query("SELECT seq FROM missions WHERE id = ?").bind(id).fetch_one(&mut *tx).await?.get(0);
        let gone = sqlx::query("DELETE FROM detections WHERE mission = ? AND step >= ?")
            .bind(seq)
            .bind(i64::from(step))
            .execute(&mut *tx)
            .await?
            .rows_affected();
        sqlx::query("DELETE FROM images WHERE mission = ? AND step >= ?")
            .bind(seq)
            .bind(i64::from(step))
            .execute(&mut *tx)
            .await?;
        sqlx::query("DELETE FROM fine_tasks WHERE mission_id = ? AND id >= ?")
            .bind(id)
            .bind(i64::from(fine_tasks))
            .execute(&mut *tx)
            .await?;
        sqlx::query("UPDATE missions SET step = ?, detections = detections - ? WHERE id = ?")
            .bind(i64::from(step))
            .bind(gone as i64)
            .bind(id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(gone)
    }

    /// Marks a mission ended (completed, cancelled or failed).
    pub async fn finish_mission(&self, id: &str, status: &str, metrics_json: &str, error: Option<&str>) -> Result<()> {
        sqlx::query("UPDATE missions SET status = ?, metrics_json = ?, error = ? WHERE id = ?")
            .bind(status)
            .bind(metrics_json)
            .bind(error)
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Stores one image's detections as a group; a batch stored before is ignored row by row.
    /// Returns how many rows were new. U0 stores a step's images in its commit
    /// ([`Store::commit_step`]); this one-transaction-per-image path is the benchmark's rival.
    #[cfg(feature = "bench-store")]
    pub async fn insert_detections(&self, mission: &str, step: u32, uav: u32, rows: &[DetectionRow]) -> Result<u64> {
        let mut tx = self.write().await?;
        let n = insert_detection_rows(&mut tx, mission, step, uav, rows).await?;
        sqlx::query("UPDATE missions SET detections = detections + ? WHERE id = ?")
            .bind(n as i64)
            .bind(mission)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(n)
    }

    /// Detections after row id `after`, oldest first, at most `limit`.
    pub async fn detections(
        &self,
        mission: &str,
        task: Option<i64>,
        after: i64,
        limit: i64,
    ) -> Result<Vec<DetectionRecord>> {
        Ok(sqlx::query_as(
            "SELECT id, step, uav, task, element, quality, crack, corrosion, loosening, deformation, c_coarse
             FROM detections WHERE mission = (SELECT seq FROM missions WHERE id = ?) AND (? IS NULL OR task = ?)
             AND id > ? ORDER BY id LIMIT ?",
        )
        .bind(mission)
        .bind(task)
        .bind(task)
        .bind(after)
        .bind(limit)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Per screened element of a mission, the highest confidence of each class over its
    /// detections: `(task, element, [crack, corrosion, loosening, deformation])`.
    pub async fn element_scores(&self, mission: &str) -> Result<Vec<(i64, i64, [f64; 4])>> {
        let rows: Vec<(i64, i64, f64, f64, f64, f64)> = sqlx::query_as(
            "SELECT task, element, MAX(crack), MAX(corrosion), MAX(loosening), MAX(deformation) FROM detections
             WHERE mission = (SELECT seq FROM missions WHERE id = ?) GROUP BY task, element ORDER BY task, element",
        )
        .bind(mission)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows.into_iter().map(|(t, e, a, b, c, d)| (t, e, [a, b, c, d])).collect())
    }

    /// Every element of a mission.
    pub async fn elements(&self, mission: &str) -> Result<Vec<ElementRecord>> {
        Ok(sqlx::query_as(
            "SELECT task, element, class, weight, captured, c_coarse, q_final, suspected FROM elements WHERE mission_id = ? ORDER BY task, element",
        )
        .bind(mission)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Every UAV of a mission as last committed, with the worker holding its lease.
    pub async fn uavs(&self, mission: &str) -> Result<Vec<UavRecord>> {
        Ok(sqlx::query_as(
            "SELECT uav, x, y, z, energy, assignment, worker_id FROM uavs WHERE mission_id = ? ORDER BY uav",
        )
        .bind(mission)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Every fine task of a mission, in creation order.
    pub async fn fine_tasks(&self, mission: &str) -> Result<Vec<FineTaskRecord>> {
        Ok(sqlx::query_as(
            "SELECT id, task, element, priority, status, deadline, views_done, cooperators, views_json, offered_by FROM fine_tasks WHERE mission_id = ? ORDER BY id",
        )
        .bind(mission)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Records a registered worker and the token that registered it.
    pub async fn insert_worker(&self, id: &str, name: &str, capabilities_json: &str, token_id: &str) -> Result<()> {
        sqlx::query("INSERT INTO workers (id, name, capabilities_json, token_id) VALUES (?, ?, ?, ?)")
            .bind(id)
            .bind(name)
            .bind(capabilities_json)
            .bind(token_id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// A registered worker: its capabilities and the token it belongs to.
    pub async fn worker(&self, id: &str) -> Result<Option<WorkerRecord>> {
        Ok(sqlx::query_as("SELECT capabilities_json, token_id FROM workers WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?)
    }

    /// Stores a new token's hash; returns the row.
    pub async fn insert_token(&self, id: &str, name: &str, role: &str, secret_hash: &str) -> Result<TokenRecord> {
        Ok(sqlx::query_as(
            "INSERT INTO tokens (id, name, role, secret_hash) VALUES (?, ?, ?, ?)
             RETURNING id, name, role, secret_hash, created_at, revoked_at",
        )
        .bind(id)
        .bind(name)
        .bind(role)
        .bind(secret_hash)
        .fetch_one(&self.pool)
        .await?)
    }

    /// Every token, oldest first.
    pub async fn tokens(&self) -> Result<Vec<TokenRecord>> {
        Ok(sqlx::query_as(
            "SELECT id, name, role, secret_hash, created_at, revoked_at FROM tokens ORDER BY created_at, id",
        )
        .fetch_all(&self.pool)
        .await?)
    }

    /// One token by its id.
    pub async fn token(&self, id: &str) -> Result<Option<TokenRecord>> {
        Ok(sqlx::query_as("SELECT id, name, role, secret_hash, created_at, revoked_at FROM tokens WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?)
    }

    /// Revokes a token; false if there is no such token (revoking twice keeps the first time).
    pub async fn revoke_token(&self, id: &str) -> Result<bool> {
        let done = sqlx::query(
            "UPDATE tokens SET revoked_at = COALESCE(revoked_at, strftime('%Y-%m-%dT%H:%M:%fZ', 'now')) WHERE id = ?",
        )
        .bind(id)
        .execute(&self.pool)
        .await?;
        Ok(done.rows_affected() == 1)
    }

    /// Creates a queued job; with `owner` at its quota of queued and running jobs (counted in the
    /// same transaction), creates nothing and returns the quota.
    pub async fn insert_job(
        &self,
        id: &str,
        kind: &str,
        spec_json: &str,
        owner: Option<(&str, u32)>,
    ) -> Result<std::result::Result<(), u32>> {
        let mut tx = self.write().await?;
        if let Some((owner, quota)) = owner {
            let waiting: i64 =
                sqlx::query("SELECT COUNT(*) FROM jobs WHERE token_id = ? AND status IN ('queued', 'running')")
                    .bind(owner)
                    .fetch_one(&mut *tx)
                    .await?
                    .get(0);
            if waiting >= i64::from(quota) {
                return Ok(Err(quota));
            }
        }
        sqlx::query("INSERT INTO jobs (id, kind, spec_json, status, token_id) VALUES (?, ?, ?, 'queued', ?)")
            .bind(id)
            .bind(kind)
            .bind(spec_json)
            .bind(owner.map(|(o, _)| o))
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(Ok(()))
    }

    /// One job.
    pub async fn job(&self, id: &str) -> Result<Option<JobRecord>> {
        Ok(sqlx::query_as("SELECT id, kind, spec_json, status, worker_id, result_json, error FROM jobs WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?)
    }

    /// Jobs, newest first; only those with `status` when given.
    pub async fn jobs(&self, status: Option<&str>) -> Result<Vec<JobRecord>> {
        Ok(sqlx::query_as(
            "SELECT id, kind, spec_json, status, worker_id, result_json, error FROM jobs WHERE ?1 IS NULL OR status = ?1 ORDER BY created_at DESC, id",
        )
        .bind(status)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Jobs newest first (by insertion), at most `limit`, those inserted before the job with key
    /// `before` when given; each with its key, for the next page.
    pub async fn jobs_page(&self, before: Option<i64>, limit: i64) -> Result<Vec<(i64, JobRecord)>> {
        let sql = "SELECT rowid AS seq, id, kind, spec_json, status, worker_id, result_json, error
                   FROM jobs WHERE ?1 IS NULL OR rowid < ?1 ORDER BY rowid DESC LIMIT ?2";
        let rows: Vec<Keyed<JobRecord>> = sqlx::query_as(sql).bind(before).bind(limit).fetch_all(&self.pool).await?;
        Ok(rows.into_iter().map(|k| (k.key, k.row)).collect())
    }

    /// Sets a job's status, worker, result and error.
    pub async fn update_job(
        &self,
        id: &str,
        status: &str,
        worker: Option<&str>,
        result: Option<&str>,
        error: Option<&str>,
    ) -> Result<()> {
        sqlx::query(
            "UPDATE jobs SET status = ?, worker_id = ?, result_json = COALESCE(?, result_json), error = ? WHERE id = ?",
        )
        .bind(status)
        .bind(worker)
        .bind(result)
        .bind(error)
        .bind(id)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// Stores job metrics; a metric sent twice is stored once.
    pub async fn insert_job_metrics(&self, job: &str, metrics: &[(u64, String, f64)]) -> Result<()> {
        let mut tx = self.write().await?;
        for (step, name, value) in metrics {
            sqlx::query("INSERT OR REPLACE INTO job_metrics (job_id, step, name, value) VALUES (?, ?, ?, ?)")
                .bind(job)
                .bind(*step as i64)
                .bind(name)
                .bind(value)
                .execute(&mut *tx)
                .await?;
        }
        tx.commit().await?;
        Ok(())
    }

    /// A job's metrics with step greater than `after` (all when `None`), in step order.
    pub async fn job_metrics(&self, job: &str, after: Option<i64>, limit: i64) -> Result<Vec<JobMetricRecord>> {
        Ok(sqlx::query_as(
            "SELECT step, name, value FROM job_metrics WHERE job_id = ? AND step > ? ORDER BY step, name LIMIT ?",
        )
        .bind(job)
        .bind(after.unwrap_or(-1))
        .bind(limit)
        .fetch_all(&self.pool)
        .await?)
    }
}

/// Rows per multi-row INSERT: 11 parameters a row, under the 32,766 bound parameters SQLite allows
/// since 3.32 (the bundled library is newer).
const ROWS_PER_INSERT: usize = 2_900;

/// Inserts detections of one image with multi-row INSERT OR IGNORE statements.
#[cfg(feature = "bench-store")]
async fn insert_detection_rows(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    mission: &str,
    step: u32,
    uav: u32,
    rows: &[DetectionRow],
) -> Result<u64> {
    let flat: Vec<(u32, u32, &DetectionRow)> = rows.iter().map(|r| (step, uav, r)).collect();
    insert_detections_flat(tx, mission, &flat).await
}

/// Inserts (step, uav, detection) rows of any number of images, each image at most once (the
/// `images` table says which are stored), up to [`ROWS_PER_INSERT`] rows a statement: the fewer
/// round trips, the closer to SQLite's own speed.
async fn insert_detections_flat(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    mission: &str,
    rows: &[(u32, u32, &DetectionRow)],
) -> Result<u64> {
    if rows.is_empty() {
        return Ok(0);
    }
    let seq: i64 =
        sqlx::query("SELECT seq FROM missions WHERE id = ?").bind(mission).fetch_one(&mut **tx).await?.get(0);
    // Which images are new: claim each (step, uav) once, in one statement; RETURNING lists the
    // rows actually inserted (those not stored before).
    let images: std::collections::BTreeSet<(u32, u32)> = rows.iter().map(|(s, u, _)| (*s, *u)).collect();
    let images: Vec<(u32, u32)> = images.into_iter().collect();
    let mut new_images = std::collections::BTreeSet::new();
    for chunk in images.chunks(10_000) {
        let mut qb = sqlx::QueryBuilder::<sqlx::Sqlite>::new("INSERT OR IGNORE INTO images (mission, step, uav) ");
        qb.push_values(chunk, |mut b, (step, uav)| {
            b.push_bind(seq).push_bind(i64::from(*step)).push_bind(i64::from(*uav));
        });
        qb.push(" RETURNING step, uav");
        // Its text changes with the number of images: not kept in the statement cache.
        for row in qb.build().persistent(false).fetch_all(&mut **tx).await? {
            new_images.insert((row.get::<i64, _>(0) as u32, row.get::<i64, _>(1) as u32));
        }
    }
    let fresh: Vec<&(u32, u32, &DetectionRow)> =
        rows.iter().filter(|(s, u, _)| new_images.contains(&(*s, *u))).collect();
    let mut inserted = 0;
    for chunk in fresh.chunks(ROWS_PER_INSERT) {
        let mut qb = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
            "INSERT INTO detections (mission, step, uav, task, element, quality, crack, corrosion, loosening, deformation, c_coarse) ",
        );
        qb.push_values(chunk, |mut b, (step, uav, row)| {
            b.push_bind(seq)
                .push_bind(i64::from(*step))
                .push_bind(i64::from(*uav))
                .push_bind(i64::from(row.task))
                .push_bind(i64::from(row.element))
                .push_bind(row.quality)
                .push_bind(row.scores[0])
                .push_bind(row.scores[1])
                .push_bind(row.scores[2])
                .push_bind(row.scores[3])
                .push_bind(row.c_coarse());
        });
        // Full chunks share one text and one cached statement; the last chunk's text is new
        // almost every step, and cached, each such statement (tens of thousands of parameters)
        // would hold memory until sqlx's cache of 100 a connection evicted it.
        let full = chunk.len() == ROWS_PER_INSERT;
        inserted += qb.build().persistent(full).execute(&mut **tx).await?.rows_affected();
    }
    Ok(inserted)
}

/// Fine tasks a statement of [`upsert_fine_tasks`] (11 parameters a row, under SQLite's 32,766).
const FINE_TASKS_PER_UPSERT: usize = 2_900;

/// Upserts fine tasks, many a statement: a mission's last commit can carry thousands, and one
/// statement each cost more than its 3 MB snapshot.
async fn upsert_fine_tasks(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    mission: &str,
    fine: &[FineTaskReport],
) -> Result<()> {
    for chunk in fine.chunks(FINE_TASKS_PER_UPSERT) {
        let mut qb = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
            "INSERT INTO fine_tasks (mission_id, id, task, element, priority, status, deadline, views_done, cooperators, views_json, offered_by) ",
        );
        qb.push_values(chunk, |mut b, f| {
            let coop = serde_json::to_string(&f.cooperators).unwrap_or_else(|_| "[]".into());
            let views = serde_json::to_string(&f.views).unwrap_or_else(|_| "[]".into());
            b.push_bind(mission)
                .push_bind(i64::from(f.id))
                .push_bind(i64::from(f.task))
                .push_bind(i64::from(f.element))
                .push_bind(f.priority)
                .push_bind(fine_status_name(f.status))
                .push_bind(i64::from(f.deadline))
                .push_bind(i64::from(f.views_done))
                .push_bind(coop)
                .push_bind(views)
                .push_bind(f.offered_by.map(i64::from));
        });
        qb.push(
            " ON CONFLICT (mission_id, id) DO UPDATE SET task = excluded.task, element = excluded.element,
               priority = excluded.priority, status = excluded.status, deadline = excluded.deadline,
               views_done = excluded.views_done, cooperators = excluded.cooperators, views_json = excluded.views_json,
               offered_by = excluded.offered_by",
        );
        // Its text changes with the number of tasks: not kept in the statement cache.
        qb.build().persistent(chunk.len() == FINE_TASKS_PER_UPSERT).execute(&mut **tx).await?;
    }
    Ok(())
}

/// Elements a statement of [`upsert_elements`] (9 parameters a row, under SQLite's 32,766).
const ELEMENTS_PER_UPSERT: usize = 3_600;

/// Upserts elements, many a statement (9 parameters a row).
async fn upsert_elements(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    mission: &str,
    elements: &[ElementReport],
) -> Result<()> {
    for chunk in elements.chunks(ELEMENTS_PER_UPSERT) {
        let mut qb = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
            "INSERT INTO elements (mission_id, task, element, class, weight, captured, c_coarse, q_final, suspected) ",
        );
        qb.push_values(chunk, |mut b, e| {
            b.push_bind(mission)
                .push_bind(i64::from(e.task))
                .push_bind(i64::from(e.element))
                .push_bind(class_name(e.class))
                .push_bind(e.weight)
                .push_bind(e.captured)
                .push_bind(e.c_coarse)
                .push_bind(e.q_final)
                .push_bind(e.suspected);
        });
        qb.push(
            " ON CONFLICT (mission_id, task, element) DO UPDATE SET weight = excluded.weight, captured = excluded.captured,
               c_coarse = excluded.c_coarse, q_final = excluded.q_final, suspected = excluded.suspected",
        );
        qb.build().persistent(chunk.len() == ELEMENTS_PER_UPSERT).execute(&mut **tx).await?;
    }
    Ok(())
}

async fn upsert_uav(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    mission: &str,
    i: usize,
    u: &UavReport,
    worker: Option<&str>,
) -> Result<()> {
    sqlx::query(
        "INSERT INTO uavs (mission_id, uav, x, y, z, energy, assignment, worker_id) VALUES (?, ?, ?, ?, ?, ?, ?, ?)
         ON CONFLICT (mission_id, uav) DO UPDATE SET x = excluded.x, y = excluded.y, z = excluded.z,
           energy = excluded.energy, assignment = excluded.assignment, worker_id = excluded.worker_id",
    )
    .bind(mission)
    .bind(i as i64)
    .bind(u.position.x)
    .bind(u.position.y)
    .bind(u.position.z)
    .bind(u.energy)
    .bind(assignment_name(u.assignment))
    .bind(worker)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests;
