#!/usr/bin/env bash
# The dashboard's polling cost: U0 flying a paper-default mission (3 workers, lockstep, 600 ms a
# step so it lasts the run) and a MADDPG training job, measured with no page open and with one
# headless Chromium page on each view (bench/dashboard_polling.py).
# Usage: bench/dashboard_polling.sh [SECONDS per case, default 30]   (needs chromium and the e2e venv:
# run the e2e suite once, or pip install -r tests/python/requirements.txt into target/e2e-venv)
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/u0.sh
viewer=$($k token create --db "$dir/kestrel.db" --role viewer --name dashboard)
start_u0 --step-interval-ms 600
for w in 1 2 3; do $k worker --server "http://$grpc" --uavs 3 --name "w$w" 2> "$dir/worker$w.log" & done
id=$($k mission submit --http "http://$http" --preset paper-default --seed 1000 --lockstep)
job=$($k job submit --http "http://$http" --kind train --algo maddpg --scenario paper-default --episodes 100000)
sleep 3
echo "U0 pid $u0, mission $id, job $job; $(nproc) cores: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
target/e2e-venv/bin/python bench/dashboard_polling.py "http://$http" "$viewer" "$id" "$job" "$u0" "${1:-30}"
$k mission status --http "http://$http" "$id" | grep -E '"status"|"step"'
