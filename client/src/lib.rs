//! kestrel-client: the Rust SDK. Typed gRPC clients for the mission, agent and job services
//! ([`grpc`]), and a small REST client ([`Rest`]) for what dashboards and scripts use. Light
//! enough to embed: it depends on the protocol crate only, not on the model.

use serde::{Deserialize, Serialize};

/// The generated gRPC clients and messages.
pub mod grpc {
    pub use kestrel_proto::v1::agent_service_client::AgentServiceClient;
    pub use kestrel_proto::v1::job_service_client::JobServiceClient;
    pub use kestrel_proto::v1::mission_service_client::MissionServiceClient;
    pub use kestrel_proto::v1::*;

    /// Connects the mission client to U0's gRPC address, e.g. `http://127.0.0.1:50051`.
    pub async fn missions(
        url: &str,
    ) -> Result<MissionServiceClient<tonic::transport::Channel>, tonic::transport::Error> {
        MissionServiceClient::connect(url.to_string()).await
    }

    /// Connects the job client.
    pub async fn jobs(url: &str) -> Result<JobServiceClient<tonic::transport::Channel>, tonic::transport::Error> {
        JobServiceClient::connect(url.to_string()).await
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
    /// running, completed, cancelled or failed.
    pub status: String,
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
}

/// A small REST client for U0.
#[derive(Clone, Debug)]
pub struct Rest {
    base: String,
    http: reqwest::Client,
}

impl Rest {
    /// A client for U0's REST address, e.g. `http://127.0.0.1:8080`.
    pub fn new(base: impl Into<String>) -> Self {
        Rest { base: base.into().trim_end_matches('/').to_string(), http: reqwest::Client::new() }
    }

    async fn read<T: serde::de::DeserializeOwned>(resp: reqwest::Response) -> Result<T, ClientError> {
        let status = resp.status();
        if status.is_success() {
            return Ok(resp.json().await?);
        }
        let text = resp.text().await?;
        Err(match serde_json::from_str::<ErrorBody>(&text) {
            Ok(b) => ClientError::Api {
                status: status.as_u16(),
                code: b.error.code,
                message: b.error.message,
                field: b.error.field,
            },
            Err(_) => ClientError::Api { status: status.as_u16(), code: "unknown".into(), message: text, field: None },
        })
    }

    /// `POST /missions` with a body such as `{"preset": {"name": "small", "seed": 1}}`.
    pub async fn create_mission(
        &self,
        body: &serde_json::Value,
        idempotency_key: Option<&str>,
    ) -> Result<Mission, ClientError> {
        let mut req = self.http.post(format!("{}/missions", self.base)).json(body);
        if let Some(k) = idempotency_key {
            req = req.header("Idempotency-Key", k);
        }
        Self::read(req.send().await?).await
    }

    /// `GET /missions/{id}`.
    pub async fn mission(&self, id: &str) -> Result<Mission, ClientError> {
        Self::read(self.http.get(format!("{}/missions/{id}", self.base)).send().await?).await
    }

    /// `GET /missions`.
    pub async fn missions(&self) -> Result<Vec<Mission>, ClientError> {
        #[derive(Deserialize)]
        struct List {
            missions: Vec<Mission>,
        }
        let l: List = Self::read(self.http.get(format!("{}/missions", self.base)).send().await?).await?;
        Ok(l.missions)
    }

    /// `DELETE /missions/{id}`.
    pub async fn cancel_mission(&self, id: &str) -> Result<Mission, ClientError> {
        Self::read(self.http.delete(format!("{}/missions/{id}", self.base)).send().await?).await
    }

    /// Any GET, as JSON (elements, tasks, detections, jobs, metrics).
    pub async fn get_json(&self, path: &str) -> Result<serde_json::Value, ClientError> {
        Self::read(self.http.get(format!("{}{path}", self.base)).send().await?).await
    }

    /// Any POST with a JSON body, as JSON.
    pub async fn post_json(&self, path: &str, body: &serde_json::Value) -> Result<serde_json::Value, ClientError> {
        Self::read(self.http.post(format!("{}{path}", self.base)).json(body).send().await?).await
    }
}
