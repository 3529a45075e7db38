//! `kestrel job ...`: submit and watch training, evaluation and report jobs.

use anyhow::Result;
use clap::Subcommand;
use kestrel_client::grpc;
use kestrel_core::policy_name::PolicyName;

use crate::endpoint::Endpoint;
use crate::output;

/// `kestrel job ...`.
#[derive(Subcommand, Debug)]
pub enum JobCommand {
    /// Submit a job; prints its id.
    Submit {
        /// eval, report or train.
        #[arg(long, default_value = "eval", value_parser = |s: &str| kestrel_core::job::JobKind::from_name(s).map_err(|e| e.reason))]
        kind: kestrel_core::job::JobKind,
        /// Scenario preset (train also takes simple_spread; report takes a comma-separated list,
        /// all three scales when left out).
        #[arg(long)]
        scenario: Option<String>,
        /// Method (eval).
        #[arg(long, default_value_t = PolicyName::default())]
        method: PolicyName,
        /// Learner (train): maddpg, iql, cddpg or mappo.
        #[arg(long, default_value = "maddpg")]
        algo: String,
        /// Episodes (eval: default 5; report: per method and scale, default 20; train: the
        /// learner's default, the paper's 2000).
        #[arg(long)]
        episodes: Option<u64>,
        /// Seed (eval: of the first episode, default 1000; train: of the run, default 1).
        #[arg(long)]
        seed: Option<u64>,
        /// Demonstration episodes of Greedy-Coop before learning (train; default 0, the paper's).
        #[arg(long, default_value_t = 0)]
        demo_episodes: u64,
        /// Learn a residual on Greedy-Coop (train, inspection scenarios; docs/model.md, "Residual
        /// learning").
        #[arg(long)]
        residual: bool,
    },
    /// Print a job.
    Status {
        /// Job id.
        id: String,
    },
    /// Print a job's metrics after a step.
    Metrics {
        /// Job id.
        id: String,
        /// Only metrics with a greater step.
        #[arg(long)]
        after: Option<i64>,
    },
    /// Cancel a job.
    Cancel {
        /// Job id.
        id: String,
    },
}

/// Runs `kestrel job ...`.
pub async fn job(cmd: JobCommand, ep: Endpoint) -> Result<()> {
    let rest = ep.rest()?;
    match cmd {
        JobCommand::Submit { kind, scenario, method, algo, episodes, seed, demo_episodes, residual } => {
            use kestrel_core::job::JobKind;
            let spec = match kind {
                JobKind::Train => {
                    let scenario = scenario.unwrap_or_else(|| "small".into());
                    serde_json::json!({ "algo": algo, "scenario": scenario, "seed": seed.unwrap_or(1), "episodes": episodes,
                        "demo_episodes": demo_episodes, "residual": residual })
                }
                JobKind::Report => {
                    let mut spec =
                        serde_json::json!({ "episodes": episodes.unwrap_or(20), "seed": seed.unwrap_or(1000) });
                    if let Some(list) = scenario {
                        spec["scenarios"] = list.split(',').map(str::trim).collect::<Vec<_>>().into();
                    }
                    spec
                }
                JobKind::Eval => {
                    let scenario = scenario.unwrap_or_else(|| "small".into());
                    serde_json::json!({ "scenario": scenario, "method": method, "episodes": episodes.unwrap_or(5), "seed": seed.unwrap_or(1000) })
                }
            };
            let body = serde_json::json!({ "kind": kind.name(), "spec": spec });
            let j = rest.post_json("/jobs", &body).await?;
            output::print(&format!("{}\n", j["id"].as_str().unwrap_or_default()))
        }
        JobCommand::Status { id } => {
            output::print(&(serde_json::to_string_pretty(&rest.get_json(&format!("/jobs/{id}")).await?)? + "\n"))
        }
        JobCommand::Metrics { id, after } => {
            let q = after.map(|a| format!("?after={a}")).unwrap_or_default();
            output::print(
                &(serde_json::to_string_pretty(&rest.get_json(&format!("/jobs/{id}/metrics{q}")).await?)? + "\n"),
            )
        }
        JobCommand::Cancel { id } => {
            let mut client = grpc::JobServiceClient::new(ep.channel().await?);
            let j = client.cancel_job(grpc::CancelJobRequest { id }).await?.into_inner();
            output::print(&format!("{} {}\n", j.id, grpc::job_status_name(j.status)))
        }
    }
}
