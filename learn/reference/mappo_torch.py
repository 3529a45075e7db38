"""The reference: MAPPO in PyTorch (Yu et al., NeurIPS 2022) in the setting of the paper's MPE
runs, the algorithm learn/src/mappo.rs implements, written independently on PyTorch and mpe2:

- one actor shared by every agent (2x64 ReLU MLP on the agent's observation, categorical over 5
  actions, output layer zeroed), one centralised critic (2x64 on the concatenated observations,
  a value per agent, each agent keeping its own PettingZoo reward);
- 128 whole episodes of 25 steps per update, GAE (gamma 0.99, lambda 0.95) bootstrapping the
  truncated last step from V(next);
- value normalisation (MAPPO's ValueNorm, beta 0.99999), advantages normalised over the batch;
- 10 epochs of one minibatch: clipped surrogate (0.2) with entropy 0.01, then the critic on the
  larger of the clipped and unclipped Huber losses (delta 10); Adam lr 7e-4 for both, gradient-norm
  clip 10.

    python mappo_torch.py [--steps 1000000] [--seed 1]

trains on simple_spread_v3 (N=3, local_ratio 0.5, max_cycles 25, continuous actions fed the
sampled one-hot, which is MPE's discrete action) and prints the wall time and the mean team-sum
return of 100 evaluation episodes with the policy's mode.

Needs torch and mpe2 (learn/reference/requirements.txt).
"""

import argparse
import json
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

BETA = 0.99999


def mlp(inp, out, hidden=64):
    return nn.Sequential(nn.Linear(inp, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, out))


class ValueNorm:
    def __init__(self):
        self.mean = self.mean_sq = self.debias = 0.0

    def update(self, x):
        self.mean = BETA * self.mean + (1 - BETA) * float(x.mean())
        self.mean_sq = BETA * self.mean_sq + (1 - BETA) * float((x ** 2).mean())
        self.debias = BETA * self.debias + (1 - BETA)

    def moments(self):
        if self.debias <= 0:
            return 0.0, 1.0
        d = max(self.debias, 1e-5)
        m = self.mean / d
        return m, max(self.mean_sq / d - m * m, 1e-2) ** 0.5

    def normalize(self, x):
        m, s = self.moments()
        return (x - m) / s

    def denormalize(self, x):
        m, s = self.moments()
        return x * s + m


def main(args):
    from mpe2 import simple_spread_v3

    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    env = simple_spread_v3.parallel_env(N=3, local_ratio=0.5, max_cycles=25, continuous_actions=True)
    obs, _ = env.reset(seed=args.seed)
    agents = env.agents
    n, od, ad = len(agents), env.observation_space(agents[0]).shape[0], 5
    actor, critic = mlp(od, ad), mlp(n * od, n)
    with torch.no_grad():
        actor[-1].weight.zero_()
        actor[-1].bias.zero_()
    a_opt = torch.optim.Adam(actor.parameters(), lr=7e-4)
    c_opt = torch.optim.Adam(critic.parameters(), lr=7e-4)
    vnorm = ValueNorm()
    episodes = args.steps // 25
    start = time.perf_counter()
    done_eps = 0
    envs = [simple_spread_v3.parallel_env(N=3, local_ratio=0.5, max_cycles=25, continuous_actions=True)
            for _ in range(128)]
    while done_eps < episodes:
        # 128 environments side by side, as MAPPO's rollout threads: one forward for every agent
        # of every environment per step; the batch is then laid out episode after episode.
        m = min(128, episodes - done_eps)
        obs_m = [e.reset(seed=int(rng.integers(1 << 31)))[0] for e in envs[:m]]
        per_env = [[] for _ in range(m)]
        for _t in range(25):
            o = torch.as_tensor(np.array([[ob[a] for a in agents] for ob in obs_m]), dtype=torch.float32)
            with torch.no_grad():
                dist = torch.distributions.Categorical(logits=actor(o))
                k = dist.sample()
                logp = dist.log_prob(k)
                v = critic(o.reshape(m, -1))
            onehot = F.one_hot(k, ad).float().numpy()
            nexts, ends = [], []
            for j, e in enumerate(envs[:m]):
                nxt, rew, term, trunc, _ = e.step({a: onehot[j, i] for i, a in enumerate(agents)})
                r = np.array([rew[a] for a in agents], np.float32)
                end = any(term[a] or trunc[a] for a in agents)
                if end and any(term[a] for a in agents):
                    raise RuntimeError("simple_spread never ends terminally")
                per_env[j].append([o[j], k[j], logp[j], v[j], r, None])
                nexts.append(nxt)
                ends.append(end)
            if all(ends):
                no = torch.as_tensor(np.array([[nx[a] for a in agents] for nx in nexts]), dtype=torch.float32)
                with torch.no_grad():
                    last = vnorm.denormalize(critic(no.reshape(m, -1)).numpy().astype(np.float64))
                for j in range(m):
                    per_env[j][-1][5] = last[j]
                break
            obs_m = nexts
        else:
            raise RuntimeError("an episode ran past max_cycles")
        B = [row for rows in per_env for row in rows]
        done_eps += m
        T = len(B)
        O = torch.stack([b[0] for b in B])  # [T, n, od]
        K = torch.stack([b[1] for b in B])  # [T, n]
        LP = torch.stack([b[2] for b in B])
        V = torch.stack([b[3] for b in B])  # normalised
        R = np.stack([b[4] for b in B]).astype(np.float64)
        Vd = vnorm.denormalize(V.numpy().astype(np.float64))
        adv = np.zeros((T, n))
        gae = np.zeros(n)
        for t in reversed(range(T)):
            if B[t][5] is not None:
                nxt_v, cont = B[t][5], 0.0
            else:
                nxt_v, cont = Vd[t + 1], 1.0
            delta = R[t] + 0.99 * nxt_v - Vd[t]
            gae = delta + 0.99 * 0.95 * cont * gae
            adv[t] = gae
        ret = adv + Vd
        vnorm.update(ret)
        adv = (adv - adv.mean()) / (adv.std() + 1e-5)
        A = torch.as_tensor(adv, dtype=torch.float32).reshape(-1)
        RET = torch.as_tensor(vnorm.normalize(ret), dtype=torch.float32)
        for _ in range(10):
            dist = torch.distributions.Categorical(logits=actor(O.reshape(-1, od)))
            logp = dist.log_prob(K.reshape(-1))
            ratio = torch.exp(logp - LP.reshape(-1))
            surr = torch.min(ratio * A, ratio.clamp(0.8, 1.2) * A)
            a_loss = -surr.mean() - 0.01 * dist.entropy().mean()
            a_opt.zero_grad()
            a_loss.backward()
            nn.utils.clip_grad_norm_(actor.parameters(), 10.0)
            a_opt.step()
            v = critic(O.reshape(T, -1))
            v_clip = V + (v - V).clamp(-0.2, 0.2)
            c_loss = torch.max(F.huber_loss(v, RET, reduction="none", delta=10.0),
                               F.huber_loss(v_clip, RET, reduction="none", delta=10.0)).mean()
            c_opt.zero_grad()
            c_loss.backward()
            nn.utils.clip_grad_norm_(critic.parameters(), 10.0)
            c_opt.step()
    wall = time.perf_counter() - start
    total = 0.0
    for e in range(100):
        obs, _ = env.reset(seed=10_000 + e)
        while env.agents:
            o = torch.as_tensor(np.array([obs[a] for a in agents]), dtype=torch.float32)
            with torch.no_grad():
                k = actor(o).argmax(-1)
            onehot = F.one_hot(k, ad).float().numpy()
            obs, rew, term, trunc, _ = env.step({a: onehot[i] for i, a in enumerate(agents)})
            total += sum(rew.values())
    print(json.dumps({"steps": episodes * 25, "seed": args.seed, "wall_s": round(wall, 1),
                      "eval_return": round(total / 100, 2)}))


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=1_000_000)
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    torch.set_num_threads(1)
    main(a)
