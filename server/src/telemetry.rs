//! U0's Prometheus metrics, served at `/metrics` in the text exposition format (0.0.4, what
//! `promtool check metrics` reads). Names follow Prometheus' conventions: a `kestrel_` prefix,
//! base units (seconds; the model's own units for data and energy, which have no SI base), a
//! `_total` suffix on counters, and only low-cardinality labels (status, kind, route, method).
//!
//! Counters of the mission loop are bumped where it commits a step ([`Telemetry::record_step`]);
//! request latencies by the REST and gRPC middlewares ([`http_latency`], [`grpc_latency`]); the
//! state gauges (missions and jobs by status, workers, leases) are read when scraped.

use std::sync::Arc;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use kestrel_core::metrics::EpisodeMetrics;
use prometheus::{
    Counter, Histogram, HistogramOpts, HistogramVec, IntCounter, IntCounterVec, IntGauge, IntGaugeVec, Opts, Registry,
    TextEncoder,
};

use crate::registry::RegistryStats;
use crate::store::{JobStatus, MissionStatus, StatusCounts};

/// gRPC methods are labelled by name only when they are U0's own or the standard services';
/// anything else a client sends is "other", so a caller cannot grow the label set.
const GRPC_PREFIXES: [&str; 4] =
    ["/kestrel.v1.", "/grpc.health.v1.", "/grpc.reflection.v1.", "/grpc.reflection.v1alpha."];
/// Latency buckets (seconds): from a cached read to a stalled step.
const LATENCY_BUCKETS: [f64; 12] = [0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 5.0];

/// Every metric U0 exports, registered once.
pub(crate) struct Telemetry {
    /// The registry `/metrics` encodes.
    registry: Registry,
    /// Missions by status (read from the store when scraped).
    missions: IntGaugeVec,
    /// Jobs by status (likewise).
    jobs: IntGaugeVec,
    /// Workers with a session open.
    workers_connected: IntGauge,
    /// Live UAV leases.
    uav_leases: IntGauge,
    /// UAV leases lost, by reason: `lapsed` (holder silent) or `unanswered` (missed a deadline).
    lease_expiries: IntCounterVec,
    /// Mission steps committed.
    mission_steps: IntCounter,
    /// Detections stored (acknowledged).
    detections: IntCounter,
    /// c_coarse (eq 8's confidence, `screening::c_coarse`) of every stored detection.
    confidence: Histogram,
    /// Fine tasks created by the closed loop.
    fine_created: IntCounter,
    /// Fine tasks completed at Q_th.
    fine_completed: IntCounter,
    /// Fine tasks that expired.
    fine_expired: IntCounter,
    /// Uplink data allocated (eq 19), in the model's data units.
    uplink: Counter,
    /// Energy spent by the fleets (eq 22's ΔB), in the model's energy units.
    energy: Counter,
    /// Job steps reported by workers, by job kind.
    job_steps: IntCounterVec,
    /// Job episodes reported by workers, by job kind.
    job_episodes: IntCounterVec,
    /// REST request latency by method, route template and status code.
    http: HistogramVec,
    /// gRPC latency (to the response head: the whole call when unary) by method.
    grpc: HistogramVec,
}

/// Mission counters since U0 started, as an episode's metrics move them.
fn delta(now: f64, before: f64) -> f64 {
    (now - before).max(0.0)
}

impl Telemetry {
    /// Every metric, registered.
    pub(crate) fn new() -> Arc<Self> {
        let registry = Registry::new();
        let gauge_vec = |name: &str, help: &str, label: &str| {
            IntGaugeVec::new(Opts::new(name, help), &[label]).expect("a valid metric name and label")
        };
        let counter =
            |name: &str, help: &str| IntCounter::with_opts(Opts::new(name, help)).expect("a valid metric name");
        let counter_vec = |name: &str, help: &str, label: &str| {
            IntCounterVec::new(Opts::new(name, help), &[label]).expect("a valid metric name and label")
        };
        let latency = |name: &str, help: &str, labels: &[&str]| {
            HistogramVec::new(HistogramOpts::new(name, help).buckets(LATENCY_BUCKETS.to_vec()), labels)
                .expect("a valid metric name and labels")
        };
        let t = Telemetry {
            missions: gauge_vec("kestrel_missions", "Missions by status.", "status"),
            jobs: gauge_vec("kestrel_jobs", "Jobs by status.", "status"),
            workers_connected: IntGauge::new("kestrel_workers_connected", "Workers with a session open.")
                .expect("a valid metric name"),
            uav_leases: IntGauge::new("kestrel_uav_leases", "Live UAV leases held by workers.")
                .expect("a valid metric name"),
            lease_expiries: counter_vec(
                "kestrel_uav_lease_expiries_total",
                "UAV leases lost: lapsed (holder silent past the lease) or unanswered (missed a deadline).",
                "reason",
            ),
            mission_steps: counter("kestrel_mission_steps_total", "Mission steps committed."),
            detections: counter("kestrel_detections_ingested_total", "Detections stored and acknowledged."),
            confidence: Histogram::with_opts(
                HistogramOpts::new(
                    "kestrel_screening_confidence",
                    "c_coarse (the largest class score) of every stored detection.",
                )
                .buckets(vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 1.0]),
            )
            .expect("a valid metric name"),
            fine_created: counter("kestrel_fine_tasks_created_total", "Fine tasks created by the closed loop."),
            fine_completed: counter("kestrel_fine_tasks_completed_total", "Fine tasks completed at Q_th."),
            fine_expired: counter("kestrel_fine_tasks_expired_total", "Fine tasks that passed their deadline."),
            uplink: Counter::new(
                "kestrel_uplink_data_total",
                "Uplink data allocated (eq 19), in the model's data units.",
            )
            .expect("a valid metric name"),
            energy: Counter::new(
                "kestrel_energy_used_total",
                "Energy spent by the fleets, in the model's energy units.",
            )
            .expect("a valid metric name"),
            job_steps: counter_vec("kestrel_job_steps_total", "Environment steps reported by job workers.", "kind"),
            job_episodes: counter_vec("kestrel_job_episodes_total", "Episodes reported by job workers.", "kind"),
            http: latency(
                "kestrel_http_request_duration_seconds",
                "REST request latency by method, route template and status code.",
                &["method", "route", "status"],
            ),
            grpc: latency(
                "kestrel_grpc_request_duration_seconds",
                "gRPC latency to the response head (the whole call when unary) by method.",
                &["method"],
            ),
            registry,
        };
        let collectors: [Box<dyn prometheus::core::Collector>; 17] = [
            Box::new(t.missions.clone()),
            Box::new(t.jobs.clone()),
            Box::new(t.workers_connected.clone()),
            Box::new(t.uav_leases.clone()),
            Box::new(t.lease_expiries.clone()),
            Box::new(t.mission_steps.clone()),
            Box::new(t.detections.clone()),
            Box::new(t.confidence.clone()),
            Box::new(t.fine_created.clone()),
            Box::new(t.fine_completed.clone()),
            Box::new(t.fine_expired.clone()),
            Box::new(t.uplink.clone()),
            Box::new(t.energy.clone()),
            Box::new(t.job_steps.clone()),
            Box::new(t.job_episodes.clone()),
            Box::new(t.http.clone()),
            Box::new(t.grpc.clone()),
        ];
        for c in collectors {
            t.registry.register(c).expect("each metric registered once");
        }
        for reason in ["lapsed", "unanswered"] {
            t.lease_expiries.with_label_values(&[reason]);
        }
        Arc::new(t)
    }

    /// One committed mission step: its stored detections' confidences, and what the step moved
    /// in the episode's metrics (`before` → `after`).
    pub(crate) fn record_step(
        &self,
        confidences: impl Iterator<Item = f64>,
        before: &EpisodeMetrics,
        after: &EpisodeMetrics,
    ) {
        self.mission_steps.inc();
        for c in confidences {
            self.detections.inc();
            self.confidence.observe(c);
        }
        self.fine_created.inc_by(u64::from(after.fine_tasks.saturating_sub(before.fine_tasks)));
        self.fine_completed.inc_by(u64::from(after.fine_completed.saturating_sub(before.fine_completed)));
        self.fine_expired.inc_by(u64::from(after.fine_expired.saturating_sub(before.fine_expired)));
        self.uplink.inc_by(delta(after.total_bandwidth, before.total_bandwidth));
        self.energy.inc_by(delta(after.energy_used, before.energy_used));
    }

    /// A worker's progress report on a job of `kind`: one episode, and its steps if it says.
    pub(crate) fn record_job_update(&self, kind: kestrel_core::job::JobKind, steps: Option<f64>) {
        let kind = kind.name();
        self.job_episodes.with_label_values(&[kind]).inc();
        if let Some(s) = steps.filter(|s| s.is_finite() && *s > 0.0) {
            self.job_steps.with_label_values(&[kind]).inc_by(s as u64);
        }
    }

    /// The text exposition, with the state gauges set from `counts` and `registry`.
    pub(crate) fn encode(&self, counts: &StatusCounts, registry: RegistryStats) -> String {
        fn set<S: Copy + PartialEq + std::fmt::Display>(gauges: &IntGaugeVec, known: &[S], counts: &[(S, u64)]) {
            for &status in known {
                let n = counts.iter().find(|(s, _)| *s == status).map_or(0, |(_, n)| *n);
                gauges.with_label_values(&[status.to_string()]).set(n as i64);
            }
        }
        // Every status is exported (0 when none), so a series never vanishes.
        set(&self.missions, &MissionStatus::ALL, &counts.missions);
        set(&self.jobs, &JobStatus::ALL, &counts.jobs);
        self.workers_connected.set(registry.workers_connected as i64);
        self.uav_leases.set(registry.uav_leases as i64);
        // The registry counts its own losses; the counters follow it (it only grows).
        for (reason, total) in [("lapsed", registry.leases_lapsed), ("unanswered", registry.leases_unanswered)] {
            let c = self.lease_expiries.with_label_values(&[reason]);
            c.inc_by(total.saturating_sub(c.get()));
        }
        let mut out = String::new();
        if let Err(e) = TextEncoder::new().encode_utf8(&self.registry.gather(), &mut out) {
            tracing::error!(error = %e, "could not encode the metrics");
        }
        out
    }

    /// The content type of [`Telemetry::encode`]'s output.
    pub(crate) fn content_type() -> &'static str {
        prometheus::TEXT_FORMAT
    }
}

/// REST middleware: times every request under its route template (`/missions/{id}`), never the
/// raw path, so ids do not become labels.
pub(crate) async fn http_latency(State(t): State<Arc<Telemetry>>, req: Request, next: Next) -> Response {
    let route = req.extensions().get::<MatchedPath>().map_or("unmatched", |p| p.as_str()).to_string();
    let method = req.method().as_str().to_string();
    let start = Instant::now();
    let response = next.run(req).await;
    let status = response.status().as_u16().to_string();
    t.http
        .with_label_values(&[method.as_str(), route.as_str(), status.as_str()])
        .observe(start.elapsed().as_secs_f64());
    response
}

/// gRPC middleware: times every call by its method path (`/kestrel.v1.MissionService/GetMission`);
/// a path U0 does not serve is timed as `other`.
pub(crate) async fn grpc_latency(State(t): State<Arc<Telemetry>>, req: Request, next: Next) -> Response {
    let path = req.uri().path();
    let method = if GRPC_PREFIXES.iter().any(|p| path.starts_with(p)) && path.len() <= 128 {
        path.to_string()
    } else {
        "other".to_string()
    };
    let start = Instant::now();
    let response = next.run(req).await;
    // An unknown method under a known prefix is answered UNIMPLEMENTED (12) in the head.
    let unimplemented = response.headers().get("grpc-status").is_some_and(|s| s.as_bytes() == b"12");
    let method = if unimplemented { "other" } else { method.as_str() };
    t.grpc.with_label_values(&[method]).observe(start.elapsed().as_secs_f64());
    response
}
