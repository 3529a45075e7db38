# Sourced by the bench scripts: builds the release binary, mints an operator and a worker token in a
# throwaway folder's SQLite file (or in the PostgreSQL database DB=postgres://... names, emptied
# first), and starts U0 on it with the arguments given (`start_u0 ARGS...`), setting $k (the
# binary), $dir, $db, $u0 (its pid), $http and $grpc (where it listens).
cargo build --release -q -p kestrel-cli
k=target/release/kestrel
dir=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$dir"' EXIT
db="${DB:-$dir/kestrel.db}"
if [[ "$db" == postgres* ]]; then
  psql "$db" -qc "DROP SCHEMA public CASCADE; CREATE SCHEMA public"
fi
export KESTREL_TOKEN=$($k token create --db "$db" --role operator --name bench)
export KESTREL_WORKER_TOKEN=$($k token create --db "$db" --role worker --name bench)

start_u0() {
  $k serve --db "$db" --http 127.0.0.1:0 --grpc 127.0.0.1:0 "$@" > "$dir/listening" 2> "$dir/server.log" &
  u0=$!
  for _ in $(seq 100); do grep -q listening "$dir/listening" 2>/dev/null && break; sleep 0.1; done
  http=$(sed -n 's/.*http=\([^ ]*\).*/\1/p' "$dir/listening")
  grpc=$(sed -n 's/.*grpc=\([^ ]*\).*/\1/p' "$dir/listening")
}
