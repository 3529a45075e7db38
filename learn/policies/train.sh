#!/usr/bin/env bash
# Trains the shipped policies and lays them out here: <algo>-<scenario>.safetensors (the actors,
# or IQL's Q-networks, or Centralized-DDPG's joint actor) and <algo>-<scenario>.metrics.jsonl
# (the run's per-episode curve, cut by cut_metrics.py to what `kestrel report` draws).
# Usage: learn/policies/train.sh [algo ...]   (default: maddpg iql cddpg mappo; every scale)
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release -p kestrel-cli
kestrel=target/release/kestrel
here=learn/policies
algos="${*:-maddpg iql cddpg mappo}"
for algo in $algos; do
  for scenario in small medium paper-default; do
    run=out/train/$algo-$scenario-seed1
    # 2000 episodes, γ 0.95, lr 1e-4 / 1e-3 (the paper's), after 50 Greedy-Coop demonstration
    # episodes, as a residual on Greedy-Coop; the policy kept is the one that flew the validation
    # missions best (checked when the demonstrations end, then every 50 episodes).
    # MAPPO learns on-policy and takes no demonstrations: its first policy, the rule itself, is
    # validated before its first batch. docs/model.md, "Learning", "Residual learning" and
    # "MAPPO", give every setting and its reason.
    # A fresh run: a finished one left in the folder would be resumed at its end, retraining nothing.
    rm -rf "$run"
    demos=50
    if [ "$algo" = mappo ]; then demos=0; fi
    "$kestrel" train --algo "$algo" --scenario "$scenario" --seed 1 --demo-episodes "$demos" --residual --out "$run" --quiet
    cp "$run/policy.safetensors" "$here/$algo-$scenario.safetensors"
    python3 "$here/cut_metrics.py" "$run/metrics.jsonl" "$here/$algo-$scenario.metrics.jsonl"
  done
done
