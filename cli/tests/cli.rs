//! The `kestrel` binary as a user runs it.

use std::path::PathBuf;
use std::process::Command;

fn kestrel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_kestrel"))
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kestrel-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn scenario_prints_a_mission_that_eval_runs_and_writes_json_and_csv() {
    let dir = temp_dir("eval");
    let mission = dir.join("mission.json");
    let out = kestrel().args(["scenario", "--preset", "small", "--seed", "3"]).output().unwrap();
    assert!(out.status.success());
    std::fs::write(&mission, &out.stdout).unwrap();
    let spec = kestrel_core::MissionSpec::from_json(&String::from_utf8(out.stdout).unwrap()).unwrap();
    assert_eq!(spec.name, "small/seed-3");

    let results = dir.join("results");
    let out = kestrel()
        .args(["eval", "--mission", mission.to_str().unwrap(), "--episodes", "3", "--seed", "5", "--quiet", "--out"])
        .arg(&results)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8(out.stdout).unwrap();
    for metric in ["completion_time", "total_bandwidth", "avg_movement_distance", "image_quality", "energy_used"] {
        assert!(table.contains(metric), "table lacks {metric}:\n{table}");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(results.join("eval.json")).unwrap()).unwrap();
    assert_eq!(report["seeds"], serde_json::json!([5, 6, 7]));
    let episodes = std::fs::read_to_string(results.join("episodes.csv")).unwrap();
    assert_eq!(episodes.lines().count(), 4, "header and three episodes");
    assert!(std::fs::read_to_string(results.join("summary.csv")).unwrap().starts_with("metric,n,mean,ci95"));
}

#[test]
fn a_bad_mission_file_names_the_field_and_fails_cleanly() {
    let dir = temp_dir("bad");
    let mission = dir.join("bad.json");
    let mut spec = serde_json::to_value(kestrel_core::Preset::Small.generate(1)).unwrap();
    spec["task_points"][4]["radius"] = serde_json::json!(-2.0);
    std::fs::write(&mission, spec.to_string()).unwrap();
    let out = kestrel().args(["eval", "--quiet", "--mission"]).arg(&mission).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("task_points[4].radius: must be > 0"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    std::fs::write(&mission, "{ not json").unwrap();
    let out = kestrel().args(["eval", "--quiet", "--mission"]).arg(&mission).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

#[test]
fn unknown_names_list_the_choices() {
    let out = kestrel().args(["eval", "--scenario", "huge"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("small, medium, paper-default"));
    let out = kestrel().args(["eval", "--policy", "ppo"]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains(
        "greedy-fine, greedy-coop, greedy-u0, auction, planner, no-screening, no-feedback, maddpg, iql, cddpg, mappo"
    ));
    let out =
        kestrel().args(["eval", "--policy", "maddpg", "--policy-file", "/nonexistent/p.safetensors"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("/nonexistent/p.safetensors") && err.contains("kestrel train"),
        "{err}"
    );
    let out = kestrel().args(["train", "--algo", "ppo"]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("maddpg, iql, cddpg, mappo"));
    let out = kestrel()
        .args(["train", "--scenario", "huge", "--out"])
        .arg(std::env::temp_dir().join("kestrel-huge"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("scenario") && !err.contains("panicked"), "{err}");
}
