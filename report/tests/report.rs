//! A report over real evaluations: rule-based methods run, a learned method runs from a
//! `kestrel train` run folder (policy and curve), the others say why they are missing, and
//! every file is written and readable.

use std::ops::ControlFlow;
use std::path::PathBuf;

use kestrel_core::Preset;
use kestrel_core::eval::Method;
use kestrel_core::policy_name::{Learner, PolicyName};
use kestrel_core::screening::Screener;
use kestrel_core::surrogate::CalibratedSurrogate;
use kestrel_learn::trainer::{self, TrainSpec};
use kestrel_report::{ReportConfig, ReportError, Row};

/// The paper's method and its rule baseline, as the sweeps name them.
const MADDPG: PolicyName = PolicyName::Learned(Learner::Maddpg);
const GREEDY_FINE: PolicyName = PolicyName::Rule(Method::GreedyFine);

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kestrel-report-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

fn surrogate() -> Result<Box<dyn Screener>, String> {
    Ok(Box::new(CalibratedSurrogate::embedded()))
}

#[test]
fn a_report_evaluates_what_it_can_and_names_what_it_cannot() {
    let policies = temp("policies");
    // Two episodes of MADDPG-Fine on small: a real (untrained) policy file and a real curve.
    let spec = TrainSpec {
        algo: Learner::Maddpg,
        scenario: "small".into(),
        seed: 3,
        episodes: Some(2),
        checkpoint_every: 50,
        demo_episodes: 0,
        validate_every: 0,
        residual: false,
    };
    trainer::run(&spec, &policies.join("maddpg-small-seed3"), &mut |_| ControlFlow::Continue(())).unwrap();

    let config = ReportConfig { scenarios: vec![Preset::Small], episodes: 3, seed: 1000, policies: policies.clone() };
    let mut seen = 0;
    let report = kestrel_report::build(&config, &mut surrogate, &mut |_, _, _| {
        seen += 1;
        true
    })
    .unwrap();
    let evaluated: Vec<&str> = report.cells.iter().filter(|c| c.eval.is_some()).map(|c| c.method.name()).collect();
    assert_eq!(
        evaluated,
        [
            "maddpg",
            "greedy-fine",
            "greedy-coop",
            "greedy-u0",
            "auction",
            "planner",
            "clairvoyant",
            "no-screening",
            "no-feedback"
        ]
    );
    // The clairvoyant plan flies each seed right after the planner, which reports both at once.
    assert_eq!(seen, 8 * 3, "progress after every episode");
    for cell in report.cells.iter().filter(|c| c.eval.is_none()) {
        let why = cell.missing.as_deref().unwrap();
        assert!(why.contains("kestrel train --algo") && why.contains(cell.method.name()), "{why}");
    }
    let greedy = report.cells.iter().find(|c| c.method.name() == "greedy-fine").unwrap();
    assert_eq!(greedy.eval.as_ref().unwrap().seeds, [1000, 1001, 1002]);
    assert_eq!(report.curves.len(), 1);
    assert_eq!(report.curves[0].episodes.len(), 2);

    let out = temp("out");
    let files = report.write(&out).unwrap();
    assert_eq!(
        files.len(),
        6 + 2 * (7 + 4),
        "report.json, 4 CSV, summary.md, figures 4-10 and 7-10 over training, each PNG and SVG"
    );
    for file in &files {
        let bytes = std::fs::read(file).unwrap();
        if file.extension().is_some_and(|e| e == "png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", file.display());
            assert!(bytes.len() > 5_000, "{} looks blank", file.display());
            let svg = std::fs::read_to_string(file.with_extension("svg")).expect("an SVG beside every PNG");
            assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{}", file.display());
            // A drawing, or (the actor and critic losses of this two-episode run) a plain refusal.
            let drawn = svg.matches("<text").count() > 10 && svg.contains("<polyline");
            assert!(drawn || svg.contains("nothing to plot"), "{} looks blank", file.display());
        }
    }
    // The training figures' legend names Greedy-Fine's line in full, in a strip below the panels.
    let svg = std::fs::read_to_string(out.join("fig7_completion_time_training.svg")).unwrap();
    assert!(svg.contains("Greedy-Fine (held-out mean)") && svg.contains("MADDPG-Fine (training)"), "{svg}");
    let episodes = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    assert_eq!(episodes.lines().count(), 1 + 9 * 3);
    let ceiling = std::fs::read_to_string(out.join("ceiling.csv")).unwrap();
    assert_eq!(ceiling.lines().count(), 1 + 9, "a ratio to the bound and to the clairvoyant plan per method");
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    for c in Row::ALL {
        assert!(md.contains(c.label()), "summary names {}", c.label());
    }
    assert!(md.contains("MADDPG-Fine's completion time is"), "{md}");
    assert!(md.contains("against the ceiling") && md.contains("completion time / lower bound"), "{md}");
    for file in files.iter().filter(|f| f.extension().is_some_and(|e| e == "png")) {
        let name = file.file_name().unwrap().to_string_lossy();
        assert!(md.contains(&format!("`{name}`")), "summary.md lists {name}");
    }
    assert!(md.contains("## Words") && md.contains("(C-DDPG)") && md.contains("uplink units"), "{md}");
    let versus = md.lines().find(|l| l.starts_with("| Greedy-Fine | better") || l.starts_with("| Greedy-Fine | worse"));
    assert!(versus.is_some(), "a verdict per metric against Greedy-Fine: {md}");
    let curves = std::fs::read_to_string(out.join("curves.csv")).unwrap();
    assert_eq!(curves.lines().count(), 1 + 2);
}

#[test]
fn every_method_shipped_ends_at_or_above_the_lower_bound_and_the_clairvoyant_plan_too() {
    // The test set: three seeds of the small and medium scales, every row of the report with the
    // shipped policies (the learners among them).
    let config = ReportConfig {
        scenarios: vec![Preset::Small, Preset::Medium],
        episodes: 3,
        seed: 1000,
        ..ReportConfig::paper()
    };
    let report = kestrel_report::build(&config, &mut surrogate, &mut |_, _, _| true).unwrap();
    let flown: Vec<&str> = report.cells.iter().filter(|c| c.eval.is_some()).map(|c| c.method.name()).collect();
    assert_eq!(flown.len(), 2 * Row::ALL.len(), "every row flew: {flown:?}");
    for cell in report.cells.iter().filter_map(|c| c.eval.as_ref().map(|e| (c, e))) {
        let (cell, eval) = cell;
        let cv = report.cells.iter().find(|c| c.scenario == cell.scenario && c.method.name() == "clairvoyant").unwrap();
        for (k, (seed, m)) in eval.seeds.iter().zip(&eval.episodes).enumerate() {
            assert!(m.lower_bound > 0.0, "{} {} seed {seed}: no bound", cell.scenario, cell.method);
            assert!(
                m.lower_bound <= m.completion_time,
                "{} {} seed {seed}: bound {} above completion time {}",
                cell.scenario,
                cell.method,
                m.lower_bound,
                m.completion_time
            );
            // The clairvoyant plan met the planner's fine tasks: their bound lies below its time.
            let planner =
                report.cells.iter().find(|c| c.scenario == cell.scenario && c.method.name() == "planner").unwrap();
            let bound = planner.eval.as_ref().unwrap().episodes[k].lower_bound;
            assert!(bound <= cv.eval.as_ref().unwrap().episodes[k].completion_time, "{} seed {seed}", cell.scenario);
        }
    }
}

#[test]
fn a_report_refuses_training_seeds_and_single_episodes() {
    let mut config = ReportConfig::paper();
    config.seed = (1 << 32) - 2;
    config.episodes = 5;
    let err = kestrel_report::build(&config, &mut surrogate, &mut |_, _, _| true).unwrap_err();
    assert!(matches!(&err, ReportError::Invalid { field, .. } if field == "seed"), "{err}");
    config.seed = 1000;
    config.episodes = 1;
    let err = kestrel_report::build(&config, &mut surrogate, &mut |_, _, _| true).unwrap_err();
    assert!(matches!(&err, ReportError::Invalid { field, .. } if field == "episodes"), "{err}");
}

#[test]
fn a_cancelled_report_keeps_what_ran() {
    let config = ReportConfig { scenarios: vec![Preset::Small], episodes: 2, seed: 1000, policies: temp("none") };
    let mut left = 3;
    let report = kestrel_report::build(&config, &mut surrogate, &mut |_, _, _| {
        left -= 1;
        left > 0
    })
    .unwrap();
    let ran: usize = report.cells.iter().filter_map(|c| c.eval.as_ref()).map(|e| e.episodes.len()).sum();
    assert_eq!(ran, 3);
    assert!(report.cells.iter().any(|c| c.missing.as_deref() == Some("cancelled")));
}

#[test]
fn the_sensitivity_sweep_covers_every_setting_and_draws_its_figure() {
    use kestrel_report::sensitivity::{self, ANGLES_DEG, FLEETS, RIVALS};
    let config =
        ReportConfig { scenarios: vec![Preset::PaperDefault], episodes: 2, seed: 1000, ..ReportConfig::paper() };
    let sweep = sensitivity::run(&config, &mut surrogate, &mut |_, _, _| true).unwrap();
    assert!(sweep.missing.is_empty(), "the shipped policies fly every fleet: {:?}", sweep.missing);
    assert_eq!(sweep.points.len(), ANGLES_DEG.len() * FLEETS.len() * (1 + RIVALS.len()));
    for angle in ANGLES_DEG {
        for uavs in FLEETS {
            for rival in RIVALS {
                // A gain wherever either side completed a mission; none where both ran out the
                // horizon (a 0 would read as a tie).
                let neither = [rival, MADDPG].iter().all(|&m| sweep.point(angle, uavs, m).unwrap().completed == 0);
                let gain = sweep.gain(angle, uavs, rival);
                match gain {
                    Some(g) => assert!(g.is_finite() && !neither, "{angle}° {uavs} UAVs vs {rival}: {g}"),
                    None => assert!(neither, "{angle}° {uavs} UAVs vs {rival}: no gain though one completed"),
                }
            }
        }
    }
    assert!(sweep.gain(60.0, 7, GREEDY_FINE).is_some(), "the preset's own setting completes missions");
    // More UAVs share the same missions: the greedy rule finishes them sooner.
    let greedy = |uavs| sweep.point(30.0, uavs, GREEDY_FINE).unwrap().completion_time;
    assert!(greedy(9) < greedy(5), "9 UAVs {} vs 5 UAVs {}", greedy(9), greedy(5));
    let csv = sensitivity::csv(&sweep);
    assert_eq!(csv.lines().count(), 1 + sweep.points.len());
    let path = temp("sensitivity").join("fig11_sensitivity.png");
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    kestrel_report::plot::sensitivity(&path, &sweep).unwrap();
    assert!(std::fs::metadata(&path).unwrap().len() > 5_000);
    assert!(std::fs::read_to_string(path.with_extension("svg")).unwrap().contains("UAVs"));
}

#[test]
fn the_wind_sweep_flies_every_method_at_every_speed_and_draws_its_figure() {
    use kestrel_report::wind_sweep::{self, METHODS, SPEEDS_20FT};
    let config = ReportConfig { scenarios: vec![Preset::PaperHard], episodes: 2, seed: 1000, ..ReportConfig::paper() };
    let sweep = wind_sweep::run(&config, &mut surrogate, &mut |_, _, _| true).unwrap();
    assert!(sweep.missing.is_empty(), "the shipped paper-default policies fly paper-hard: {:?}", sweep.missing);
    assert_eq!(sweep.points.len(), SPEEDS_20FT.len() * METHODS.len());
    for p in &sweep.points {
        assert_eq!(p.episodes, 2);
        let share = f64::from(p.completed) / 2.0;
        assert!(p.completed_ci95.0 <= share && share <= p.completed_ci95.1, "{} at {}: {p:?}", p.method, p.speed_20ft);
        assert!(p.completion_time.is_finite() && p.completion_time <= 500.0);
        assert_eq!(p.policy.is_some(), matches!(p.method, PolicyName::Learned(_)), "{}", p.method);
    }
    // The wind costs energy, so the calm and the windiest settings are different missions.
    let planner = |s| sweep.point(s, PolicyName::Rule(Method::Planner)).unwrap().completion_time;
    assert_ne!(planner(0.0), planner(6.0));
    let csv = wind_sweep::csv(&sweep);
    assert_eq!(csv.lines().count(), 1 + sweep.points.len());
    assert!(wind_sweep::markdown(&sweep).contains("| planner |"));
    let path = temp("wind").join("fig12_wind.png");
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    kestrel_report::plot::wind(&path, &sweep).unwrap();
    assert!(std::fs::metadata(&path).unwrap().len() > 5_000);
    assert!(
        std::fs::read_to_string(path.with_extension("svg")).unwrap().contains("greedy-coop"),
        "the legend names each method"
    );
}
