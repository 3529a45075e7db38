//! TLS for both APIs when `kestrel serve` is given a certificate: rustls (aws-lc-rs) for REST
//! through tokio-rustls, and tonic's rustls acceptor for gRPC, from the same PEM files; with a
//! client CA, gRPC also verifies the client certificates workers present (mutual TLS).

use std::sync::Arc;

use rustls_pki_types::pem::PemObject;
use rustls_pki_types::{CertificateDer, PrivateKeyDer};
use tokio_rustls::rustls;

/// A server certificate chain and its private key, PEM-encoded.
#[derive(Clone, Debug)]
pub struct TlsIdentity {
    /// The certificate chain, leaf first.
    pub cert_pem: Vec<u8>,
    /// The private key (PKCS#8, PKCS#1 or SEC1).
    pub key_pem: Vec<u8>,
    /// CA certificates (PEM) that client certificates are verified against on the gRPC port;
    /// a client may still connect without one (operators, viewers), and a token bound to a
    /// certificate is accepted only with it.
    pub client_ca_pem: Option<Vec<u8>>,
}

/// Why the certificate could not be used.
#[derive(Debug, thiserror::Error)]
pub enum TlsError {
    /// The PEM files do not hold a certificate and a key.
    #[error("TLS certificate or key: {0}")]
    Pem(String),
    /// rustls refused them (a key that does not match the certificate, say).
    #[error("TLS: {0}")]
    Rustls(#[from] rustls::Error),
    /// tonic refused them.
    #[error("gRPC TLS: {0}")]
    Grpc(#[from] tonic::transport::Error),
}

impl TlsIdentity {
    /// The REST acceptor: HTTP/2 and HTTP/1.1 offered by ALPN.
    pub fn rest_acceptor(&self) -> Result<tokio_rustls::TlsAcceptor, TlsError> {
        let certs = CertificateDer::pem_slice_iter(&self.cert_pem)
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| TlsError::Pem(format!("certificate: {e}")))?;
        if certs.is_empty() {
            return Err(TlsError::Pem("no certificate in the certificate file".into()));
        }
        let key = PrivateKeyDer::from_pem_slice(&self.key_pem).map_err(|e| TlsError::Pem(format!("key: {e}")))?;
        let provider = Arc::new(rustls::crypto::aws_lc_rs::default_provider());
        let mut config = rustls::ServerConfig::builder_with_provider(provider)
            .with_safe_default_protocol_versions()?
            .with_no_client_auth()
            .with_single_cert(certs, key)?;
        config.alpn_protocols = vec![b"h2".to_vec(), b"http/1.1".to_vec()];
        Ok(tokio_rustls::TlsAcceptor::from(Arc::new(config)))
    }

    /// The gRPC server's TLS settings; a handshake not done within `handshake` is dropped.
    pub fn grpc_config(&self, handshake: std::time::Duration) -> tonic::transport::ServerTlsConfig {
        let identity = tonic::transport::Identity::from_pem(&self.cert_pem, &self.key_pem);
        let config = tonic::transport::ServerTlsConfig::new().identity(identity).timeout(handshake);
        match &self.client_ca_pem {
            Some(ca) => config.client_ca_root(tonic::transport::Certificate::from_pem(ca)).client_auth_optional(true),
            None => config,
        }
    }
}
