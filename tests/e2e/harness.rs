//! Real processes on loopback: a `kestrel serve` and `kestrel worker`s, each test in its own
//! folder with its own SQLite file and ports.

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

/// A free loopback port (bound and released; good enough for a test).
pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port()).expect("free port")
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
pub fn mint(db: &Path, role: &str, name: &str) -> String {
    let out = kestrel()
        .args(["token", "create", "--db"])
        .arg(db)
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
    db: PathBuf,
    ports: (u16, u16),
    lease_ttl_ms: u64,
    snapshot_every: u32,
    /// More `kestrel serve` arguments, kept for restarts.
    extra: Vec<String>,
}

impl Server {
    /// Starts U0 on `dir/kestrel.db` with fixed ports (so workers find it again after a restart).
    pub fn start(dir: &Path, lease_ttl_ms: u64) -> Server {
        Self::start_with(dir, lease_ttl_ms, 1)
    }

    /// As [`Server::start`], storing snapshots only every `snapshot_every` steps.
    pub fn start_with(dir: &Path, lease_ttl_ms: u64, snapshot_every: u32) -> Server {
        Self::start_fresh(dir, lease_ttl_ms, snapshot_every, Vec::new())
    }

    /// As [`Server::start`], with more `kestrel serve` arguments.
    pub fn start_with_args(dir: &Path, lease_ttl_ms: u64, extra: &[&str]) -> Server {
        Self::start_fresh(dir, lease_ttl_ms, 1, extra.iter().map(|s| s.to_string()).collect())
    }

    /// Mints the tokens in `dir/kestrel.db`, then starts U0 on it with free ports.
    fn start_fresh(dir: &Path, lease_ttl_ms: u64, snapshot_every: u32, extra: Vec<String>) -> Server {
        let db = dir.join("kestrel.db");
        let tokens = Tokens {
            operator: mint(&db, "operator", "e2e operator"),
            viewer: mint(&db, "viewer", "e2e viewer"),
            worker: mint(&db, "worker", "e2e workers"),
        };
        Self::start_on(db, tokens, (free_port(), free_port()), lease_ttl_ms, snapshot_every, extra)
    }

    fn start_on(
        db: PathBuf,
        tokens: Tokens,
        ports: (u16, u16),
        lease_ttl_ms: u64,
        snapshot_every: u32,
        extra: Vec<String>,
    ) -> Server {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(db.with_extension("server.log"))
            .expect("log file");
        let mut child = kestrel()
            .args(["serve", "--db"])
            .arg(&db)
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
        let grpc_addr = format!("127.0.0.1:{}", ports.1);
        Server {
            child,
            tokens,
            http: format!("http://127.0.0.1:{}", ports.0),
            grpc: format!("http://{grpc_addr}"),
            grpc_addr,
            db,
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
            self.db.clone(),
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

    /// The database file.
    pub fn db(&self) -> &Path {
        &self.db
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
        let log = std::fs::File::create(server.db.with_extension(format!("{name}.log"))).expect("log file");
        // Workers of one U0 share a runs folder, as workers that may take over train jobs must.
        let runs = server.db.with_file_name("runs");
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
    use kestrel_core::policy::{GreedyFine, Policy};
    use kestrel_core::screening::Screener;
    let mut screener = kestrel_core::surrogate::CalibratedSurrogate::embedded();
    let options = kestrel_core::eval::Method::GreedyFine.options();
    let mut env = kestrel_core::Environment::new(preset.generate(seed), options).expect("valid preset");
    env.reset(seed);
    let mut actions = vec![kestrel_core::Action::default(); env.agents()];
    let mut detections = 0u64;
    while !env.done() {
        GreedyFine.act(env.observations(), &mut actions);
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

/// Detections stored for mission `id` in the SQLite file `db`.
pub async fn stored_detections(db: &Path, id: &str) -> i64 {
    count(db, "SELECT COUNT(*) FROM detections WHERE mission = (SELECT seq FROM missions WHERE id = ?)", id).await
}

/// Counts rows in the mission's SQLite file.
pub async fn count(db: &Path, sql: &'static str, mission: &str) -> i64 {
    use sqlx::Row;
    use sqlx::sqlite::SqliteConnectOptions;
    let options = SqliteConnectOptions::new().filename(db).read_only(true);
    let mut conn = sqlx::ConnectOptions::connect(&options).await.expect("open db");
    sqlx::query(sql).bind(mission).fetch_one(&mut conn).await.expect("query").get(0)
}

/// The public id of a token `kst_<id>_<secret>`, as `kestrel token revoke` takes it.
pub fn token_id(token: &str) -> &str {
    token.trim_start_matches("kst_").split('_').next().unwrap_or_default()
}

/// Revokes a token with the real CLI.
pub fn revoke(db: &Path, token: &str) {
    let out = kestrel()
        .args(["token", "revoke", "--db"])
        .arg(db)
        .arg(token_id(token))
        .output()
        .expect("kestrel token revoke");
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
