#!/usr/bin/env python3
"""Memory U0 spends on idle gRPC connections: each client sends the HTTP/2 preface and SETTINGS
and then nothing, as the finding's attacker did. For each binary given (default: the release
build), starts U0 on a fresh SQLite file, opens N such connections, and prints U0's resident memory
before, while it holds them, and after they are gone.

Usage: bench/idle_connections.py [-n 5000] [--args '...'] BINARY [BINARY ...]
(`cargo build --release -p kestrel-cli` first; an older binary given beside it is the "before").
"""
import argparse, os, re, socket, subprocess, tempfile, time

PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + b"\x00\x00\x00\x04\x00\x00\x00\x00\x00"


def rss_mib(pid):
    with open(f"/proc/{pid}/status") as f:
        kib = int(re.search(r"VmRSS:\s+(\d+)", f.read()).group(1))
    return kib / 1024


def open_files(pid):
    return len(os.listdir(f"/proc/{pid}/fd"))


def measure(binary, n, extra):
    d = tempfile.mkdtemp()
    u0 = subprocess.Popen(
        [binary, "serve", "--db", f"{d}/k.db", "--http", "127.0.0.1:0", "--grpc", "127.0.0.1:0", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    line = u0.stdout.readline()
    grpc = re.search(r"grpc=(\S+)", line).group(1)
    host, port = grpc.rsplit(":", 1)
    time.sleep(1)
    base_files, before = open_files(u0.pid), rss_mib(u0.pid)
    socks = []
    for _ in range(n):
        s = socket.create_connection((host, int(port)))
        s.sendall(PREFACE)
        socks.append(s)
    # U0 accepts from the backlog at its own pace: wait (up to 5 s) until it holds them.
    for _ in range(250):
        if open_files(u0.pid) - base_files >= n:
            break
        time.sleep(0.02)
    held_files, held = open_files(u0.pid) - base_files, rss_mib(u0.pid)
    # A new U0 closes them itself within --authenticate-within-ms; an old one only when we do.
    deadline = time.time() + 30
    closed_by_u0 = 0
    for s in socks:
        s.settimeout(max(0.01, deadline - time.time()))
        try:
            while s.recv(4096):
                pass
            closed_by_u0 += 1
        except OSError:
            pass
        s.close()
    time.sleep(3)
    after = rss_mib(u0.pid)
    u0.terminate()
    u0.wait()
    per = (held - before) * 1024 / max(1, held_files)
    print(f"{binary} {' '.join(extra)}: {n} opened, {held_files} held at once, {closed_by_u0} closed by U0 "
          f"within 30 s; RSS {before:.0f} MiB before, {held:.0f} MiB held ({per:.1f} KiB a held "
          f"connection), {after:.0f} MiB 3 s after they were gone")


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("-n", type=int, default=5000, help="connections to open")
    p.add_argument("--args", default="", help="extra arguments to kestrel serve, for every binary")
    p.add_argument("binaries", nargs="*", default=["target/release/kestrel"])
    a = p.parse_args()
    for b in a.binaries:
        measure(b, a.n, a.args.split())
