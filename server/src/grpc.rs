//! The gRPC API: missions, agents (workers) and jobs, plus the standard health service and
//! server reflection so `grpcurl` works unconfigured.

use std::pin::Pin;
use std::sync::Arc;

use futures::Stream;
use kestrel_proto::v1::agent_message::Kind as AgentKind;
use kestrel_proto::v1::agent_service_server::AgentService;
use kestrel_proto::v1::job_service_server::JobService;
use kestrel_proto::v1::mission_service_server::MissionService;
use kestrel_proto::v1::server_message::Kind;
use kestrel_proto::v1::{self, create_mission_request::Source};
use tokio::sync::{Semaphore, mpsc, oneshot};
use tokio_stream::StreamExt;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status, Streaming};

use crate::App;
use crate::auth::Principal;
use crate::error::{ApiError, shown};
use crate::missions::{self, CreateMission};
use crate::paging::Page;
use crate::registry::{Capabilities, Outbox};
use crate::runner::Inbound;
use crate::store::JobKind;

/// Detection batches of one session waiting for their commit: two steps of the most UAVs a
/// worker flies.
const ACKS_IN_FLIGHT: usize = 2 * crate::registry::MAX_UAVS_PER_WORKER as usize;

type Boxed<T> = Pin<Box<dyn Stream<Item = Result<T, Status>> + Send + 'static>>;

/// The three Kestrel services over one shared state.
#[derive(Clone)]
pub(crate) struct Services(pub Arc<App>);

/// Builds a [`CreateMission`] from the wire request, naming the field at fault.
pub(crate) fn create_request(r: v1::CreateMissionRequest) -> Result<CreateMission, ApiError> {
    let (spec, default_seed) = match r.source {
        Some(Source::SpecJson(text)) => (missions::spec_from_json(&text, "spec_json")?, 0),
        Some(Source::Preset(p)) => (missions::preset_mission(&p.name, p.seed)?, p.seed),
        None => return Err(ApiError::invalid("source", "give spec_json or preset")),
    };
    Ok(CreateMission {
        spec,
        seed: if r.seed == 0 { default_seed } else { r.seed },
        policy: missions::policy_name(&r.policy, "policy")?,
        lockstep: r.lockstep,
        idempotency_key: missions::idempotency_key(
            (!r.idempotency_key.is_empty()).then_some(r.idempotency_key),
            "idempotency_key",
        )?,
        owner: None,
    })
}

impl Services {
    /// Mission `id` as `caller` may see it.
    async fn mission_proto(&self, id: &str, caller: Option<&Principal>) -> Result<v1::Mission, ApiError> {
        Ok(missions::to_proto(&*self.0.missions.visible(id, caller).await?))
    }
}

#[tonic::async_trait]
impl MissionService for Services {
    async fn create_mission(
        &self,
        request: Request<v1::CreateMissionRequest>,
    ) -> Result<Response<v1::Mission>, Status> {
        let owner = caller(&request)?.token_id;
        let mut req = create_request(request.into_inner())?;
        req.owner = Some(owner);
        let (rec, _) = self.0.missions.create(req).await?;
        Ok(Response::new(self.mission_proto(&rec.id, None).await?))
    }

    async fn get_mission(&self, request: Request<v1::GetMissionRequest>) -> Result<Response<v1::Mission>, Status> {
        let who = seen_by(&request);
        Ok(Response::new(self.mission_proto(&request.into_inner().id, who.as_ref()).await?))
    }

    async fn list_missions(
        &self,
        request: Request<v1::ListMissionsRequest>,
    ) -> Result<Response<v1::ListMissionsResponse>, Status> {
        let who = seen_by(&request);
        let r = request.into_inner();
        let page = Page::from_request(r.page_size, &r.page_token)?;
        let owner = Principal::only_own(who.as_ref());
        let rows = self.0.store.missions(page.before, page.fetch(), owner).await.map_err(ApiError::from)?;
        let (missions, next) = page.cut(rows);
        let missions = missions.iter().map(missions::to_proto).collect();
        Ok(Response::new(v1::ListMissionsResponse { missions, next_page_token: next_token(next) }))
    }

    type WatchMissionStream = Boxed<v1::Mission>;

    async fn watch_mission(
        &self,
        request: Request<v1::WatchMissionRequest>,
    ) -> Result<Response<Self::WatchMissionStream>, Status> {
        let who = seen_by(&request);
        let id = request.into_inner().id;
        let first = self.mission_proto(&id, who.as_ref()).await?;
        let (tx, rx) = mpsc::channel(16);
        let me = self.clone();
        let mut progress = self.0.missions.subscribe(&id);
        tokio::spawn(async move {
            let running = first.status == v1::MissionStatus::Running as i32;
            if tx.send(Ok(first)).await.is_err() || !running {
                return;
            }
            loop {
                let more = match progress.as_mut() {
                    Some(p) => p.changed().await.is_ok(),
                    None => false,
                };
                let m = match me.mission_proto(&id, who.as_ref()).await {
                    Ok(m) => m,
                    Err(e) => {
                        let _ = tx.send(Err(e.into())).await;
                        return;
                    }
                };
                let ended = m.status != v1::MissionStatus::Running as i32;
                if tx.send(Ok(m)).await.is_err() || ended {
                    return;
                }
                if !more {
                    // The runner is gone but the store still says running (a restart is on
                    // its way): poll until it says otherwise.
                    tokio::time::sleep(std::time::Duration::from_millis(200)).await;
                    progress = me.0.missions.subscribe(&id);
                }
            }
        });
        Ok(Response::new(Box::pin(ReceiverStream::new(rx))))
    }

    async fn cancel_mission(
        &self,
        request: Request<v1::CancelMissionRequest>,
    ) -> Result<Response<v1::Mission>, Status> {
        let who = seen_by(&request);
        let id = request.into_inner().id;
        self.0.missions.cancel(&id, who.as_ref()).await?;
        Ok(Response::new(self.mission_proto(&id, who.as_ref()).await?))
    }
}

#[tonic::async_trait]
impl AgentService for Services {
    async fn register(&self, request: Request<v1::RegisterRequest>) -> Result<Response<v1::RegisterResponse>, Status> {
        let token_id = caller(&request)?.token_id;
        let r = request.into_inner();
        if r.name.trim().is_empty() {
            return Err(ApiError::invalid("name", "give the worker a name of 1 to 200 characters").into());
        }
        // The name goes into U0's log: a newline or an escape in it would forge or recolour lines.
        kestrel_core::validation::check_text("name", &r.name, 200).map_err(ApiError::from)?;
        let caps = Capabilities::from(&r.capabilities.unwrap_or_default());
        caps.check()?;
        let id = format!("w-{}", uuid::Uuid::new_v4().simple());
        let caps_json = serde_json::to_string(&caps).map_err(ApiError::internal)?;
        let forgotten = self
            .0
            .store
            .insert_worker(&id, &r.name, &caps_json, &token_id, self.0.workers_per_token)
            .await
            .map_err(ApiError::from)?;
        tracing::info!(worker = %id, name = %r.name, token = %token_id, max_uavs = caps.max_uavs, forgotten, "worker registered");
        let replicas = self.0.store.live_replicas(self.0.replica_window).await.map_err(ApiError::from)?;
        Ok(Response::new(v1::RegisterResponse {
            worker_id: id,
            lease_ttl_ms: self.0.registry.ttl().as_millis() as u32,
            replicas: replicas.into_iter().map(|(id, grpc_url)| v1::Replica { id, grpc_url }).collect(),
            replica_id: self.0.replica.clone(),
        }))
    }

    type SessionStream = Boxed<v1::ServerMessage>;

    async fn session(
        &self,
        request: Request<Streaming<v1::AgentMessage>>,
    ) -> Result<Response<Self::SessionStream>, Status> {
        let token_id = caller(&request)?.token_id;
        let mut inbound = request.into_inner();
        let hello = match inbound.message().await? {
            Some(v1::AgentMessage { kind: Some(AgentKind::Hello(h)) }) => h,
            _ => return Err(ApiError::invalid("kind", "the first message of a session must be hello").into()),
        };
        let worker = hello.worker_id;
        let Some(record) = self.0.store.worker(&worker).await.map_err(ApiError::from)? else {
            return Err(ApiError::not_found(format!("no worker '{}'; register first", shown(&worker))).into());
        };
        // A worker's identity is its token's: anyone can read worker ids, nobody else can use them.
        if record.token_id.as_deref() != Some(token_id.as_str()) {
            return Err(Status::permission_denied(format!(
                "worker_id: worker '{}' belongs to another token; register with your own",
                shown(&worker)
            )));
        }
        let caps: Capabilities = serde_json::from_str(&record.capabilities_json).unwrap_or_default();
        let (tx, stream) = Outbox::open();
        let session = self.0.registry.connect(&worker, caps, tx.clone());
        tracing::info!(%worker, session, "worker connected");
        let app = self.0.clone();
        // Batches waiting for their step's commit: when the worker does not read its acks, this
        // loop stops reading its batches and HTTP/2 flow control slows the worker down.
        let acks_in_flight = Arc::new(Semaphore::new(ACKS_IN_FLIGHT));
        tokio::spawn(async move {
            loop {
                let next = tokio::select! {
                    biased;
                    () = tx.was_cut() => {
                        tracing::warn!(%worker, "the worker's reply stream is cut or gone; session closed");
                        break;
                    }
                    next = inbound.next() => next,
                };
                let msg = match next {
                    Some(Ok(m)) => m,
                    Some(Err(e)) => {
                        tracing::info!(%worker, status = %e, "worker stream ended");
                        break;
                    }
                    None => break,
                };
                if !app.auth.still_valid(&token_id) {
                    tracing::warn!(%worker, token = %token_id, "token revoked; closing the session");
                    tx.send(Err(Status::unauthenticated("this token was revoked")));
                    break;
                }
                app.registry.touch(&worker);
                match msg.kind {
                    Some(AgentKind::Hello(_)) | Some(AgentKind::Heartbeat(_)) | None => {}
                    Some(AgentKind::Actions(batch)) => {
                        let mission = batch.mission_id.clone();
                        app.missions.route(&mission, Inbound::Actions { worker: worker.clone(), batch });
                    }
                    Some(AgentKind::Detections(batch)) => {
                        let (seq, step, uav) = (batch.seq, batch.step, batch.uav);
                        let mission = batch.mission_id.clone();
                        let permit = tokio::select! {
                            biased;
                            () = tx.was_cut() => {
                                tracing::warn!(%worker, "the worker's reply stream is cut or gone; session closed");
                                break;
                            }
                            permit = acks_in_flight.clone().acquire_owned() => match permit {
                                Ok(p) => p,
                                Err(_) => break,
                            },
                        };
                        let (reply, answer) = oneshot::channel();
                        let inbound = Inbound::Detections { worker: worker.clone(), batch, reply };
                        let routed = app.missions.route(&mission, inbound);
                        let (app, tx, worker) = (app.clone(), tx.clone(), worker.clone());
                        // The ack comes when the step commits: wait for it aside, so the next
                        // batches of this stream keep flowing meanwhile.
                        tokio::spawn(async move {
                            let result = if routed {
                                answer.await.unwrap_or_else(|_| Err(ApiError::precondition("the mission ended")))
                            } else {
                                match app.store.mission(&mission).await {
                                    // Running but not here: another replica flies it, and asks
                                    // again for what this batch held (from its last commit on).
                                    Ok(Some(m)) if m.status == crate::store::MissionStatus::Running => {
                                        Err(ApiError::precondition(format!(
                                            "mission '{}' is flown by another U0 replica now; it asks for its screenings itself",
                                            shown(&mission)
                                        )))
                                    }
                                    // A mission that has ended: its last holder's resent batch for an image
                                    // stored before the end is acknowledged (the first ack was lost); nothing
                                    // else is, so another token learns nothing of the mission from the answer.
                                    Ok(Some(_)) => ended_batch(&app, &mission, &worker, step, uav).await,
                                    _ => Err(ApiError::not_found(format!("no mission '{}'", shown(&mission)))),
                                }
                            };
                            let reply = match result {
                                Ok(()) => Kind::Ack(v1::Ack { seq }),
                                Err(e) => Kind::Reject(v1::Reject {
                                    seq,
                                    field: e.field.unwrap_or_default(),
                                    reason: e.message,
                                }),
                            };
                            tx.send_within(Ok(v1::ServerMessage { kind: Some(reply) }), app.ack_wait).await;
                            drop(permit);
                        });
                    }
                    Some(AgentKind::JobUpdate(u)) => {
                        if let Err(e) = app.jobs.update(&worker, u).await {
                            tracing::warn!(%worker, error = %e.message, "job update refused");
                        }
                    }
                }
            }
            app.registry.disconnect(&worker, session);
            tracing::info!(%worker, session, "worker disconnected");
        });
        Ok(Response::new(stream))
    }

    async fn neighbours(
        &self,
        request: Request<v1::NeighboursRequest>,
    ) -> Result<Response<v1::NeighboursResponse>, Status> {
        let token_id = caller(&request)?.token_id;
        let r = request.into_inner();
        // Only for a UAV one of the caller's workers holds, and one answer for every other case
        // (not running, not here, not yours), so it tells nobody else which missions fly.
        let not_yours = || {
            Status::permission_denied(format!(
                "uav {} of mission '{}' is not leased to a worker of this token",
                r.uav,
                shown(&r.mission_id)
            ))
        };
        let Some(holder) = self.0.registry.holder(&r.mission_id, r.uav) else { return Err(not_yours()) };
        let owner = self.0.store.worker(&holder).await.map_err(ApiError::from)?.and_then(|w| w.token_id);
        if owner.as_deref() != Some(token_id.as_str()) {
            return Err(not_yours());
        }
        let (reply, answer) = oneshot::channel();
        if !self.0.missions.route(&r.mission_id, Inbound::Neighbours { uav: r.uav, reply }) {
            return Err(not_yours());
        }
        let neighbours = answer.await.map_err(|_| ApiError::precondition("the mission ended"))?;
        Ok(Response::new(v1::NeighboursResponse { neighbours }))
    }
}

#[tonic::async_trait]
impl JobService for Services {
    async fn submit_job(&self, request: Request<v1::SubmitJobRequest>) -> Result<Response<v1::Job>, Status> {
        let owner = caller(&request)?.token_id;
        let r = request.into_inner();
        let key =
            missions::idempotency_key((!r.idempotency_key.is_empty()).then_some(r.idempotency_key), "idempotency_key")?;
        let kind = JobKind::from_name(&r.kind).map_err(|e| ApiError::invalid(e.field, e.reason))?;
        let (job, _) = self.0.jobs.submit(kind, &r.spec_json, Some(&owner), key.as_deref()).await?;
        Ok(Response::new(crate::jobs::to_proto(&job)))
    }

    async fn get_job(&self, request: Request<v1::GetJobRequest>) -> Result<Response<v1::Job>, Status> {
        let who = seen_by(&request);
        Ok(Response::new(crate::jobs::to_proto(&self.0.jobs.visible(&request.into_inner().id, who.as_ref()).await?)))
    }

    async fn list_jobs(&self, request: Request<v1::ListJobsRequest>) -> Result<Response<v1::ListJobsResponse>, Status> {
        let who = seen_by(&request);
        let r = request.into_inner();
        let page = Page::from_request(r.page_size, &r.page_token)?;
        let owner = Principal::only_own(who.as_ref());
        let rows = self.0.store.jobs_page(page.before, page.fetch(), owner).await.map_err(ApiError::from)?;
        let (jobs, next) = page.cut(rows);
        let jobs = jobs.iter().map(crate::jobs::to_proto).collect();
        Ok(Response::new(v1::ListJobsResponse { jobs, next_page_token: next_token(next) }))
    }

    type WatchJobMetricsStream = Boxed<v1::JobMetric>;

    async fn watch_job_metrics(
        &self,
        request: Request<v1::WatchJobMetricsRequest>,
    ) -> Result<Response<Self::WatchJobMetricsStream>, Status> {
        let who = seen_by(&request);
        let r = request.into_inner();
        self.0.jobs.visible(&r.id, who.as_ref()).await?;
        let (tx, rx) = mpsc::channel(64);
        let app = self.0.clone();
        let mut changed = app.jobs.subscribe();
        tokio::spawn(async move {
            let mut after = r.after_step as i64 - i64::from(r.after_step == 0);
            loop {
                let job = match app.jobs.get(&r.id).await {
                    Ok(j) => j,
                    Err(e) => {
                        let _ = tx.send(Err(e.into())).await;
                        return;
                    }
                };
                let metrics = match app.store.job_metrics(&r.id, Some(after), 10_000).await {
                    Ok(m) => m,
                    Err(e) => {
                        let _ = tx.send(Err(ApiError::from(e).into())).await;
                        return;
                    }
                };
                for m in metrics {
                    after = after.max(m.step);
                    let out = v1::JobMetric { step: m.step as u64, name: m.name, value: m.value };
                    if tx.send(Ok(out)).await.is_err() {
                        return;
                    }
                }
                if job.status.is_terminal() {
                    return;
                }
                if changed.changed().await.is_err() {
                    return;
                }
            }
        });
        Ok(Response::new(Box::pin(ReceiverStream::new(rx))))
    }

    async fn cancel_job(&self, request: Request<v1::CancelJobRequest>) -> Result<Response<v1::Job>, Status> {
        let who = seen_by(&request);
        Ok(Response::new(crate::jobs::to_proto(&self.0.jobs.cancel(&request.into_inner().id, who.as_ref()).await?)))
    }
}

/// The caller the auth middleware found; every Kestrel method has one.
fn caller<T>(request: &Request<T>) -> Result<Principal, Status> {
    seen_by(request).ok_or_else(|| Status::unauthenticated("no token"))
}

/// The caller the authentication middleware found, whose view of missions and jobs a read or a
/// cancel takes.
fn seen_by<T>(request: &Request<T>) -> Option<Principal> {
    request.extensions().get::<Principal>().cloned()
}

/// Routes of the gRPC server: Kestrel's services (messages up to `limit` bytes), health and reflection.
pub(crate) fn routes(app: Arc<App>, limit: usize) -> Result<tonic::service::Routes, tonic_reflection::server::Error> {
    let auth = app.auth.clone();
    let telemetry = app.telemetry.clone();
    use kestrel_proto::v1::agent_service_server::AgentServiceServer;
    use kestrel_proto::v1::job_service_server::JobServiceServer;
    use kestrel_proto::v1::mission_service_server::MissionServiceServer;
    let services = Services(app);
    let (_reporter, health) = tonic_health::server::health_reporter();
    // Both reflection versions: older clients (grpcurl 1.8) speak only v1alpha.
    let reflection = || {
        tonic_reflection::server::Builder::configure()
            .register_encoded_file_descriptor_set(kestrel_proto::FILE_DESCRIPTOR_SET)
            .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
    };
    let reflection_v1 = reflection().build_v1()?;
    let reflection_v1alpha = reflection().build_v1alpha()?;
    Ok(tonic::service::Routes::new(health)
        .add_service(reflection_v1)
        .add_service(reflection_v1alpha)
        .add_service(MissionServiceServer::new(services.clone()).max_decoding_message_size(limit))
        .add_service(AgentServiceServer::new(services.clone()).max_decoding_message_size(limit))
        .add_service(JobServiceServer::new(services).max_decoding_message_size(limit))
        .into_axum_router()
        .layer(axum::middleware::from_fn_with_state(auth, crate::auth::grpc_middleware))
        .layer(axum::middleware::from_fn_with_state(telemetry, crate::telemetry::grpc_latency))
        .into())
}

/// A page's cursor as a gRPC `next_page_token` (empty on the last page).
fn next_token(next: Option<i64>) -> String {
    next.map(|k| k.to_string()).unwrap_or_default()
}

/// A detection batch for a mission that has ended: acknowledged only when it comes from the UAV's
/// last holder (as the mission's last commit recorded it) for an image stored before the end, the
/// resend of a batch whose ack was lost; refused otherwise.
async fn ended_batch(app: &App, mission: &str, worker: &str, step: u32, uav: u32) -> Result<(), ApiError> {
    let holder = app.store.uavs(mission).await?.into_iter().find(|u| u.uav == i64::from(uav)).and_then(|u| u.worker_id);
    if holder.as_deref() == Some(worker) && app.store.image_stored(mission, step, uav).await? {
        return Ok(());
    }
    Err(ApiError::precondition("the mission ended; this batch was not stored"))
}
