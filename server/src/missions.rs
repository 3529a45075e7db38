//! Missions at U0: creation (validated, idempotent), the runners that fly them, taking missions
//! over (after a restart, or from a replica that died), cancellation, and the channels that let
//! watchers follow them.
//!
//! With several replicas on one database, each running mission is flown by the replica holding
//! its lease ([`crate::store::Fence`]); [`Missions::renew_leases`] renews this replica's leases and
//! stops the runners of missions another replica took, and [`Missions::take_over_lapsed`] takes
//! over missions whose lease lapsed.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use kestrel_core::env::EnvSnapshot;
use kestrel_core::metrics::EpisodeMetrics;
use kestrel_core::policy_name::PolicyName;
use kestrel_core::{Environment, MissionSpec};
use kestrel_proto::{convert, v1};
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use crate::auth::Principal;
use crate::error::{ApiError, ErrorCode};
use crate::registry::Registry;
use crate::runner::{Inbound, Ownership, Runner};
use crate::store::{Fence, MissionRecord, MissionStatus, NewMission, NotCreated, Store};

/// Missions a replica claims in one statement when taking missions over.
const TAKEOVER_BATCH: i64 = 16;

/// A request to create a mission, already parsed.
#[derive(Clone, Debug)]
pub(crate) struct CreateMission {
    /// The mission.
    pub spec: MissionSpec,
    /// Episode seed.
    pub seed: u64,
    /// The policy the workers fly.
    pub policy: PolicyName,
    /// Step only when every action is in.
    pub lockstep: bool,
    /// Makes retries safe.
    pub idempotency_key: Option<String>,
    /// The token that asks for it (its quota applies); `None` from inside U0.
    pub owner: Option<String>,
}

struct Handle {
    /// Elements of the mission, counted against [`crate::config::Limits::running_elements`].
    elements: u64,
    inbox: mpsc::UnboundedSender<Inbound>,
    progress: watch::Receiver<u32>,
    cancel: CancellationToken,
    /// The lease the runner flies under.
    fence: Fence,
    /// Whether the runner still flies under its lease ([`crate::runner::Ownership`]).
    ownership: Arc<AtomicU8>,
}

/// All missions this U0 runs.
pub(crate) struct Missions {
    store: Store,
    registry: Arc<Registry>,
    pace: crate::runner::Pace,
    limits: crate::config::Limits,
    /// The missions' latest rows, for readers.
    cache: Arc<crate::mission_cache::MissionCache>,
    /// Where the runners count what their steps did.
    telemetry: Arc<crate::telemetry::Telemetry>,
    runners: Mutex<HashMap<String, Handle>>,
    /// What each mission's environment screens fine views and uploads with.
    screener: crate::config::ScreenerSource,
    /// This replica's id in the mission leases.
    replica: String,
}

/// A mission spec from JSON; errors name the field under `prefix` (the request field holding it).
pub(crate) fn spec_from_json(text: &str, prefix: &str) -> Result<MissionSpec, ApiError> {
    MissionSpec::from_json(text).map_err(|e| ApiError::invalid(format!("{prefix}.{}", e.field), e.reason))
}

/// The mission a preset generates for `seed`; an unknown name is an error on `preset.name`.
pub(crate) fn preset_mission(name: &str, seed: u64) -> Result<MissionSpec, ApiError> {
    let preset = kestrel_core::Preset::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = kestrel_core::Preset::ALL.iter().map(|p| p.name()).collect();
        ApiError::invalid("preset.name", format!("unknown preset '{name}'; choose one of {}", names.join(", ")))
    })?;
    Ok(preset.generate(seed))
}

/// The policy called `name` (`field` names it in the request); unknown is a 400, empty the default.
pub(crate) fn policy_name(name: &str, field: &str) -> Result<PolicyName, ApiError> {
    if name.is_empty() {
        return Ok(PolicyName::default());
    }
    name.parse().map_err(|e: kestrel_core::policy_name::UnknownPolicy| ApiError::invalid(field, e.to_string()))
}

impl Missions {
    /// No missions yet.
    pub(crate) fn new(
        store: Store,
        registry: Arc<Registry>,
        pace: crate::runner::Pace,
        limits: crate::config::Limits,
        telemetry: Arc<crate::telemetry::Telemetry>,
        screener: crate::config::ScreenerSource,
        replica: String,
    ) -> Self {
        Missions {
            replica,
            screener,
            telemetry,
            store,
            registry,
            limits,
            cache: Arc::new(crate::mission_cache::MissionCache::default()),
            pace: crate::runner::Pace { snapshot_every: pace.snapshot_every.max(1), ..pace },
            runners: Mutex::new(HashMap::new()),
        }
    }

    fn runners(&self) -> std::sync::MutexGuard<'_, HashMap<String, Handle>> {
        self.runners.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Creates and starts a mission. Returns it and whether it is new (false: an earlier request
    /// with the same idempotency key created it).
    pub(crate) async fn create(&self, req: CreateMission) -> Result<(MissionRecord, bool), ApiError> {
        let options = req.policy.options();
        if !req.policy.decentralised() {
            return Err(ApiError::invalid(
                "policy",
                format!(
                    "'{}' needs every UAV's observation at one controller, and workers fly each UAV from its own; \
                     choose one of {} (evaluate '{}' with `kestrel eval`)",
                    req.policy,
                    PolicyName::mission_names(),
                    req.policy
                ),
            ));
        }
        let mut env = Environment::new(req.spec.clone(), options)?
            .with_screener(self.screener.make().map_err(|e| ApiError::internal(format!("U0's screener: {e}")))?);
        env.reset(req.seed);
        let elements_now: u64 = self.runners().values().map(|h| h.elements).sum();
        let asked = env.element_reports().count() as u64;
        if elements_now + asked > self.limits.running_elements {
            return Err(ApiError::quota(format!(
                "U0 flies {elements_now} elements now and takes at most {} at once (--max-running-elements); \
                 this mission has {asked}: try again when a mission ends",
                self.limits.running_elements
            )));
        }
        let id = uuid::Uuid::new_v4().simple().to_string();
        let spec_json = serde_json::to_string(&req.spec).map_err(ApiError::internal)?;
        let metrics_json = serde_json::to_string(&env.metrics()).map_err(ApiError::internal)?;
        let elements: Vec<_> = env.element_reports().collect();
        let uavs: Vec<_> = env.uav_reports().collect();
        let new = NewMission {
            id: &id,
            name: &req.spec.name,
            spec_json: &spec_json,
            seed: req.seed,
            policy: req.policy,
            lockstep: req.lockstep,
            horizon: req.spec.horizon,
            metrics_json: &metrics_json,
            idempotency_key: req.idempotency_key.as_deref(),
            owner: req.owner.as_deref().map(|o| (o, self.limits.running_missions_per_token)),
        };
        match self.store.insert_mission(&new, &req.spec, &elements, &uavs, &self.replica).await? {
            Err(NotCreated::OverQuota(quota)) => Err(ApiError::quota(format!(
                "this token has {quota} missions running, its quota (--max-missions-per-token); \
                 cancel one or wait for one to end"
            ))),
            Err(NotCreated::Earlier(earlier)) if !earlier.same_request => Err(ApiError {
                code: ErrorCode::FailedPrecondition,
                message: format!(
                    "this key was first used for mission {} with a different request; send that request again \
                     or use a new key",
                    earlier.id
                ),
                field: Some("Idempotency-Key".into()),
            }),
            Err(NotCreated::Earlier(earlier)) => {
                let rec = self
                    .store
                    .mission(&earlier.id)
                    .await?
                    .ok_or_else(|| ApiError::internal("idempotent mission vanished"))?;
                Ok((rec, false))
            }
            Ok(fence) => {
                tracing::info!(mission = %id, name = %req.spec.name, policy = %req.policy, lockstep = req.lockstep, "mission created");
                self.spawn(id.clone(), fence, req.policy, req.lockstep, env, elements);
                let rec = self.store.mission(&id).await?.ok_or_else(|| ApiError::internal("new mission vanished"))?;
                Ok((rec, true))
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn spawn(
        &self,
        id: String,
        fence: Fence,
        policy: PolicyName,
        lockstep: bool,
        env: Environment,
        stored: Vec<kestrel_core::env::ElementReport>,
    ) {
        let elements = env.element_reports().count() as u64;
        let (inbox_tx, inbox) = mpsc::unbounded_channel();
        let (progress, progress_rx) = watch::channel(env.steps());
        let progress = std::sync::Arc::new(progress);
        let cancel = CancellationToken::new();
        let ownership = Arc::new(AtomicU8::new(Ownership::Ours as u8));
        let runner = Runner {
            id: id.clone(),
            fence: fence.clone(),
            ownership: ownership.clone(),
            policy,
            lockstep,
            pace: self.pace,
            stored_fine: if stored.is_empty() { Vec::new() } else { env.fine_task_reports().collect() },
            counted: env.metrics(),
            env,
            store: self.store.clone(),
            cache: self.cache.clone(),
            registry: self.registry.clone(),
            telemetry: self.telemetry.clone(),
            inbox,
            progress,
            cancel: cancel.clone(),
            stored_elements: stored,
            accepted: Vec::new(),
            in_flight: None,
        };
        self.runners()
            .insert(id, Handle { elements, inbox: inbox_tx, progress: progress_rx, cancel, fence, ownership });
        tokio::spawn(runner.run());
    }

    /// Takes over at most `limit` running missions whose lease lapsed (with `own`, also those
    /// this replica's id holds, as at start: a restarted U0 takes its missions back at once) and
    /// resumes each from its last snapshot; returns how many it claimed.
    pub(crate) async fn take_over(&self, own: bool, limit: i64) -> Result<usize, ApiError> {
        let claimed = self.store.claim_missions(&self.replica, own, limit).await?;
        let count = claimed.len();
        for (id, fence) in claimed {
            // A runner of ours still on it (its lease lapsed while this replica was slow or
            // paused) is out of date and fenced out: the new one replays from the snapshot.
            let replaced = self.runners().remove(&id);
            if let Some(old) = &replaced {
                old.ownership.store(Ownership::Replaced as u8, Ordering::SeqCst);
                old.cancel.cancel();
            }
            let resumed = match self.resume(&id, fence).await {
                Ok(resumed) => resumed,
                Err(e) => {
                    // Its lease lapses again, unrenewed, and it is claimed once more.
                    tracing::error!(mission = %id, error = %e.message, "cannot take the mission over");
                    false
                }
            };
            if replaced.is_some() && !resumed {
                // The replaced runner left its leases and row to a successor that did not come.
                self.registry.release_mission(&id, "the mission is not flown here any more");
                self.cache.forget(&id);
            }
        }
        Ok(count)
    }

    /// Takes back every running mission whose lease is this replica's or has lapsed, as a
    /// (re)started replica does, in one claim; returns how many.
    pub(crate) async fn take_back_all(&self) -> Result<usize, ApiError> {
        self.take_over(true, i64::MAX).await
    }

    /// Restarts mission `id` under `fence` from its last snapshot; false if it is not running.
    async fn resume(&self, id: &str, fence: Fence) -> Result<bool, ApiError> {
        let Some((rec, spec_json, snapshot)) = self.store.running_mission(id).await? else { return Ok(false) };
        let result: Result<(PolicyName, Environment), String> = (|| {
            let spec = MissionSpec::from_json(&spec_json).map_err(|e| e.to_string())?;
            let policy = policy_name(&rec.policy, "policy").map_err(|e| e.message)?;
            let options = policy.options();
            match snapshot {
                Some(s) => {
                    let snap: EnvSnapshot = serde_json::from_str(&s).map_err(|e| e.to_string())?;
                    let env = Environment::restore(spec, options, snap).map_err(|e| e.to_string())?;
                    Ok((policy, env.with_screener(self.screener.make()?)))
                }
                None => {
                    let mut env = Environment::new(spec, options)
                        .map_err(|e| e.to_string())?
                        .with_screener(self.screener.make()?);
                    env.reset(rec.seed as u64);
                    Ok((policy, env))
                }
            }
        })();
        let result = match result {
            Ok((policy, env)) => {
                let fine_tasks = env.fine_task_reports().count() as u32;
                match self.store.rewind(&fence, &rec.id, env.steps(), fine_tasks).await {
                    Ok(discarded) => Ok((policy, env, discarded)),
                    // Not the mission's fault: left to lapse and be claimed again.
                    Err(e) if e.hands_mission_over() => {
                        return Err(e.into());
                    }
                    Err(e) => Err(format!("rewinding to step {}: {e}", env.steps())),
                }
            }
            Err(e) => Err(e),
        };
        match result {
            Ok((policy, env, discarded)) => {
                tracing::info!(mission = %rec.id, step = env.steps(), discarded, token = fence.token, "mission resumed");
                self.cache.forget(&rec.id);
                // The store may be ahead of the snapshot: rewrite every element at the first commit.
                self.spawn(rec.id.clone(), fence, policy, rec.lockstep, env, Vec::new());
                Ok(true)
            }
            Err(e) => {
                tracing::error!(mission = %rec.id, error = %e, "cannot resume mission");
                let why = format!("cannot resume: {e}");
                self.store
                    .finish_mission(&fence, &rec.id, MissionStatus::Failed, &rec.metrics_json, Some(&why))
                    .await?;
                self.cache.refresh(&self.store, &rec.id).await?;
                Ok(false)
            }
        }
    }

    /// Renews this replica's lease on each mission it flies (through `leases`, the keeper's own
    /// pool) and stops the runners of those another replica has taken, or that ended elsewhere
    /// (they could commit nothing anyway: the fence). Run every third of a lease.
    pub(crate) async fn renew_leases(&self, leases: &Store) -> Result<(), ApiError> {
        // Judged: the runners that existed before the renewal (one created meanwhile is not).
        let flying: Vec<(String, i64)> = self
            .runners()
            .iter()
            .filter(|(_, h)| !h.inbox.is_closed() && h.ownership.load(Ordering::SeqCst) == Ownership::Ours as u8)
            .map(|(id, h)| (id.clone(), h.fence.token))
            .collect();
        let held = leases.renew_leases(&self.replica, &flying).await?;
        for (id, token) in flying.into_iter().filter(|(id, _)| !held.contains(id)) {
            if let Some(h) = self.runners().get(&id).filter(|h| h.fence.token == token && !h.inbox.is_closed()) {
                tracing::warn!(mission = %id, token, "the mission's lease is no longer ours; stopping here");
                h.ownership.store(Ownership::Lost as u8, Ordering::SeqCst);
                h.cancel.cancel();
            }
        }
        Ok(())
    }

    /// One round of takeovers: claims at most a few missions whose lease lapsed and resumes them
    /// (a few a round, so that many at once do not keep this replica from its own work).
    pub(crate) async fn take_over_lapsed(&self) -> Result<(), ApiError> {
        let resumed = self.take_over(false, TAKEOVER_BATCH).await?;
        if resumed > 0 {
            tracing::info!(resumed, replica = %self.replica, "took missions over");
        }
        Ok(())
    }

    /// Passes a worker's message to the mission's runner; false if the mission is not running.
    pub(crate) fn route(&self, mission: &str, msg: Inbound) -> bool {
        self.runners().get(mission).is_some_and(|h| h.inbox.send(msg).is_ok())
    }

    /// A receiver that changes whenever the mission commits a step (closed when it ends).
    pub(crate) fn subscribe(&self, mission: &str) -> Option<watch::Receiver<u32>> {
        self.runners().get(mission).map(|h| h.progress.clone())
    }

    /// Stops a running mission `caller` may see and waits (a little) until its end is recorded.
    pub(crate) async fn cancel(&self, id: &str, caller: Option<&Principal>) -> Result<MissionRecord, ApiError> {
        let rec = self
            .store
            .mission(id)
            .await?
            .filter(|m| Principal::sees(caller, m.owner.as_deref()))
            .ok_or_else(|| ApiError::not_found(format!("no mission '{}'", crate::error::shown(id))))?;
        if rec.status.is_terminal() {
            return Ok(rec);
        }
        // A runner here that still flies under its lease, if any.
        let handle = self
            .runners()
            .get(id)
            .filter(|h| !h.inbox.is_closed() && h.ownership.load(Ordering::SeqCst) == Ownership::Ours as u8)
            .map(|h| (h.cancel.clone(), h.progress.clone()));
        if let Some((cancel, mut progress)) = handle {
            cancel.cancel();
            let _ =
                tokio::time::timeout(Duration::from_secs(5), async { while progress.changed().await.is_ok() {} }).await;
        }
        let rec = self
            .store
            .mission(id)
            .await?
            .ok_or_else(|| ApiError::not_found(format!("no mission '{}'", crate::error::shown(id))))?;
        // Still running: another replica flies it (or this one's runner lost its lease meanwhile).
        // Its lease becomes ours with the end, so that replica's runner commits nothing more.
        if rec.status == MissionStatus::Running && self.store.cancel_elsewhere(id, &self.replica).await? {
            tracing::info!(mission = %id, "cancelled a mission another replica flew");
            self.cache.forget(id);
        }
        self.store
            .mission(id)
            .await?
            .ok_or_else(|| ApiError::not_found(format!("no mission '{}'", crate::error::shown(id))))
    }

    /// Mission `id` as last committed (from memory where it can), if `caller` may see it.
    pub(crate) async fn visible(&self, id: &str, caller: Option<&Principal>) -> Result<Arc<MissionRecord>, ApiError> {
        self.cache
            .get(&self.store, id)
            .await?
            .filter(|m| Principal::sees(caller, m.owner.as_deref()))
            .ok_or_else(|| ApiError::not_found(format!("no mission '{}'", crate::error::shown(id))))
    }

    /// Missions with a runner here whose task still takes messages (taking the runners' lock,
    /// which a liveness probe wants to see free).
    pub(crate) fn hosted(&self) -> usize {
        self.runners().values().filter(|h| !h.inbox.is_closed()).count()
    }

    /// Forgets runners whose missions ended.
    pub(crate) fn reap(&self) {
        self.runners().retain(|_, h| !h.inbox.is_closed());
    }
}

/// The stored metrics, parsed (default if unreadable).
pub(crate) fn metrics_of(rec: &MissionRecord) -> EpisodeMetrics {
    serde_json::from_str(&rec.metrics_json).unwrap_or_default()
}

/// A stored mission on the wire.
pub(crate) fn to_proto(rec: &MissionRecord) -> v1::Mission {
    v1::Mission {
        id: rec.id.clone(),
        name: rec.name.clone(),
        status: rec.status.wire() as i32,
        step: rec.step as u32,
        horizon: rec.horizon as u32,
        seed: rec.seed as u64,
        policy: rec.policy.clone(),
        lockstep: rec.lockstep,
        uavs: rec.uavs as u32,
        task_points: rec.task_points as u32,
        metrics: Some(convert::metrics(&metrics_of(rec))),
        detections: rec.detections as u64,
        error: rec.error.clone().unwrap_or_default(),
        owner: rec.owner.clone().unwrap_or_default(),
    }
}

/// Longest idempotency key, in bytes.
pub(crate) const MAX_IDEMPOTENCY_KEY: usize = 200;

/// Checks a client's idempotency key (`field` names it as the client sent it): 1 to
/// [`MAX_IDEMPOTENCY_KEY`] bytes, as REST and gRPC both require.
pub(crate) fn idempotency_key(key: Option<String>, field: &str) -> Result<Option<String>, ApiError> {
    match key {
        Some(k) if k.is_empty() || k.len() > MAX_IDEMPOTENCY_KEY => {
            Err(ApiError::invalid(field, format!("must be 1 to {MAX_IDEMPOTENCY_KEY} characters")))
        }
        key => Ok(key),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn idempotency_keys_are_bounded_and_name_their_field() {
        assert_eq!(idempotency_key(None, "k").unwrap(), None);
        assert_eq!(idempotency_key(Some("a".into()), "k").unwrap().as_deref(), Some("a"));
        for bad in [String::new(), "x".repeat(MAX_IDEMPOTENCY_KEY + 1)] {
            assert_eq!(
                idempotency_key(Some(bad), "idempotency_key").unwrap_err().field.as_deref(),
                Some("idempotency_key")
            );
        }
    }
}
