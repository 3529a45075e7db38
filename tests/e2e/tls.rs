//! Both APIs over TLS from one certificate: a worker, the SDK and the CLI verify U0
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
    let server = Server::builder(&dir, 3000)
        .args(&["--tls-cert", cert.to_str().unwrap(), "--tls-key", key.to_str().unwrap()])
        .start();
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
    let done = wait_for(&rest, &m.id, Duration::from_secs(180), |m| m.status.is_terminal()).await;
    let _ = worker.kill();
    let _ = worker.wait();
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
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

/// A client certificate for a worker, `NAME.pem` and `NAME.key`, signed by the CA `CA.pem` (made
/// by [`make_certificates`], or a second one made here when missing).
fn make_client_certificate(dir: &Path, ca: &str, name: &str) {
    let run = |args: &[&str]| {
        let out = Command::new("openssl").args(args).current_dir(dir).output().expect("openssl");
        assert!(out.status.success(), "openssl {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    };
    let ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"];
    if !dir.join(format!("{ca}.pem")).exists() {
        let (key, pem) = (format!("{ca}.key"), format!("{ca}.pem"));
        run(&[&["req", "-x509"][..], &ec, &["-keyout", &key, "-out", &pem, "-days", "2", "-subj", "/CN=another CA"]]
            .concat());
    }
    let (key, csr, pem, ext) =
        (format!("{name}.key"), format!("{name}.csr"), format!("{name}.pem"), format!("{name}.ext"));
    run(&[&["req"][..], &ec, &["-keyout", &key, "-out", &csr, "-subj", &format!("/CN={name}")]].concat());
    std::fs::write(
        dir.join(&ext),
        "basicConstraints=CA:FALSE\nkeyUsage=digitalSignature\nextendedKeyUsage=clientAuth\n",
    )
    .unwrap();
    let (ca_pem, ca_key) = (format!("{ca}.pem"), format!("{ca}.key"));
    run(&[
        "x509",
        "-req",
        "-in",
        &csr,
        "-CA",
        &ca_pem,
        "-CAkey",
        &ca_key,
        "-CAcreateserial",
        "-out",
        &pem,
        "-days",
        "2",
        "-extfile",
        &ext,
    ]);
}

/// A worker process on `grpcs` with `token`, presenting the client certificate `cert` if given.
fn tls_worker(dir: &Path, grpcs: &str, token: &str, cert: Option<&str>, log: &str) -> std::process::Child {
    let mut command = kestrel();
    command.args(["worker", "--server", grpcs, "--uavs", "3", "--name", log, "--ca-cert"]).arg(dir.join("ca.pem"));
    if let Some(cert) = cert {
        command
            .arg("--tls-cert")
            .arg(dir.join(format!("{cert}.pem")))
            .arg("--tls-key")
            .arg(dir.join(format!("{cert}.key")));
    }
    command
        .env("KESTREL_WORKER_TOKEN", token)
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(dir.join(format!("{log}.log"))).unwrap())
        .spawn()
        .unwrap()
}

#[tokio::test(flavor = "multi_thread")]
async fn a_worker_token_bound_to_its_certificate_flies_only_with_it() {
    let dir = temp_dir("mtls");
    make_certificates(&dir);
    make_client_certificate(&dir, "ca", "worker-1");
    make_client_certificate(&dir, "other-ca", "impostor");
    let server = Server::builder(&dir, 3000)
        .args(&[
            "--tls-cert",
            dir.join("cert.pem").to_str().unwrap(),
            "--tls-key",
            dir.join("key.pem").to_str().unwrap(),
            "--tls-client-ca",
            dir.join("ca.pem").to_str().unwrap(),
        ])
        .start();
    let grpcs = server.grpc.replace("http://", "https://");
    let https = server.http.replace("http://", "https://");
    let rest = Rest::new(&https)
        .with_ca(&std::fs::read(dir.join("ca.pem")).unwrap())
        .unwrap()
        .with_token(&server.tokens.operator);
    // The worker's token is bound to worker-1's certificate.
    let out = kestrel()
        .args(["token", "create", "--db", server.db(), "--role", "worker", "--name", "worker-1", "--cert"])
        .arg(dir.join("worker-1.pem"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bound = String::from_utf8(out.stdout).unwrap().trim().to_string();

    // The bound token without its certificate, and with a certificate from another CA: no worker
    // registers (the first is refused by U0, the second by the TLS handshake).
    let mut without = tls_worker(&dir, &grpcs, &bound, None, "without");
    let mut impostor = tls_worker(&dir, &grpcs, &bound, Some("impostor"), "impostor");
    // With its certificate: it registers and flies a lockstep mission exactly as in process.
    let mut worker = tls_worker(&dir, &grpcs, &bound, Some("worker-1"), "worker-1");
    let m = submit(&rest, "small", 29, true).await;
    let done = wait_for(&rest, &m.id, Duration::from_secs(180), |m| m.status.is_terminal()).await;
    for w in [&mut without, &mut impostor, &mut worker] {
        let _ = w.kill();
        let _ = w.wait();
    }
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let got: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();
    assert_eq!(got, in_process(Preset::Small, 29).0);
    let registered = count(server.db(), "SELECT COUNT(*) FROM workers WHERE token_id = ?", token_id(&bound)).await;
    assert_eq!(registered, 1, "only the worker with the certificate registers");
    let without_log = std::fs::read_to_string(dir.join("without.log")).unwrap();
    assert!(without_log.contains("bound to a client certificate"), "{without_log}");
    // Operators and viewers still connect without a client certificate.
    let viewer =
        kestrel_client::grpc::channel(&grpcs, Some(&std::fs::read(dir.join("ca.pem")).unwrap())).await.unwrap();
    let mut missions = kestrel_client::grpc::MissionServiceClient::with_interceptor(
        viewer,
        kestrel_client::grpc::Bearer::new(Some(server.tokens.viewer.as_str())),
    );
    let listed = missions.list_missions(kestrel_client::grpc::ListMissionsRequest::default()).await.unwrap();
    assert!(listed.into_inner().missions.iter().any(|x| x.id == m.id));
}
