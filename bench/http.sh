#!/usr/bin/env bash
# GET /missions/{id} under load from wrk, next to a bare route of the same server (/healthz),
# in one run. Usage: bench/http.sh  (needs wrk: apt-get install wrk)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p kestrel-cli
k=target/release/kestrel
dir=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$dir"' EXIT
$k serve --db "$dir/kestrel.db" --http 127.0.0.1:0 --grpc 127.0.0.1:0 > "$dir/listening" 2> "$dir/server.log" &
for _ in $(seq 100); do grep -q listening "$dir/listening" 2>/dev/null && break; sleep 0.1; done
http=$(sed -n 's/.*http=\([^ ]*\).*/\1/p' "$dir/listening"); grpc=$(sed -n 's/.*grpc=\([^ ]*\).*/\1/p' "$dir/listening")
$k worker --server "http://$grpc" --uavs 8 2> "$dir/worker.log" &
id=$($k mission submit --http "http://$http" --preset small --seed 1 --lockstep)
until $k mission status --http "http://$http" "$id" | grep -q '"status": "completed"'; do sleep 0.2; done
echo "== bare route: GET /healthz"
wrk -t2 -c32 -d10s --latency "http://$http/healthz" | grep -E 'Requests/sec|  99%|  50%'
echo "== GET /missions/$id (reads SQLite: mission row and detection count)"
wrk -t2 -c32 -d10s --latency "http://$http/missions/$id" | grep -E 'Requests/sec|  99%|  50%'
