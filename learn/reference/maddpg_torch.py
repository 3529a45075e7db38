"""The reference: MADDPG in PyTorch with the original hyperparameters (Lowe et al. 2017,
openai/maddpg): 2x64 ReLU MLPs, Adam lr 1e-2 for actors and critics, batch 1024, one update
every 100 environment steps once 1024 * 25 transitions are stored, tau 0.01, gradient-norm
clip 0.5, gamma 0.95, Gumbel-softmax actions with a 1e-3 penalty on the logits.

Two modes:

  python maddpg_torch.py spread [--steps 750000] [--seed 1]
      trains on PettingZoo/MPE2 simple_spread_v3 (N=3, local_ratio 0.5, max_cycles 25,
      continuous actions: the relaxed one-hot is the action in [0, 1]^5) and prints the wall
      time and the mean team-sum return of 100 evaluation episodes (softmax actions, no noise).

  python maddpg_torch.py update --agents 7 --obs 61 --act 9 [--iters 50]
      times one update of all agents (critics then actors then target updates) at batch 1024
      on random data, the same networks Kestrel trains on paper-default; prints the median ms.

Needs torch and mpe2 (learn/reference/requirements.txt).
"""

import argparse
import json
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F


def mlp(inp, out, hidden=64):
    return nn.Sequential(nn.Linear(inp, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, out))


def gumbel_softmax(logits):
    u = torch.rand_like(logits).clamp_(1e-10, 1.0)
    return F.softmax(logits - torch.log(-torch.log(u)), dim=-1)


class Maddpg:
    def __init__(self, n, obs_dim, act_dim, lr=1e-2, gamma=0.95, tau=0.01, clip=0.5):
        self.n, self.obs_dim, self.act_dim = n, obs_dim, act_dim
        self.gamma, self.tau, self.clip = gamma, tau, clip
        self.actors = [mlp(obs_dim, act_dim) for _ in range(n)]
        self.critics = [mlp(n * (obs_dim + act_dim), 1) for _ in range(n)]
        self.t_actors = [mlp(obs_dim, act_dim) for _ in range(n)]
        self.t_critics = [mlp(n * (obs_dim + act_dim), 1) for _ in range(n)]
        for t, s in zip(self.t_actors + self.t_critics, self.actors + self.critics):
            t.load_state_dict(s.state_dict())
        self.a_opt = [torch.optim.Adam(a.parameters(), lr=lr) for a in self.actors]
        self.c_opt = [torch.optim.Adam(c.parameters(), lr=lr) for c in self.critics]

    @torch.no_grad()
    def act(self, obs, explore):
        out = []
        for i, a in enumerate(self.actors):
            logits = a(torch.as_tensor(obs[i], dtype=torch.float32))
            out.append((gumbel_softmax(logits) if explore else F.softmax(logits, -1)).numpy())
        return out

    def update(self, obs, act, rew, next_obs, done):
        """obs/next_obs: [n][B, obs_dim], act: [n][B, act_dim], rew: [n][B], done: [B]."""
        with torch.no_grad():
            next_act = [gumbel_softmax(self.t_actors[j](next_obs[j])) for j in range(self.n)]
            next_in = torch.cat(next_obs + next_act, 1)
        joint_in = torch.cat(obs + act, 1)
        for i in range(self.n):
            with torch.no_grad():
                y = rew[i].unsqueeze(1) + self.gamma * (1 - done.unsqueeze(1)) * self.t_critics[i](next_in)
            q = self.critics[i](joint_in)
            c_loss = F.mse_loss(q, y)
            self.c_opt[i].zero_grad()
            c_loss.backward()
            nn.utils.clip_grad_norm_(self.critics[i].parameters(), self.clip)
            self.c_opt[i].step()
            logits = self.actors[i](obs[i])
            acts = list(act)
            acts[i] = gumbel_softmax(logits)
            a_loss = -self.critics[i](torch.cat(obs + acts, 1)).mean() + 1e-3 * (logits ** 2).mean()
            self.a_opt[i].zero_grad()
            a_loss.backward()
            nn.utils.clip_grad_norm_(self.actors[i].parameters(), self.clip)
            self.a_opt[i].step()
        with torch.no_grad():
            for t, s in zip(self.t_actors + self.t_critics, self.actors + self.critics):
                for tp, sp in zip(t.parameters(), s.parameters()):
                    tp.mul_(1 - self.tau).add_(self.tau * sp)


def spread(args):
    from mpe2 import simple_spread_v3

    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    env = simple_spread_v3.parallel_env(N=3, local_ratio=0.5, max_cycles=25, continuous_actions=True)
    obs, _ = env.reset(seed=args.seed)
    agents = env.agents
    n, od, ad = len(agents), env.observation_space(agents[0]).shape[0], 5
    learner = Maddpg(n, od, ad)
    cap, size, ptr = 1_000_000, 0, 0
    B_obs = np.zeros((cap, n, od), np.float32)
    B_act = np.zeros((cap, n, ad), np.float32)
    B_rew = np.zeros((cap, n), np.float32)
    B_next = np.zeros((cap, n, od), np.float32)
    B_done = np.zeros(cap, np.float32)
    start = time.perf_counter()
    episode = 0
    for step in range(1, args.steps + 1):
        o = [obs[a] for a in agents]
        acts = learner.act(o, True)
        nxt, rew, term, trunc, _ = env.step({a: acts[i] for i, a in enumerate(agents)})
        B_obs[ptr], B_act[ptr] = np.array(o), np.array(acts)
        B_rew[ptr] = [rew[a] for a in agents]
        B_next[ptr] = [nxt[a] for a in agents]
        B_done[ptr] = float(any(term[a] for a in agents))
        ptr, size = (ptr + 1) % cap, min(size + 1, cap)
        obs = nxt
        if any(term[a] or trunc[a] for a in agents):
            episode += 1
            obs, _ = env.reset(seed=int(rng.integers(1 << 31)))
        if size >= 1024 * 25 and step % 100 == 0:
            idx = rng.integers(0, size, 1024)
            t = lambda x: torch.as_tensor(x[idx])
            ob, ac, nx = t(B_obs), t(B_act), t(B_next)
            learner.update([ob[:, i] for i in range(n)], [ac[:, i] for i in range(n)],
                           [t(B_rew)[:, i] for i in range(n)], [nx[:, i] for i in range(n)], t(B_done))
    wall = time.perf_counter() - start
    total = 0.0
    for e in range(100):
        obs, _ = env.reset(seed=10_000 + e)
        while env.agents:
            acts = learner.act([obs[a] for a in agents], False)
            obs, rew, term, trunc, _ = env.step({a: acts[i] for i, a in enumerate(agents)})
            total += sum(rew.values())
    print(json.dumps({"steps": args.steps, "wall_s": round(wall, 1), "eval_return": round(total / 100, 2)}))


def update_bench(args):
    torch.manual_seed(0)
    n, od, ad, b = args.agents, args.obs, args.act, 1024
    learner = Maddpg(n, od, ad, lr=1e-3)
    obs = [torch.randn(b, od) for _ in range(n)]
    act = [F.softmax(torch.randn(b, ad), -1) for _ in range(n)]
    rew = [torch.randn(b) for _ in range(n)]
    nxt = [torch.randn(b, od) for _ in range(n)]
    done = torch.zeros(b)
    times = []
    for k in range(args.iters + 5):
        t = time.perf_counter()
        learner.update(obs, act, rew, nxt, done)
        if k >= 5:
            times.append((time.perf_counter() - t) * 1e3)
    times.sort()
    print(json.dumps({"agents": n, "obs": od, "act": ad, "batch": b, "threads": torch.get_num_threads(),
                      "median_ms": round(times[len(times) // 2], 3)}))


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="mode", required=True)
    s = sub.add_parser("spread")
    s.add_argument("--steps", type=int, default=750_000)
    s.add_argument("--seed", type=int, default=1)
    u = sub.add_parser("update")
    u.add_argument("--agents", type=int, default=7)
    u.add_argument("--obs", type=int, default=61)
    u.add_argument("--act", type=int, default=9)
    u.add_argument("--iters", type=int, default=50)
    a = p.parse_args()
    torch.set_num_threads(2)
    spread(a) if a.mode == "spread" else update_bench(a)
