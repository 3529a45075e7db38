"""Reference for the environment-throughput benchmark: PettingZoo/MPE2 simple_spread_v3
(N=3, continuous actions, max_cycles=25) stepped with uniform-random actions on one core.
Prints agent-steps per second. Requires `pip install mpe2==1.1.1`."""

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from mpe2 import simple_spread_v3  # noqa: E402


def main(seconds: float = 5.0) -> None:
    env = simple_spread_v3.parallel_env(N=3, local_ratio=0.5, max_cycles=25, continuous_actions=True)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    agent_steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        actions = {a: rng.random(env.action_space(a).shape, dtype=np.float32) for a in env.agents}
        _, _, term, trunc, _ = env.step(actions)
        agent_steps += len(actions)
        if not env.agents or all(term.values()) or all(trunc.values()):
            env.reset()
    elapsed = time.perf_counter() - start
    print(f"mpe2 simple_spread_v3: {agent_steps / elapsed:.0f} agent-steps/s over {elapsed:.1f} s")


if __name__ == "__main__":
    main()
