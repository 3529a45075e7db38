//! Both APIs over TLS from one certificate (issue 14): a worker, the SDK and the CLI verify U0
//! against a CA of the test's own, and plain connections to the TLS ports get nowhere.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use kestrel_client::Rest;
use kestrel_core::Preset;

use crate::harness::*;

/// A CA and a certificate it signs for 127.0.0.1 and localhost, made with the openssl CLI.
fn make_certificates(dir: &Path) {
    let run = |args: &[&str]| {
        let out = Command::new("openssl").args(args).current_dir(dir).output().expect("openssl");
        assert!(out.status.success(), "openssl {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    };
    let ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"];
    run(&[
        &["req", "-x509"][..],
        &ec,
        &["-keyout", "ca.key", "-out", "ca.pem", "-days", "2", "-subj", "/CN=kestrel test CA"],
    ]
    .concat());
    run(&[&["req"][..], &ec, &["-keyout", "key.pem", "-out", "leaf.csr", "-subj", "/CN=localhost"]].concat());
    std::fs::write(
        dir.join("leaf.ext"),
        "subjectAltName=DNS:localhost,IP:127.0.0.1\nbasicConstraints=CA:FALSE\nkeyUsage=digitalSignature\nextendedKeyUsage=serverAuth\n",
    )
    .unwrap();
    run(&[
        "x509",
        "-req",
        "-in",
        "leaf.csr",
        "-CA",
        "ca.pem",
        "-CAkey",
        "ca.key",
        "-CAcreateserial",
        "-out",
        "cert.pem",
        "-days",
        "2",
        "-extfile",
        "leaf.ext",
    ]);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_mission_flies_over_tls_and_plain_connections_are_refused() {
    let dir = temp_dir("tls");
    make_certificates(&dir);
    let (cert, key, ca) = (dir.join("cert.pem"), dir.join("key.pem"), dir.join("ca.pem"));
    let server = Server::start_with_args(
        &dir,
        3000,
        &["--tls-cert", cert.to_str().unwrap(), "--tls-key", key.to_str().unwrap()],
    );
    let https = server.http.replace("http://", "https://");
    let grpcs = server.grpc.replace("http://", "https://");
    let ca_pem = std::fs::read(&ca).unwrap();

    // Plain HTTP and plaintext gRPC to the TLS ports get no answer.
    assert!(matches!(server.rest().missions().await, Err(kestrel_client::ClientError::Http(_))));
    assert!(
        kestrel_client::grpc::missions(&server.grpc, Some(&server.tokens.operator))
            .await
            .map(|mut c| async move { c.list_missions(kestrel_client::grpc::ListMissionsRequest::default()).await.is_err() })
            .unwrap()
            .await
    );
    // Without our CA, the certificate is not trusted.
    assert!(Rest::new(&https).with_token(&server.tokens.operator).missions().await.is_err());

    let rest = Rest::new(&https).with_ca(&ca_pem).unwrap().with_token(&server.tokens.operator);
    let log = std::fs::File::create(dir.join("worker.log")).unwrap();
    let mut worker = kestrel()
        .args(["worker", "--server", &grpcs, "--uavs", "3", "--name", "tls", "--ca-cert"])
        .arg(&ca)
        .env("KESTREL_WORKER_TOKEN", &server.tokens.worker)
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap();
    let m = submit(&rest, "small", 27, true).await;
    let done = wait_for(&rest, &m.id, Duration::from_secs(180), |m| m.status != "running").await;
    let _ = worker.kill();
    let _ = worker.wait();
    assert_eq!(done.status, "completed", "{:?}", done.error);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();
    assert_eq!(got, in_process(Preset::Small, 27).0);

    // The CLI over TLS: REST status and the gRPC watch stream.
    for command in [vec!["mission", "status", &m.id], vec!["mission", "watch", &m.id]] {
        let out = kestrel()
            .args(&command)
            .args(["--http", &https, "--grpc", &grpcs, "--ca-cert"])
            .arg(&ca)
            .env("KESTREL_TOKEN", &server.tokens.viewer)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{command:?}: {}", String::from_utf8_lossy(&out.stderr));
        // One spelling of statuses everywhere: `completed`, never `MISSION_STATUS_COMPLETED`.
        assert!(stdout.contains("completed") && !stdout.contains("MISSION_STATUS"), "{command:?}: {stdout}");
    }
}
