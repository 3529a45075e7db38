#!/usr/bin/env bash
# One MADDPG update of all agents at batch 1024 (critics, actors, soft target updates), ours
# against the same networks in PyTorch on the CPU, in one run: paper-default's shapes (7 UAVs,
# 63 observations, 9 action values) and simple_spread's (3, 18, 5).
# Needs a Python with torch as $PYTHON.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
echo "== kestrel (criterion, median), one tensor thread"
RAYON_NUM_THREADS=1 cargo bench -q -p kestrel-learn --bench update 2>&1 | grep -E "maddpg update|time:"
echo "== PyTorch $("$PYTHON" -c 'import torch; print(torch.__version__)'), two threads"
"$PYTHON" learn/reference/maddpg_torch.py update --agents 7 --obs 63 --act 9
"$PYTHON" learn/reference/maddpg_torch.py update --agents 3 --obs 18 --act 5
