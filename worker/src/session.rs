//! One session with U0.

use std::collections::BTreeMap;
use std::time::Duration;

use kestrel_core::eval::Method;
use kestrel_core::observation::LocalObservation;
use kestrel_core::policy::Policy;
use kestrel_core::policy_name::PolicyName;
use kestrel_core::screening::{Screener, ScreeningRng};
use kestrel_learn::policy::{LearnedPolicy, PolicyLibrary};
use kestrel_proto::convert;
use kestrel_proto::v1::agent_message::Kind as Out;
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

/// How a worker flies one mission's UAVs.
enum MissionPolicy {
    /// Greedy-Fine or an ablation.
    Rule(Box<dyn Policy>),
    /// A learned policy, each UAV from its own observation.
    Learned(Box<LearnedPolicy>),
}

impl Default for MissionPolicy {
    /// Greedy-Fine, the default policy, for a mission the worker has no grant of.
    fn default() -> Self {
        MissionPolicy::Rule(Method::GreedyFine.policy())
    }
}

impl MissionPolicy {
    /// The policy a lease asks for: a learned one from the library, picked for the mission's
    /// fleet, or a rule-based method (Greedy-Fine for a name the worker does not know).
    fn for_grant(grant: &v1::LeaseGrant, library: &PolicyLibrary) -> Self {
        let name = PolicyName::from_name(&grant.policy).unwrap_or_else(|| {
            tracing::warn!(mission = %grant.mission_id, policy = %grant.policy, "unknown policy; flying greedy-fine");
            PolicyName::default()
        });
        match name {
            PolicyName::Rule(method) => MissionPolicy::Rule(method.policy()),
            PolicyName::Learned(learner) => {
                match library.pick(learner, grant.fleet as usize).filter(|(_, p)| p.decentralised()) {
                    Some((path, p)) => {
                        tracing::info!(mission = %grant.mission_id, file = %path.display(), "flying a learned policy");
                        MissionPolicy::Learned(Box::new(p.clone()))
                    }
                    None => MissionPolicy::default(),
                }
            }
        }
    }

    /// UAV `uav`'s action from its local observation.
    fn act(&mut self, uav: u32, o: &LocalObservation) -> kestrel_core::Action {
        match self {
            MissionPolicy::Rule(p) => {
                let mut a = [kestrel_core::Action::default()];
                p.act(std::slice::from_ref(o), &mut a);
                a[0]
            }
            MissionPolicy::Learned(p) => p.act_uav(uav as usize, o).unwrap_or_default(),
        }
    }
}

fn send(tx: &mpsc::UnboundedSender<AgentMessage>, kind: Out) -> Result<(), WorkerError> {
    tx.send(AgentMessage { kind: Some(kind) }).map_err(|_| WorkerError::Closed)
}

/// Runs one session until it ends.
pub(crate) async fn run_session(
    config: &WorkerConfig,
    library: &PolicyLibrary,
    state: &mut State,
    screener: &mut dyn Screener,
    found: &mpsc::UnboundedSender<crate::Found>,
) -> Result<(), WorkerError> {
    let identity = config.client_identity.as_ref().map(|(cert, key)| (cert.as_slice(), key.as_slice()));
    let channel = kestrel_client::grpc::channel_as(&config.server, config.ca_pem.as_deref(), identity)
        .await
        .map_err(|source| WorkerError::Connect { server: config.server.clone(), source })?;
    let bearer = kestrel_client::grpc::Bearer::new(config.token.as_deref());
    let mut client = kestrel_client::grpc::AgentServiceClient::with_interceptor(channel, bearer)
        .max_decoding_message_size(16 * 1024 * 1024);
    let screener_name = screener.name().to_string();
    if state.worker_id.is_none() {
        let reply = client
            .register(v1::RegisterRequest {
                name: config.name.clone(),
                capabilities: Some(v1::Capabilities {
                    policies: Method::ALL
                        .iter()
                        .map(|m| m.name().to_string())
                        .chain(library.decentralised_algos())
                        .collect(),
                    screener: screener_name.clone(),
                    max_uavs: config.max_uavs,
                    jobs: config.jobs,
                }),
            })
            .await?
            .into_inner();
        let replicas: Vec<(String, String)> = reply.replicas.into_iter().map(|r| (r.id, r.grpc_url)).collect();
        tracing::info!(worker = %reply.worker_id, server = %config.server, replica = %reply.replica_id, ?replicas, "registered with U0");
        state.worker_id = Some(reply.worker_id);
        let _ = found.send((reply.replica_id, replicas));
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
    let mut policies: BTreeMap<String, MissionPolicy> = BTreeMap::new();
    let mut leased: BTreeMap<String, std::collections::BTreeSet<u32>> = BTreeMap::new();
    let mut jobs = JobRunner::new(config.runs_dir.clone(), config.policies_dir.clone());
    let result = loop {
        let msg = match inbound.message().await {
            Ok(Some(m)) => m,
            Ok(None) => break Err(WorkerError::Closed),
            Err(status) => break Err(status.into()),
        };
        match msg.kind {
            Some(In::Lease(grant)) => {
                tracing::info!(mission = %grant.mission_id, uavs = ?grant.uavs, policy = %grant.policy, "leased");
                leased.entry(grant.mission_id.clone()).or_default().extend(grant.uavs.iter().copied());
                if let std::collections::btree_map::Entry::Vacant(slot) = policies.entry(grant.mission_id.clone()) {
                    slot.insert(MissionPolicy::for_grant(&grant, library));
                }
            }
            Some(In::Revoked(r)) => {
                tracing::info!(mission = %r.mission_id, uavs = ?r.uavs, reason = %r.reason, "lease ended");
                let left = leased.get_mut(&r.mission_id).map_or(0, |set| {
                    r.uavs.iter().for_each(|u| {
                        set.remove(u);
                    });
                    set.len()
                });
                // The mission's policy stays while any of its UAVs is still ours.
                if left == 0 {
                    leased.remove(&r.mission_id);
                    policies.remove(&r.mission_id);
                }
            }
            Some(In::Observe(req)) => {
                let policy = policies.entry(req.mission_id.clone()).or_default();
                let mut actions = Vec::with_capacity(req.observations.len());
                for o in &req.observations {
                    let obs = convert::from_observation(&o.observation.clone().unwrap_or_default());
                    actions.push(convert::action(o.uav, &policy.act(o.uav, &obs)));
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
