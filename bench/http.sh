#!/usr/bin/env bash
# GET /missions/{id} under load from wrk, next to a bare route of the same server (/healthz),
# in one run. Usage: [RUNNING=1] [DB=postgres://...] bench/http.sh  (needs wrk: apt-get install
# wrk); RUNNING=1 reads a mission in flight instead of a completed one; DB puts U0 on PostgreSQL,
# and then a second replica, which does not fly the mission, is measured too.
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/u0.sh
# No rate limit: the figure is U0's throughput, not one token's allowance.
start_u0 --rate-limit-per-token 0
$k worker --server "http://$grpc" --uavs 8 2> "$dir/worker.log" &
id=$($k mission submit --http "http://$http" --preset small --seed 1 --lockstep)
until $k mission status --http "http://$http" "$id" | grep -q '"status": "completed"'; do sleep 0.2; done
if [ "${RUNNING:-0}" = 1 ]; then
  # A running mission instead: with its worker gone, a lockstep mission waits at its step.
  kill %2
  id=$($k mission submit --http "http://$http" --preset small --seed 2 --lockstep)
fi
echo "== bare route: GET /healthz"
wrk -t2 -c32 -d10s --latency "http://$http/healthz" | grep -E 'Requests/sec|  99%|  50%'
echo "== GET /missions/$id (checks the bearer token, reads the mission)"
wrk -t2 -c32 -d10s --latency -H "Authorization: Bearer $KESTREL_TOKEN" "http://$http/missions/$id" | grep -E 'Requests/sec|  99%|  50%'
if [[ "$db" == postgres* ]]; then
  # A replica that does not fly the mission reads its row from PostgreSQL on every request (while
  # it runs; once ended, from memory).
  first_http=$http
  start_u0 --rate-limit-per-token 0 --replica-id bench-other
  echo "== GET /missions/$id on a second replica (the first flies it)"
  wrk -t2 -c32 -d10s --latency -H "Authorization: Bearer $KESTREL_TOKEN" "http://$http/missions/$id" | grep -E 'Requests/sec|  99%|  50%'
  http=$first_http
fi
