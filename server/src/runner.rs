//! One running mission: U0's side of the loop. Each step it asks the workers holding the UAVs'
//! leases for actions (decentralised execution from local observations), steps the world
//! model, asks for the on-board screening of every image taken, stores the detections, finishes
//! the step (the closed loop, uplink, allocation) and commits it with a snapshot to resume from.
//! The same `begin_step` / `finish_step` that `kestrel eval` runs in-process.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use kestrel_core::Environment;
use kestrel_core::action::Action;
use kestrel_core::env::{ElementReport, FineTaskReport, StepError, UavReport};
use kestrel_core::screening::{ClassScores, ElementInView};
use kestrel_proto::convert;
use kestrel_proto::v1::{self, server_message::Kind};
use tokio::sync::{mpsc, oneshot, watch};
use tokio::time::Instant;
use tokio_util::sync::CancellationToken;

use crate::error::ApiError;
use crate::registry::Registry;
use crate::store::{DetectionRow, Fence, MissionStatus, Store, StoreError};

/// A message for a mission's runner, routed from a worker's session.
#[derive(Debug)]
pub(crate) enum Inbound {
    /// Actions of some UAVs for one step.
    Actions {
        /// Who sent them.
        worker: String,
        /// The batch.
        batch: v1::ActionBatch,
    },
    /// The screening of one image; `reply` says whether it is stored.
    Detections {
        /// Who sent it.
        worker: String,
        /// The batch.
        batch: v1::DetectionBatch,
        /// Ok once durable; the error names the field at fault otherwise.
        reply: oneshot::Sender<Result<(), ApiError>>,
    },
    /// Who is near a UAV.
    Neighbours {
        /// The UAV.
        uav: u32,
        /// Its neighbours.
        reply: oneshot::Sender<Vec<v1::NeighbourState>>,
    },
}

/// How a mission ended.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Ending {
    /// The episode is over (complete, horizon or empty batteries).
    Completed,
    /// Cancelled by a user.
    Cancelled,
}

/// Why a runner stopped early.
#[derive(Debug, thiserror::Error)]
pub(crate) enum RunError {
    /// The world model refused a step.
    #[error(transparent)]
    Step(#[from] StepError),
    /// The store failed.
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    /// The snapshot could not be written.
    #[error("snapshot: {0}")]
    Snapshot(#[from] serde_json::Error),
    /// The server is shutting down.
    #[error("the runner's inbox closed")]
    Closed,
    /// A step's commit task stopped before it finished.
    #[error("the step's commit stopped: {0}")]
    Commit(#[from] tokio::task::JoinError),
}

/// How often a waiting runner re-checks leases.
const TICK: Duration = Duration::from_millis(50);

/// A runner's waits and snapshot cadence (from [`crate::ServerConfig`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pace {
    /// Without lockstep, how long a step waits for actions before missing UAVs hover.
    pub step_timeout: Duration,
    /// How long a lease holder may take to answer an observation or a screening request
    /// before its lease on that UAV moves to another worker (lockstep or not: a worker that
    /// heartbeats but never answers must not freeze a mission).
    pub answer_timeout: Duration,
    /// Snapshot every this many steps (at least 1).
    pub snapshot_every: u32,
    /// Each step takes at least this long (zero: as fast as the workers answer), so a person
    /// can watch a mission fly, at real time with Δt when set to the mission's time step.
    pub step_interval: Duration,
}

/// Whether a runner still flies under its lease, shared with the replica's lease keeper.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub(crate) enum Ownership {
    /// It does.
    Ours = 0,
    /// Another replica took the lease (or ended the mission): stop, write nothing.
    Lost = 1,
    /// This replica took the mission over again with a new token and a new runner: stop, and
    /// leave the registry's leases and the published row to the new runner.
    Replaced = 2,
}

/// What the runner last asked a UAV's holder: which worker, in which session, and when.
type Asked = Option<(String, u64, Instant)>;

/// The runner of one mission.
pub(crate) struct Runner {
    /// Mission id.
    pub id: String,
    /// The lease this replica flies the mission under; every commit checks it.
    pub fence: Fence,
    /// Whether it still flies under its lease ([`Ownership`], set with `cancel` when not): if not,
    /// it stops and records nothing.
    pub ownership: Arc<std::sync::atomic::AtomicU8>,
    /// Policy the workers run.
    pub policy: kestrel_core::policy_name::PolicyName,
    /// Wait for every action before stepping.
    pub lockstep: bool,
    /// How long it waits, and how often it snapshots.
    pub pace: Pace,
    /// The world model.
    pub env: Environment,
    /// The store.
    pub store: Store,
    /// Where the mission's latest row is published for readers.
    pub cache: Arc<crate::mission_cache::MissionCache>,
    /// Workers and leases.
    pub registry: Arc<Registry>,
    /// Where each committed step is counted for `/metrics`.
    pub telemetry: Arc<crate::telemetry::Telemetry>,
    /// Messages from workers.
    pub inbox: mpsc::UnboundedReceiver<Inbound>,
    /// The step last committed, for watchers (sent by the commit task).
    pub progress: Arc<watch::Sender<u32>>,
    /// Set to stop the mission.
    pub cancel: CancellationToken,
    /// Elements as last written to the store.
    pub stored_elements: Vec<ElementReport>,
    /// Fine tasks as last written to the store.
    pub stored_fine: Vec<FineTaskReport>,
    /// Detection batches of the step in progress, waiting for its commit to be acknowledged.
    pub accepted: Vec<AcceptedBatch>,
    /// The episode's metrics as last counted in [`Runner::telemetry`] (at start or resume, the
    /// environment's own: a resumed mission's earlier steps were counted by an earlier U0).
    pub counted: kestrel_core::metrics::EpisodeMetrics,
    /// The previous step's commit, written by its own task while this step is flown.
    pub in_flight: Option<tokio::task::JoinHandle<Result<(), RunError>>>,
}

/// A checked detection batch, stored with its step and acknowledged after the commit.
#[derive(Debug)]
pub(crate) struct AcceptedBatch {
    /// Step of the image.
    step: u32,
    /// UAV that took it.
    uav: u32,
    /// Its detections.
    rows: Vec<DetectionRow>,
    /// Where the acknowledgement goes.
    reply: oneshot::Sender<Result<(), ApiError>>,
}

impl Runner {
    /// Flies the mission to its end and records how it ended.
    pub(crate) async fn run(mut self) {
        // Readers are served this replica's row from memory from the start (a running mission's
        // row read from the store is not kept: another replica may be flying it).
        if let Err(e) = self.cache.refresh(&self.store, &self.id).await {
            tracing::warn!(mission = %self.id, error = %e, "could not read the mission back");
        }
        let flown = self.fly().await;
        // Whatever ended the flight, the last step's commit lands (or fails) before the end is
        // recorded.
        let outcome = match (flown, self.settle().await) {
            (Ok(ending), Ok(())) => Ok(ending),
            (Err(e), _) | (Ok(_), Err(e)) => Err(e),
        };
        let ownership = self.ownership.load(std::sync::atomic::Ordering::SeqCst);
        if ownership == Ownership::Replaced as u8 {
            // A newer runner of this replica flies it now, with the same registry and views.
            tracing::info!(mission = %self.id, token = self.fence.token, "superseded by a newer runner here");
            return;
        }
        match &outcome {
            Err(RunError::Store(StoreError::Fenced { .. })) => return self.moved_away(),
            _ if ownership == Ownership::Lost as u8 => return self.moved_away(),
            Err(RunError::Store(e)) if e.is_transient() => {
                // The database is out of reach: not a reason to fail the mission. Its lease,
                // unrenewed, lapses, and a replica (this one, maybe) resumes it from its last commit.
                tracing::warn!(mission = %self.id, error = %e, "the store is out of reach; the mission will be resumed from its last commit");
                return self.moved_away();
            }
            _ => {}
        }
        let metrics = serde_json::to_string(&self.env.metrics()).unwrap_or_else(|_| "{}".into());
        let (status, error) = match &outcome {
            Ok(Ending::Completed) => (MissionStatus::Completed, None),
            Ok(Ending::Cancelled) => (MissionStatus::Cancelled, None),
            Err(e) => (MissionStatus::Failed, Some(e.to_string())),
        };
        match self.store.finish_mission(&self.fence, &self.id, status, &metrics, error.as_deref()).await {
            Ok(()) => {
                tracing::info!(mission = %self.id, status = status.name(), steps = self.env.steps(), "mission ended")
            }
            // Another replica took over meanwhile, or the database is out of reach (a connection
            // it closed while this replica was paused, say): not ours to end, or not now.
            Err(e) if e.hands_mission_over() => return self.moved_away(),
            Err(e) => {
                tracing::error!(mission = %self.id, status = status.name(), error = %e, "could not record the end of the mission")
            }
        }
        if let Err(e) = self.cache.refresh(&self.store, &self.id).await {
            tracing::warn!(mission = %self.id, error = %e, "could not read the mission back");
        }
        self.registry.release_mission(&self.id, status.name());
        self.progress.send_replace(self.env.steps());
    }

    /// Another replica flies the mission now (or will, once the lease this runner leaves
    /// unrenewed lapses), from its last committed step: this runner stops and writes nothing more.
    fn moved_away(&self) {
        if self.ownership.load(std::sync::atomic::Ordering::SeqCst) == Ownership::Replaced as u8 {
            // A newer runner here took over meanwhile: the registry's leases and the row are its.
            return;
        }
        tracing::warn!(mission = %self.id, token = self.fence.token, steps = self.env.steps(), "lease lost; another replica flies the mission, or will");
        self.registry.release_mission(&self.id, "the mission moved to another U0 replica");
        self.cache.forget(&self.id);
        self.progress.send_replace(self.env.steps());
    }

    async fn fly(&mut self) -> Result<Ending, RunError> {
        let n = self.env.agents();
        loop {
            if self.cancel.is_cancelled() {
                return Ok(Ending::Cancelled);
            }
            if self.env.done() {
                return Ok(Ending::Completed);
            }
            let step = self.env.steps();
            let paced_until = tokio::time::Instant::now() + self.pace.step_interval;
            let Some(actions) = self.collect_actions(step, n).await? else { return Ok(Ending::Cancelled) };
            self.env.begin_step(&actions)?;
            let frames: Vec<(usize, u64, Vec<ElementInView>)> =
                self.env.frames().map(|(i, seed, f)| (i, seed, f.to_vec())).collect();
            let Some(screened) = self.collect_screenings(step, n, &frames).await? else {
                // Finish the step with no screening so the state stays consistent, then stop.
                return Ok(Ending::Cancelled);
            };
            self.env.finish_step(&screened)?;
            self.commit().await?;
            // The last step flown ends the mission at once; a paced one waits out its interval,
            // and a cancel during the wait stops it there.
            if !self.env.done() && !self.pace.step_interval.is_zero() {
                tokio::select! {
                    () = tokio::time::sleep_until(paced_until) => {}
                    () = self.cancel.cancelled() => return Ok(Ending::Cancelled),
                }
            }
        }
    }

    /// Whether `uav`'s holder must be asked (again): it was not asked yet, the lease moved, or
    /// the holder opened a new session since (the request went to the old one). A holder that
    /// let [`Pace::answer_timeout`] pass loses the lease, and the next holder is asked.
    fn ask_again(&self, uav: u32, asked: &mut Asked) -> bool {
        let Some((worker, session)) = self.registry.holder_session(&self.id, uav) else { return false };
        match asked {
            Some((w, s, at)) if *w == worker && *s == session => {
                if at.elapsed() < self.pace.answer_timeout {
                    return false;
                }
                self.registry.drop_unanswered(&self.id, uav, &worker, at.elapsed());
                *asked = None;
                false
            }
            _ => {
                *asked = Some((worker, session, Instant::now()));
                true
            }
        }
    }

    fn all_uavs(n: usize) -> Vec<u32> {
        (0..n as u32).collect()
    }

    /// Asks each UAV's lease holder for its action; re-asks when a lease moves to another worker.
    async fn collect_actions(&mut self, step: u32, n: usize) -> Result<Option<Vec<Action>>, RunError> {
        let mut actions: Vec<Option<Action>> = vec![None; n];
        let mut asked: Vec<Asked> = vec![None; n];
        let deadline = (!self.lockstep).then(|| Instant::now() + self.pace.step_timeout);
        let uavs = Self::all_uavs(n);
        let observations: Vec<v1::Observation> = self.env.observations().iter().map(convert::observation).collect();
        loop {
            self.registry.assign(&self.id, &uavs, n as u32, self.policy);
            let mut by_worker: BTreeMap<String, Vec<v1::UavObservation>> = BTreeMap::new();
            for uav in 0..n {
                if actions[uav].is_some() {
                    continue;
                }
                if self.ask_again(uav as u32, &mut asked[uav]) {
                    if let Some((w, _, _)) = &asked[uav] {
                        by_worker
                            .entry(w.clone())
                            .or_default()
                            .push(v1::UavObservation { uav: uav as u32, observation: Some(observations[uav].clone()) });
                    }
                }
            }
            for (w, observations) in by_worker {
                let req = v1::ObserveRequest { mission_id: self.id.clone(), step, observations };
                self.registry.send(&w, Kind::Observe(req));
            }
            if actions.iter().all(Option::is_some) {
                return Ok(Some(actions.into_iter().map(Option::unwrap_or_default).collect()));
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return Ok(Some(actions.into_iter().map(Option::unwrap_or_default).collect()));
            }
            tokio::select! {
                _ = self.cancel.cancelled() => return Ok(None),
                msg = self.inbox.recv() => match msg {
                    None => return Err(RunError::Closed),
                    Some(Inbound::Actions { worker, batch }) if batch.step == step => {
                        for (k, a) in batch.actions.iter().enumerate() {
                            let uav = a.uav as usize;
                            if uav >= n || self.registry.holder(&self.id, a.uav).as_deref() != Some(worker.as_str()) {
                                continue;
                            }
                            match convert::from_action(a, &format!("actions[{k}]")) {
                                Ok(action) => actions[uav] = Some(action),
                                Err(e) => tracing::warn!(mission = %self.id, %worker, error = %e, "bad action ignored"),
                            }
                        }
                    }
                    Some(other) => {
                        self.handle_other(other, step, None, &[]).await?;
                    }
                },
                _ = tokio::time::sleep(TICK) => {}
            }
        }
    }

    /// Asks the holder of each UAV that took an image to screen it; stores each answer as it comes.
    async fn collect_screenings(
        &mut self,
        step: u32,
        n: usize,
        frames: &[(usize, u64, Vec<ElementInView>)],
    ) -> Result<Option<Vec<Vec<ClassScores>>>, RunError> {
        let mut screened: Vec<Vec<ClassScores>> = vec![Vec::new(); n];
        let mut pending: Vec<bool> = vec![false; n];
        for (i, _, _) in frames {
            pending[*i] = true;
        }
        let mut asked: Vec<Asked> = vec![None; n];
        let uavs = Self::all_uavs(n);
        loop {
            self.registry.assign(&self.id, &uavs, n as u32, self.policy);
            for (i, seed, frame) in frames {
                if !pending[*i] {
                    continue;
                }
                if self.ask_again(*i as u32, &mut asked[*i]) {
                    if let Some((w, _, _)) = &asked[*i] {
                        let req = v1::ScreenRequest {
                            mission_id: self.id.clone(),
                            step,
                            uav: *i as u32,
                            seed: *seed,
                            elements: frame.iter().map(convert::element_view).collect(),
                        };
                        self.registry.send(w, Kind::Screen(req));
                    }
                }
            }
            if !pending.iter().any(|&p| p) {
                return Ok(Some(screened));
            }
            tokio::select! {
                _ = self.cancel.cancelled() => return Ok(None),
                msg = self.inbox.recv() => match msg {
                    None => return Err(RunError::Closed),
                    Some(m) => {
                        if let Some((uav, scores)) = self.handle_other(m, step, Some(&pending), frames).await? {
                            pending[uav] = false;
                            screened[uav] = scores;
                        }
                    }
                },
                _ = tokio::time::sleep(TICK) => {}
            }
        }
    }

    /// Detections, neighbour queries and stale actions. With `pending` (the screening phase),
    /// a batch that screens an awaited image is checked against it, stored, and returned.
    async fn handle_other(
        &mut self,
        msg: Inbound,
        step: u32,
        pending: Option<&[bool]>,
        frames: &[(usize, u64, Vec<ElementInView>)],
    ) -> Result<Option<(usize, Vec<ClassScores>)>, RunError> {
        match msg {
            Inbound::Actions { .. } => Ok(None),
            Inbound::Neighbours { uav, reply } => {
                let near = self
                    .env
                    .neighbours_of(uav as usize)
                    .into_iter()
                    .map(|(k, p, kind, views)| v1::NeighbourState {
                        uav: k as u32,
                        position: Some(convert::vec3(&p)),
                        assignment: convert::assignment_code(kind),
                        completed_views: views.iter().map(convert::vec3).collect(),
                    })
                    .collect();
                let _ = reply.send(near);
                Ok(None)
            }
            Inbound::Detections { worker, batch, reply } => {
                // Only the worker holding the UAV's lease screens its images; anyone else learns
                // nothing, not even what the image shows.
                if self.registry.holder(&self.id, batch.uav).as_deref() != Some(worker.as_str()) {
                    let _ = reply.send(Err(ApiError::invalid(
                        "uav",
                        format!(
                            "uav {} of this mission is not leased to worker '{}'",
                            batch.uav,
                            crate::error::shown(&worker)
                        ),
                    )));
                    return Ok(None);
                }
                // An image of an earlier step was stored before that step was finished.
                if batch.step < step {
                    let _ = reply.send(Ok(()));
                    return Ok(None);
                }
                let uav = batch.uav as usize;
                let awaited = batch.step == step && pending.is_some_and(|p| p.get(uav).copied().unwrap_or(false));
                if !awaited {
                    let already = batch.step == step && pending.is_some() && frames.iter().any(|(i, _, _)| *i == uav);
                    let _ = reply.send(if already {
                        Ok(())
                    } else {
                        Err(ApiError::invalid(
                            "step",
                            format!("no image of uav {} at step {} awaits screening", batch.uav, batch.step),
                        ))
                    });
                    return Ok(None);
                }
                let Some((_, _, frame)) = frames.iter().find(|(i, _, _)| *i == uav) else {
                    let _ = reply.send(Err(ApiError::invalid("uav", "no such image")));
                    return Ok(None);
                };
                match check_detections(&batch, frame) {
                    Err(e) => {
                        let _ = reply.send(Err(e));
                        Ok(None)
                    }
                    Ok((rows, scores)) => {
                        // Stored with the step, in one transaction; acknowledged after it commits.
                        self.accepted.push(AcceptedBatch { step: batch.step, uav: batch.uav, rows, reply });
                        Ok(Some((uav, scores)))
                    }
                }
            }
        }
    }

    /// Writes the step: its detections and progress, and when due the snapshot and what changed; then acknowledges
    /// the detection batches. A crash before the commit loses nothing acknowledged: the
    /// restarted U0 re-runs the step and the workers, still holding the batches, resend them.
    async fn commit(&mut self) -> Result<(), RunError> {
        // The mission's derived state (snapshot, elements, fine tasks, UAVs) is written every
        // `snapshot_every` steps and at the end; its detections and progress every step.
        let due = self.env.steps() % self.pace.snapshot_every.max(1) == 0 || self.env.done();
        let (snapshot, changed, fine_changed, uavs, elements, fine) = if due {
            let elements: Vec<ElementReport> = self.env.element_reports().collect();
            let changed: Vec<ElementReport> = elements
                .iter()
                .zip(self.stored_elements.iter().map(Some).chain(std::iter::repeat(None)))
                .filter(|(now, before)| before.is_none_or(|b| b != *now))
                .map(|(now, _)| *now)
                .collect();
            let fine: Vec<FineTaskReport> = self.env.fine_task_reports().collect();
            let fine_changed: Vec<FineTaskReport> =
                fine.iter().filter(|f| self.stored_fine.get(f.id as usize) != Some(f)).cloned().collect();
            let uavs: Vec<_> = self
                .env
                .uav_reports()
                .enumerate()
                .map(|(i, u)| (i, u, self.registry.holder(&self.id, i as u32)))
                .collect();
            let snapshot = Some(serde_json::to_string(&self.env.snapshot()?)?);
            (snapshot, changed, fine_changed, uavs, Some(elements), Some(fine))
        } else {
            (None, Vec::new(), Vec::new(), Vec::new(), None, None)
        };
        let episode = self.env.metrics();
        let write = StepWrite {
            fence: self.fence.clone(),
            store: self.store.clone(),
            id: self.id.clone(),
            step: self.env.steps(),
            metrics: serde_json::to_string(&episode)?,
            snapshot,
            elements: changed,
            fine: fine_changed,
            uavs,
            accepted: std::mem::take(&mut self.accepted),
            shots: self.env.step_shots().to_vec(),
            counted: std::mem::replace(&mut self.counted, episode.clone()),
            episode,
            telemetry: self.telemetry.clone(),
            cache: self.cache.clone(),
            progress: self.progress.clone(),
        };
        if let Some(e) = elements {
            self.stored_elements = e;
        }
        if let Some(f) = fine {
            self.stored_fine = f;
        }
        // Steps commit in order: the previous one first, then this one in the background while
        // the next step is flown (its batches are acknowledged only once this commit is durable).
        self.settle().await?;
        self.in_flight = Some(tokio::spawn(write.commit()));
        Ok(())
    }

    /// Waits for the step commit in flight, if any.
    async fn settle(&mut self) -> Result<(), RunError> {
        match self.in_flight.take() {
            Some(task) => task.await?,
            None => Ok(()),
        }
    }
}

/// One step's writes, made by [`Runner::commit`] and committed by their own task.
struct StepWrite {
    /// The lease the commit is made under.
    fence: Fence,
    /// The store.
    store: Store,
    /// Mission id.
    id: String,
    /// Steps done after this one.
    step: u32,
    /// The episode's metrics, as JSON.
    metrics: String,
    /// The snapshot to resume from, when one is due.
    snapshot: Option<String>,
    /// Elements changed since last written.
    elements: Vec<ElementReport>,
    /// Fine tasks changed since last written.
    fine: Vec<FineTaskReport>,
    /// Every UAV and its lease holder, when a snapshot is due.
    uavs: Vec<(usize, UavReport, Option<String>)>,
    /// The step's detection batches, acknowledged once committed.
    accepted: Vec<AcceptedBatch>,
    /// The images the step took.
    shots: Vec<kestrel_core::env::ShotReport>,
    /// The metrics already counted in the telemetry.
    counted: kestrel_core::metrics::EpisodeMetrics,
    /// The metrics after this step.
    episode: kestrel_core::metrics::EpisodeMetrics,
    /// Where the step is counted.
    telemetry: Arc<crate::telemetry::Telemetry>,
    /// Where the mission's row is published.
    cache: Arc<crate::mission_cache::MissionCache>,
    /// Where watchers learn the step committed.
    progress: Arc<watch::Sender<u32>>,
}

impl StepWrite {
    /// Commits the step in one transaction, then acknowledges its batches, counts it and
    /// publishes the mission's row and progress.
    async fn commit(self) -> Result<(), RunError> {
        let detections: Vec<(u32, u32, &[DetectionRow])> =
            self.accepted.iter().map(|a| (a.step, a.uav, a.rows.as_slice())).collect();
        self.store
            .commit_step(
                &self.fence,
                &self.id,
                self.step,
                &self.metrics,
                self.snapshot.as_deref(),
                &detections,
                &self.elements,
                &self.fine,
                &self.uavs,
                &self.shots,
            )
            .await?;
        let confidences = self.accepted.iter().flat_map(|a| a.rows.iter().map(DetectionRow::c_coarse));
        self.telemetry.record_step(confidences, &self.counted, &self.episode);
        for a in self.accepted {
            let _ = a.reply.send(Ok(()));
        }
        self.cache.refresh(&self.store, &self.id).await?;
        self.progress.send_replace(self.step);
        Ok(())
    }
}

/// Checks a detection batch against the image it screens: one entry per element in view, in
/// order, with valid confidences.
fn check_detections(
    batch: &v1::DetectionBatch,
    frame: &[ElementInView],
) -> Result<(Vec<DetectionRow>, Vec<ClassScores>), ApiError> {
    if batch.detections.len() != frame.len() {
        return Err(ApiError::invalid(
            "detections",
            format!("the image shows {} elements, the batch screens {}", frame.len(), batch.detections.len()),
        ));
    }
    let mut rows = Vec::with_capacity(frame.len());
    let mut scores = Vec::with_capacity(frame.len());
    for (k, (d, e)) in batch.detections.iter().zip(frame).enumerate() {
        if d.task != e.task || d.element != e.element {
            return Err(ApiError::invalid(
                format!("detections[{k}]"),
                format!("expected task {} element {}, got task {} element {}", e.task, e.element, d.task, d.element),
            ));
        }
        let field = format!("detections[{k}].scores");
        let s = convert::scores(&d.scores, &field).map_err(|w| ApiError::invalid(w.field, w.reason))?;
        rows.push(DetectionRow { task: d.task, element: d.element, quality: e.quality, scores: s });
        scores.push(s);
    }
    Ok((rows, scores))
}
