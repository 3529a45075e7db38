#!/usr/bin/env bash
# MAPPO on simple_spread, ours against the reference PyTorch MAPPO (learn/reference/mappo_torch.py),
# same machine: 1,000,000 environment steps each for seeds 1-3, then the team-sum return of 100
# evaluation episodes with the policy's mode. Needs a Python with torch and mpe2
# (learn/reference/requirements.txt) as $PYTHON. SEEDS overrides the seeds.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
SEEDS=${SEEDS:-1 2 3}
cargo build --release -q -p kestrel-cli
out=$(mktemp -d)
for seed in $SEEDS; do
  echo "== kestrel train --algo mappo --scenario simple_spread --seed $seed"
  /usr/bin/time -f "kestrel wall %e s" ./target/release/kestrel train --algo mappo --scenario simple_spread \
    --seed "$seed" --quiet --out "$out/ours-$seed"
done
for seed in $SEEDS; do
  echo "== reference: learn/reference/mappo_torch.py --steps 1000000 --seed $seed"
  "$PYTHON" learn/reference/mappo_torch.py --steps 1000000 --seed "$seed"
done
