//! Connected workers and the leases they hold: UAVs of running missions, and jobs. A lease
//! lasts `lease_ttl` past the worker's last message; a worker that goes silent loses its
//! leases and U0 gives the work to another.

use std::collections::{BTreeMap, HashMap};
use std::sync::Mutex;
use std::time::{Duration, Instant};

pub(crate) use crate::outbox::Outbox;
use kestrel_core::policy_name::PolicyName;
use kestrel_proto::v1::{self, server_message::Kind};

/// What a worker said it can do.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct Capabilities {
    /// Policies it runs; empty means any.
    pub policies: Vec<String>,
    /// Screener name.
    pub screener: String,
    /// The most UAVs it flies at once.
    pub max_uavs: u32,
    /// Whether it runs jobs.
    pub jobs: bool,
}

/// Most policy names a worker may offer.
pub(crate) const MAX_POLICIES: usize = 64;
/// Longest policy or screener name, in bytes.
pub(crate) const MAX_NAME_BYTES: usize = 64;
/// Most UAVs one worker may fly.
pub(crate) const MAX_UAVS_PER_WORKER: u32 = 1024;

impl Capabilities {
    /// Checks what a worker offers before U0 stores it: a few short names, a bounded fleet
    /// (unbounded, five 15 MB registrations grew the database by 83 MB).
    pub(crate) fn check(&self) -> Result<(), crate::error::ApiError> {
        use crate::error::ApiError;
        if self.policies.len() > MAX_POLICIES {
            return Err(ApiError::invalid("capabilities.policies", format!("at most {MAX_POLICIES} policies")));
        }
        for (k, p) in self.policies.iter().enumerate() {
            if p.is_empty() || p.len() > MAX_NAME_BYTES || !p.bytes().all(|b| b.is_ascii_graphic()) {
                return Err(ApiError::invalid(
                    format!("capabilities.policies[{k}]"),
                    format!("a policy name is 1 to {MAX_NAME_BYTES} visible ASCII characters"),
                ));
            }
        }
        if self.screener.len() > MAX_NAME_BYTES {
            return Err(ApiError::invalid("capabilities.screener", format!("at most {MAX_NAME_BYTES} bytes")));
        }
        kestrel_core::validation::check_text("capabilities.screener", &self.screener, MAX_NAME_BYTES)?;
        if self.max_uavs > MAX_UAVS_PER_WORKER {
            return Err(ApiError::invalid("capabilities.max_uavs", format!("at most {MAX_UAVS_PER_WORKER}")));
        }
        Ok(())
    }
}

impl From<&v1::Capabilities> for Capabilities {
    fn from(c: &v1::Capabilities) -> Self {
        Capabilities { policies: c.policies.clone(), screener: c.screener.clone(), max_uavs: c.max_uavs, jobs: c.jobs }
    }
}

#[derive(Debug)]
struct Worker {
    /// What it offered at registration.
    capabilities: Capabilities,
    /// The open session, if any.
    outbox: Option<Outbox>,
    /// Identifies the session, so an old stream closing does not drop a newer one.
    session: u64,
    /// When it last sent anything.
    last_seen: Instant,
    /// The job it runs.
    job: Option<String>,
    /// It missed an answer deadline: no new UAV leases before this time.
    suspended_until: Option<Instant>,
}

#[derive(Debug)]
struct Lease {
    /// The holder.
    worker: String,
    /// When it lapses without a heartbeat.
    expires: Instant,
    /// The mission's policy, resent with the grant when the holder opens a new session.
    policy: PolicyName,
    /// The mission's fleet size, likewise.
    fleet: u32,
}

#[derive(Debug, Default)]
struct Inner {
    workers: HashMap<String, Worker>,
    /// (mission, uav) → lease.
    leases: BTreeMap<(String, u32), Lease>,
    sessions: u64,
    /// UAV leases that lapsed because their holder went silent, since start.
    lapsed: u64,
    /// UAV leases taken back because their holder did not answer in time, since start.
    unanswered: u64,
}

/// What [`Registry::stats`] counts, for `/metrics`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct RegistryStats {
    /// Workers with a session open.
    pub workers_connected: u64,
    /// Live UAV leases.
    pub uav_leases: u64,
    /// UAV leases that lapsed because their holder went silent, since start.
    pub leases_lapsed: u64,
    /// UAV leases taken back because their holder did not answer in time, since start.
    pub leases_unanswered: u64,
}

/// The registry; shared by the gRPC services and the mission runners.
#[derive(Debug)]
pub(crate) struct Registry {
    inner: Mutex<Inner>,
    ttl: Duration,
}

impl Registry {
    /// An empty registry whose leases last `ttl`.
    pub(crate) fn new(ttl: Duration) -> Self {
        Registry { inner: Mutex::new(Inner::default()), ttl }
    }

    /// Lease duration.
    pub(crate) fn ttl(&self) -> Duration {
        self.ttl
    }

    /// Connected workers, live leases and the leases lost so far.
    pub(crate) fn stats(&self) -> RegistryStats {
        let g = self.lock();
        let now = Instant::now();
        RegistryStats {
            workers_connected: g.workers.values().filter(|w| w.outbox.is_some()).count() as u64,
            uav_leases: g.leases.values().filter(|l| l.expires > now).count() as u64,
            leases_lapsed: g.lapsed,
            leases_unanswered: g.unanswered,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        // A panic while holding the lock leaves plain data behind; keep serving.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A worker opened its session; returns the session number.
    pub(crate) fn connect(&self, worker: &str, capabilities: Capabilities, outbox: Outbox) -> u64 {
        let mut g = self.lock();
        g.sessions += 1;
        let session = g.sessions;
        let now = Instant::now();
        let w = g.workers.entry(worker.to_string()).or_insert_with(|| Worker {
            capabilities: capabilities.clone(),
            outbox: None,
            session,
            last_seen: now,
            job: None,
            suspended_until: None,
        });
        w.capabilities = capabilities;
        // The session this one replaces learns it, instead of staying open with nothing sent
        // to it (its worker then reconnects, or stops if it is the impostor).
        if let Some(old) = w.outbox.replace(outbox) {
            let _ = old.send(Err(tonic::Status::aborted("a newer session of this worker took over")));
        }
        w.session = session;
        w.last_seen = now;
        // A new session knows nothing of the old one's leases: grant them again.
        let mut grants: BTreeMap<(String, String, u32), Vec<u32>> = BTreeMap::new();
        for ((mission, uav), lease) in g.leases.iter_mut().filter(|(_, l)| l.worker == worker) {
            lease.expires = now + self.ttl;
            grants.entry((mission.clone(), lease.policy.name().to_string(), lease.fleet)).or_default().push(*uav);
        }
        if let Some(tx) = g.workers.get(worker).and_then(|w| w.outbox.as_ref()) {
            for ((mission_id, policy, fleet), uavs) in grants {
                let grant = v1::LeaseGrant { mission_id, uavs, policy, fleet };
                let _ = tx.send(Ok(v1::ServerMessage { kind: Some(Kind::Lease(grant)) }));
            }
        }
        session
    }

    /// The holder of a live lease on `uav` and its current session number.
    pub(crate) fn holder_session(&self, mission: &str, uav: u32) -> Option<(String, u64)> {
        let worker = self.holder(mission, uav)?;
        let session = self.lock().workers.get(&worker).map_or(0, |w| w.session);
        Some((worker, session))
    }

    /// `worker` did not answer a request about `uav` in time: its lease on it ends, and it gets
    /// no new lease for one lease period, so another worker takes the UAV over.
    pub(crate) fn drop_unanswered(&self, mission: &str, uav: u32, worker: &str, waited: Duration) {
        let mut g = self.lock();
        let key = (mission.to_string(), uav);
        if g.leases.get(&key).is_some_and(|l| l.worker == worker) {
            g.leases.remove(&key);
            g.unanswered += 1;
        }
        let until = Instant::now() + self.ttl;
        if let Some(w) = g.workers.get_mut(worker) {
            w.suspended_until = Some(until);
            if let Some(tx) = &w.outbox {
                let reason = format!("no answer within {} ms", waited.as_millis());
                let revoked = v1::LeaseRevoked { mission_id: mission.to_string(), uavs: vec![uav], reason };
                let _ = tx.send(Ok(v1::ServerMessage { kind: Some(Kind::Revoked(revoked)) }));
            }
        }
        tracing::warn!(mission, uav, %worker, ?waited, "no answer in time; lease moved");
    }

    /// A session closed. Its UAV leases stay until they expire: the worker may be back in time.
    /// Its job does not: the worker stops its jobs when its session ends, so U0 hands the job
    /// out again.
    /// A worker with no lease left and no suspension running is forgotten, so registrations
    /// that come and go do not grow the registry.
    pub(crate) fn disconnect(&self, worker: &str, session: u64) {
        let mut g = self.lock();
        let Some(w) = g.workers.get_mut(worker) else { return };
        if w.session != session {
            return;
        }
        w.outbox = None;
        w.job = None;
        let suspended = w.suspended_until.is_some_and(|t| t > Instant::now());
        if !suspended && !g.leases.values().any(|l| l.worker == worker) {
            g.workers.remove(worker);
        }
    }

    /// The worker spoke: renew it and every lease it holds.
    pub(crate) fn touch(&self, worker: &str) {
        let mut g = self.lock();
        let now = Instant::now();
        if let Some(w) = g.workers.get_mut(worker) {
            w.last_seen = now;
        }
        for lease in g.leases.values_mut().filter(|l| l.worker == worker) {
            if lease.expires > now {
                lease.expires = now + self.ttl;
            }
        }
    }

    /// Whether a worker has been heard from within the lease time and has a session open.
    pub(crate) fn alive(&self, worker: &str) -> bool {
        let g = self.lock();
        g.workers.get(worker).is_some_and(|w| w.outbox.is_some() && w.last_seen.elapsed() < self.ttl)
    }

    /// The worker holding a live lease on `uav` of `mission`; an expired lease is dropped here.
    pub(crate) fn holder(&self, mission: &str, uav: u32) -> Option<String> {
        let mut g = self.lock();
        let key = (mission.to_string(), uav);
        match g.leases.get(&key) {
            Some(l) if l.expires > Instant::now() => Some(l.worker.clone()),
            Some(l) => {
                tracing::warn!(mission, uav, worker = %l.worker, "lease expired");
                g.leases.remove(&key);
                g.lapsed += 1;
                None
            }
            None => None,
        }
    }

    /// Sends a message to a worker's open session; false if it has none.
    pub(crate) fn send(&self, worker: &str, kind: Kind) -> bool {
        let g = self.lock();
        match g.workers.get(worker).and_then(|w| w.outbox.as_ref()) {
            Some(tx) => tx.send(Ok(v1::ServerMessage { kind: Some(kind) })),
            None => false,
        }
    }

    /// Leases every UAV in `uavs` (of a mission of `fleet` UAVs) that has no live lease to a
    /// connected worker that runs `policy` and has room, the one with the most room first, and
    /// tells each worker what it got.
    pub(crate) fn assign(&self, mission: &str, uavs: &[u32], fleet: u32, policy: PolicyName) {
        let mut g = self.lock();
        let now = Instant::now();
        let before = g.leases.len();
        g.leases.retain(|(m, uav), l| {
            let live = l.expires > now;
            if !live {
                tracing::warn!(mission = %m, uav, worker = %l.worker, "lease expired");
            }
            live
        });
        g.lapsed += (before - g.leases.len()) as u64;
        let mut load: HashMap<String, u32> = HashMap::new();
        for l in g.leases.values() {
            *load.entry(l.worker.clone()).or_default() += 1;
        }
        let mut granted: BTreeMap<String, Vec<u32>> = BTreeMap::new();
        for &uav in uavs {
            if g.leases.contains_key(&(mission.to_string(), uav)) {
                continue;
            }
            let best = g
                .workers
                .iter()
                .filter(|(_, w)| w.outbox.is_some() && w.last_seen.elapsed() < self.ttl)
                .filter(|(_, w)| w.suspended_until.is_none_or(|t| t <= now))
                .filter(|(_, w)| {
                    w.capabilities.policies.is_empty() || w.capabilities.policies.iter().any(|p| p == policy.name())
                })
                .map(|(id, w)| (id, w.capabilities.max_uavs.saturating_sub(load.get(id).copied().unwrap_or(0))))
                .filter(|&(_, room)| room > 0)
                .max_by(|a, b| a.1.cmp(&b.1).then_with(|| b.0.cmp(a.0)))
                .map(|(id, _)| id.clone());
            let Some(worker) = best else { break };
            *load.entry(worker.clone()).or_default() += 1;
            let lease = Lease { worker: worker.clone(), expires: now + self.ttl, policy, fleet };
            g.leases.insert((mission.to_string(), uav), lease);
            granted.entry(worker).or_default().push(uav);
        }
        for (worker, uavs) in granted {
            tracing::info!(mission, %worker, ?uavs, "leased UAVs");
            if let Some(tx) = g.workers.get(&worker).and_then(|w| w.outbox.as_ref()) {
                let grant =
                    v1::LeaseGrant { mission_id: mission.to_string(), uavs, policy: policy.name().to_string(), fleet };
                let _ = tx.send(Ok(v1::ServerMessage { kind: Some(Kind::Lease(grant)) }));
            }
        }
    }

    /// Ends every lease of a mission and tells the workers why.
    pub(crate) fn release_mission(&self, mission: &str, reason: &str) {
        let mut g = self.lock();
        let mut by_worker: BTreeMap<String, Vec<u32>> = BTreeMap::new();
        g.leases.retain(|(m, uav), l| {
            if m == mission {
                by_worker.entry(l.worker.clone()).or_default().push(*uav);
                false
            } else {
                true
            }
        });
        for (worker, uavs) in by_worker {
            if let Some(tx) = g.workers.get(&worker).and_then(|w| w.outbox.as_ref()) {
                let revoked = v1::LeaseRevoked { mission_id: mission.to_string(), uavs, reason: reason.to_string() };
                let _ = tx.send(Ok(v1::ServerMessage { kind: Some(Kind::Revoked(revoked)) }));
            }
        }
    }

    /// A live worker that runs jobs and has none now.
    pub(crate) fn free_job_worker(&self) -> Option<String> {
        let g = self.lock();
        let mut free: Vec<&String> = g
            .workers
            .iter()
            .filter(|(_, w)| {
                w.capabilities.jobs && w.job.is_none() && w.outbox.is_some() && w.last_seen.elapsed() < self.ttl
            })
            .map(|(id, _)| id)
            .collect();
        free.sort();
        free.first().map(|s| s.to_string())
    }

    /// Records which job a worker runs (None: it is free again).
    pub(crate) fn set_job(&self, worker: &str, job: Option<String>) {
        if let Some(w) = self.lock().workers.get_mut(worker) {
            w.job = job;
        }
    }

    /// The job a worker runs, if any.
    pub(crate) fn job_of(&self, worker: &str) -> Option<String> {
        self.lock().workers.get(worker).and_then(|w| w.job.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn caps() -> Capabilities {
        Capabilities { policies: vec!["greedy-fine".into()], screener: "onnx".into(), max_uavs: 4, jobs: true }
    }

    #[test]
    fn what_a_worker_offers_is_bounded_and_names_the_field() {
        assert!(caps().check().is_ok());
        let field = |c: Capabilities| c.check().unwrap_err().field.unwrap_or_default();
        assert_eq!(
            field(Capabilities { policies: vec!["p".into(); MAX_POLICIES + 1], ..caps() }),
            "capabilities.policies"
        );
        let huge = "x".repeat(15 * 1024 * 1024);
        assert_eq!(
            field(Capabilities { policies: vec!["ok".into(), huge.clone()], ..caps() }),
            "capabilities.policies[1]"
        );
        assert_eq!(field(Capabilities { screener: huge, ..caps() }), "capabilities.screener");
        assert_eq!(field(Capabilities { max_uavs: MAX_UAVS_PER_WORKER + 1, ..caps() }), "capabilities.max_uavs");
    }
}
