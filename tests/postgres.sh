#!/usr/bin/env bash
# A throwaway PostgreSQL cluster for the tests.
#
#   tests/postgres.sh start   start it (or find it running) and print its URL on stdout:
#                             postgres://kestrel@127.0.0.1:PORT/postgres
#   tests/postgres.sh stop    stop it; no error if it is not running
#
# The cluster lives in ${CARGO_TARGET_DIR:-REPO/target}/pg (or /tmp/kestrel-pg-PORT when run as
# root and the postgres user cannot reach that), listens only on 127.0.0.1:${KESTREL_PG_PORT:-55432},
# trusts every local connection and trades durability for speed (unless KESTREL_PG_DURABLE=1).
# A data dir left by an earlier run is reused.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PORT="${KESTREL_PG_PORT:-55432}"
TARGET="${CARGO_TARGET_DIR:-$REPO/target}"
BASE="$TARGET/pg"

die() { echo "postgres.sh: $*" >&2; exit 1; }

# initdb and pg_ctl: on PATH, else from the newest /usr/lib/postgresql/*/bin.
find_bin() {
  if command -v initdb >/dev/null 2>&1 && command -v pg_ctl >/dev/null 2>&1; then
    # Through any symlink (Debian links them into /usr/local/bin), to the folder with postgres.
    BIN="$(dirname "$(readlink -f "$(command -v initdb)")")"
    return
  fi
  local d newest=""
  for d in $(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V); do
    [ -x "$d/initdb" ] && [ -x "$d/pg_ctl" ] && newest="$d"
  done
  [ -n "$newest" ] || die "no initdb/pg_ctl on PATH nor in /usr/lib/postgresql/*/bin"
  BIN="$newest"
}

# As root, the server runs as the postgres user (initdb refuses root).
AS=()
if [ "$(id -u)" -eq 0 ]; then
  if ! id -u postgres >/dev/null 2>&1; then
    useradd --system --no-create-home postgres
  fi
  AS=(runuser -u postgres --)
  # The postgres user must be able to reach the cluster's folder; if it cannot reach the target
  # folder (a home directory without o+x, say), use a folder under /tmp instead.
  mkdir -p "$TARGET"
  if ! runuser -u postgres -- test -x "$TARGET"; then
    BASE="/tmp/kestrel-pg-$PORT"
  fi
fi

DATA="$BASE/data"
SOCK="$BASE/sock"
LOG="$BASE/server.log"
URL="postgres://kestrel@127.0.0.1:$PORT/postgres"

pg() { "${AS[@]}" "$@"; }

running() {
  [ -f "$DATA/postmaster.pid" ] && pg "$BIN/pg_ctl" -D "$DATA" status >/dev/null 2>&1
}

start() {
  find_bin
  mkdir -p "$BASE" "$SOCK"
  if [ "${#AS[@]}" -gt 0 ]; then
    chown -R postgres: "$BASE"
  fi
  if running; then
    echo "$URL"
    return
  fi
  if [ ! -f "$DATA/PG_VERSION" ]; then
    rm -rf "$DATA"
    pg "$BIN/initdb" -D "$DATA" --auth=trust -U kestrel --encoding=UTF8 --no-sync >"$BASE/initdb.log" 2>&1 \
      || { cat "$BASE/initdb.log" >&2; die "initdb failed"; }
  fi
  local opts="-c listen_addresses=127.0.0.1 -p $PORT -c unix_socket_directories=$SOCK"
  # Tests trade durability for speed; KESTREL_PG_DURABLE=1 keeps PostgreSQL's defaults (fsync,
  # synchronous commit), for benchmarks against SQLite's synchronous = FULL.
  if [ "${KESTREL_PG_DURABLE:-0}" != 1 ]; then
    opts+=" -c fsync=off -c synchronous_commit=off -c full_page_writes=off"
  fi
  opts+=" -c max_connections=400 -c shared_buffers=128MB"
  if ! pg "$BIN/pg_ctl" -D "$DATA" -l "$LOG" -w -t 60 -o "$opts" start >/dev/null 2>&1; then
    tail -n 30 "$LOG" >&2 2>/dev/null || true
    die "the server did not start (log: $LOG)"
  fi
  echo "$URL"
}

stop() {
  find_bin
  if [ -d "$DATA" ] && running; then
    pg "$BIN/pg_ctl" -D "$DATA" -m fast -w stop >/dev/null
  fi
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac
