//! Who may call U0: bearer tokens in three roles, checked by one middleware in front of both
//! APIs (the gRPC routes are served through axum too, so the same function guards them).
//!
//! A token reads `kst_<id>_<secret>`: the id is public (it names the token in `kestrel token
//! list` and in the log), the secret is 32 random bytes of which U0 keeps only a SHA-256, compared
//! in constant time. Tokens live in the store; U0 keeps them in memory and reloads them every
//! [`RELOAD_EVERY`], so a token `kestrel token create|revoke` writes to the database file takes
//! effect within that time without a restart. Health and readiness are open; nothing else is.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant};

use axum::extract::{Request, State};
use axum::http::{HeaderMap, Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

use crate::error::{ApiError, ErrorCode};
use crate::role::Role;
use crate::store::{Store, StoreError, TokenRecord};

/// How often U0 reloads the tokens from the store (a revocation's longest delay).
pub(crate) const RELOAD_EVERY: Duration = Duration::from_secs(1);

/// What a route asks of its caller.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Access {
    /// Anyone: health and readiness.
    Open,
    /// Any valid token (reflection: the schema, nothing more).
    Authenticated,
    /// A viewer, an operator or an admin.
    Read,
    /// An operator or an admin.
    Write,
    /// A worker.
    Agent,
}

impl Access {
    fn allows(self, role: Role) -> bool {
        match self {
            Access::Open | Access::Authenticated => true,
            Access::Read => matches!(role, Role::Viewer | Role::Operator | Role::Admin),
            Access::Write => matches!(role, Role::Operator | Role::Admin),
            Access::Agent => role == Role::Worker,
        }
    }

    fn needs(self) -> &'static str {
        match self {
            Access::Open | Access::Authenticated => "any token",
            Access::Read => "a viewer, operator or admin token",
            Access::Write => "an operator or admin token",
            Access::Agent => "a worker token",
        }
    }
}

/// What a REST route asks: reads need a viewer, writes an operator; health and the dashboard's
/// files (no data in them) are open.
pub(crate) fn rest_access(method: &Method, path: &str) -> Access {
    match path {
        "/healthz" | "/readyz" => Access::Open,
        _ if crate::dashboard::serves(path) && method == Method::GET => Access::Open,
        _ if method == Method::GET || method == Method::HEAD => Access::Read,
        _ => Access::Write,
    }
}

/// What a gRPC method (`/package.Service/Method`) asks.
pub(crate) fn grpc_access(path: &str) -> Access {
    let mut parts = path.trim_start_matches('/').splitn(2, '/');
    let (service, method) = (parts.next().unwrap_or_default(), parts.next().unwrap_or_default());
    match service {
        "grpc.health.v1.Health" => Access::Open,
        "grpc.reflection.v1.ServerReflection" | "grpc.reflection.v1alpha.ServerReflection" => Access::Authenticated,
        "kestrel.v1.AgentService" => Access::Agent,
        "kestrel.v1.MissionService" | "kestrel.v1.JobService" => {
            if method.starts_with("Get") || method.starts_with("List") || method.starts_with("Watch") {
                Access::Read
            } else {
                Access::Write
            }
        }
        // Unknown services answer UNIMPLEMENTED, but only to a caller with a token.
        _ => Access::Authenticated,
    }
}

/// The caller of a request, as the middleware found it; handlers read it from the extensions.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Principal {
    /// The token's public id.
    pub token_id: String,
    /// Its role.
    pub role: Role,
}

impl Principal {
    /// Whether this caller sees (and, with the role for it, cancels) what token `owner` created:
    /// a viewer or an admin sees everything, an operator its own; anything else is not found
    /// for it, so nobody learns of another's missions by trying ids. No caller (U0 itself) sees all.
    pub(crate) fn sees(caller: Option<&Principal>, owner: Option<&str>) -> bool {
        match caller {
            None => true,
            Some(p) => matches!(p.role, Role::Viewer | Role::Admin) || owner == Some(p.token_id.as_str()),
        }
    }

    /// The owner a list is cut to for `caller`: its own token for an operator, none (all) else.
    pub(crate) fn only_own(caller: Option<&Principal>) -> Option<&str> {
        caller.filter(|p| !matches!(p.role, Role::Viewer | Role::Admin)).map(|p| p.token_id.as_str())
    }
}

/// Why a request was refused.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Denied {
    /// No token, a malformed one, an unknown one or a revoked one (401 / UNAUTHENTICATED).
    Unauthenticated(&'static str),
    /// A valid token of the wrong role (403 / PERMISSION_DENIED).
    Forbidden(String),
    /// A valid token over its rate limit (429 / RESOURCE_EXHAUSTED); try again after this long.
    RateLimited(Duration),
}

impl Denied {
    fn api_error(self) -> ApiError {
        match self {
            Denied::Unauthenticated(why) => {
                ApiError { code: ErrorCode::Unauthenticated, message: why.into(), field: Some("Authorization".into()) }
            }
            Denied::Forbidden(why) => ApiError { code: ErrorCode::PermissionDenied, message: why, field: None },
            Denied::RateLimited(wait) => ApiError::quota(format!(
                "this token's rate limit is reached (--rate-limit-per-token); try again in {} ms",
                wait.as_millis().max(1)
            )),
        }
    }
}

/// A token bucket: `rate` requests a second, in bursts of up to `2 × rate`.
#[derive(Debug)]
struct Bucket {
    /// Requests it may make now.
    tokens: f64,
    /// When `tokens` was last brought up to date.
    at: Instant,
}

impl Bucket {
    fn full(rate: u32, now: Instant) -> Self {
        Bucket { tokens: 2.0 * f64::from(rate), at: now }
    }

    /// One request at `now`, or how long until one is allowed.
    fn take(&mut self, rate: u32, now: Instant) -> Result<(), Duration> {
        let rate = f64::from(rate);
        self.tokens = (self.tokens + rate * now.saturating_duration_since(self.at).as_secs_f64()).min(2.0 * rate);
        self.at = now;
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            Ok(())
        } else {
            Err(Duration::from_secs_f64((1.0 - self.tokens) / rate))
        }
    }
}

/// One token as U0 holds it in memory.
#[derive(Clone, Debug)]
struct Known {
    role: Role,
    secret_hash: [u8; 32],
    revoked: bool,
    /// SHA-256 of the client certificate the token is bound to: without it, the token is refused.
    certificate: Option<[u8; 32]>,
}

/// The tokens U0 accepts, reloaded from the store.
#[derive(Debug)]
pub(crate) struct Auth {
    /// Where the tokens live.
    store: Store,
    /// The tokens, by id.
    tokens: RwLock<HashMap<String, Known>>,
    /// Requests a second one viewer or operator token may make; 0 for no limit.
    rate: u32,
    /// Each token's bucket.
    buckets: Mutex<HashMap<String, Bucket>>,
}

/// A stored token as U0 holds it; `None` for a row it cannot read.
fn known(t: TokenRecord) -> Option<(String, Known)> {
    let role = t.role;
    let Some(secret_hash) = unhex(&t.secret_hash) else {
        tracing::warn!(token = %t.id, "unreadable token row ignored");
        return None;
    };
    let certificate = match t.cert_sha256.as_deref().map(unhex) {
        None => None,
        Some(Some(hash)) => Some(hash),
        // A bound token whose binding cannot be read must not become an unbound one.
        Some(None) => {
            tracing::warn!(token = %t.id, "unreadable certificate binding; token ignored");
            return None;
        }
    };
    Some((t.id, Known { role, secret_hash, revoked: t.revoked_at.is_some(), certificate }))
}

/// A token's two parts, `kst_<id>_<secret>`.
fn split(token: &str) -> Option<(&str, &str)> {
    let rest = token.strip_prefix("kst_")?;
    let (id, secret) = rest.split_once('_')?;
    (!id.is_empty() && !secret.is_empty()).then_some((id, secret))
}

/// The id of a token [`split`] accepts.
fn split_id(token: &str) -> &str {
    split(token).map_or("", |(id, _)| id)
}

fn sha256(secret: &str) -> [u8; 32] {
    Sha256::digest(secret.as_bytes()).into()
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(text: &str) -> Option<[u8; 32]> {
    let mut out = [0u8; 32];
    if text.len() != 64 {
        return None;
    }
    for (k, o) in out.iter_mut().enumerate() {
        *o = u8::from_str_radix(text.get(2 * k..2 * k + 2)?, 16).ok()?;
    }
    Some(out)
}

/// SHA-256 of a certificate's DER: what a token is bound to.
pub(crate) fn certificate_sha256(der: &[u8]) -> [u8; 32] {
    Sha256::digest(der).into()
}

/// Mints a token of `role` named `name` and stores its hash, bound to the client certificate
/// whose DER has SHA-256 `certificate` when given; returns the token, the only time it is seen.
pub(crate) async fn create_token(
    store: &Store,
    role: Role,
    name: &str,
    certificate: Option<[u8; 32]>,
) -> Result<(TokenRecord, String), StoreError> {
    use rand::Rng;
    let mut rng = rand::rng();
    let id = hex(&rng.random::<[u8; 6]>());
    let secret = hex(&rng.random::<[u8; 32]>());
    let bound = certificate.map(|c| hex(&c));
    let record = store.insert_token(&id, name, role, &hex(&sha256(&secret)), bound.as_deref()).await?;
    Ok((record, format!("kst_{id}_{secret}")))
}

impl Auth {
    /// Loads the tokens from `store`; viewers and operators may make `rate` requests a second.
    pub(crate) async fn load(store: Store, rate: u32) -> Result<Arc<Auth>, StoreError> {
        let auth =
            Arc::new(Auth { store, tokens: RwLock::new(HashMap::new()), rate, buckets: Mutex::new(HashMap::new()) });
        auth.reload().await?;
        Ok(auth)
    }

    /// Reads the tokens table again.
    pub(crate) async fn reload(&self) -> Result<(), StoreError> {
        let tokens = self.store.tokens().await?.into_iter().filter_map(known).collect();
        *self.tokens.write().unwrap_or_else(|p| p.into_inner()) = tokens;
        Ok(())
    }

    /// Reads one token the memory does not hold yet (one minted since the last reload).
    async fn fetch(&self, id: &str) -> Result<bool, StoreError> {
        let Some((id, k)) = self.store.token(id).await?.and_then(known) else { return Ok(false) };
        self.tokens.write().unwrap_or_else(|p| p.into_inner()).insert(id, k);
        Ok(true)
    }

    /// Reloads every [`RELOAD_EVERY`], forever.
    pub(crate) async fn reload_forever(self: Arc<Self>) {
        let mut tick = tokio::time::interval(RELOAD_EVERY);
        loop {
            tick.tick().await;
            if let Err(e) = self.reload().await {
                tracing::warn!(error = %e, "reloading tokens failed; keeping the previous set");
            }
        }
    }

    /// The caller a bearer `token` names, if it is valid and not revoked.
    pub(crate) fn verify(&self, token: &str) -> Result<Principal, Denied> {
        let (id, secret) = split(token).ok_or(Denied::Unauthenticated("a token reads kst_<id>_<secret>"))?;
        let tokens = self.tokens.read().unwrap_or_else(|p| p.into_inner());
        // An unknown id still pays for one hash and compare, so timing says nothing about ids.
        let known = tokens.get(id);
        let expected = known.map(|k| k.secret_hash).unwrap_or([0u8; 32]);
        let matches: bool = sha256(secret).ct_eq(&expected).into();
        match known {
            Some(k) if matches && !k.revoked => Ok(Principal { token_id: id.to_string(), role: k.role }),
            Some(k) if matches && k.revoked => Err(Denied::Unauthenticated("this token was revoked")),
            _ => Err(Denied::Unauthenticated("unknown token")),
        }
    }

    /// Whether `token` is well formed with an id the memory does not hold.
    fn is_new(&self, token: &str) -> bool {
        split(token).is_some_and(|(id, _)| !self.tokens.read().unwrap_or_else(|p| p.into_inner()).contains_key(id))
    }

    /// Whether the token `id` is still valid (a session checks it on every message).
    pub(crate) fn still_valid(&self, id: &str) -> bool {
        self.tokens.read().unwrap_or_else(|p| p.into_inner()).get(id).is_some_and(|k| !k.revoked)
    }

    /// The caller of a request with `headers`, on a connection that presented the client
    /// certificate with SHA-256 `certificate` (if any), checked against `access`.
    pub(crate) async fn check(
        &self,
        headers: &HeaderMap,
        access: Access,
        certificate: Option<[u8; 32]>,
    ) -> Result<Option<Principal>, Denied> {
        if access == Access::Open {
            return Ok(None);
        }
        let value = headers
            .get(header::AUTHORIZATION)
            .ok_or(Denied::Unauthenticated("send Authorization: Bearer <token>"))?
            .to_str()
            .map_err(|_| Denied::Unauthenticated("the Authorization header is not text"))?;
        let token = value
            .strip_prefix("Bearer ")
            .or_else(|| value.strip_prefix("bearer "))
            .ok_or(Denied::Unauthenticated("the Authorization header reads Bearer <token>"))?;
        let token = token.trim();
        let principal = match self.verify(token) {
            // Minted since the last reload: read it now rather than refuse it for a second.
            Err(Denied::Unauthenticated(_)) if self.is_new(token) => match self.fetch(split_id(token)).await {
                Ok(true) => self.verify(token)?,
                Ok(false) => return Err(Denied::Unauthenticated("unknown token")),
                Err(e) => {
                    tracing::error!(error = %e, "reading a token failed");
                    return Err(Denied::Unauthenticated("tokens cannot be read now; try again"));
                }
            },
            answer => answer?,
        };
        let bound =
            self.tokens.read().unwrap_or_else(|p| p.into_inner()).get(&principal.token_id).and_then(|k| k.certificate);
        if let Some(bound) = bound {
            let presented: bool = certificate.is_some_and(|c| bool::from(c.ct_eq(&bound)));
            if !presented {
                return Err(Denied::Unauthenticated(
                    "this token is bound to a client certificate: connect over TLS with that certificate",
                ));
            }
        }
        if !access.allows(principal.role) {
            return Err(Denied::Forbidden(format!(
                "this needs {}; token {} is a {} token",
                access.needs(),
                principal.token_id,
                principal.role.name()
            )));
        }
        self.take(&principal.token_id)?;
        Ok(Some(principal))
    }

    /// Takes one request from token `id`'s bucket.
    fn take(&self, id: &str) -> Result<(), Denied> {
        if self.rate == 0 {
            return Ok(());
        }
        let now = Instant::now();
        let mut buckets = self.buckets.lock().unwrap_or_else(|p| p.into_inner());
        let bucket = buckets.entry(id.to_string()).or_insert_with(|| Bucket::full(self.rate, now));
        bucket.take(self.rate, now).map_err(Denied::RateLimited)
    }
}

/// Checks `req` against `access`: the request with its [`Principal`] in the extensions (where
/// the handlers, tonic's included, find it), or why it is refused.
async fn admit(auth: &Auth, access: Access, mut req: Request) -> Result<Request, Denied> {
    let certificate = crate::admission::client_certificate(req.extensions()).map(|der| certificate_sha256(&der));
    if let Some(p) = auth.check(req.headers(), access, certificate).await? {
        crate::admission::mark_authenticated(req.extensions());
        req.extensions_mut().insert(p);
    }
    Ok(req)
}

/// The REST middleware: 401, 403 or 429 (with `Retry-After`) with the usual JSON error body.
pub(crate) async fn rest_middleware(State(auth): State<Arc<Auth>>, req: Request, next: Next) -> Response {
    let _in_flight = crate::admission::in_flight(req.extensions());
    let access = rest_access(req.method(), req.uri().path());
    match admit(&auth, access, req).await {
        Ok(req) => next.run(req).await,
        Err(denied) => {
            let retry = match &denied {
                Denied::RateLimited(wait) => Some(wait.as_secs_f64().ceil().max(1.0) as u64),
                _ => None,
            };
            let mut response = denied.api_error().into_response();
            if let Some(v) = retry.and_then(|s| header::HeaderValue::from_str(&s.to_string()).ok()) {
                response.headers_mut().insert(header::RETRY_AFTER, v);
            }
            response
        }
    }
}

/// The gRPC middleware: UNAUTHENTICATED, PERMISSION_DENIED or RESOURCE_EXHAUSTED.
pub(crate) async fn grpc_middleware(State(auth): State<Arc<Auth>>, req: Request, next: Next) -> Response {
    let _in_flight = crate::admission::in_flight(req.extensions());
    match admit(&auth, grpc_access(req.uri().path()), req).await {
        Ok(req) => next.run(req).await,
        Err(denied) => tonic::Status::from(denied.api_error()).into_http(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_token_splits_into_id_and_secret() {
        assert_eq!(split("kst_ab12_cd34"), Some(("ab12", "cd34")));
        for bad in ["", "kst_", "kst__x", "kst_x_", "xyz_ab_cd", "kst_ab"] {
            assert_eq!(split(bad), None, "{bad}");
        }
    }

    #[test]
    fn a_bucket_allows_bursts_of_twice_the_rate_then_the_rate() {
        let t0 = Instant::now();
        let mut b = Bucket::full(2, t0);
        for _ in 0..4 {
            assert!(b.take(2, t0).is_ok());
        }
        let wait = b.take(2, t0).unwrap_err();
        assert!(wait > Duration::ZERO && wait <= Duration::from_millis(500), "{wait:?}");
        // Half a second later, one more (2 a second).
        assert!(b.take(2, t0 + Duration::from_millis(500)).is_ok());
        assert!(b.take(2, t0 + Duration::from_millis(500)).is_err());
        // Long idle refills to the burst, no more.
        let later = t0 + Duration::from_secs(60);
        assert_eq!((0..10).filter(|_| b.take(2, later).is_ok()).count(), 4);
    }

    #[test]
    fn hashes_read_back() {
        let h = sha256("secret");
        assert_eq!(unhex(&hex(&h)), Some(h));
        assert_eq!(unhex("zz"), None);
        assert_eq!(unhex(&"g".repeat(64)), None);
    }

    #[test]
    fn reads_need_a_viewer_writes_an_operator_and_the_agent_service_a_worker() {
        assert_eq!(rest_access(&Method::GET, "/healthz"), Access::Open);
        assert_eq!(rest_access(&Method::GET, "/missions/x"), Access::Read);
        assert_eq!(rest_access(&Method::POST, "/missions"), Access::Write);
        assert_eq!(rest_access(&Method::DELETE, "/missions/x"), Access::Write);
        assert_eq!(grpc_access("/grpc.health.v1.Health/Check"), Access::Open);
        assert_eq!(grpc_access("/kestrel.v1.MissionService/WatchMission"), Access::Read);
        assert_eq!(grpc_access("/kestrel.v1.MissionService/CreateMission"), Access::Write);
        assert_eq!(grpc_access("/kestrel.v1.JobService/CancelJob"), Access::Write);
        assert_eq!(grpc_access("/kestrel.v1.AgentService/Session"), Access::Agent);
        assert_eq!(grpc_access("/nope.Service/X"), Access::Authenticated);
        assert!(Access::Read.allows(Role::Viewer) && !Access::Write.allows(Role::Viewer));
        assert!(!Access::Read.allows(Role::Worker) && !Access::Agent.allows(Role::Operator));
        assert!(
            Access::Read.allows(Role::Admin) && Access::Write.allows(Role::Admin) && !Access::Agent.allows(Role::Admin)
        );
    }

    #[test]
    fn an_operator_sees_its_own_a_viewer_and_an_admin_everything() {
        let as_role = |role| Principal { token_id: "me".into(), role };
        let (operator, viewer, admin) = (as_role(Role::Operator), as_role(Role::Viewer), as_role(Role::Admin));
        assert!(Principal::sees(Some(&operator), Some("me")));
        assert!(!Principal::sees(Some(&operator), Some("you")));
        // Rows from before tokens have no owner: an admin's, not any operator's.
        assert!(!Principal::sees(Some(&operator), None));
        for all in [&viewer, &admin] {
            assert!(Principal::sees(Some(all), Some("you")) && Principal::sees(Some(all), None));
        }
        assert_eq!(Principal::only_own(Some(&operator)), Some("me"));
        assert_eq!((Principal::only_own(Some(&viewer)), Principal::only_own(Some(&admin))), (None, None));
    }
}
