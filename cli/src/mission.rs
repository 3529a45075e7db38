//! `kestrel mission ...`: submit, watch, cancel, report and export missions over REST and gRPC.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use indicatif::ProgressStyle;
use kestrel_client::grpc;
use kestrel_core::policy_name::PolicyName;
use tokio_stream::StreamExt;

use crate::endpoint::Endpoint;
use crate::output;

/// `kestrel mission ...`.
#[derive(Subcommand, Debug)]
pub enum MissionCommand {
    /// Submit a mission (a preset or a spec file) over REST; prints its id.
    Submit {
        /// Preset to generate (ignored with --mission).
        #[arg(long, default_value = "paper-default")]
        preset: String,
        /// Preset seed.
        #[arg(long, default_value_t = 1000)]
        seed: u64,
        /// A mission spec JSON file instead of a preset.
        #[arg(long)]
        mission: Option<PathBuf>,
        /// greedy-fine, greedy-coop, greedy-u0, auction, planner, no-screening, no-feedback, or a learned policy the
        /// workers hold (maddpg, iql, mappo).
        #[arg(long, default_value_t = PolicyName::default())]
        policy: PolicyName,
        /// Wait for every action each step (metrics then equal `kestrel eval`'s).
        #[arg(long)]
        lockstep: bool,
        /// Makes a retry of this submission safe.
        #[arg(long)]
        idempotency_key: Option<String>,
    },
    /// Print a mission's status and metrics.
    Status {
        /// Mission id.
        id: String,
    },
    /// Follow a mission to its end (gRPC stream), with a progress bar.
    Watch {
        /// Mission id.
        id: String,
    },
    /// List missions.
    List,
    /// Cancel a running mission.
    Cancel {
        /// Mission id.
        id: String,
    },
    /// Write a mission's report (metrics, accuracy per category, flagged elements with their fine
    /// views, missed defects) as JSON and HTML, with each fine view re-rendered.
    Report {
        /// Mission id.
        id: String,
        /// Folder to write report.json, report.html, report.pdf, the GeoJSON and CSV exports and images/ into.
        #[arg(long, default_value = "out/mission-report")]
        out: PathBuf,
        /// Skip the pictures (the coarse images and the re-rendered fine views).
        #[arg(long)]
        no_images: bool,
        /// The ONNX detector whose detections are drawn on the views (default: the shipped one).
        #[arg(long)]
        model: Option<PathBuf>,
    },
    /// Export a mission's suspected defects and detections (GeoJSON, CSV) or its flown routes
    /// (QGroundControl .plan, QGC WPL 110, KML).
    Export {
        /// Mission id.
        id: String,
        /// geojson (RFC 7946 Points in WGS84), csv, or the flown routes: plan (QGroundControl),
        /// wpl (QGC WPL 110) or kml (Google Earth); all but csv need an origin.
        #[arg(long, value_enum)]
        format: crate::export::Format,
        /// Where it is placed and written.
        #[command(flatten)]
        to: crate::export::Placement,
    },
}

/// Builds the `POST /missions` body.
pub fn mission_body(
    preset: &str,
    seed: u64,
    mission: Option<&PathBuf>,
    policy: &str,
    lockstep: bool,
) -> Result<serde_json::Value> {
    let mut body = serde_json::json!({ "policy": policy, "lockstep": lockstep, "seed": seed });
    match mission {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
            body["spec"] = serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
        }
        None => body["preset"] = serde_json::json!({ "name": preset, "seed": seed }),
    }
    Ok(body)
}

/// Runs `kestrel mission ...`.
pub async fn mission(cmd: MissionCommand, ep: Endpoint) -> Result<()> {
    let rest = ep.rest()?;
    match cmd {
        MissionCommand::Submit { preset, seed, mission, policy, lockstep, idempotency_key } => {
            let body = mission_body(&preset, seed, mission.as_ref(), policy.name(), lockstep)?;
            let m = rest.create_mission(&body, idempotency_key.as_deref()).await?;
            output::print(&format!("{}\n", m.id))
        }
        MissionCommand::Status { id } => {
            let m = rest.mission(&id).await?;
            output::print(&(serde_json::to_string_pretty(&m)? + "\n"))
        }
        MissionCommand::List => {
            let mut text =
                format!("{:<34} {:<28} {:<10} {:>11} {:>11}\n", "id", "name", "status", "step", "detections");
            for m in rest.missions().await? {
                text += &format!(
                    "{:<34} {:<28} {:<10} {:>5}/{:<5} {:>11}\n",
                    m.id, m.name, m.status, m.step, m.horizon, m.detections
                );
            }
            output::print(&text)
        }
        MissionCommand::Cancel { id } => {
            let m = rest.cancel_mission(&id).await?;
            output::print(&format!("{} {}\n", m.id, m.status))
        }
        MissionCommand::Report { id, out, no_images, model } => {
            crate::mission_report::write(&rest, &id, &out, !no_images, model).await
        }
        MissionCommand::Export { id, format, to } => {
            crate::export::export(&rest, &id, format, to.origin, to.uav, to.out.as_deref()).await
        }
        MissionCommand::Watch { id } => {
            let mut client = grpc::MissionServiceClient::new(ep.channel().await?);
            let mut stream = client.watch_mission(grpc::WatchMissionRequest { id }).await?.into_inner();
            let bar = crate::output::progress_bar(0, false);
            bar.set_style(
                ProgressStyle::with_template("{msg} [{bar:30}] step {pos}/{len} {elapsed}")?.progress_chars("=> "),
            );
            let mut last = None;
            while let Some(m) = stream.next().await {
                let m = m?;
                bar.set_length(u64::from(m.horizon));
                bar.set_position(u64::from(m.step));
                bar.set_message(format!("{} ({} detections)", m.name, m.detections));
                last = Some(m);
            }
            bar.finish_and_clear();
            let Some(m) = last else { bail!("the stream ended without a mission") };
            let status = grpc::mission_status_name(m.status);
            output::print(&format!("{} {} after {} steps, {} detections\n", m.id, status, m.step, m.detections))
        }
    }
}
