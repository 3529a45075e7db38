//! Peers nobody here wrote: grpcurl (reflection, health) and a Python grpcio client generated from
//! proto/. Both come from PyPI into a virtual environment under target/ on first use.

use std::process::Command;

use crate::harness::*;

fn grpcurl(args: &[&str]) -> String {
    let out = Command::new(venv().join("bin/grpcurl")).args(args).output().expect("grpcurl");
    assert!(out.status.success(), "grpcurl {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).expect("utf-8")
}

#[test]
fn grpcurl_lists_the_services_by_reflection_and_health_is_serving() {
    let dir = temp_dir("grpcurl");
    let server = Server::start(&dir, 3000);
    let bearer = format!("authorization: Bearer {}", server.tokens.viewer);
    let services = grpcurl(&["-plaintext", "-H", &bearer, &server.grpc_addr, "list"]);
    for s in ["kestrel.v1.MissionService", "kestrel.v1.AgentService", "kestrel.v1.JobService", "grpc.health.v1.Health"]
    {
        assert!(services.contains(s), "{s} missing from:\n{services}");
    }
    // Health needs no token; reflection and every Kestrel method do.
    let protos = repo().join("tests/e2e");
    let protos = protos.to_str().unwrap();
    let health = grpcurl(&[
        "-plaintext",
        "-import-path",
        protos,
        "-proto",
        "health.proto",
        &server.grpc_addr,
        "grpc.health.v1.Health/Check",
    ]);
    assert!(health.contains("SERVING"), "{health}");
    let out =
        Command::new(venv().join("bin/grpcurl")).args(["-plaintext", &server.grpc_addr, "list"]).output().unwrap();
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("Unauthenticated"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let described = grpcurl(&["-plaintext", "-H", &bearer, &server.grpc_addr, "describe", "kestrel.v1.MissionService"]);
    assert!(described.contains("WatchMission"), "{described}");
    // An unknown mission is NOT_FOUND, a bad request INVALID_ARGUMENT.
    let out = Command::new(venv().join("bin/grpcurl"))
        .args([
            "-plaintext",
            "-H",
            &bearer,
            "-d",
            r#"{"id": "nope"}"#,
            &server.grpc_addr,
            "kestrel.v1.MissionService/GetMission",
        ])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("NotFound"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = Command::new(venv().join("bin/grpcurl"))
        .args([
            "-plaintext",
            "-H",
            &format!("authorization: Bearer {}", server.tokens.operator),
            "-d",
            r#"{"preset": {"name": "huge"}}"#,
            &server.grpc_addr,
            "kestrel.v1.MissionService/CreateMission",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("InvalidArgument") && err.contains("preset.name"), "{err}");
}

#[test]
fn a_python_grpcio_client_submits_and_watches_a_mission() {
    let dir = temp_dir("python");
    let server = Server::start(&dir, 3000);
    let _w = Worker::start(&server, 4, "py");
    let out = Command::new(venv().join("bin/python"))
        .arg(repo().join("tests/python/mission_client.py"))
        .args(["--server", &server.grpc_addr, "--proto", repo().join("proto").to_str().unwrap(), "--out"])
        .arg(&dir)
        .args(["--viewer-token", &server.tokens.viewer])
        .env("KESTREL_TOKEN", &server.tokens.operator)
        .output()
        .expect("python client");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "client failed:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("final MISSION_STATUS_COMPLETED"), "{stdout}");
}

/// Copies the folder `from` to `to`, leaving out what an in-tree build leaves behind.
fn copy_tracked(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).expect("sdk dir");
    for entry in std::fs::read_dir(from).expect("read the SDK") {
        let path = entry.expect("entry").path();
        let name = path.file_name().unwrap_or_default().to_string_lossy().to_string();
        if name == "build" || name.ends_with(".egg-info") || name == "__pycache__" {
            continue;
        }
        if path.is_dir() {
            copy_tracked(&path, &to.join(&name));
        } else {
            std::fs::copy(&path, to.join(&name)).expect("copy the SDK");
        }
    }
}

#[test]
fn the_python_sdk_installs_from_the_repository_and_flies_a_mission() {
    // `pip install ./sdk/python`, as a user would: the build generates the stubs from proto/.
    // Into a copy of the checkout's SDK folder, so the in-tree build leaves nothing in the repository.
    let dir = temp_dir("python-sdk");
    let sdk = dir.join("sdk/python");
    copy_tracked(&repo().join("sdk/python"), &sdk);
    std::os::unix::fs::symlink(repo().join("proto"), dir.join("proto")).expect("proto beside the copy");
    let ok = Command::new(venv().join("bin/pip"))
        .args(["install", "--quiet", "--disable-pip-version-check", "--force-reinstall", "--no-deps"])
        .arg(&sdk)
        .status()
        .expect("pip")
        .success();
    assert!(ok, "pip install sdk/python failed");
    let server = Server::start(&dir, 3000);
    let _w = Worker::start(&server, 4, "sdk");
    let out = Command::new(venv().join("bin/python"))
        .arg(repo().join("tests/python/sdk_client.py"))
        .args(["--http", &server.http, "--grpc", &server.grpc_addr])
        .env("KESTREL_TOKEN", &server.tokens.operator)
        .output()
        .expect("python sdk client");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "SDK client failed:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("completed after"), "{stdout}");
}

#[tokio::test(flavor = "multi_thread")]
async fn the_openapi_document_passes_openapi_spec_validator() {
    let dir = temp_dir("openapi");
    let server = Server::start(&dir, 3000);
    let body = reqwest::Client::new()
        .get(format!("{}/openapi.json", server.http))
        .bearer_auth(&server.tokens.viewer)
        .send()
        .await
        .and_then(|r| r.error_for_status())
        .expect("GET /openapi.json")
        .text()
        .await
        .expect("a body");
    let doc = dir.join("openapi.json");
    std::fs::write(&doc, body).expect("write the document");
    let out =
        Command::new(venv().join("bin/openapi-spec-validator")).arg(&doc).output().expect("openapi-spec-validator");
    assert!(
        out.status.success(),
        "openapi-spec-validator refused /openapi.json:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn schemathesis_finds_no_server_error_and_no_response_off_the_openapi_document() {
    let dir = temp_dir("schemathesis");
    // Unlimited, so that schemathesis's hundreds of calls test the API rather than the quotas.
    let server = Server::builder(&dir, 3000)
        .args(&["--rate-limit-per-token", "0", "--max-missions-per-token", "100000"])
        .start();
    // Every check on every operation but the two whose bodies carry a spec that core validates
    // with rules across fields (task points inside the space, seeds clear of the validation
    // missions, ...), which no JSON schema states: there, schema-valid bodies can be refused with
    // 400 naming the field, so positive_data_acceptance is left out for them alone.
    let spec_bodies = ["POST /missions", "POST /jobs"];
    let mut everything_else: Vec<String> = Vec::new();
    for name in spec_bodies {
        everything_else.extend(["--exclude-name".into(), name.into()]);
    }
    let mut spec_operations: Vec<String> = Vec::new();
    for name in spec_bodies {
        spec_operations.extend(["--include-name".into(), name.into()]);
    }
    spec_operations.extend(["--exclude-checks".into(), "positive_data_acceptance".into()]);
    for filters in [everything_else, spec_operations] {
        let out = Command::new(venv().join("bin/schemathesis"))
            .args(["run", &format!("{}/openapi.json", server.http)])
            .args(["-H", &format!("Authorization: Bearer {}", server.tokens.operator)])
            .args(["--checks", "all", "--max-examples", "40", "--seed", "1"])
            .args(&filters)
            .env("NO_COLOR", "1")
            .output()
            .expect("schemathesis");
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "schemathesis {filters:?} failed:\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains("passed"), "{stdout}");
    }
}
