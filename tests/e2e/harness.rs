//! Real processes on loopback: a `kestrel serve` and `kestrel worker`s, each test in its own
//! folder with its own database and ports.
//!
//! The suite runs on either store: SQLite files by default, and PostgreSQL with
//! `KESTREL_E2E_STORE=postgres`, where each test's U0 gets a fresh database on the server that
//! `KESTREL_TEST_POSTGRES` names (`.ci/run` starts one and runs the suite once on each store).

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use kestrel_client::Rest;

/// The kestrel binary under test.
pub fn kestrel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_kestrel"))
}

/// A fresh folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kestrel-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A loopback port nothing listens on, for a client's "is U0 running there?" error: bound and
/// released. Every U0 of the suite binds port 0 and reports what it got.
pub fn closed_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port()).expect("free port")
}

/// Whether this run of the suite puts U0 on PostgreSQL (`KESTREL_E2E_STORE=postgres`).
pub fn on_postgres() -> bool {
    match std::env::var("KESTREL_E2E_STORE").as_deref() {
        Ok("postgres") => true,
        Ok("sqlite") | Err(_) => false,
        Ok(other) => panic!("KESTREL_E2E_STORE={other}: say sqlite or postgres"),
    }
}

/// The PostgreSQL server the suite tests against: `KESTREL_TEST_POSTGRES`, or else a throwaway
/// cluster in `target/pg` that `tests/postgres.sh start` starts once (and `tests/postgres.sh
/// stop` stops; `.ci/run` does both).
pub fn postgres_admin() -> &'static str {
    static URL: OnceLock<String> = OnceLock::new();
    URL.get_or_init(|| {
        if let Ok(url) = std::env::var("KESTREL_TEST_POSTGRES") {
            return url;
        }
        let out = Command::new(repo().join("tests/postgres.sh")).arg("start").output().expect("tests/postgres.sh");
        assert!(
            out.status.success(),
            "no KESTREL_TEST_POSTGRES, and tests/postgres.sh could not start a PostgreSQL cluster \
             (tests/setup.sh installs Debian's postgresql package):\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).lines().last().unwrap_or_default().trim().to_string()
    })
}

/// A fresh PostgreSQL database on the [`postgres_admin`] server, made with psql; its URL.
pub fn fresh_postgres(name: &str) -> String {
    let admin = postgres_admin();
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let name: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).take(40).collect();
    let db = format!("e2e_{name}_{}_{nanos}", std::process::id()).to_lowercase();
    let out = Command::new("psql")
        .arg(admin)
        .args(["-v", "ON_ERROR_STOP=1", "-qc", &format!("CREATE DATABASE {db}")])
        .output()
        .expect("psql");
    assert!(out.status.success(), "CREATE DATABASE: {}", String::from_utf8_lossy(&out.stderr));
    let base = admin.rsplit_once('/').map_or(admin, |(base, _)| base);
    format!("{base}/{db}")
}

/// The `--db` of a test's U0 in `dir`: `dir/kestrel.db`, or a fresh PostgreSQL database.
pub fn database_for(dir: &Path) -> String {
    if on_postgres() {
        fresh_postgres(&dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default())
    } else {
        dir.join("kestrel.db").to_string_lossy().to_string()
    }
}

/// The tokens a test's U0 accepts, minted with `kestrel token create` before it starts.
#[derive(Clone, Debug)]
pub struct Tokens {
    /// Creates and cancels missions and jobs.
    pub operator: String,
    /// Reads only.
    pub viewer: String,
    /// The workers' token.
    pub worker: String,
}

/// Mints a token of `role` in the database `db` with the real CLI.
pub fn mint(db: &str, role: &str, name: &str) -> String {
    let out = kestrel()
        .args(["token", "create", "--db", db])
        .args(["--role", role, "--name", name])
        .output()
        .expect("kestrel token create");
    assert!(out.status.success(), "kestrel token create: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).expect("utf-8").trim().to_string()
}

/// A running `kestrel serve`, killed on drop.
pub struct Server {
    child: Child,
    /// Its tokens.
    pub tokens: Tokens,
    /// REST base URL.
    pub http: String,
    /// gRPC URL.
    pub grpc: String,
    /// gRPC host:port.
    pub grpc_addr: String,
    /// `dir/kestrel.db`: the SQLite file, and the stem of the logs' names on either store.
    file: PathBuf,
    /// The `--db` it was started with.
    database: String,
    /// The (REST, gRPC) ports U0 printed it bound; a restart binds them again.
    ports: (u16, u16),
    /// `--lease-ttl-ms`.
    lease_ttl_ms: u64,
    /// `--snapshot-every`.
    snapshot_every: u32,
    /// More `kestrel serve` arguments, kept for restarts.
    extra: Vec<String>,
}

/// How to start a [`Server`]: [`Server::builder`], then [`ServerBuilder::start`].
pub struct ServerBuilder {
    /// The test's folder: its database and logs.
    dir: PathBuf,
    /// `--lease-ttl-ms`.
    lease_ttl_ms: u64,
    /// `--snapshot-every` (1: every step).
    snapshot_every: u32,
    /// More `kestrel serve` arguments.
    extra: Vec<String>,
    /// A fresh PostgreSQL database whatever store the suite runs on (several replicas need one).
    own_postgres: bool,
}

impl ServerBuilder {
    /// Snapshots stored only every `steps` steps.
    pub fn snapshot_every(mut self, steps: u32) -> Self {
        self.snapshot_every = steps;
        self
    }

    /// More `kestrel serve` arguments, kept for restarts.
    pub fn args(mut self, extra: &[&str]) -> Self {
        self.extra.extend(extra.iter().map(|s| s.to_string()));
        self
    }

    /// On a fresh PostgreSQL database of its own, whatever store the suite runs on.
    pub fn own_postgres(mut self) -> Self {
        self.own_postgres = true;
        self
    }

    /// Mints the tokens, then starts U0 on ports the system picks.
    pub fn start(self) -> Server {
        let database = if self.own_postgres {
            fresh_postgres(&self.dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default())
        } else {
            database_for(&self.dir)
        };
        Server::start_in(&self.dir, database, self.lease_ttl_ms, self.snapshot_every, self.extra)
    }
}

impl Server {
    /// Starts U0 on `dir`'s database with the defaults; [`Server::builder`] for anything else.
    pub fn start(dir: &Path, lease_ttl_ms: u64) -> Server {
        Self::builder(dir, lease_ttl_ms).start()
    }

    /// A U0 to start on `dir`'s database (`dir/kestrel.db`, or a PostgreSQL database of its
    /// name when the suite runs on PostgreSQL), UAV leases lasting `lease_ttl_ms`.
    pub fn builder(dir: &Path, lease_ttl_ms: u64) -> ServerBuilder {
        ServerBuilder {
            dir: dir.to_path_buf(),
            lease_ttl_ms,
            snapshot_every: 1,
            extra: Vec::new(),
            own_postgres: false,
        }
    }

    /// Mints the tokens in `database`, then starts U0 on it on ports the system picks, logging in `dir`.
    fn start_in(dir: &Path, database: String, lease_ttl_ms: u64, snapshot_every: u32, extra: Vec<String>) -> Server {
        let tokens = Tokens {
            operator: mint(&database, "operator", "e2e operator"),
            viewer: mint(&database, "viewer", "e2e viewer"),
            worker: mint(&database, "worker", "e2e workers"),
        };
        let file = dir.join("kestrel.db");
        Self::start_on(file, database, tokens, (0, 0), lease_ttl_ms, snapshot_every, extra)
    }

    /// Another U0 replica on this one's database, named `replica` (its log is
    /// `kestrel-<replica>.server.log`), with the same tokens, ports of its own and `extra` arguments.
    pub fn replica(&self, replica: &str, extra: &[&str]) -> Server {
        let mut args: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        args.extend(["--replica-id".to_string(), replica.to_string()]);
        Self::start_on(
            self.file.with_file_name(format!("kestrel-{replica}.db")),
            self.database.clone(),
            self.tokens.clone(),
            (0, 0),
            self.lease_ttl_ms,
            self.snapshot_every,
            args,
        )
    }

    /// Starts U0 on `ports` (0: the system picks, and U0 prints what it bound, so no port is
    /// handed on between a probe and U0's bind).
    #[allow(clippy::too_many_arguments)]
    fn start_on(
        file: PathBuf,
        database: String,
        tokens: Tokens,
        ports: (u16, u16),
        lease_ttl_ms: u64,
        snapshot_every: u32,
        extra: Vec<String>,
    ) -> Server {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(file.with_extension("server.log"))
            .expect("log file");
        let mut child = kestrel()
            .args(["serve", "--db", &database])
            .args(["--http", &format!("127.0.0.1:{}", ports.0), "--grpc", &format!("127.0.0.1:{}", ports.1)])
            .args(["--lease-ttl-ms", &lease_ttl_ms.to_string(), "--snapshot-every", &snapshot_every.to_string()])
            .args(&extra)
            .env("RUST_LOG", "info")
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .expect("start kestrel serve");
        let mut line = String::new();
        BufReader::new(child.stdout.take().expect("stdout")).read_line(&mut line).expect("read listening line");
        assert!(line.starts_with("listening "), "unexpected first line from kestrel serve: {line:?}");
        let bound = |key: &str| -> u16 {
            line.split_whitespace()
                .find_map(|w| w.strip_prefix(key))
                .and_then(|addr| addr.rsplit(':').next())
                .and_then(|port| port.parse().ok())
                .unwrap_or_else(|| panic!("no {key}PORT in {line:?}"))
        };
        let ports = (bound("http="), bound("grpc="));
        let grpc_addr = format!("127.0.0.1:{}", ports.1);
        Server {
            child,
            tokens,
            http: format!("http://127.0.0.1:{}", ports.0),
            grpc: format!("http://{grpc_addr}"),
            grpc_addr,
            file,
            database,
            ports,
            lease_ttl_ms,
            snapshot_every,
            extra,
        }
    }

    /// SIGKILLs the server and starts it again on the same database and ports.
    pub fn kill_and_restart(&mut self) {
        self.child.kill().expect("kill server");
        let _ = self.child.wait();
        let again = Self::start_on(
            self.file.clone(),
            self.database.clone(),
            self.tokens.clone(),
            self.ports,
            self.lease_ttl_ms,
            self.snapshot_every,
            self.extra.clone(),
        );
        *self = again;
    }

    /// The REST client, as an operator.
    pub fn rest(&self) -> Rest {
        Rest::new(&self.http).with_token(&self.tokens.operator)
    }

    /// A plain HTTP client from `builder` that sends the operator token with every request.
    pub fn http_client(&self, builder: reqwest::ClientBuilder) -> reqwest::Client {
        let mut headers = reqwest::header::HeaderMap::new();
        let bearer = format!("Bearer {}", self.tokens.operator).parse().expect("header value");
        headers.insert(reqwest::header::AUTHORIZATION, bearer);
        builder.default_headers(headers).build().expect("http client")
    }

    /// The database it runs on, as its `--db` (a SQLite path or a PostgreSQL URL).
    pub fn db(&self) -> &str {
        &self.database
    }

    /// The server's log file.
    pub fn log(&self) -> PathBuf {
        self.file.with_extension("server.log")
    }

    /// The server's log so far.
    pub fn log_text(&self) -> String {
        std::fs::read_to_string(self.log()).unwrap_or_default()
    }

    /// U0's resident memory now, in MiB (from /proc).
    pub fn rss_mib(&self) -> f64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).expect("U0's /proc status");
        let kib: f64 = status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            .expect("VmRSS in /proc status");
        kib / 1024.0
    }

    /// How many files (sockets included) U0 holds open now.
    pub fn open_files(&self) -> usize {
        std::fs::read_dir(format!("/proc/{}/fd", self.child.id())).map(|d| d.count()).unwrap_or(0)
    }

    /// Sends `signal` (STOP, CONT, KILL, ...) with kill(1).
    pub fn signal(&self, signal: &str) {
        let status =
            Command::new("kill").args([&format!("-{signal}"), &self.child.id().to_string()]).status().expect("kill");
        assert!(status.success(), "kill -{signal}");
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A running `kestrel worker`, killed on drop.
pub struct Worker(Child);

impl Worker {
    /// Starts a worker for up to `uavs` UAVs.
    pub fn start(server: &Server, uavs: u32, name: &str) -> Worker {
        Worker::start_with_policies(server, uavs, name, None)
    }

    /// [`Worker::start`], flying learned policies from `policies` (default: the shipped ones).
    pub fn start_with_policies(server: &Server, uavs: u32, name: &str, policies: Option<&Path>) -> Worker {
        Worker::spawn(server, uavs, name, policies, &server.tokens.worker)
    }

    /// Starts a worker with its own `token` instead of the server's worker token.
    pub fn start_with_token(server: &Server, uavs: u32, name: &str, token: &str) -> Worker {
        Worker::spawn(server, uavs, name, None, token)
    }

    fn spawn(server: &Server, uavs: u32, name: &str, policies: Option<&Path>, token: &str) -> Worker {
        let log = std::fs::File::create(server.file.with_extension(format!("{name}.log"))).expect("log file");
        // Workers of one U0 share a runs folder, as workers that may take over train jobs must.
        let runs = server.file.with_file_name("runs");
        let child = kestrel()
            .args(["worker", "--server", &server.grpc, "--uavs", &uavs.to_string(), "--name", name])
            .arg("--runs-dir")
            .arg(&runs)
            .args(policies.map(|p| vec!["--policies".into(), p.as_os_str().to_owned()]).unwrap_or_default())
            .env("KESTREL_WORKER_TOKEN", token)
            .env("RUST_LOG", "info")
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .expect("start kestrel worker");
        Worker(child)
    }

    /// Waits up to `limit` for the worker to exit by itself; its status, or `None` if it runs on.
    pub fn wait_exit(&mut self, limit: Duration) -> Option<std::process::ExitStatus> {
        let start = Instant::now();
        while start.elapsed() < limit {
            if let Ok(Some(status)) = self.0.try_wait() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        None
    }

    /// Sends `signal` (STOP, CONT, ...) with kill(1).
    pub fn signal(&self, signal: &str) {
        let status =
            Command::new("kill").args([&format!("-{signal}"), &self.0.id().to_string()]).status().expect("kill");
        assert!(status.success(), "kill -{signal}");
    }

    /// SIGKILL.
    pub fn kill(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.kill();
    }
}

/// Polls the mission until `done` says so, or panics after `limit`.
pub async fn wait_for(
    rest: &Rest,
    id: &str,
    limit: Duration,
    done: impl Fn(&kestrel_client::Mission) -> bool,
) -> kestrel_client::Mission {
    let start = Instant::now();
    loop {
        if let Ok(m) = rest.mission(id).await {
            if done(&m) {
                return m;
            }
            assert!(start.elapsed() < limit, "mission {id} stuck at step {} ({})", m.step, m.status);
        } else {
            assert!(start.elapsed() < limit, "U0 unreachable for {limit:?}");
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Polls a job until it is neither queued nor running, or panics after `limit`; returns it.
pub async fn wait_job(rest: &Rest, id: &str, limit: Duration) -> serde_json::Value {
    let start = Instant::now();
    loop {
        let j = rest.get_json(&format!("/jobs/{id}")).await.unwrap();
        if j["status"] != "running" && j["status"] != "queued" {
            return j;
        }
        assert!(start.elapsed() < limit, "job stuck: {j}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// Submits a preset mission over REST.
pub async fn submit(rest: &Rest, preset: &str, seed: u64, lockstep: bool) -> kestrel_client::Mission {
    let body = serde_json::json!({ "preset": { "name": preset, "seed": seed }, "lockstep": lockstep });
    create_mission(rest, &body).await.unwrap_or_else(|e| panic!("submit failed: {e}"))
}

/// `POST /missions` with `body` once U0 answers (retrying while it is not reachable yet); U0's
/// answer, a refusal included.
pub async fn create_mission(
    rest: &Rest,
    body: &serde_json::Value,
) -> Result<kestrel_client::Mission, kestrel_client::ClientError> {
    for _ in 0..100 {
        match rest.create_mission(body, None).await {
            Err(kestrel_client::ClientError::Http(_)) => tokio::time::sleep(Duration::from_millis(50)).await,
            answer => return answer,
        }
    }
    panic!("U0 never answered");
}

/// What the same mission gives in-process, and how many detections it stores (one per element in
/// each on-board screened image).
pub fn in_process(preset: kestrel_core::Preset, seed: u64) -> (kestrel_core::metrics::EpisodeMetrics, u64) {
    in_process_with(preset, seed, kestrel_core::eval::Method::GreedyFine)
}

/// [`in_process`] for the rule-based `method`.
pub fn in_process_with(
    preset: kestrel_core::Preset,
    seed: u64,
    method: kestrel_core::eval::Method,
) -> (kestrel_core::metrics::EpisodeMetrics, u64) {
    use kestrel_core::screening::Screener;
    let mut screener = kestrel_core::surrogate::CalibratedSurrogate::embedded();
    let mut env = kestrel_core::Environment::new(preset.generate(seed), method.options()).expect("valid preset");
    let mut policy = method.policy();
    env.reset(seed);
    let mut actions = vec![kestrel_core::Action::default(); env.agents()];
    let mut detections = 0u64;
    while !env.done() {
        policy.act(env.observations(), &mut actions);
        env.begin_step(&actions).expect("step");
        let mut screened = vec![Vec::new(); env.agents()];
        let frames: Vec<_> = env.frames().map(|(i, s, f)| (i, s, f.to_vec())).collect();
        for (i, s, f) in frames {
            detections += f.len() as u64;
            screener.screen(&f, &mut kestrel_core::screening::ScreeningRng::new(s), &mut screened[i]);
        }
        env.finish_step(&screened).expect("step");
    }
    (env.metrics(), detections)
}

/// Mission `done` (on the database `db`) completed as an undisturbed `preset` mission with
/// `seed` would: `kestrel eval`'s metrics, and each of its detections stored exactly once.
pub async fn assert_ended_as_in_process(
    db: &str,
    done: &kestrel_client::Mission,
    preset: kestrel_core::Preset,
    seed: u64,
) {
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let (expected, expected_detections) = in_process(preset, seed);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();
    assert_eq!(got, expected, "the mission must end exactly as an undisturbed one");
    let stored = stored_detections(db, &done.id).await;
    assert_eq!(stored as u64, expected_detections, "every detection stored exactly once");
    assert_eq!(done.detections, expected_detections, "the mission's count follows the rows");
    let distinct = count(
        db,
        "SELECT COUNT(*) FROM (SELECT DISTINCT step, uav, task, element FROM detections WHERE mission = (SELECT seq FROM missions WHERE id = ?)) AS d",
        &done.id,
    )
    .await;
    assert_eq!(distinct, stored, "no detection stored twice");
}

/// Detections stored for mission `id` in the database `db` (a `--db`).
pub async fn stored_detections(db: &str, id: &str) -> i64 {
    count(db, "SELECT COUNT(*) FROM detections WHERE mission = (SELECT seq FROM missions WHERE id = ?)", id).await
}

/// Counts rows in the database `db` (a `--db`, SQLite or PostgreSQL) with `sql`, whose one `?`
/// is the mission's id.
pub async fn count(db: &str, sql: &'static str, mission: &str) -> i64 {
    use sqlx::Row;
    if db.starts_with("postgres://") {
        let mut conn = <sqlx::PgConnection as sqlx::Connection>::connect(db).await.expect("connect to postgres");
        let sql = sql.replacen('?', "$1", 1);
        sqlx::query(sqlx::AssertSqlSafe(sql)).bind(mission).fetch_one(&mut conn).await.expect("query").get(0)
    } else {
        let options = sqlx::sqlite::SqliteConnectOptions::new().filename(db).read_only(true);
        let mut conn = sqlx::ConnectOptions::connect(&options).await.expect("open db");
        sqlx::query(sql).bind(mission).fetch_one(&mut conn).await.expect("query").get(0)
    }
}

/// The first column of the first row `sql` returns, as text, from the database `db`.
pub async fn first_text(db: &str, sql: &'static str) -> String {
    use sqlx::Row;
    if db.starts_with("postgres://") {
        let mut conn = <sqlx::PgConnection as sqlx::Connection>::connect(db).await.expect("connect to postgres");
        sqlx::query(sql).fetch_one(&mut conn).await.expect("query").get(0)
    } else {
        let options = sqlx::sqlite::SqliteConnectOptions::new().filename(db).read_only(true);
        let mut conn = sqlx::ConnectOptions::connect(&options).await.expect("open db");
        sqlx::query(sql).fetch_one(&mut conn).await.expect("query").get(0)
    }
}

/// Another process's hold on U0's write lock: SQLite's (BEGIN IMMEDIATE), or on PostgreSQL an
/// exclusive lock on the mission leases, which every step's commit needs.
pub enum WriteLock {
    /// A SQLite connection inside BEGIN IMMEDIATE.
    Sqlite(sqlx::SqliteConnection),
    /// A PostgreSQL connection holding the lock.
    Postgres(sqlx::PgConnection),
}

/// Takes U0's write lock in the database `db` (a `--db`) until released.
pub async fn hold_write_lock(db: &str) -> WriteLock {
    use sqlx::Connection;
    if db.starts_with("postgres://") {
        let mut conn = sqlx::PgConnection::connect(db).await.expect("connect to postgres");
        sqlx::query("BEGIN").execute(&mut conn).await.expect("begin");
        sqlx::query("LOCK TABLE mission_leases IN ACCESS EXCLUSIVE MODE").execute(&mut conn).await.expect("lock");
        WriteLock::Postgres(conn)
    } else {
        let options = sqlx::sqlite::SqliteConnectOptions::new().filename(db);
        let mut conn = sqlx::SqliteConnection::connect_with(&options).await.expect("open db");
        sqlx::query("BEGIN IMMEDIATE").execute(&mut conn).await.expect("begin immediate");
        WriteLock::Sqlite(conn)
    }
}

impl WriteLock {
    /// Lets go of the lock.
    pub async fn release(self) {
        match self {
            WriteLock::Sqlite(mut c) => sqlx::query("ROLLBACK").execute(&mut c).await.map(|_| ()),
            WriteLock::Postgres(mut c) => sqlx::query("ROLLBACK").execute(&mut c).await.map(|_| ()),
        }
        .expect("rollback");
    }
}

/// The public id of a token `kst_<id>_<secret>`, as `kestrel token revoke` takes it.
pub fn token_id(token: &str) -> &str {
    token.trim_start_matches("kst_").split('_').next().unwrap_or_default()
}

/// Revokes a token with the real CLI.
pub fn revoke(db: &str, token: &str) {
    let out =
        kestrel().args(["token", "revoke", "--db", db]).arg(token_id(token)).output().expect("kestrel token revoke");
    assert!(out.status.success(), "kestrel token revoke: {}", String::from_utf8_lossy(&out.stderr));
}

/// Pinned versions of the Python tools.
const REQUIREMENTS: &str = "tests/python/requirements.txt";

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A virtual environment with the pinned Python tools (grpcio, grpcurl, schemathesis, the
/// validators); created once per checkout.
pub fn venv() -> &'static PathBuf {
    static VENV: OnceLock<PathBuf> = OnceLock::new();
    VENV.get_or_init(|| {
        let dir = repo().join("target/e2e-venv");
        let marker = dir.join(".installed");
        let want = std::fs::read_to_string(repo().join(REQUIREMENTS)).expect("requirements");
        if std::fs::read_to_string(&marker).ok().as_deref() != Some(want.as_str()) {
            let ok =
                Command::new("python3").args(["-m", "venv"]).arg(&dir).status().expect("python3 -m venv").success();
            assert!(ok, "could not create {}", dir.display());
            let ok = Command::new(dir.join("bin/pip"))
                .args(["install", "--quiet", "--disable-pip-version-check", "-r"])
                .arg(repo().join(REQUIREMENTS))
                .status()
                .expect("pip")
                .success();
            assert!(ok, "pip install -r {REQUIREMENTS} failed");
            std::fs::write(&marker, want).expect("marker");
        }
        dir
    })
}
