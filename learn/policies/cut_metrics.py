"""Cuts a training run's metrics.jsonl to what `kestrel report` draws, for shipping beside its policy.

Usage: python3 learn/policies/cut_metrics.py RUN/metrics.jsonl learn/policies/<algo>-<scenario>.metrics.jsonl
Figures 4-6 use MADDPG-Fine's reward and losses, figures 7-10 over training every learner's mission
metrics; the validations that picked the shipped policy are kept too. Values are rounded to 4
significant digits.
"""

import json
import sys

KEEP = {
    "charts/episodic_return",
    "losses/actor_loss",
    "losses/critic_loss",
    "mission/completion_time",
    "mission/total_bandwidth",
    "mission/avg_movement_distance",
    "mission/image_quality",
    "validation/completion_time",
    "validation/completed",
    "validation/coverage",
}

with open(sys.argv[1]) as src, open(sys.argv[2], "w") as dst:
    for line in src:
        r = json.loads(line)
        r["metrics"] = [[k, float(f"{v:.4g}")] for k, v in r["metrics"] if k in KEEP and v is not None]
        dst.write(json.dumps(r, separators=(",", ":")) + "\n")
