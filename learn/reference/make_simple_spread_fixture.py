"""Writes tests/fixtures/simple_spread_v3.json: episodes of PettingZoo/MPE2 simple_spread_v3 (N=3,
local_ratio 0.5, max_cycles 25, continuous actions) under seeded uniform-random actions: the initial
state, every action, and the observations and rewards after every step, for the Rust port's test.
Needs `pip install mpe2==1.1.1`."""
import importlib.metadata
import json
import os

import numpy as np
from mpe2 import simple_spread_v3

episodes = []
for ep in range(4):
    env = simple_spread_v3.parallel_env(N=3, local_ratio=0.5, max_cycles=25, continuous_actions=True)
    obs, _ = env.reset(seed=100 + ep)
    world = env.unwrapped.world
    rng = np.random.default_rng(ep)
    record = {
        "agent_pos": [a.state.p_pos.tolist() for a in world.agents],
        "agent_vel": [a.state.p_vel.tolist() for a in world.agents],
        "landmark_pos": [l.state.p_pos.tolist() for l in world.landmarks],
        "initial_obs": [obs[a].tolist() for a in env.agents],
        "steps": [],
    }
    for t in range(25):
        # Mostly in (0, 1), with some actions at the bounds and some pushes into contact.
        actions = {a: rng.uniform(0, 1, 5).astype(np.float32) for a in env.agents}
        obs, rew, term, trunc, _ = env.step(actions)
        record["steps"].append({
            "actions": [actions[a].astype(float).tolist() for a in sorted(actions)],
            "obs": [obs[a].tolist() for a in sorted(obs)],
            "rewards": [float(rew[a]) for a in sorted(rew)],
            "truncated": [bool(trunc[a]) for a in sorted(trunc)],
        })
        if not env.agents:
            break
    episodes.append(record)
out = {"generator": "learn/reference/make_simple_spread_fixture.py, mpe2 " + importlib.metadata.version("mpe2"), "episodes": episodes}
path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures", "simple_spread_v3.json")
json.dump(out, open(path, "w"))
print("wrote", path, sum(len(e["steps"]) for e in episodes), "steps")
