//! Connections U0 holds: closed when they never present a token, capped per peer, and given
//! back, memory included, when they go.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use crate::harness::*;

/// What an HTTP/2 client sends first: the preface and an empty SETTINGS frame.
const H2_PREFACE: &[u8] = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n\x00\x00\x00\x04\x00\x00\x00\x00\x00";

/// Reads from `stream` until U0 closes it (returns what came), or panics after `limit`.
fn read_until_closed(stream: &mut TcpStream, limit: Duration) -> Vec<u8> {
    stream.set_read_timeout(Some(limit)).unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        match stream.read(&mut buf) {
            Ok(0) => return got,
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => return got,
            Err(e) => panic!("U0 kept the connection open ({e}); got {} bytes", got.len()),
        }
    }
}

/// Reads one HTTP/1.1 answer's head and its `Content-Length` body from `stream`.
fn read_answer(stream: &mut TcpStream) -> String {
    stream.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        let n = stream.read(&mut buf).expect("an answer");
        assert!(n > 0, "U0 closed the connection; got {:?}", String::from_utf8_lossy(&got));
        got.extend_from_slice(&buf[..n]);
        let text = String::from_utf8_lossy(&got).into_owned();
        if let Some(head_end) = text.find("\r\n\r\n") {
            let length = text[..head_end]
                .lines()
                .find_map(|l| l.to_ascii_lowercase().strip_prefix("content-length:").map(|v| v.trim().to_string()))
                .and_then(|v| v.parse::<usize>().ok())
                .unwrap_or(0);
            if got.len() >= head_end + 4 + length {
                return text;
            }
        }
    }
}

fn get(stream: &mut TcpStream, path: &str, token: Option<&str>) -> String {
    let auth = token.map(|t| format!("Authorization: Bearer {t}\r\n")).unwrap_or_default();
    stream.write_all(format!("GET {path} HTTP/1.1\r\nHost: x\r\n{auth}\r\n").as_bytes()).unwrap();
    read_answer(stream)
}

#[test]
fn connections_that_never_present_a_token_are_closed_on_both_apis() {
    let dir = temp_dir("unauthenticated-connections");
    // The header timeout and the connection age are far away: only the token deadline can close.
    let server = Server::builder(&dir, 3000)
        .args(&[
            "--authenticate-within-ms",
            "1000",
            "--http-header-timeout-ms",
            "600000",
            "--max-connection-age-ms",
            "600000",
        ])
        .start();
    let http = server.http.trim_start_matches("http://").to_string();
    let grpc = server.grpc.trim_start_matches("http://").to_string();
    let limit = Duration::from_secs(30);
    // Without the authentication deadline, each of these would stay open for as long as the client liked.
    // gRPC: connects and sends nothing (U0's own SETTINGS come, then the close).
    let mut silent = TcpStream::connect(&grpc).unwrap();
    read_until_closed(&mut silent, limit);
    // gRPC: the HTTP/2 preface and SETTINGS, then nothing: U0's SETTINGS come back, then it closes.
    let mut preface = TcpStream::connect(&grpc).unwrap();
    preface.write_all(H2_PREFACE).unwrap();
    assert!(!read_until_closed(&mut preface, limit).is_empty(), "U0 never spoke HTTP/2");
    // REST: an open route (health) answered, then nothing more: closed too.
    let mut probe = TcpStream::connect(&http).unwrap();
    assert!(get(&mut probe, "/healthz", None).starts_with("HTTP/1.1 200"));
    read_until_closed(&mut probe, limit);
    // A connection that presented a token stays: a second request after the deadline is answered.
    let mut operator = TcpStream::connect(&http).unwrap();
    assert!(get(&mut operator, "/missions", Some(&server.tokens.operator)).starts_with("HTTP/1.1 200"));
    std::thread::sleep(Duration::from_millis(2500));
    let again = get(&mut operator, "/healthz", None);
    assert!(again.starts_with("HTTP/1.1 200"), "{again}");
    assert!(server.log_text().contains("U0 listening"));
}

#[test]
fn one_connection_over_the_per_peer_cap_is_closed_and_a_closed_one_gives_its_place_back() {
    let dir = temp_dir("connection-caps");
    let server = Server::builder(&dir, 3000)
        .args(&[
            "--max-connections-per-peer",
            "4",
            "--authenticate-within-ms",
            "600000",
            "--http-header-timeout-ms",
            "600000",
        ])
        .start();
    let http = server.http.trim_start_matches("http://").to_string();
    let grpc = server.grpc.trim_start_matches("http://").to_string();
    // Four connections from 127.0.0.1, on both ports: the cap is for both APIs together. U0
    // accepts them from the kernel's backlog at its own pace: wait until it holds all four.
    let files = server.open_files();
    let held: Vec<TcpStream> =
        (0..4).map(|i| TcpStream::connect(if i % 2 == 0 { &http } else { &grpc }).unwrap()).collect();
    for _ in 0..200 {
        if server.open_files() >= files + 4 {
            break;
        }
        std::thread::sleep(Duration::from_millis(25));
    }
    // The fifth, with a complete request and a valid token, gets no answer: it is closed at once.
    let mut over = TcpStream::connect(&http).unwrap();
    over.write_all(
        format!("GET /missions HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {}\r\n\r\n", server.tokens.operator)
            .as_bytes(),
    )
    .unwrap();
    let answer = read_until_closed(&mut over, Duration::from_secs(30));
    assert!(answer.is_empty(), "a connection over the cap was served: {:?}", String::from_utf8_lossy(&answer));
    // Closing the four gives their places back (U0 sees the close a moment later).
    drop(held);
    let mut answered = None;
    for _ in 0..100 {
        let mut fresh = TcpStream::connect(&http).unwrap();
        fresh
            .write_all(
                format!(
                    "GET /missions HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {}\r\n\r\n",
                    server.tokens.operator
                )
                .as_bytes(),
            )
            .unwrap();
        let got = read_until_closed_or_answer(&mut fresh);
        if got.starts_with("HTTP/1.1 200") {
            answered = Some(got);
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(answered.is_some(), "no place was given back after four connections closed");
}

/// The answer's first bytes, or nothing when U0 closes the connection without one.
fn read_until_closed_or_answer(stream: &mut TcpStream) -> String {
    stream.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let mut buf = [0u8; 4096];
    match stream.read(&mut buf) {
        Ok(n) => String::from_utf8_lossy(&buf[..n]).into_owned(),
        Err(_) => String::new(),
    }
}

#[test]
fn ten_thousand_idle_grpc_connections_close_and_memory_comes_back() {
    const CONNECTIONS: usize = 10_000;
    // This process and U0 (which inherits it) each hold one descriptor a connection: raise the
    // soft open-files limit as far as the hard one allows.
    let needed = (CONNECTIONS + 2_000) as libc::rlim_t;
    let mut limit = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit and setrlimit only read and write the struct handed to them.
    unsafe {
        assert_eq!(libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit), 0, "getrlimit");
        if limit.rlim_cur < needed {
            limit.rlim_cur = needed.min(limit.rlim_max);
            assert_eq!(libc::setrlimit(libc::RLIMIT_NOFILE, &limit), 0, "setrlimit");
        }
    }
    assert!(
        limit.rlim_cur >= needed,
        "this test needs {needed} open files; the hard limit (ulimit -Hn) is {}",
        limit.rlim_max
    );
    let dir = temp_dir("idle-connections");
    let server = Server::builder(&dir, 3000)
        .args(&[
            "--authenticate-within-ms",
            "3000",
            "--max-connections",
            "20000",
            "--max-connections-per-peer",
            "20000",
        ])
        .start();
    let grpc = server.grpc.trim_start_matches("http://").to_string();
    let before = server.rss_mib();
    // The attack of the finding: the HTTP/2 preface and SETTINGS, then silence, many times over.
    let mut idle: Vec<TcpStream> = Vec::with_capacity(CONNECTIONS);
    for _ in 0..CONNECTIONS {
        let mut s = TcpStream::connect(&grpc).unwrap();
        s.write_all(H2_PREFACE).unwrap();
        idle.push(s);
    }
    // U0 accepts from the kernel's backlog at its own pace: count until it holds them all.
    let mut held = server.rss_mib();
    for _ in 0..100 {
        if server.open_files() >= CONNECTIONS {
            held = server.rss_mib();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    for s in &mut idle {
        read_until_closed(s, Duration::from_secs(60));
    }
    drop(idle);
    // U0 frees what the connections held once their tasks end; give the allocator a moment.
    let mut after = server.rss_mib();
    for _ in 0..50 {
        if after - before <= 50.0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
        after = server.rss_mib();
    }
    eprintln!(
        "U0's memory: {before:.0} MiB before, {held:.0} MiB with {CONNECTIONS} idle connections, {after:.0} MiB after"
    );
    assert!(after - before <= 50.0, "memory did not come back: {before:.0} MiB before, {after:.0} MiB after");
}
