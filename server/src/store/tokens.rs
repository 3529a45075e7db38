//! Bearer tokens, stored by hash.

use super::*;
use crate::role::Role;

impl Store {
    /// Stores a new token's hash, bound to the client certificate with hex SHA-256 `cert_sha256`
    /// when given; returns the row.
    pub async fn insert_token(
        &self,
        id: &str,
        name: &str,
        role: Role,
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
            .bind(role.name())
            .bind(secret_hash)
            .bind(cert_sha256)
            .fetch_one(pool)
            .await?)
        })
    }

    /// Every token, oldest first.
    pub async fn tokens(&self) -> Result<Vec<TokenRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT id, name, role, secret_hash, created_at, revoked_at, cert_sha256 FROM tokens ORDER BY created_at, id",
            ))
            .fetch_all(pool)
            .await?)
        })
    }

    /// One token by its id.
    pub async fn token(&self, id: &str) -> Result<Option<TokenRecord>> {
        on_backend!(self, pool, d, DB => {
            Ok(sqlx::query_as(d.sql(
                "SELECT id, name, role, secret_hash, created_at, revoked_at, cert_sha256 FROM tokens WHERE id = ?",
            ))
            .bind(id)
            .fetch_optional(pool)
            .await?)
        })
    }

    /// Revokes a token; false if there is no such token (revoking twice keeps the first time).
    pub async fn revoke_token(&self, id: &str) -> Result<bool> {
        on_backend!(self, pool, d, DB => {
            let done = sqlx::query(d.sql("UPDATE tokens SET revoked_at = COALESCE(revoked_at, {now_text}) WHERE id = ?"))
                .bind(id)
                .execute(pool)
                .await?;
            Ok(done.rows_affected() == 1)
        })
    }
}
