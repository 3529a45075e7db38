//! `kestrel demo` as a new user runs it: by default it flies the real detector on every worker and
//! still equals the in-process run with the same screener; the dashboard address it prints works,
//! and `--keep` keeps U0 up after the mission until Ctrl-C (flown here with the surrogate); with
//! `--replicas 2` on PostgreSQL, two U0 replicas share the fleet.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use crate::harness::*;

#[tokio::test(flavor = "multi_thread")]
async fn demo_keep_serves_the_dashboard_after_the_mission_until_ctrl_c() {
    let dir = temp_dir("demo-keep");
    let mut child = kestrel()
        .args(["demo", "--scenario", "small", "--screener", "surrogate", "--keep", "--dir"])
        .arg(dir.join("out"))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (tx, rx) = mpsc::channel();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    let mut seen = Vec::new();
    let kept = loop {
        let line = rx.recv_timeout(Duration::from_secs(180)).unwrap_or_else(|_| panic!("demo stalled: {seen:#?}"));
        seen.push(line.clone());
        if line.starts_with("U0 stays up") {
            break line;
        }
    };
    assert!(seen.iter().any(|l| l.starts_with("dashboard: http://")), "{seen:#?}");
    assert!(seen.iter().any(|l| l.contains("in-process on the same mission and seed: yes")), "{seen:#?}");
    // The address it gives: the page, and with its token the mission it names.
    let url = kept.split_whitespace().find(|w| w.starts_with("http://")).unwrap();
    let (base, fragment) = url.split_once("/#").unwrap();
    let (route, token) = fragment.split_once("?token=").unwrap();
    let id = route.trim_start_matches("/missions/");
    let page = reqwest::get(format!("{base}/")).await.unwrap();
    assert_eq!(page.status(), 200);
    assert!(page.text().await.unwrap().contains("/ui/app.js"));
    let mission: serde_json::Value = reqwest::Client::new()
        .get(format!("{base}/missions/{id}"))
        .bearer_auth(token)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(mission["status"], "completed", "{mission}");
    // Ctrl-C ends it cleanly, U0 with it.
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    assert!(reqwest::get(format!("{base}/healthz")).await.is_err(), "U0 stopped with the demo");
}

/// The processes `pid` started that are still alive (its children, read from every one of its
/// threads' `children` lists in /proc).
fn children_of(pid: u32) -> Vec<u32> {
    let mut kids = Vec::new();
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else { return kids };
    for task in tasks.flatten() {
        let text = std::fs::read_to_string(task.path().join("children")).unwrap_or_default();
        kids.extend(text.split_whitespace().filter_map(|p| p.parse::<u32>().ok()));
    }
    kids.sort_unstable();
    kids.dedup();
    kids
}

#[tokio::test(flavor = "multi_thread")]
async fn sigterm_mid_mission_stops_the_demo_and_every_process_it_started() {
    // As a service manager or `timeout` stops it: SIGTERM to the demo alone, not its process group.
    let dir = temp_dir("demo-term");
    let mut child = kestrel()
        .args(["demo", "--scenario", "small", "--screener", "surrogate", "--step-interval-ms", "100", "--dir"])
        .arg(dir.join("out"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    let mut seen = Vec::new();
    loop {
        let line = rx.recv_timeout(Duration::from_secs(120)).unwrap_or_else(|_| panic!("demo stalled: {seen:#?}"));
        seen.push(line.clone());
        if line.starts_with("dashboard: http://") {
            break;
        }
    }
    let kids = children_of(child.id());
    assert!(kids.len() >= 4, "U0 and three workers are running: {kids:?}");
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let status = child.wait().unwrap();
    assert!(!status.success(), "a mission cut short is not a success: {status:?}");
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    assert!(stderr.contains("stopped by a signal"), "{stderr}");
    // The demo waited for them: none is left, not even as a zombie of an orphan.
    for kid in kids {
        assert!(!std::path::Path::new(&format!("/proc/{kid}")).exists(), "process {kid} outlived the demo");
    }
    let log = std::fs::read_to_string(dir.join("out/server.log")).unwrap();
    assert!(log.contains("shutting down"), "U0 was asked to stop, not killed: {log}");
}

#[test]
fn demo_flies_the_real_detector_by_default_and_equals_the_in_process_run_with_it() {
    let dir = temp_dir("demo-onnx");
    let o = kestrel().args(["demo", "--scenario", "small", "--dir"]).arg(dir.join("out")).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{text}");
    assert!(
        text.contains("equal to `kestrel eval --screener onnx` in-process on the same mission and seed: yes"),
        "{text}"
    );
    let worker_log = std::fs::read_to_string(dir.join("out/worker-0.log")).unwrap();
    assert!(worker_log.contains("screener=\"onnx:"), "the workers screened with the detector: {worker_log}");
    // It hands over the mission's report: every flagged element's coarse image and fine views
    // inlined in the HTML, and its PDF.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/report/report.json")).unwrap()).unwrap();
    let flagged = report["flagged"].as_array().unwrap();
    let pictures = flagged.len() + flagged.iter().map(|f| f["views"].as_array().unwrap().len()).sum::<usize>();
    assert!(!flagged.is_empty(), "{report}");
    let html = std::fs::read_to_string(dir.join("out/report/report.html")).unwrap();
    assert_eq!(html.matches("<img src=\"data:image/jpeg;base64,").count(), pictures, "{text}");
    assert_eq!(&std::fs::read(dir.join("out/report/report.pdf")).unwrap()[..5], b"%PDF-", "{text}");
}

#[test]
fn demo_flies_two_replicas_on_postgres_and_refuses_two_on_one_sqlite_file() {
    let dir = temp_dir("demo-replicas");
    let db = fresh_postgres("demo_replicas");
    let o = kestrel()
        .args(["demo", "--scenario", "small", "--screener", "surrogate", "--replicas", "2", "--db", &db, "--dir"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{text}");
    assert!(text.contains("U0 replica u0-0 listening") && text.contains("U0 replica u0-1 listening"), "{text}");
    assert!(text.contains("in-process on the same mission and seed: yes"), "{text}");
    assert!(text.contains("(PostgreSQL: missions"), "{text}");
    // Each worker found the second replica through the first and kept a session with it.
    let worker_log = std::fs::read_to_string(dir.join("out/worker-0.log")).unwrap();
    assert!(worker_log.contains("another U0 replica; keeping a session with it too"), "{worker_log}");

    let o = kestrel().args(["demo", "--replicas", "2", "--dir"]).arg(dir.join("sqlite")).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs a PostgreSQL --db"), "{o:?}");
}
