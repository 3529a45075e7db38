//! `kestrel plan`: the plan to fly before take-off. The planner (`--policy planner`) solves
//! the fleet's survey routes and lays each survey out as its shortest tour of coarse viewpoints
//! (`Environment::planned_surveys`); this writes them as the flight plans `kestrel mission
//! export` writes for flown routes: a QGroundControl `.plan` or `QGC WPL 110` list for one UAV,
//! or a KML of every UAV's tour. Fine tasks are not in it: nobody knows them before the fleet
//! screens, and a later survey is laid out again when its UAV begins it.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use kestrel_core::Environment;
use kestrel_core::eval::Method;

use crate::flight_plan::ShotView;

/// Arguments of `kestrel plan`.
#[derive(Args, Debug)]
pub struct PlanArgs {
    /// Preset scenario: small, medium, paper-default or paper-hard (ignored with --mission).
    #[arg(long, default_value = "paper-default")]
    scenario: String,
    /// A mission spec JSON file to plan instead of a preset.
    #[arg(long)]
    mission: Option<PathBuf>,
    /// Seed of the mission (a preset's layout) and of its episode.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// plan (QGroundControl), wpl (QGC WPL 110) or kml (Google Earth).
    #[arg(long, value_enum)]
    format: crate::export::Format,
    /// Where it is placed and written.
    #[command(flatten)]
    to: crate::export::Placement,
}

/// Plans the take-off and writes it.
pub fn run(args: PlanArgs) -> Result<()> {
    let scenario = crate::eval::parse_scenario(&args.scenario, args.mission.as_deref())?;
    let spec = scenario.mission(args.seed);
    let Some(origin) = args.to.origin.or(spec.origin) else {
        bail!(
            "--origin: the mission has no WGS84 origin, and flight plans are WGS84; pass --origin LAT,LON,ALT \
             or give the mission spec an \"origin\""
        );
    };
    use crate::export::Format;
    if matches!(args.format, Format::Geojson | Format::Csv) {
        bail!("--format: a plan is written as plan, wpl or kml");
    }
    let mut env = Environment::new(spec.clone(), Method::Planner.options())?;
    env.reset(args.seed);
    let shots: Vec<ShotView> = env
        .planned_surveys()
        .iter()
        .enumerate()
        .flat_map(|(uav, tour)| {
            tour.iter().enumerate().map(move |(k, s)| ShotView {
                step: k as i64,
                uav: uav as i64,
                position: [s.position.x, s.position.y, s.position.z],
                aim: [s.aim.x, s.aim.y, s.aim.z],
                resolution: "coarse".into(),
                elements: 0,
                planned_task: Some(s.task),
            })
        })
        .collect();
    let text = match args.format {
        Format::Plan => crate::flight_plan::plan(&spec, &origin, &shots, args.to.uav)?,
        Format::Wpl => crate::flight_plan::wpl(&spec, &origin, &shots, args.to.uav)?,
        Format::Kml => crate::flight_plan::kml(&format!("plan, seed {}", args.seed), &spec, &origin, &shots, &[]),
        Format::Geojson | Format::Csv => unreachable!("refused above"),
    };
    match &args.to.out {
        Some(path) => std::fs::write(path, text).with_context(|| format!("--out: cannot write {}", path.display())),
        None => crate::output::print(&text),
    }
}
