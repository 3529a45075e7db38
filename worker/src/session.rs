//! One session with U0.

use std::collections::BTreeMap;
use std::time::Duration;

use kestrel_core::eval::Method;
use kestrel_core::policy::Policy;
use kestrel_core::screening::{Screener, ScreeningRng};
use kestrel_proto::convert;
use kestrel_proto::v1::agent_message::Kind as Out;
use kestrel_proto::v1::agent_service_client::AgentServiceClient;
use kestrel_proto::v1::server_message::Kind as In;
use kestrel_proto::v1::{self, AgentMessage};
use tokio::sync::mpsc;
use tokio_stream::wrappers::UnboundedReceiverStream;

use crate::job::JobRunner;
use crate::{WorkerConfig, WorkerError};

/// What survives a reconnection.
#[derive(Default)]
pub(crate) struct State {
    /// Our id at U0, once registered.
    worker_id: Option<String>,
    /// Detection batches sent but not yet acknowledged, by sequence number: resent on reconnect.
    unacked: BTreeMap<u64, v1::DetectionBatch>,
    /// Next sequence number.
    next_seq: u64,
    /// A session has been open at least once.
    pub(crate) connected_once: bool,
    /// The last session got as far as being open (so the backoff restarts small).
    pub(crate) session_was_up: bool,
}

fn send(tx: &mpsc::UnboundedSender<AgentMessage>, kind: Out) -> Result<(), WorkerError> {
    tx.send(AgentMessage { kind: Some(kind) }).map_err(|_| WorkerError::Closed)
}

/// Runs one session until it ends.
pub(crate) async fn run_session(
    config: &WorkerConfig,
    state: &mut State,
    screener: &mut dyn Screener,
) -> Result<(), WorkerError> {
    let mut client = AgentServiceClient::connect(config.server.clone())
        .await
        .map_err(|source| WorkerError::Connect { server: config.server.clone(), source })?
        .max_decoding_message_size(16 * 1024 * 1024);
    let screener_name = screener.name().to_string();
    if state.worker_id.is_none() {
        let reply = client
            .register(v1::RegisterRequest {
                name: config.name.clone(),
                capabilities: Some(v1::Capabilities {
                    policies: Method::ALL.iter().map(|m| m.name().to_string()).collect(),
                    screener: screener_name.clone(),
                    max_uavs: config.max_uavs,
                    jobs: config.jobs,
                }),
            })
            .await?
            .into_inner();
        tracing::info!(worker = %reply.worker_id, "registered with U0");
        state.worker_id = Some(reply.worker_id);
    }
    let worker_id = state.worker_id.clone().unwrap_or_default();
    let (tx, rx) = mpsc::unbounded_channel();
    send(&tx, Out::Hello(v1::Hello { worker_id: worker_id.clone() }))?;
    let mut inbound = match client.session(UnboundedReceiverStream::new(rx)).await {
        Ok(r) => r.into_inner(),
        Err(status) if status.code() == tonic::Code::NotFound => {
            // U0 does not know us (a new database): register again next time.
            state.worker_id = None;
            return Err(status.into());
        }
        Err(status) => return Err(status.into()),
    };
    state.connected_once = true;
    state.session_was_up = true;
    tracing::info!(worker = %worker_id, unacked = state.unacked.len(), "session open");
    for batch in state.unacked.values() {
        send(&tx, Out::Detections(batch.clone()))?;
    }
    let heartbeat_tx = tx.clone();
    let heartbeat = tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_millis(500));
        loop {
            tick.tick().await;
            if heartbeat_tx.send(AgentMessage { kind: Some(Out::Heartbeat(v1::Heartbeat {})) }).is_err() {
                return;
            }
        }
    });

    // mission → policy; UAVs leased per mission.
    let mut policies: BTreeMap<String, Box<dyn Policy>> = BTreeMap::new();
    let mut jobs = JobRunner::new(config.runs_dir.clone());
    let result = loop {
        let msg = match inbound.message().await {
            Ok(Some(m)) => m,
            Ok(None) => break Err(WorkerError::Closed),
            Err(status) => break Err(status.into()),
        };
        match msg.kind {
            Some(In::Lease(grant)) => {
                let method = Method::from_name(&grant.policy).unwrap_or(Method::GreedyFine);
                tracing::info!(mission = %grant.mission_id, uavs = ?grant.uavs, policy = method.name(), "leased");
                policies.entry(grant.mission_id).or_insert_with(|| method.policy());
            }
            Some(In::Revoked(r)) => {
                tracing::info!(mission = %r.mission_id, uavs = ?r.uavs, reason = %r.reason, "lease ended");
                policies.remove(&r.mission_id);
            }
            Some(In::Observe(req)) => {
                let policy = policies.entry(req.mission_id.clone()).or_insert_with(|| Method::GreedyFine.policy());
                let mut actions = Vec::with_capacity(req.observations.len());
                for o in &req.observations {
                    let obs = convert::from_observation(&o.observation.clone().unwrap_or_default());
                    let mut a = [kestrel_core::Action::default()];
                    policy.act(std::slice::from_ref(&obs), &mut a);
                    actions.push(convert::action(o.uav, &a[0]));
                }
                send(&tx, Out::Actions(v1::ActionBatch { mission_id: req.mission_id, step: req.step, actions }))?;
            }
            Some(In::Screen(req)) => {
                let mut frame = Vec::with_capacity(req.elements.len());
                let mut bad = None;
                for (k, e) in req.elements.iter().enumerate() {
                    match convert::from_element_view(e, &format!("elements[{k}]")) {
                        Ok(v) => frame.push(v),
                        Err(e) => bad = Some(e),
                    }
                }
                if let Some(e) = bad {
                    tracing::warn!(error = %e, "cannot screen an image U0 described badly");
                    continue;
                }
                let mut rng = ScreeningRng::new(req.seed);
                let mut scores = Vec::with_capacity(frame.len());
                screener.screen(&frame, &mut rng, &mut scores);
                let seq = state.next_seq;
                state.next_seq += 1;
                let batch = v1::DetectionBatch {
                    seq,
                    mission_id: req.mission_id,
                    step: req.step,
                    uav: req.uav,
                    detections: convert::detections(&frame, &scores),
                };
                state.unacked.insert(seq, batch.clone());
                send(&tx, Out::Detections(batch))?;
            }
            Some(In::Ack(ack)) => {
                state.unacked.remove(&ack.seq);
            }
            Some(In::Reject(r)) => {
                tracing::warn!(seq = r.seq, field = %r.field, reason = %r.reason, "U0 refused a detection batch");
                state.unacked.remove(&r.seq);
            }
            Some(In::Job(assignment)) => jobs.start(assignment, tx.clone()),
            Some(In::JobCancel(c)) => jobs.cancel(&c.job_id),
            None => {}
        }
    };
    heartbeat.abort();
    jobs.cancel_all();
    result
}
