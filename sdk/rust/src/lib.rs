//! kestrel-client: the Rust SDK. Typed gRPC clients for the mission, agent and job services
//! ([`grpc`]), and a small REST client ([`Rest`]) for what dashboards and scripts use. Light
//! enough to embed: it depends on the protocol crate only, not on the model.
//!
//! Layout: [`grpc`] re-exports the generated clients and messages and adds connections that carry
//! a bearer token; [`Rest`] and its [`Mission`] cover the REST calls; [`MissionStatus`] and
//! [`JobStatus`] are the protocol's statuses, by name; [`ClientError`] is every failure, with the
//! field U0 named.
//!
//! # Examples
//!
//! REST: create a mission from a preset and read it back (an operator token, `kestrel token
//! create --role operator`).
//!
//! ```no_run
//! # async fn example() -> Result<(), kestrel_client::ClientError> {
//! use kestrel_client::Rest;
//! let rest = Rest::new("http://127.0.0.1:8080").with_token("kst_...");
//! let body = serde_json::json!({ "preset": { "name": "small", "seed": 12 }, "lockstep": true });
//! let mission = rest.create_mission(&body, Some("my-retry-key")).await?;
//! println!("{} is {}", mission.id, rest.mission(&mission.id).await?.status);
//! # Ok(()) }
//! ```
//!
//! `MissionService`: watch a mission to its end, then page through the list.
//!
//! ```no_run
//! # async fn example() -> Result<(), Box<dyn std::error::Error>> {
//! use kestrel_client::grpc;
//! let mut missions = grpc::missions("http://127.0.0.1:50051", Some("kst_...")).await?;
//! let mut updates = missions.watch_mission(grpc::WatchMissionRequest { id: "ID".into() }).await?.into_inner();
//! while let Some(m) = updates.message().await? {
//!     println!("step {} of {}: {}", m.step, m.horizon, grpc::mission_status_name(m.status));
//! }
//! let mut page_token = String::new();
//! loop {
//!     let page = missions.list_missions(grpc::ListMissionsRequest { page_size: 100, page_token }).await?.into_inner();
//!     page.missions.iter().for_each(|m| println!("{}", m.id));
//!     if page.next_page_token.is_empty() { break }
//!     page_token = page.next_page_token;
//! }
//! # Ok(()) }
//! ```
//!
//! `JobService`: submit an evaluation and follow its metrics.
//!
//! ```no_run
//! # async fn example() -> Result<(), Box<dyn std::error::Error>> {
//! use kestrel_client::grpc;
//! let mut jobs = grpc::jobs("http://127.0.0.1:50051", Some("kst_...")).await?;
//! let spec = r#"{"scenario": "small", "method": "greedy-fine", "episodes": 5, "seed": 1000}"#;
//! let job = jobs.submit_job(grpc::SubmitJobRequest { kind: "eval".into(), spec_json: spec.into(), ..Default::default() }).await?.into_inner();
//! let mut metrics = jobs.watch_job_metrics(grpc::WatchJobMetricsRequest { id: job.id, after_step: 0 }).await?.into_inner();
//! while let Some(m) = metrics.message().await? {
//!     println!("{} {} = {}", m.step, m.name, m.value);
//! }
//! # Ok(()) }
//! ```
//!
//! `AgentService` (a worker token, `--role worker`): register a worker. The session that follows
//! streams leases, observations and screening requests; `kestrel-worker` is the full client.
//!
//! ```no_run
//! # async fn example() -> Result<(), Box<dyn std::error::Error>> {
//! use kestrel_client::grpc;
//! let mut agents = grpc::agents("http://127.0.0.1:50051", Some("kst_...")).await?;
//! let capabilities = grpc::Capabilities { policies: vec!["greedy-fine".into()], screener: "surrogate".into(), max_uavs: 4, jobs: false };
//! let worker = agents.register(grpc::RegisterRequest { name: "my-worker".into(), capabilities: Some(capabilities) }).await?;
//! println!("worker {}", worker.into_inner().worker_id);
//! # Ok(()) }
//! ```

pub use kestrel_proto::status::{JobStatus, MissionStatus};
use serde::{Deserialize, Serialize};

/// The generated gRPC clients and messages, and connections that carry a bearer token.
pub mod grpc {
    pub use kestrel_proto::status::{job_status_name, mission_status_name};
    pub use kestrel_proto::v1::agent_service_client::AgentServiceClient;
    pub use kestrel_proto::v1::job_service_client::JobServiceClient;
    pub use kestrel_proto::v1::mission_service_client::MissionServiceClient;
    pub use kestrel_proto::v1::*;

    use tonic::service::interceptor::InterceptedService;
    use tonic::transport::Channel;

    /// Adds `authorization: Bearer <token>` to every call (U0 refuses calls without one).
    #[derive(Clone, Debug)]
    pub struct Bearer(Option<tonic::metadata::MetadataValue<tonic::metadata::Ascii>>);

    impl Bearer {
        /// The header for `token`; `None` sends none. A token that is not ASCII sends none
        /// either, and U0 answers UNAUTHENTICATED.
        pub fn new(token: Option<&str>) -> Self {
            Bearer(token.and_then(|t| format!("Bearer {t}").parse().ok()))
        }
    }

    impl tonic::service::Interceptor for Bearer {
        fn call(&mut self, mut req: tonic::Request<()>) -> Result<tonic::Request<()>, tonic::Status> {
            if let Some(v) = &self.0 {
                req.metadata_mut().insert("authorization", v.clone());
            }
            Ok(req)
        }
    }

    /// A channel to U0 whose calls carry a token.
    pub type Authed = InterceptedService<Channel, Bearer>;

    /// How long connecting to U0 may take.
    pub const CONNECT_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(5);
    /// How long a call may wait for U0's answer to begin (a stream's messages may come later).
    pub const CALL_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(30);

    /// A channel to U0's gRPC address. An `https://` address is verified against `ca_pem` (a
    /// PEM certificate, for a U0 with its own CA) or else the system's roots.
    pub async fn channel(url: &str, ca_pem: Option<&[u8]>) -> Result<Channel, tonic::transport::Error> {
        channel_as(url, ca_pem, None).await
    }

    /// As [`channel`], presenting the client certificate and key `identity` (PEM, certificate
    /// first) over TLS: a worker whose token is bound to its certificate (mutual TLS).
    pub async fn channel_as(
        url: &str,
        ca_pem: Option<&[u8]>,
        identity: Option<(&[u8], &[u8])>,
    ) -> Result<Channel, tonic::transport::Error> {
        let mut endpoint = tonic::transport::Endpoint::from_shared(url.to_string())?
            .connect_timeout(CONNECT_TIMEOUT)
            .timeout(CALL_TIMEOUT);
        if url.starts_with("https://") {
            let tls = tonic::transport::ClientTlsConfig::new();
            let tls = match ca_pem {
                Some(pem) => tls.ca_certificate(tonic::transport::Certificate::from_pem(pem)),
                None => tls.with_native_roots(),
            };
            let tls = match identity {
                Some((cert, key)) => tls.identity(tonic::transport::Identity::from_pem(cert, key)),
                None => tls,
            };
            endpoint = endpoint.tls_config(tls)?;
        }
        endpoint.connect().await
    }

    /// Connects the mission client to U0's gRPC address, e.g. `http://127.0.0.1:50051` (for a
    /// U0 whose certificate the system does not trust, wrap [`channel`] with its CA yourself:
    /// `MissionServiceClient::with_interceptor(channel(url, Some(ca)).await?, Bearer::new(token))`).
    pub async fn missions(
        url: &str,
        token: Option<&str>,
    ) -> Result<MissionServiceClient<Authed>, tonic::transport::Error> {
        Ok(MissionServiceClient::with_interceptor(channel(url, None).await?, Bearer::new(token)))
    }

    /// Connects the job client.
    pub async fn jobs(url: &str, token: Option<&str>) -> Result<JobServiceClient<Authed>, tonic::transport::Error> {
        Ok(JobServiceClient::with_interceptor(channel(url, None).await?, Bearer::new(token)))
    }

    /// Connects the agent client (a worker token).
    pub async fn agents(url: &str, token: Option<&str>) -> Result<AgentServiceClient<Authed>, tonic::transport::Error> {
        Ok(AgentServiceClient::with_interceptor(channel(url, None).await?, Bearer::new(token)))
    }
}

/// A failed REST call.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// U0 answered with an error body.
    #[error("{status}: {code}: {message}{}", field.as_ref().map(|f| format!(" (field {f})")).unwrap_or_default())]
    Api {
        /// HTTP status.
        status: u16,
        /// Stable error code.
        code: String,
        /// Message.
        message: String,
        /// Field at fault.
        field: Option<String>,
    },
    /// The request did not get an answer.
    #[error("request failed: {0}")]
    Http(#[from] reqwest::Error),
}

#[derive(Deserialize)]
struct ErrorBody {
    error: ErrorDetail,
}

#[derive(Deserialize)]
struct ErrorDetail {
    code: String,
    message: String,
    field: Option<String>,
}

/// A mission as the REST API returns it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Mission {
    /// Id.
    pub id: String,
    /// Name.
    pub name: String,
    /// Where it is in its life.
    pub status: MissionStatus,
    /// Steps committed.
    pub step: u64,
    /// Most steps.
    pub horizon: u64,
    /// Detections stored.
    pub detections: u64,
    /// Metrics, as `kestrel eval` names them.
    pub metrics: serde_json::Value,
    /// Why it failed.
    pub error: Option<String>,
    /// The id of the token that created it (an operator sees only its own missions).
    #[serde(default)]
    pub owner: Option<String>,
}

/// A small REST client for U0.
#[derive(Clone, Debug)]
pub struct Rest {
    /// U0's REST address, without a trailing slash.
    base: String,
    /// The connection pool.
    http: reqwest::Client,
    /// Bearer token sent with every request.
    token: Option<String>,
}

impl Rest {
    /// A client for U0's REST address, e.g. `http://127.0.0.1:8080`, sending no token.
    pub fn new(base: impl Into<String>) -> Self {
        let http = Self::builder().build().unwrap_or_default();
        Rest { base: base.into().trim_end_matches('/').to_string(), http, token: None }
    }

    /// The HTTP client's settings: the SDK's connect and call timeouts.
    fn builder() -> reqwest::ClientBuilder {
        reqwest::Client::builder().connect_timeout(grpc::CONNECT_TIMEOUT).timeout(grpc::CALL_TIMEOUT)
    }

    /// The same client, trusting the PEM certificate `ca_pem` for an `https://` U0 (besides the
    /// system's roots).
    pub fn with_ca(mut self, ca_pem: &[u8]) -> Result<Self, ClientError> {
        let ca = reqwest::Certificate::from_pem(ca_pem)?;
        self.http = Self::builder().add_root_certificate(ca).build()?;
        Ok(self)
    }

    /// The same client, sending `Authorization: Bearer <token>` (`kestrel token create`).
    pub fn with_token(mut self, token: impl Into<String>) -> Self {
        self.token = Some(token.into());
        self
    }

    fn request(&self, method: reqwest::Method, path: &str) -> reqwest::RequestBuilder {
        let req = self.http.request(method, format!("{}{path}", self.base));
        match &self.token {
            Some(t) => req.bearer_auth(t),
            None => req,
        }
    }

    async fn read<T: serde::de::DeserializeOwned>(resp: reqwest::Response) -> Result<T, ClientError> {
        if resp.status().is_success() {
            return Ok(resp.json().await?);
        }
        Err(Self::error(resp).await)
    }

    /// The API's error body of a failed response as a [`ClientError`].
    async fn error(resp: reqwest::Response) -> ClientError {
        let status = resp.status();
        let text = match resp.text().await {
            Ok(t) => t,
            Err(e) => return e.into(),
        };
        match serde_json::from_str::<ErrorBody>(&text) {
            Ok(b) => ClientError::Api {
                status: status.as_u16(),
                code: b.error.code,
                message: b.error.message,
                field: b.error.field,
            },
            Err(_) => ClientError::Api { status: status.as_u16(), code: "unknown".into(), message: text, field: None },
        }
    }

    /// `POST /missions` with a body such as `{"preset": {"name": "small", "seed": 1}}`.
    pub async fn create_mission(
        &self,
        body: &serde_json::Value,
        idempotency_key: Option<&str>,
    ) -> Result<Mission, ClientError> {
        let mut req = self.request(reqwest::Method::POST, "/missions").json(body);
        if let Some(k) = idempotency_key {
            req = req.header("Idempotency-Key", k);
        }
        Self::read(req.send().await?).await
    }

    /// `GET /missions/{id}`.
    pub async fn mission(&self, id: &str) -> Result<Mission, ClientError> {
        Self::read(self.request(reqwest::Method::GET, &format!("/missions/{id}")).send().await?).await
    }

    /// `GET /missions`, every page: all missions, newest first.
    pub async fn missions(&self) -> Result<Vec<Mission>, ClientError> {
        #[derive(Deserialize)]
        struct Page {
            missions: Vec<Mission>,
            next_cursor: Option<i64>,
        }
        let (mut all, mut path) = (Vec::new(), "/missions?limit=1000".to_string());
        loop {
            let page: Page = Self::read(self.request(reqwest::Method::GET, &path).send().await?).await?;
            all.extend(page.missions);
            match page.next_cursor {
                Some(c) => path = format!("/missions?limit=1000&cursor={c}"),
                None => return Ok(all),
            }
        }
    }

    /// `DELETE /missions/{id}`.
    pub async fn cancel_mission(&self, id: &str) -> Result<Mission, ClientError> {
        Self::read(self.request(reqwest::Method::DELETE, &format!("/missions/{id}")).send().await?).await
    }

    /// Any GET, as JSON (elements, tasks, detections, jobs, metrics).
    pub async fn get_json(&self, path: &str) -> Result<serde_json::Value, ClientError> {
        Self::read(self.request(reqwest::Method::GET, path).send().await?).await
    }

    /// Any GET, as bytes (an element's evidence image: `/missions/{id}/elements/{task}/{element}/image`).
    pub async fn get_bytes(&self, path: &str) -> Result<Vec<u8>, ClientError> {
        let resp = self.request(reqwest::Method::GET, path).send().await?;
        if resp.status().is_success() { Ok(resp.bytes().await?.to_vec()) } else { Err(Self::error(resp).await) }
    }

    /// Any POST with a JSON body, as JSON.
    pub async fn post_json(&self, path: &str, body: &serde_json::Value) -> Result<serde_json::Value, ClientError> {
        Self::read(self.request(reqwest::Method::POST, path).json(body).send().await?).await
    }
}
