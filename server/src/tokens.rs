//! Token administration, the one part of U0 used without a running server: `kestrel token
//! create|list|revoke` and `kestrel demo` mint, list and revoke bearer tokens straight in U0's
//! database (whoever can write it administers U0); a running U0 picks a change up
//! within `crate::auth::RELOAD_EVERY`.

use std::time::Duration;

pub use crate::role::Role;
use crate::store::{Store, StoreError};

/// A token as `kestrel token list` shows it (the secret is never kept, only its hash).
#[derive(Clone, Debug)]
pub struct TokenInfo {
    /// Public id, the `<id>` of `kst_<id>_<secret>`.
    pub id: String,
    /// Who or what it is for.
    pub name: String,
    /// What it may do.
    pub role: Role,
    /// Creation time, UTC.
    pub created_at: String,
    /// Revocation time, UTC, once revoked.
    pub revoked_at: Option<String>,
    /// Hex SHA-256 of the client certificate the token is bound to, if any.
    pub certificate_sha256: Option<String>,
}

impl From<crate::store::TokenRecord> for TokenInfo {
    fn from(t: crate::store::TokenRecord) -> Self {
        TokenInfo {
            id: t.id,
            name: t.name,
            role: t.role,
            created_at: t.created_at,
            revoked_at: t.revoked_at,
            certificate_sha256: t.cert_sha256,
        }
    }
}

/// Mints a token of `role` for `name` in the database at `db` (created and migrated when new);
/// returns it and the token itself, shown only this once.
pub async fn create(db: &crate::store::Database, role: Role, name: &str) -> Result<(TokenInfo, String), StoreError> {
    let store = Store::open(db, Duration::from_secs(3)).await?;
    let (record, token) = crate::auth::create_token(&store, role, name, None).await?;
    Ok((record.into(), token))
}

/// As [`create`], the token bound to the client certificate `cert_der` (its leaf, DER): U0
/// accepts it only on a TLS connection that presented that certificate (`kestrel serve
/// --tls-client-ca` verifies it against the CA).
pub async fn create_bound(
    db: &crate::store::Database,
    role: Role,
    name: &str,
    cert_der: &[u8],
) -> Result<(TokenInfo, String), StoreError> {
    let store = Store::open(db, Duration::from_secs(3)).await?;
    let hash = crate::auth::certificate_sha256(cert_der);
    let (record, token) = crate::auth::create_token(&store, role, name, Some(hash)).await?;
    Ok((record.into(), token))
}

/// The DER of the first certificate in `pem`, or why there is none.
pub fn first_certificate(pem: &[u8]) -> Result<Vec<u8>, String> {
    use rustls_pki_types::pem::PemObject;
    let first = rustls_pki_types::CertificateDer::pem_slice_iter(pem).next().ok_or("no certificate")?;
    Ok(first.map_err(|e| e.to_string())?.as_ref().to_vec())
}

/// Every token in the database at `db`, oldest first.
pub async fn list(db: &crate::store::Database) -> Result<Vec<TokenInfo>, StoreError> {
    let store = Store::open(db, Duration::from_secs(3)).await?;
    let tokens = store.tokens().await?;
    Ok(tokens.into_iter().map(TokenInfo::from).collect())
}

/// Revokes the token `id` in the database at `db`; false when there is no such token.
pub async fn revoke(db: &crate::store::Database, id: &str) -> Result<bool, StoreError> {
    let store = Store::open(db, Duration::from_secs(3)).await?;
    let revoked = store.revoke_token(id).await?;
    Ok(revoked)
}
