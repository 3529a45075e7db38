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
//!
//! Layout, one job a file: this file holds the engines, the error, the handle and its health;
//! `bulk` the multi-row writes that a mission's creation and its steps share; `missions`,
//! `leases` (replicas and who flies what), `steps` (a step's fenced commit and a resume's rewind),
//! `detections` (what a mission stored, read back), `workers`, `tokens` and `jobs`; `records` the
//! rows they return.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use dialect::Dialect;
use kestrel_core::env::{ElementReport, FineTaskReport, ShotReport, UavReport};
pub use kestrel_core::job::JobKind;
pub use kestrel_proto::status::{JobStatus, MissionStatus};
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

mod dialect;
#[macro_use]
mod bulk;
mod detections;
mod jobs;
mod leases;
mod missions;
mod records;
mod steps;
mod tokens;
mod workers;

pub use jobs::NotQueued;
pub use missions::{NewMission, NotCreated};
pub use records::*;

/// Handle to the database; cheap to clone.
#[derive(Clone, Debug)]
pub struct Store {
    /// Connection pool.
    pool: Pool,
    /// How long a mission lease lasts past its last renewal, in ms.
    lease_ms: i64,
}

/// The right to write one mission's steps: the replica that holds its lease and the fencing
/// token the lease had when this replica took it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fence {
    /// The replica's id.
    pub replica: String,
    /// The lease's token when taken.
    pub token: i64,
}

/// What [`Store::status_counts`] found: (status, count) of missions and of jobs.
#[derive(Clone, Debug, Default)]
pub struct StatusCounts {
    /// Missions by status.
    pub missions: Vec<(MissionStatus, u64)>,
    /// Jobs by status.
    pub jobs: Vec<(JobStatus, u64)>,
}

/// The (status, count) rows whose status `S` names; a row another program wrote with a status of
/// its own is left out, with a warning.
fn by_status<S: TryFrom<String, Error = kestrel_proto::status::UnknownStatus>>(
    rows: Vec<(String, u64)>,
) -> Vec<(S, u64)> {
    rows.into_iter()
        .filter_map(|(name, n)| match S::try_from(name) {
            Ok(s) => Some((s, n)),
            Err(e) => {
                tracing::warn!(error = %e, "a row's status is not one of this build's; it is not counted");
                None
            }
        })
        .collect()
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

impl Store {
    /// Opens the database (a SQLite file is created if missing) and brings its schema up to date;
    /// mission leases last `lease` past their last renewal.
    pub async fn open(database: &Database, lease: Duration) -> Result<Self> {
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
    pub async fn connect(database: &Database, lease: Duration, connections: u32) -> Result<Self> {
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
    pub fn engine(&self) -> &'static str {
        match self.pool {
            Pool::Sqlite(_) => "sqlite",
            Pool::Postgres(_) => "postgres",
        }
    }

    /// What readiness checks: whether U0 can take the write lock it commits steps under now
    /// (taken and released, nothing written: SQLite's database lock, within its busy timeout;
    /// on PostgreSQL a writer's lock on the mission leases, within 5 s, which a read-only
    /// server refuses), and the migrations applied against those this build knows.
    pub async fn readiness(&self) -> Readiness {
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
    pub async fn status_counts(&self) -> Result<StatusCounts> {
        on_backend!(self, pool, d, DB => {
            let (mut missions, mut jobs) = (Vec::new(), Vec::new());
            for (sql, into) in [
                ("SELECT status, COUNT(*) FROM missions GROUP BY status", &mut missions),
                ("SELECT status, COUNT(*) FROM jobs GROUP BY status", &mut jobs),
            ] {
                let rows = sqlx::query(d.sql(sql)).fetch_all(pool).await?;
                *into = rows.iter().map(|r| (r.get::<String, _>(0), r.get::<i64, _>(1).max(0) as u64)).collect();
            }
            Ok(StatusCounts { missions: by_status(missions), jobs: by_status(jobs) })
        })
    }
}

#[cfg(test)]
pub(crate) mod tests;
