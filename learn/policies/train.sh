#!/usr/bin/env bash
# Trains the shipped policies and lays them out here: <algo>-<scenario>.safetensors (the actors,
# or IQL's Q-networks, or Centralized-DDPG's joint actor) and, for MADDPG-Fine, whose curves are
# figures 4-6, <algo>-<scenario>.metrics.jsonl (the run's per-episode curve, cut to those metrics
# and the mission's coverage).
# Usage: learn/policies/train.sh [algo ...]   (default: maddpg iql cddpg; every scale)
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release -p kestrel-cli
kestrel=target/release/kestrel
here=learn/policies
algos="${*:-maddpg iql cddpg}"
for algo in $algos; do
  for scenario in small medium paper-default; do
    run=out/train/$algo-$scenario-seed1
    # Paper settings (2000 episodes, γ 0.95, lr 1e-4 / 1e-3, ε 0.2 decaying to 0) after 50
    # Greedy-Fine demonstration episodes (docs/model.md, "Learning").
    "$kestrel" train --algo "$algo" --scenario "$scenario" --seed 1 --demo-episodes 50 --out "$run" --quiet
    cp "$run/policy.safetensors" "$here/$algo-$scenario.safetensors"
    [ "$algo" = maddpg ] || continue
    python3 - "$run/metrics.jsonl" "$here/$algo-$scenario.metrics.jsonl" <<'PY'
import json, sys
keep = {"charts/episodic_return", "losses/actor_loss", "losses/critic_loss", "mission/coverage", "mission/completed"}
with open(sys.argv[1]) as src, open(sys.argv[2], "w") as dst:
    for line in src:
        r = json.loads(line)
        r["metrics"] = [[k, round(v, 5)] for k, v in r["metrics"] if k in keep and v is not None]
        dst.write(json.dumps(r, separators=(",", ":")) + "\n")
PY
  done
done
