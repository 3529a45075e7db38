//! Jobs at U0: a queue in the store, handed to workers that run jobs, watched through their
//! metrics. A job whose worker goes silent past its lease goes back to the queue and restarts.
//! With several replicas, a replica claims a queued job for one of its own workers
//! (`FOR UPDATE SKIP LOCKED`, so no job starts twice) and only it watches that worker; the jobs
//! of a replica that stopped heartbeating go back to the queue.

use std::sync::Arc;
use std::time::Duration;

use kestrel_core::job::JobRequest;
use kestrel_proto::v1::{self, server_message::Kind};
use tokio::sync::watch;

use crate::auth::Principal;
use crate::error::{ApiError, ErrorCode};
use crate::registry::Registry;
use crate::store::{JobKind, JobRecord, JobStatus, NotQueued, Store};
use crate::telemetry::Telemetry;

/// Longest metric name a worker may report, in characters (the dashboard draws them as labels).
const MAX_METRIC_NAME_CHARS: usize = 64;
/// Longest error text of a failed job that U0 keeps, in characters.
const MAX_ERROR_CHARS: usize = 2_000;

/// The job queue.
pub(crate) struct Jobs {
    store: Store,
    registry: Arc<Registry>,
    /// Jobs one token may have queued or running.
    quota: u32,
    /// Where workers' job reports are counted.
    telemetry: Arc<Telemetry>,
    /// Bumped whenever any job or job metric changes, so watchers re-read.
    changed: watch::Sender<u64>,
    /// This replica's id, recorded on the jobs it hands out.
    replica: String,
    /// A replica not heard from for this long is gone, and its running jobs are requeued.
    replica_window: Duration,
    /// Dispatch rounds so far.
    rounds: std::sync::atomic::AtomicU64,
}

/// A stored job on the wire.
pub(crate) fn to_proto(j: &JobRecord) -> v1::Job {
    v1::Job {
        id: j.id.clone(),
        kind: j.kind.name().to_string(),
        status: j.status.wire() as i32,
        spec_json: j.spec_json.clone(),
        worker_id: j.worker_id.clone().unwrap_or_default(),
        result_json: j.result_json.clone().unwrap_or_default(),
        error: j.error.clone().unwrap_or_default(),
        owner: j.owner.clone().unwrap_or_default(),
    }
}

impl Jobs {
    /// An empty queue over `store`.
    pub(crate) fn new(
        store: Store,
        registry: Arc<Registry>,
        quota: u32,
        telemetry: Arc<Telemetry>,
        replica: String,
        replica_window: Duration,
    ) -> Self {
        Jobs {
            store,
            registry,
            quota,
            telemetry,
            changed: watch::channel(0).0,
            replica,
            replica_window,
            rounds: Default::default(),
        }
    }

    /// A receiver that changes whenever a job or metric changes.
    pub(crate) fn subscribe(&self) -> watch::Receiver<u64> {
        self.changed.subscribe()
    }

    fn bump(&self) {
        self.changed.send_modify(|n| *n += 1);
    }

    /// Validates and queues a job of `kind` asked for by `owner` (whose quota of jobs applies):
    /// the job and whether it is new. With an idempotency `key` that `owner` used before, the
    /// earlier job for the same request, or FAILED_PRECONDITION for another request.
    pub(crate) async fn submit(
        &self,
        kind: JobKind,
        spec_json: &str,
        owner: Option<&str>,
        key: Option<&str>,
    ) -> Result<(JobRecord, bool), ApiError> {
        // Parsed once here, so a bad spec is refused with its field; the worker parses the
        // stored spec again into the same type.
        JobRequest::parse(kind, spec_json).map_err(|e| ApiError::invalid(e.field, e.reason))?;
        let id = uuid::Uuid::new_v4().simple().to_string();
        match self.store.insert_job(&id, kind, spec_json, owner.map(|o| (o, self.quota)), key).await? {
            Err(NotQueued::OverQuota(quota)) => Err(ApiError::quota(format!(
                "this token has {quota} jobs queued or running, its quota (--max-jobs-per-token); \
                 cancel one or wait for one to end"
            ))),
            Err(NotQueued::Earlier { id, same_request: false }) => Err(ApiError {
                code: ErrorCode::FailedPrecondition,
                message: format!(
                    "this key was first used for job {id} with a different request; send that request again \
                     or use a new key"
                ),
                field: Some("Idempotency-Key".into()),
            }),
            Err(NotQueued::Earlier { id, same_request: true }) => Ok((self.get(&id).await?, false)),
            Ok(()) => {
                self.bump();
                tracing::info!(job = %id, kind = kind.name(), "job queued");
                Ok((self.get(&id).await?, true))
            }
        }
    }

    /// One job, or NOT_FOUND.
    pub(crate) async fn get(&self, id: &str) -> Result<JobRecord, ApiError> {
        self.store.job(id).await?.ok_or_else(|| ApiError::not_found(format!("no job '{}'", crate::error::shown(id))))
    }

    /// Job `id` if `caller` may see it (else NOT_FOUND, as for no job).
    pub(crate) async fn visible(&self, id: &str, caller: Option<&Principal>) -> Result<JobRecord, ApiError> {
        let job = self.get(id).await?;
        if !Principal::sees(caller, job.owner.as_deref()) {
            return Err(ApiError::not_found(format!("no job '{}'", crate::error::shown(id))));
        }
        Ok(job)
    }

    /// Cancels a job `caller` may see that has not ended; its worker is told to stop.
    pub(crate) async fn cancel(&self, id: &str, caller: Option<&Principal>) -> Result<JobRecord, ApiError> {
        let job = self.visible(id, caller).await?;
        if job.status.is_terminal() {
            return Ok(job);
        }
        self.store.update_job(id, JobStatus::Cancelled, job.worker_id.as_deref(), None, None).await?;
        if let Some(w) = &job.worker_id {
            self.registry.send(w, Kind::JobCancel(v1::JobCancel { job_id: id.to_string() }));
            self.registry.set_job(w, None);
        }
        self.bump();
        self.get(id).await
    }

    /// A worker's progress report on the job it runs.
    pub(crate) async fn update(&self, worker: &str, u: v1::JobUpdate) -> Result<(), ApiError> {
        let job = self.get(&u.job_id).await?;
        if job.worker_id.as_deref() != Some(worker) || job.status != JobStatus::Running {
            // A report from a worker that lost the job (or after a cancel): not its to make; and
            // the worker is free for another (a requeue elsewhere did not tell this registry).
            if self.registry.job_of(worker).as_deref() == Some(job.id.as_str()) {
                self.registry.set_job(worker, None);
            }
            return Ok(());
        }
        let metrics: Vec<(u64, String, f64)> = u.metrics.iter().map(|m| (m.step, m.name.clone(), m.value)).collect();
        for (k, (_, name, v)) in metrics.iter().enumerate() {
            if name.is_empty() || !v.is_finite() {
                return Err(ApiError::invalid(format!("metrics[{k}]"), "every metric needs a name and a finite value"));
            }
            // Metric names are the dashboard's chart labels.
            kestrel_core::validation::check_text(&format!("metrics[{k}].name"), name, MAX_METRIC_NAME_CHARS)?;
        }
        self.store.insert_job_metrics(&job.id, &metrics).await?;
        if !metrics.is_empty() {
            // One report per episode; its steps under a name ending in `steps` (`mission/steps`,
            // `eval/steps`), where the job reports them.
            let steps = metrics.iter().find(|(_, name, _)| name.ends_with("/steps")).map(|(_, _, v)| *v);
            self.telemetry.record_job_update(job.kind, steps);
        }
        if u.done {
            let status = if u.error.is_some() { JobStatus::Failed } else { JobStatus::Succeeded };
            // A failure is recorded whatever its text: kept, but safe to log and show.
            let error = u.error.as_deref().map(|e| kestrel_core::validation::clean_text(e, MAX_ERROR_CHARS));
            self.store.update_job(&job.id, status, Some(worker), u.result_json.as_deref(), error.as_deref()).await?;
            self.registry.set_job(worker, None);
            tracing::info!(job = %job.id, status = status.name(), "job ended");
        }
        self.bump();
        Ok(())
    }

    /// Hands queued jobs to this replica's free workers, and requeues jobs whose worker went
    /// silent or whose replica is gone.
    pub(crate) async fn dispatch(&self) -> Result<(), ApiError> {
        for job in self.store.jobs_running_on(&self.replica).await? {
            let Some(w) = job.worker_id.as_deref() else { continue };
            if !self.registry.alive(w) || self.registry.job_of(w).as_deref() != Some(job.id.as_str()) {
                tracing::warn!(job = %job.id, worker = w, "job lost its worker; requeued");
                self.registry.set_job(w, None);
                self.store.update_job(&job.id, JobStatus::Queued, None, None, None).await?;
                self.bump();
            }
        }
        // Orphans appear only when a replica dies: looked for once every 25 rounds (5 s), not
        // with every write lock SQLite's dispatch would otherwise take.
        let round = self.rounds.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let orphaned = if round % 25 == 0 { self.store.requeue_orphaned_jobs(self.replica_window).await? } else { 0 };
        if orphaned > 0 {
            tracing::warn!(jobs = orphaned, "the replica running these jobs is gone; requeued");
            self.bump();
        }
        while let Some(w) = self.registry.free_job_worker() {
            let Some(job) = self.store.claim_job(&self.replica, &w).await? else { break };
            self.registry.set_job(&w, Some(job.id.clone()));
            let sent = self.registry.send(
                &w,
                Kind::Job(v1::JobAssignment {
                    job_id: job.id.clone(),
                    kind: job.kind.name().to_string(),
                    spec_json: job.spec_json.clone(),
                }),
            );
            self.bump();
            if !sent {
                self.registry.set_job(&w, None);
                self.store.update_job(&job.id, JobStatus::Queued, None, None, None).await?;
                break;
            }
            tracing::info!(job = %job.id, worker = %w, "job started");
        }
        Ok(())
    }

    /// Runs [`Jobs::dispatch`] forever, every `period`.
    pub(crate) async fn dispatch_forever(self: Arc<Self>, period: Duration) {
        let mut tick = tokio::time::interval(period);
        loop {
            tick.tick().await;
            if let Err(e) = self.dispatch().await {
                tracing::error!(error = %e.message, "job dispatch failed");
            }
        }
    }
}
