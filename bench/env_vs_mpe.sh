#!/usr/bin/env bash
# Environment throughput, Kestrel vs the Python MPE reference, in one run on one core each.
# Usage: bench/env_vs_mpe.sh   (needs `pip install mpe2==1.1.1`)
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== reference: mpe2 simple_spread_v3 (python, one core)"
taskset -c 0 python3 bench/mpe_reference.py
echo "== kestrel: paper-default, Greedy-Coop and the auction acting (criterion, one core)"
taskset -c 0 cargo bench -p kestrel-core --bench env_throughput -- --warm-up-time 2 --measurement-time 10 2>&1 \
  | grep -E 'env/|time:|thrpt:'
