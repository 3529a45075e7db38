//! Where U0 listens and how to reach it, for the client commands.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use kestrel_client::{Rest, grpc};

/// Where U0 listens, for the client commands.
#[derive(Args, Debug, Clone)]
pub struct Endpoint {
    /// U0's REST address.
    #[arg(long, default_value = "http://127.0.0.1:8080", global = true)]
    http: String,
    /// U0's gRPC address.
    #[arg(long, default_value = "http://127.0.0.1:50051", global = true)]
    grpc: String,
    /// Operator or viewer token (`kestrel token create`).
    #[arg(long, env = "KESTREL_TOKEN", hide_env_values = true, global = true)]
    token: Option<String>,
    /// PEM certificate to verify an `https://` U0 against (default: the system's roots).
    #[arg(long, env = "KESTREL_CA_CERT", global = true)]
    ca_cert: Option<PathBuf>,
}

/// The certificate at `path`, if one is given.
pub(crate) fn read_ca(path: Option<&PathBuf>) -> Result<Option<Vec<u8>>> {
    path.map(|p| std::fs::read(p).with_context(|| format!("--ca-cert: cannot read {}", p.display()))).transpose()
}

impl Endpoint {
    /// The REST client, with the token and the CA.
    pub(crate) fn rest(&self) -> Result<Rest> {
        let mut rest = Rest::new(&self.http);
        if let Some(ca) = read_ca(self.ca_cert.as_ref())? {
            rest = rest.with_ca(&ca)?;
        }
        Ok(match &self.token {
            Some(t) => rest.with_token(t),
            None => rest,
        })
    }

    /// A gRPC channel to U0, with the CA.
    pub(crate) async fn channel(&self) -> Result<grpc::Authed> {
        let ca = read_ca(self.ca_cert.as_ref())?;
        let channel =
            grpc::channel(&self.grpc, ca.as_deref()).await.with_context(|| format!("cannot reach {}", self.grpc))?;
        Ok(tonic::service::interceptor::InterceptedService::new(channel, grpc::Bearer::new(self.token.as_deref())))
    }
}
