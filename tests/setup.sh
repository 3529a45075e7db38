#!/usr/bin/env bash
# What the test suite needs beyond Rust, installed when it is missing: the openssl command line
# (the TLS tests make certificates with it), promtool (Debian's prometheus package: the metrics
# test checks /metrics with it), Chromium (Debian's chromium: the dashboard test drives it
# headless) and PostgreSQL (Debian's postgresql: the store, replica and demo tests start a
# throwaway cluster with tests/postgres.sh). Python 3 with pip and the network to PyPI are
# needed too (the end-to-end suite puts its Python clients in target/e2e-venv itself).
#
#   tests/setup.sh && cargo test --workspace
#
# As root with apt-get (as on this project's CI machines) it installs what is missing; otherwise
# it says exactly what to install and exits 1. It changes nothing when everything is there.
set -euo pipefail

missing=()
command -v openssl >/dev/null 2>&1 || missing+=(openssl)
command -v promtool >/dev/null 2>&1 || missing+=(prometheus)
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
if ! command -v initdb >/dev/null 2>&1 && ! ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then
  missing+=(postgresql)
fi
command -v python3 >/dev/null 2>&1 || missing+=(python3 python3-venv)

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ] || ! command -v apt-get >/dev/null 2>&1; then
  echo "tests/setup.sh: the tests need these Debian packages: ${missing[*]}" >&2
  echo "install them (as root: apt-get install -y --no-install-recommends ${missing[*]}) and run it again" >&2
  exit 1
fi
echo "tests/setup.sh: installing ${missing[*]}" >&2
install() { DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "$@" >/dev/null; }
# The package lists may be stale on a fresh machine: update them once if the first try fails.
install "${missing[@]}" || { apt-get update >/dev/null && install "${missing[@]}"; }
