#!/usr/bin/env bash
# MADDPG on simple_spread, ours against the reference PyTorch MADDPG, same machine, one after the
# other: 750,000 environment steps each, then the team-sum return of 100 evaluation episodes.
# Needs a Python with torch and mpe2 (learn/reference/requirements.txt) as $PYTHON.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
cargo build --release -q -p kestrel-cli
out=$(mktemp -d)
echo "== kestrel train --algo maddpg --scenario simple_spread --seed 1"
/usr/bin/time -f "kestrel wall %e s" ./target/release/kestrel train --algo maddpg --scenario simple_spread --seed 1 --quiet --out "$out/ours"
echo "== reference: learn/reference/maddpg_torch.py spread --steps 750000 --seed 1"
"$PYTHON" learn/reference/maddpg_torch.py spread --steps 750000 --seed 1
