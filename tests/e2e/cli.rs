//! The command line as people use it: errors as one line and their causes with a hint, never a
//! backtrace (even with `RUST_BACKTRACE=1`, which many set), a worker that says it is waiting for
//! U0, and shell completions.

use std::io::{BufRead, BufReader};
use std::process::Stdio;

use crate::harness::*;

#[test]
fn errors_are_a_line_and_their_causes_with_a_hint_and_no_backtrace() {
    let nobody = format!("http://127.0.0.1:{}", closed_port());
    let out = kestrel()
        .args(["mission", "list", "--http", &nobody, "--token", "kst_x_y"])
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert!(stderr.contains("hint: is U0 running there? Start it with `kestrel serve`"), "{stderr}");
    assert!(!stderr.to_lowercase().contains("backtrace"), "no backtrace: {stderr}");

    let out = kestrel().args(["eval", "--scenario", "huge"]).env("RUST_BACKTRACE", "1").output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(stderr.contains("unknown scenario preset 'huge'"), "{stderr}");

    // -v asks for the full report.
    let out = kestrel().args(["-v", "eval", "--scenario", "huge"]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).lines().count() > 1);
}

#[test]
fn a_worker_started_before_u0_says_where_it_waits() {
    let nobody = format!("http://127.0.0.1:{}", closed_port());
    let mut worker = kestrel()
        .args(["worker", "--server", &nobody, "--uavs", "1"])
        .env("KESTREL_WORKER_TOKEN", "kst_x_y")
        .env_remove("RUST_LOG")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = worker.stderr.take().unwrap();
    let first = BufReader::new(stderr).lines().next().map(|l| l.unwrap()).unwrap_or_default();
    let _ = worker.kill();
    let _ = worker.wait();
    assert!(first.contains(&format!("waiting for U0 at {nobody}")), "{first}");
}

#[test]
fn completions_come_for_each_shell() {
    for (shell, mark) in [("bash", "_kestrel()"), ("zsh", "#compdef kestrel"), ("fish", "complete -c kestrel")] {
        let out = kestrel().args(["completions", shell]).output().unwrap();
        assert!(out.status.success(), "{shell}");
        let script = String::from_utf8_lossy(&out.stdout);
        assert!(script.contains(mark) && script.contains("mission"), "{shell}: {}", &script[..script.len().min(200)]);
    }
}

#[test]
fn serve_reads_a_config_file_and_its_flags_override_it() {
    let dir = temp_dir("config-file");
    // Addresses the default could not be: REST on 127.0.0.2 from the file, gRPC on 127.0.0.3 from
    // the flag over the file's TEST-NET address, which no interface here holds, so U0 could not
    // start on it. Port 0 everywhere: nothing is probed and handed on.
    let config = dir.join("u0.toml");
    let db = dir.join("k.db");
    std::fs::write(
        &config,
        format!(
            "db = {db:?}\nhttp = \"127.0.0.2:0\"\ngrpc = \"192.0.2.1:9\"\nsnapshot_every = 3\n",
            db = db.to_str().unwrap()
        ),
    )
    .unwrap();
    let mut server = kestrel()
        .args(["serve", "--config", config.to_str().unwrap(), "--grpc", "127.0.0.3:0"])
        .env("RUST_LOG", "info")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // U0 logs where it listens once both listeners are bound. Read on a thread, so a U0 that
    // never says it fails the test (after a generous bound) instead of hanging it.
    let stderr = server.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let line = BufReader::new(stderr).lines().map_while(Result::ok).find(|l| l.contains("U0 listening"));
        let _ = tx.send(line);
    });
    let listening = rx.recv_timeout(std::time::Duration::from_secs(120)).ok().flatten();
    let _ = server.kill();
    let _ = server.wait();
    let line = listening.expect("U0 started");
    assert!(line.contains("127.0.0.2:"), "REST from the file: {line}");
    assert!(line.contains("127.0.0.3:") && !line.contains("192.0.2.1"), "gRPC from the flag, over the file: {line}");
    assert!(db.exists(), "the database the file names");

    std::fs::write(&config, "htp = \"127.0.0.1:1\"\n").unwrap();
    let out = kestrel().args(["serve", "--config", config.to_str().unwrap()]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("unknown key 'htp' for `kestrel serve`") && stderr.contains("http"), "{stderr}");
}
