//! The store: every SQL statement Kestrel runs, behind one type, on one of two engines chosen by
//! the URL given to `kestrel serve --db`:
//!
//! - SQLite (a path or `sqlite://...`), the embedded default: WAL mode with a busy timeout, writes
//!   that must not be lost in transactions, and `synchronous = FULL` so a commit is durable before
//!   anything is acknowledged. One U0 per file.
//! - PostgreSQL (`postgres://...`), for several U0 replicas on one database: each running mission
//!   is flown by one replica under a lease row whose fencing token every step's commit checks in
//!   its own transaction; jobs are claimed with `FOR UPDATE SKIP LOCKED`.
//!
//! Each statement is written once; `dialect` translates it for PostgreSQL, and `on_backend!`
//! compiles each method's body once per engine (sqlx's executor is generic only through two dozen
//! higher-ranked bounds, which a concrete type per arm avoids).

mod dialect;

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use dialect::Dialect;
use kestrel_core::env::{ElementReport, FineTaskReport, ShotReport, UavReport};
pub(crate) use kestrel_core::job::JobKind;
pub(crate) use kestrel_proto::status::{JobStatus, MissionStatus};
use sqlx::postgres::{PgConnectOptions, PgPool, PgPoolOptions};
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
    /// This replica no longer holds the mission's lease: another replica took it over, and this
    /// one's writes for it are refused (the fencing token did not match).
    #[error("mission {mission} is flown by another replica now (this replica's lease on it ended)")]
    Fenced {
        /// The mission.
        mission: String,
    },
}

impl StoreError {
    /// Whether the statement broke a unique index (a key already taken).
    pub fn is_unique_violation(&self) -> bool {
        matches!(self, StoreError::Db(sqlx::Error::Database(e)) if e.is_unique_violation())
    }

    /// Whether a runner meeting this error should stop and leave its mission to a takeover
    /// (its lease is another's, or the database is out of reach) rather than end it.
    pub fn hands_mission_over(&self) -> bool {
        matches!(self, StoreError::Fenced { .. }) || self.is_transient()
    }

    /// Whether the database could not be reached or dropped the connection (rather than refusing
    /// the statement): retrying later, on a new connection, may well succeed.
    pub fn is_transient(&self) -> bool {
        match self {
            StoreError::Db(sqlx::Error::Database(e)) => {
                let code = e.code().unwrap_or_default();
                // PostgreSQL: connection exceptions, the server shutting down or ending an idle
                // session, serialisation failures and deadlocks; SQLite: busy and locked.
                code.starts_with("08")
                    || matches!(code.as_ref(), "57P01" | "57P02" | "57P03" | "25P03" | "40001" | "40P01" | "5" | "6")
            }
            StoreError::Db(
                sqlx::Error::Io(_)
                | sqlx::Error::Tls(_)
                | sqlx::Error::Protocol(_)
                | sqlx::Error::PoolTimedOut
                | sqlx::Error::PoolClosed
                | sqlx::Error::WorkerCrashed,
            ) => true,
            _ => false,
        }
    }
}

type Result<T> = std::result::Result<T, StoreError>;

/// Where U0 keeps its state, as `kestrel serve --db` names it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Database {
    /// A SQLite file (created if missing).
    Sqlite(PathBuf),
    /// A PostgreSQL database, by its `postgres://` URL.
    Postgres(String),
}

impl FromStr for Database {
    type Err = std::convert::Infallible;

    /// `postgres://...` or `postgresql://...` is PostgreSQL (a URL sqlx then checks; `postgres:`
    /// with a typo after it is an error at open, not a file of that name); `sqlite://PATH` or a
    /// plain path is SQLite.
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        Ok(if s.starts_with("postgres:") || s.starts_with("postgresql:") {
            Database::Postgres(s.to_string())
        } else {
            Database::Sqlite(PathBuf::from(s.strip_prefix("sqlite://").unwrap_or(s)))
        })
    }
}

impl From<PathBuf> for Database {
    fn from(path: PathBuf) -> Self {
        Database::Sqlite(path)
    }
}

impl From<&Path> for Database {
    fn from(path: &Path) -> Self {
        Database::Sqlite(path.to_path_buf())
    }
}

impl std::fmt::Display for Database {
    /// The SQLite path, or the PostgreSQL URL without its password (in the user part or as a
    /// `password=` parameter).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Database::Sqlite(path) => write!(f, "{}", path.display()),
            Database::Postgres(url) => {
                let mut shown = url.clone();
                // The user info ends at the authority's last '@' (a password may hold '@').
                if let Some(scheme) = shown.find("://").map(|s| s + 3) {
                    let end = shown[scheme..].find(['/', '?', '#']).map_or(shown.len(), |e| scheme + e);
                    if let Some(at) = shown[scheme..end].rfind('@').map(|a| scheme + a) {
                        if let Some(colon) = shown[scheme..at].find(':').map(|c| scheme + c) {
                            shown.replace_range(colon + 1..at, "***");
                        }
                    }
                }
                let mut from = 0;
                while let Some(p) = shown[from..].find("password=").map(|p| from + p + "password=".len()) {
                    let end = shown[p..].find('&').map_or(shown.len(), |e| p + e);
                    shown.replace_range(p..end, "***");
                    from = p + 3;
                }
                f.write_str(&shown)
            }
        }
    }
}

/// The connection pool of one engine.
#[derive(Clone, Debug)]
enum Pool {
    /// SQLite.
    Sqlite(SqlitePool),
    /// PostgreSQL.
    Postgres(PgPool),
}

/// Runs `$body` with `$pool` the engine's concrete pool, `$d` its [`Dialect`] and `$db` its sqlx
/// database type: one body, compiled once per engine.
macro_rules! on_backend {
    ($store:expr, $pool:ident, $d:ident, $db:ident => $body:block) => {
        match &$store.pool {
            Pool::Sqlite($pool) => {
                #[allow(dead_code)]
                type $db = sqlx::Sqlite;
                #[allow(unused_variables)]
                let $d = Dialect::Sqlite;
                $body
            }
            Pool::Postgres($pool) => {
                #[allow(dead_code)]
                type $db = sqlx::Postgres;
                #[allow(unused_variables)]
                let $d = Dialect::Postgres;
                $body
            }
        }
    };
}

/// A write transaction. On SQLite it takes the write lock up front (BEGIN IMMEDIATE): a deferred
/// one that reads first and writes later can fail at once with SQLITE_BUSY instead of waiting.
macro_rules! begin {
    ($pool:ident, $d:ident) => {
        match $d {
            Dialect::Sqlite => $pool.begin_with("BEGIN IMMEDIATE").await?,
            Dialect::Postgres => $pool.begin().await?,
        }
    };
}

/// Checks in transaction `$tx` that `$fence` still holds mission `$id`'s lease, and renews the
/// lease for `$lease_ms`; the row stays locked until the transaction ends, so no other replica
/// can take the mission over between this check and the commit. Returns `Fenced` if not.
macro_rules! check_fence {
    ($tx:ident, $d:ident, $id:expr, $fence:expr, $lease_ms:expr) => {
        let held = sqlx::query($d.sql(
            "UPDATE mission_leases SET expires_ms = {now_ms} + ? WHERE mission_id = ? AND owner = ? AND token = ?",
        ))
        .bind($lease_ms)
        .bind($id)
        .bind(&$fence.replica)
        .bind($fence.token)
        .execute(&mut *$tx)
        .await?
        .rows_affected();
        if held != 1 {
            return Err(StoreError::Fenced { mission: $id.to_string() });
        }
    };
}

/// Handle to the database; cheap to clone.
#[derive(Clone, Debug)]
pub(crate) struct Store {
    /// Connection pool.
    pool: Pool,
    /// How long a mission lease lasts past its last renewal, in ms.
    lease_ms: i64,
}

/// The right to write one mission's steps: the replica that holds its lease and the fencing
/// token the lease had when this replica took it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Fence {
    /// The replica's id.
    pub replica: String,
    /// The lease's token when taken.
    pub token: i64,
}

/// What [`Store::status_counts`] found: (status, count) of missions and of jobs.
#[derive(Clone, Debug, Default)]
pub(crate) struct StatusCounts {
    /// Missions by status.
    pub missions: Vec<(String, u64)>,
    /// Jobs by status.
    pub jobs: Vec<(String, u64)>,
}

/// What [`Store::readiness`] found.
#[derive(Clone, Debug)]
pub(crate) struct Readiness {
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
    /// Hex SHA-256 of the client certificate (DER) the token is bound to, if any.
    pub cert_sha256: Option<String>,
}

/// A registered worker as stored.
#[derive(Clone, Debug, FromRow)]
pub(crate) struct WorkerRecord {
    /// Its capabilities, as JSON.
    pub capabilities_json: String,
    /// The token that registered it (none for workers registered before tokens existed).
    pub token_id: Option<String>,
}

/// A mission as stored.
#[derive(Clone, Debug, FromRow)]
pub(crate) struct MissionRecord {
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
    /// Where it is in its life.
    #[sqlx(try_from = "String")]
    pub status: MissionStatus,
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
    /// The id of the token that created it (`None` for missions from before tokens).
    #[sqlx(rename = "token_id")]
    pub owner: Option<String>,
}

/// Why a job was not queued.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum NotQueued {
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

/// Why a mission was not created.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum NotCreated {
    /// Its idempotency key was used before.
    Earlier(EarlierMission),
    /// Its owner already has this many missions running, its quota.
    OverQuota(u32),
}

/// The mission an idempotency key was first used for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct EarlierMission {
    /// Its id.
    pub id: String,
    /// Whether it was asked for with the same spec, seed, policy and lockstep.
    pub same_request: bool,
}

/// What creating a mission needs.
#[derive(Clone, Debug)]
pub(crate) struct NewMission<'a> {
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

/// A stored shot: one image a UAV took ([`kestrel_core::env::ShotReport`]).
#[derive(Clone, Debug, FromRow)]
pub(crate) struct ShotRecord {
    /// Step it was taken in.
    pub step: i64,
    /// UAV that took it.
    pub uav: i64,
    /// Where the UAV stood, local metres.
    pub x: f64,
    /// North.
    pub y: f64,
    /// Up.
    pub z: f64,
    /// Where its gimbal aimed, local metres.
    pub aim_x: f64,
    /// North.
    pub aim_y: f64,
    /// Up.
    pub aim_z: f64,
    /// At the fine focal length.
    pub fine: bool,
    /// Surface elements in view.
    pub elements: i64,
}

/// A stored detection.
#[derive(Clone, Debug, FromRow)]
pub(crate) struct DetectionRecord {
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
pub(crate) struct DetectionRow {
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
    pub(crate) fn c_coarse(&self) -> f64 {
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
pub(crate) struct UavRecord {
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
pub(crate) struct ElementRecord {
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
pub(crate) struct FineTaskRecord {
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
pub(crate) struct JobRecord {
    /// Job id.
    pub id: String,
    /// What it does.
    #[sqlx(try_from = "String")]
    pub kind: JobKind,
    /// Parameters as JSON.
    pub spec_json: String,
    /// Where it is in its life.
    #[sqlx(try_from = "String")]
    pub status: JobStatus,
    /// Worker running it.
    pub worker_id: Option<String>,
    /// Result as JSON when done.
    pub result_json: Option<String>,
    /// Error when failed.
    pub error: Option<String>,
    /// The id of the token that submitted it (`None` for jobs from before tokens).
    #[sqlx(rename = "token_id")]
    pub owner: Option<String>,
}

/// One job metric.
#[derive(Clone, Debug, FromRow)]
pub(crate) struct JobMetricRecord {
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
pub(crate) fn fine_status_name(s: kestrel_core::env::FineStatus) -> &'static str {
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

/// Rows per multi-row INSERT: 11 parameters a row, under the 32,766 bound parameters SQLite allows
/// since 3.32 (the bundled library is newer) and PostgreSQL's 65,535.
const ROWS_PER_INSERT: usize = 2_900;

/// Inserts (step, uav, detection) rows of any number of images into transaction `$tx`, each
/// image at most once (the `images` table says which are stored), up to [`ROWS_PER_INSERT`] rows
/// a statement: the fewer round trips, the closer to the engine's own speed. Evaluates to the
/// rows inserted.
macro_rules! insert_detections_flat {
    ($tx:ident, $d:ident, $db:ty, $mission:expr, $rows:expr) => {{
        let rows: &[(u32, u32, &DetectionRow)] = $rows;
        let mut inserted: u64 = 0;
        if !rows.is_empty() {
            let seq: i64 =
                sqlx::query($d.sql("SELECT seq FROM missions WHERE id = ?")).bind($mission).fetch_one(&mut *$tx).await?.get(0);
            // Which images are new: claim each (step, uav) once, in one statement; RETURNING lists
            // the rows actually inserted (those not stored before).
            let images: std::collections::BTreeSet<(u32, u32)> = rows.iter().map(|(s, u, _)| (*s, *u)).collect();
            let images: Vec<(u32, u32)> = images.into_iter().collect();
            let mut new_images = std::collections::BTreeSet::new();
            for chunk in images.chunks(10_000) {
                let mut qb = sqlx::QueryBuilder::<$db>::new("INSERT INTO images (mission, step, uav) ");
                qb.push_values(chunk, |mut b, (step, uav)| {
                    b.push_bind(seq).push_bind(i64::from(*step)).push_bind(i64::from(*uav));
                });
                qb.push(" ON CONFLICT DO NOTHING RETURNING step, uav");
                // Its text changes with the number of images: not kept in the statement cache.
                for row in qb.build().persistent(false).fetch_all(&mut *$tx).await? {
                    new_images.insert((row.get::<i64, _>(0) as u32, row.get::<i64, _>(1) as u32));
                }
            }
            let fresh: Vec<&(u32, u32, &DetectionRow)> =
                rows.iter().filter(|(s, u, _)| new_images.contains(&(*s, *u))).collect();
            for chunk in fresh.chunks(ROWS_PER_INSERT) {
                let mut qb = sqlx::QueryBuilder::<$db>::new(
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
                // almost every step, and cached, each such statement (tens of thousands of
                // parameters) would hold memory until sqlx's cache of 100 a connection evicted it.
                let full = chunk.len() == ROWS_PER_INSERT;
                inserted += qb.build().persistent(full).execute(&mut *$tx).await?.rows_affected();
            }
        }
        inserted
    }};
}

/// Fine tasks a statement of [`upsert_fine_tasks`] (11 parameters a row, under SQLite's 32,766).
const FINE_TASKS_PER_UPSERT: usize = 2_900;

/// Upserts fine tasks into transaction `$tx`, many a statement: a mission's last commit can
/// carry thousands, and one statement each cost more than its 3 MB snapshot.
macro_rules! upsert_fine_tasks {
    ($tx:ident, $db:ty, $mission:expr, $fine:expr) => {{
        let fine: &[FineTaskReport] = $fine;
        for chunk in fine.chunks(FINE_TASKS_PER_UPSERT) {
            let mut qb = sqlx::QueryBuilder::<$db>::new(
                "INSERT INTO fine_tasks (mission_id, id, task, element, priority, status, deadline, views_done, cooperators, views_json, offered_by) ",
            );
            qb.push_values(chunk, |mut b, f| {
                let coop = serde_json::to_string(&f.cooperators).unwrap_or_else(|_| "[]".into());
                let views = serde_json::to_string(&f.views).unwrap_or_else(|_| "[]".into());
                b.push_bind($mission)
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
            qb.build().persistent(chunk.len() == FINE_TASKS_PER_UPSERT).execute(&mut *$tx).await?;
        }
    }};
}

/// Elements a statement of [`upsert_elements`] (9 parameters a row, under SQLite's 32,766).
const ELEMENTS_PER_UPSERT: usize = 3_600;

/// Upserts elements into transaction `$tx`, many a statement (9 parameters a row).
macro_rules! upsert_elements {
    ($tx:ident, $db:ty, $mission:expr, $elements:expr) => {{
        let elements: &[ElementReport] = $elements;
        for chunk in elements.chunks(ELEMENTS_PER_UPSERT) {
            let mut qb = sqlx::QueryBuilder::<$db>::new(
                "INSERT INTO elements (mission_id, task, element, class, weight, captured, c_coarse, q_final, suspected) ",
            );
            qb.push_values(chunk, |mut b, e| {
                b.push_bind($mission)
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
            qb.build().persistent(chunk.len() == ELEMENTS_PER_UPSERT).execute(&mut *$tx).await?;
        }
    }};
}

/// Upserts UAV `$i` of a mission, with the worker holding its lease, into transaction `$tx`.
macro_rules! upsert_uav {
    ($tx:ident, $d:ident, $mission:expr, $i:expr, $u:expr, $worker:expr) => {{
        let u: &UavReport = $u;
        sqlx::query($d.sql(
            "INSERT INTO uavs (mission_id, uav, x, y, z, energy, assignment, worker_id) VALUES (?, ?, ?, ?, ?, ?, ?, ?)
             ON CONFLICT (mission_id, uav) DO UPDATE SET x = excluded.x, y = excluded.y, z = excluded.z,
               energy = excluded.energy, assignment = excluded.assignment, worker_id = excluded.worker_id",
        ))
        .bind($mission)
        .bind($i as i64)
        .bind(u.position.x)
        .bind(u.position.y)
        .bind(u.position.z)
        .bind(u.energy)
        .bind(assignment_name(u.assignment))
        .bind($worker)
        .execute(&mut *$tx)
        .await?;
    }};
}

impl Store {
    /// Opens the database (a SQLite file is created if missing) and brings its schema up to date;
    /// mission leases last `lease` past their last renewal.
    pub(crate) async fn open(database: &Database, lease: Duration) -> Result<Self> {
        let store = Store::connect(database, lease, 16).await?;
        match &store.pool {
            Pool::Sqlite(pool) => sqlx::migrate!("../migrations").run(pool).await?,
            Pool::Postgres(pool) => sqlx::migrate!("../migrations/postgres").run(pool).await?,
        }
        Ok(store)
    }

    /// Another handle on a database [`Store::open`] has brought up to date, with at most
    /// `connections` connections of its own to PostgreSQL (SQLite: at most 4, its one writer at a
    /// time needs no more): the lease keeper's, so that its renewals never queue behind step commits.
    pub(crate) async fn connect(database: &Database, lease: Duration, connections: u32) -> Result<Self> {
        let pool = match database {
            Database::Sqlite(path) => {
                let url = format!("sqlite://{}", path.display());
                let options = SqliteConnectOptions::from_str(&url)?
                    .create_if_missing(true)
                    .journal_mode(SqliteJournalMode::Wal)
                    .synchronous(SqliteSynchronous::Full)
                    .busy_timeout(Duration::from_secs(10))
                    .foreign_keys(true);
                Pool::Sqlite(SqlitePoolOptions::new().max_connections(connections.min(4)).connect_with(options).await?)
            }
            Database::Postgres(url) => {
                // A replica paused inside a transaction (SIGSTOP, a VM freeze) must not hold its
                // row locks, and so its missions, much past its lease: the server ends such a session.
                // At least a second, so that a live commit slowed by a busy machine is not cut off.
                let idle_ms = lease.as_millis().clamp(1_000, 60_000).to_string();
                let options =
                    PgConnectOptions::from_str(url)?.options([("idle_in_transaction_session_timeout", idle_ms)]);
                Pool::Postgres(
                    PgPoolOptions::new()
                        .max_connections(connections)
                        .acquire_timeout(Duration::from_secs(10))
                        .connect_with(options)
                        .await?,
                )
            }
        };
        Ok(Store { pool, lease_ms: lease.as_millis().min(i64::MAX as u128) as i64 })
    }

    /// `sqlite` or `postgres`, for logs and `/metrics`.
    pub(crate) fn engine(&self) -> &'static str {
        match self.pool {
            Pool::Sqlite(_) => "sqlite",
            Pool::Postgres(_) => "postgres",
        }
    }

    /// What readiness checks: whether U0 can take the write lock it commits steps under now
    /// (taken and released, nothing written: SQLite's database lock, within its busy timeout;
    /// on PostgreSQL a writer's lock on the mission leases, within 5 s, which a read-only
    /// server refuses), and the migrations applied against those this build knows.
    pub(crate) async fn readiness(&self) -> Readiness {
        on_backend!(self, pool, d, DB => {
            let writable = async {
                let mut tx = begin!(pool, d);
                if d == Dialect::Postgres {
                    sqlx::query("SET LOCAL lock_timeout = '5s'").execute(&mut *tx).await?;
                    sqlx::query("LOCK TABLE mission_leases IN ROW EXCLUSIVE MODE").execute(&mut *tx).await?;
                }
                tx.rollback().await?;
                Ok::<(), StoreError>(())
            }
            .await
            .map_err(|e| e.to_string());
            let known = match d {
                Dialect::Sqlite => sqlx::migrate!("../migrations"),
                Dialect::Postgres => sqlx::migrate!("../migrations/postgres"),
            }
            .iter()
            .filter(|m| m.migration_type.is_up_migration())
            .count();
            let applied = sqlx::query(d.sql("SELECT COUNT(*) FROM _sqlx_migrations WHERE success"))
                .fetch_one(pool)
                .await
                .map(|r| r.get::<i64, _>(0) as usize)
                .map_err(|e| e.to_string());
            Readiness { writable, applied, known }
        })
    }

    /// How many missions and jobs there are in each status, for `/metrics`.
    pub(crate) async fn status_counts(&self) -> Result<StatusCounts> {
        on_backend!(self, pool, d, DB => {
            let mut counts = StatusCounts::default();
            for (sql, into) in [
                ("SELECT status, COUNT(*) FROM missions GROUP BY status", &mut counts.missions),
                ("SELECT status, COUNT(*) FROM jobs GROUP BY status", &mut counts.jobs),
            ] {
                let rows = sqlx::query(d.sql(sql)).fetch_all(pool).await?;
                *into = rows.iter().map(|r| (r.get::<String, _>(0), r.get::<i64, _>(1).max(0) as u64)).collect();
            }
            Ok(counts)
        })
    }

    /// Creates a mission with its task points, elements and UAVs in one transaction, its lease
    /// held by `replica`. With an idempotency key already used, creates nothing and returns the
    /// earlier mission; with its owner at its quota of running missions (counted in the same
    /// transaction), nothing either.
    pub(crate) async fn insert_mission(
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
                        && row.get::<String, _>(3) == m.policy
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
    pub(crate) async fn mission(&self, id: &str) -> Result<Option<MissionRecord>> {
        on_backend!(self, pool, d, DB => {
            let sql = "SELECT id, name, seed, policy, lockstep, status, step, horizon, uavs, task_points, metrics_json, detections, error, created_at, token_id FROM missions WHERE id = ?";
            Ok(sqlx::query_as(d.sql(sql)).bind(id).fetch_optional(pool).await?)
        })
    }

    /// Missions newest first, at most `limit`, those created before the mission with key `before`
    /// when given, only those of token `owner` when given; each with its key, for the next page.
    pub(crate) async fn missions(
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
    pub(crate) async fn mission_spec(&self, id: &str) -> Result<Option<String>> {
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
    pub(crate) async fn running_mission(&self, id: &str) -> Result<Option<(MissionRecord, String, Option<String>)>> {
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

    /// Records replica `id` as alive now, reachable by workers at `grpc_url`.
    pub(crate) async fn register_replica(&self, id: &str, grpc_url: &str) -> Result<()> {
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
    pub(crate) async fn renew_leases(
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
    pub(crate) async fn live_replicas(&self, within: Duration) -> Result<Vec<(String, String)>> {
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
    pub(crate) async fn claim_missions(&self, replica: &str, own: bool, limit: i64) -> Result<Vec<(String, Fence)>> {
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
    pub(crate) async fn cancel_elsewhere(&self, id: &str, replica: &str) -> Result<bool> {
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

    /// Commits one step under `fence`: the mission's progress, the snapshot to resume from (when
    /// one is due), and every element, fine task and UAV that changed, all or nothing, and only
    /// if this replica still holds the mission's lease ([`StoreError::Fenced`] otherwise).
    /// The step's detection batches (`(step, uav, rows)`) go in the same transaction: one
    /// durable commit for the whole step, after which every batch can be acknowledged.
    #[allow(clippy::too_many_arguments)]
    pub(crate) async fn commit_step(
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
    pub(crate) async fn rewind(&self, fence: &Fence, id: &str, step: u32, fine_tasks: u32) -> Result<u64> {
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

    /// Marks a mission ended (completed, cancelled or failed), under `fence`.
    pub(crate) async fn finish_mission(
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

    /// The shot UAV `uav` took in step `step`, if it took one.
    pub(crate) async fn shot(&self, mission: &str, step: i64, uav: i64) -> Result<Option<ShotRecord>> {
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
    pub(crate) async fn best_detection(
        &self,
        mission: &str,
        task: i64,
        element: i64,
    ) -> Result<Option<DetectionRecord>> {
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
    pub(crate) async fn image_detections(&self, mission: &str, step: i64, uav: i64) -> Result<Vec<DetectionRecord>> {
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
    pub(crate) async fn shots(&self, mission: &str) -> Result<Vec<ShotRecord>> {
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
    pub(crate) async fn detections(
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
    pub(crate) async fn element_scores(&self, mission: &str) -> Result<Vec<(i64, i64, [f64; 4])>> {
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
    pub(crate) async fn elements(&self, mission: &str) -> Result<Vec<ElementRecord>> {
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
    pub(crate) async fn uavs(&self, mission: &str) -> Result<Vec<UavRecord>> {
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
    pub(crate) async fn image_stored(&self, mission: &str, step: u32, uav: u32) -> Result<bool> {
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
    pub(crate) async fn fine_tasks(&self, mission: &str) -> Result<Vec<FineTaskRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT id, task, element, priority, status, deadline, views_done, cooperators, views_json, offered_by FROM fine_tasks WHERE mission_id = ? ORDER BY id",
            ))
            .bind(mission)
            .fetch_all(pool)
            .await?)
        })
    }

    /// Registers a worker of `token_id`, forgetting the token's oldest beyond `keep` (their
    /// sessions, if any are open, go on; a reconnect asks them to register again). Returns how
    /// many were forgotten.
    pub(crate) async fn insert_worker(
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
    pub(crate) async fn worker(&self, id: &str) -> Result<Option<WorkerRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql("SELECT capabilities_json, token_id FROM workers WHERE id = ?"))
                .bind(id)
                .fetch_optional(pool)
                .await?)
        })
    }

    /// Stores a new token's hash, bound to the client certificate with hex SHA-256 `cert_sha256`
    /// when given; returns the row.
    pub(crate) async fn insert_token(
        &self,
        id: &str,
        name: &str,
        role: &str,
        secret_hash: &str,
        cert_sha256: Option<&str>,
    ) -> Result<TokenRecord> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "INSERT INTO tokens (id, name, role, secret_hash, cert_sha256) VALUES (?, ?, ?, ?, ?)
                 RETURNING id, name, role, secret_hash, created_at, revoked_at, cert_sha256",
            ))
            .bind(id)
            .bind(name)
            .bind(role)
            .bind(secret_hash)
            .bind(cert_sha256)
            .fetch_one(pool)
            .await?)
        })
    }

    /// Every token, oldest first.
    pub(crate) async fn tokens(&self) -> Result<Vec<TokenRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT id, name, role, secret_hash, created_at, revoked_at, cert_sha256 FROM tokens ORDER BY created_at, id",
            ))
            .fetch_all(pool)
            .await?)
        })
    }

    /// One token by its id.
    pub(crate) async fn token(&self, id: &str) -> Result<Option<TokenRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql("SELECT id, name, role, secret_hash, created_at, revoked_at, cert_sha256 FROM tokens WHERE id = ?"))
                .bind(id)
                .fetch_optional(pool)
                .await?)
        })
    }

    /// Revokes a token; false if there is no such token (revoking twice keeps the first time).
    pub(crate) async fn revoke_token(&self, id: &str) -> Result<bool> {
        on_backend!(self, pool, d, DB => {
            let done = sqlx::query(d.sql("UPDATE tokens SET revoked_at = COALESCE(revoked_at, {now_text}) WHERE id = ?"))
                .bind(id)
                .execute(pool)
                .await?;
            Ok(done.rows_affected() == 1)
        })
    }

    /// Creates a queued job; with `key` used by `owner` before, creates nothing and names the
    /// earlier job; with `owner` at its quota of queued and running jobs (counted in the same
    /// transaction), creates nothing and returns the quota.
    pub(crate) async fn insert_job(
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
    pub(crate) async fn job(&self, id: &str) -> Result<Option<JobRecord>> {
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
    pub(crate) async fn jobs_page(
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
    pub(crate) async fn jobs_running_on(&self, replica: &str) -> Result<Vec<JobRecord>> {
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
    pub(crate) async fn requeue_orphaned_jobs(&self, within: Duration) -> Result<u64> {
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
    pub(crate) async fn claim_job(&self, replica: &str, worker: &str) -> Result<Option<JobRecord>> {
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
    pub(crate) async fn update_job(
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
    pub(crate) async fn insert_job_metrics(&self, job: &str, metrics: &[(u64, String, f64)]) -> Result<()> {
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
    pub(crate) async fn job_metrics(&self, job: &str, after: Option<i64>, limit: i64) -> Result<Vec<JobMetricRecord>> {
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

#[cfg(test)]
pub(crate) mod tests;
