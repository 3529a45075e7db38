//! Jobs on a worker: each runs on a blocking thread and reports its metrics as it goes. Train
//! jobs keep their run folder (checkpoint, metrics, policy) under the worker's runs directory.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use kestrel_core::eval;
use kestrel_core::job::{JobKind, JobRequest};
use kestrel_core::surrogate::CalibratedSurrogate;
use kestrel_learn::run::EpisodeRecord;
use kestrel_learn::trainer::{self, TrainSpec};
use kestrel_proto::v1::agent_message::Kind as Out;
use kestrel_proto::v1::{self, AgentMessage};
use kestrel_report::ReportConfig;
use tokio::sync::mpsc::UnboundedSender;

/// The jobs this worker runs, with their stop flags.
pub(crate) struct JobRunner {
    /// Stop flag of each running job.
    running: HashMap<String, Arc<AtomicBool>>,
    /// Where train jobs keep their run folders and report jobs their files.
    runs_dir: PathBuf,
    /// Learned policies report jobs evaluate.
    policies_dir: PathBuf,
}

fn update(
    job: &str,
    metrics: Vec<v1::JobMetric>,
    result: Option<String>,
    error: Option<String>,
    done: bool,
) -> AgentMessage {
    AgentMessage {
        kind: Some(Out::JobUpdate(v1::JobUpdate {
            job_id: job.to_string(),
            metrics,
            result_json: result,
            error,
            done,
        })),
    }
}

impl JobRunner {
    /// No jobs yet; train jobs' run folders and reports go under `runs_dir`, reports evaluate
    /// the learned policies in `policies_dir`.
    pub(crate) fn new(runs_dir: PathBuf, policies_dir: PathBuf) -> Self {
        JobRunner { running: HashMap::new(), runs_dir, policies_dir }
    }

    /// Starts a job; its reports go out on `tx`.
    pub(crate) fn start(&mut self, a: v1::JobAssignment, tx: UnboundedSender<AgentMessage>) {
        let stop = Arc::new(AtomicBool::new(false));
        self.running.insert(a.job_id.clone(), stop.clone());
        tracing::info!(job = %a.job_id, kind = %a.kind, "job started");
        let (runs_dir, policies_dir) = (self.runs_dir.clone(), self.policies_dir.clone());
        tokio::task::spawn_blocking(move || {
            let job = a.job_id.clone();
            let outcome = run_job(&a, &stop, &tx, &runs_dir, &policies_dir);
            let msg = match outcome {
                Ok(result) => update(&job, Vec::new(), Some(result), None, true),
                Err(e) => update(&job, Vec::new(), None, Some(e), true),
            };
            if !stop.load(Ordering::Relaxed) {
                let _ = tx.send(msg);
            }
            tracing::info!(%job, "job finished");
        });
    }

    /// Asks a job to stop.
    pub(crate) fn cancel(&mut self, job: &str) {
        if let Some(stop) = self.running.remove(job) {
            stop.store(true, Ordering::Relaxed);
        }
    }

    /// Stops every job (the session ended; U0 will hand them out again).
    pub(crate) fn cancel_all(&mut self) {
        for (_, stop) in self.running.drain() {
            stop.store(true, Ordering::Relaxed);
        }
    }
}

/// The episodes before `episode` in a run folder's `metrics.jsonl` (unreadable lines skipped).
fn earlier_episodes(path: &Path, episode: u64) -> Vec<EpisodeRecord> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines().filter_map(|l| serde_json::from_str::<EpisodeRecord>(l).ok()).filter(|r| r.episode < episode).collect()
}

/// Runs one job to its end; returns its result as JSON.
fn run_job(
    a: &v1::JobAssignment,
    stop: &AtomicBool,
    tx: &UnboundedSender<AgentMessage>,
    runs_dir: &Path,
    policies_dir: &Path,
) -> Result<String, String> {
    let kind = JobKind::from_name(&a.kind).map_err(|e| e.to_string())?;
    match JobRequest::parse(kind, &a.spec_json).map_err(|e| e.to_string())? {
        JobRequest::Train(req) => {
            let spec = TrainSpec::from_request(&req).map_err(|e| e.to_string())?;
            // The job id is U0's: hex only, so it is a safe folder name.
            let dir = runs_dir.join(&a.job_id);
            let as_metrics = |r: &EpisodeRecord| -> Vec<v1::JobMetric> {
                r.metrics
                    .iter()
                    .filter(|(_, v)| v.is_finite())
                    .map(|(name, value)| v1::JobMetric { step: r.episode, name: name.clone(), value: *value })
                    .collect()
            };
            let mut first = true;
            let summary = trainer::run(&spec, &dir, &mut |r| {
                if std::mem::take(&mut first) && r.episode > 0 {
                    // Resumed from a checkpoint: the worker before this one may have died with
                    // its reports of the last episodes before it still in flight, so every
                    // episode the run folder holds is sent again (U0 keeps one row per episode
                    // and metric).
                    for earlier in earlier_episodes(&trainer::RunDir { dir: dir.clone() }.metrics(), r.episode) {
                        if tx.send(update(&a.job_id, as_metrics(&earlier), None, None, false)).is_err() {
                            return ControlFlow::Break(());
                        }
                    }
                }
                let sent = tx.send(update(&a.job_id, as_metrics(r), None, None, false)).is_ok();
                if sent && !stop.load(Ordering::Relaxed) { ControlFlow::Continue(()) } else { ControlFlow::Break(()) }
            })
            .map_err(|e| e.to_string())?;
            if stop.load(Ordering::Relaxed) {
                return Err("cancelled".into());
            }
            serde_json::to_string(&serde_json::json!({
                "summary": summary,
                "policy": trainer::RunDir { dir: dir.clone() }.policy(),
            }))
            .map_err(|e| e.to_string())
        }
        JobRequest::Eval(req) => {
            let (scenario, method) = req.resolve().map_err(|e| e.to_string())?;
            let report = eval::evaluate(
                &scenario,
                method,
                req.episodes,
                req.seed,
                Box::new(CalibratedSurrogate::embedded()),
                |k: u32, m: &kestrel_core::metrics::EpisodeMetrics| {
                    let metrics = m
                        .scalars()
                        .into_iter()
                        .map(|(name, value)| v1::JobMetric { step: u64::from(k), name: format!("eval/{name}"), value })
                        .collect();
                    let sent = tx.send(update(&a.job_id, metrics, None, None, false)).is_ok();
                    sent && !stop.load(Ordering::Relaxed)
                },
            )
            .map_err(|e| e.to_string())?;
            if stop.load(Ordering::Relaxed) {
                return Err("cancelled".into());
            }
            serde_json::to_string(&serde_json::json!({
                "scenario": report.scenario,
                "method": report.method,
                "seeds": report.seeds,
                "summary": report.summary,
            }))
            .map_err(|e| e.to_string())
        }
        JobRequest::Report(req) => {
            let config = ReportConfig::from_request(&req, policies_dir.to_path_buf()).map_err(|e| e.to_string())?;
            let mut episodes = 0u64;
            let mut surrogate =
                || Ok(Box::new(CalibratedSurrogate::embedded()) as Box<dyn kestrel_core::screening::Screener>);
            let report = kestrel_report::build(&config, &mut surrogate, &mut |_, _, _| {
                episodes += 1;
                let metric = v1::JobMetric { step: episodes, name: "report/episodes".into(), value: episodes as f64 };
                let sent = tx.send(update(&a.job_id, vec![metric], None, None, false)).is_ok();
                sent && !stop.load(Ordering::Relaxed)
            })
            .map_err(|e| e.to_string())?;
            if stop.load(Ordering::Relaxed) {
                return Err("cancelled".into());
            }
            // The job id is U0's: hex only, so it is a safe folder name.
            let dir = runs_dir.join(&a.job_id);
            let files = report.write(&dir).map_err(|e| e.to_string())?;
            let cells: Vec<serde_json::Value> = report
                .cells
                .iter()
                .map(|c| {
                    let stats: serde_json::Map<String, serde_json::Value> = kestrel_report::COMPARISONS
                        .iter()
                        .map(|(_, m, _)| *m)
                        .chain(["completed"])
                        .filter_map(|m| c.stat(m).map(|(mean, ci95)| (m.to_string(), serde_json::json!({ "mean": mean, "ci95": ci95 }))))
                        .collect();
                    serde_json::json!({ "scenario": c.scenario, "method": c.method, "missing": c.missing, "stats": stats })
                })
                .collect();
            serde_json::to_string(&serde_json::json!({ "dir": dir, "files": files, "cells": cells }))
                .map_err(|e| e.to_string())
        }
    }
}
