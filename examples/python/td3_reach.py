#!/usr/bin/env python3
"""TD3 in PyTorch on freefloat.EnvPool: the 3-DOF fixed-base reach with random targets.

A single-file learner in the CleanRL style that brings its own algorithm to
freefloat's environments. It trains on the scenario of
configs/reach3-fixed-base-random-target.yaml (targets drawn per episode, the
§5.2.2 reward scaled by 0.01) with 3-step returns and observation
normalisation, then scores the final policy on fresh episodes it never saw
(suite seed 424242, success as spec §6: d < 0.1 m at the episode's end).

    PYTHONPATH=build/python python3 examples/python/td3_reach.py            # ~10 min on 2 cores
    PYTHONPATH=build/python python3 examples/python/td3_reach.py --env-steps 50000 --eval-episodes 20

Progress goes to stderr; the last line on stdout is one JSON object with the
result (success_rate, env_steps, updates, seconds). docs/python.md records
measured runs.
"""

from __future__ import annotations

import os

# One thread per library: the networks are small, and idle BLAS/OpenMP
# threads spinning beside the learner cost more than they bring.
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse
import collections
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

import freefloat

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_CONFIG = ROOT / "configs" / "reach3-fixed-base-random-target.yaml"


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default=str(DEFAULT_CONFIG), help="training config whose scenario is trained")
    p.add_argument("--env-steps", type=int, default=200_000, help="env steps to collect (all envs)")
    p.add_argument("--envs", type=int, default=8, help="environments in the pool")
    p.add_argument("--threads", type=int, default=1, help="pool threads")
    p.add_argument("--torch-threads", type=int, default=1, help="torch intra-op threads")
    p.add_argument("--updates-per-env-step", type=float, default=1.0)
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--hidden", type=int, default=128)
    p.add_argument("--n-step", type=int, default=3)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--tau", type=float, default=0.005)
    p.add_argument("--actor-lr", type=float, default=3e-4)
    p.add_argument("--critic-lr", type=float, default=1e-3)
    p.add_argument("--noise", type=float, default=0.2, help="exploration sigma (action units)")
    p.add_argument("--random-steps", type=int, default=2000, help="uniform random actions first")
    p.add_argument("--replay", type=int, default=50_000, help="replay capacity (spec §6: 50 000)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--eval-episodes", type=int, default=100)
    p.add_argument("--eval-seed", type=int, default=424242)
    p.add_argument("--save", default="", help="write the actor's state_dict here (torch.save)")
    return p.parse_args()


class RunningNorm:
    """Observation standardisation from every observation seen (Welford, batched)."""

    def __init__(self, size: int, clip: float = 5.0, min_std: float = 1e-4) -> None:
        self.mean = np.zeros(size)
        self.m2 = np.zeros(size)
        self.count = 1e-4
        self.clip = clip
        self.min_std = min_std  # constant inputs (a fixed base, a fixed attitude) stay finite

    def update(self, batch: np.ndarray) -> None:
        n = batch.shape[0]
        mean = batch.mean(axis=0)
        delta = mean - self.mean
        total = self.count + n
        self.mean += delta * n / total
        self.m2 += batch.var(axis=0) * n + delta**2 * self.count * n / total
        self.count = total

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        std = np.maximum(np.sqrt(self.m2 / self.count), self.min_std)
        mean_t = torch.as_tensor(self.mean, dtype=torch.float32)
        std_t = torch.as_tensor(std, dtype=torch.float32)
        return ((x - mean_t) / std_t).clamp(-self.clip, self.clip)


FINAL_LAYER_INIT = 3e-3  # last layers start near zero (Lillicrap et al.), as freefloat's learner


class Actor(torch.nn.Module):
    def __init__(self, obs: int, act: int, hidden: int) -> None:
        super().__init__()
        self.net = torch.nn.Sequential(
            torch.nn.Linear(obs, hidden), torch.nn.ReLU(),
            torch.nn.Linear(hidden, hidden), torch.nn.ReLU(),
            torch.nn.Linear(hidden, act), torch.nn.Tanh())
        last = self.net[4]
        torch.nn.init.uniform_(last.weight, -FINAL_LAYER_INIT, FINAL_LAYER_INIT)
        torch.nn.init.uniform_(last.bias, -FINAL_LAYER_INIT, FINAL_LAYER_INIT)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class TwinCritic(torch.nn.Module):
    """TD3's two Q networks evaluated as one batched product (half the small-op overhead)."""

    def __init__(self, inputs: int, hidden: int) -> None:
        super().__init__()
        sizes = [inputs, hidden, hidden, 1]
        self.weights = torch.nn.ParameterList()
        self.biases = torch.nn.ParameterList()
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
            bound = FINAL_LAYER_INIT if fan_out == 1 else 1.0 / np.sqrt(fan_in)
            self.weights.append(torch.nn.Parameter(torch.empty(2, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(torch.nn.Parameter(torch.empty(2, 1, fan_out).uniform_(-bound, bound)))

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        h = torch.cat([obs, act], dim=1).expand(2, -1, -1)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(b, h, w)
            if i < last:
                h = F.relu(h)
        return h.squeeze(-1)  # (2, batch)


class Replay:
    def __init__(self, capacity: int, obs: int, act: int) -> None:
        self.obs = np.zeros((capacity, obs), np.float32)
        self.next_obs = np.zeros((capacity, obs), np.float32)
        self.act = np.zeros((capacity, act), np.float32)
        self.ret = np.zeros(capacity, np.float32)
        self.discount = np.zeros(capacity, np.float32)  # gamma^k, 0 after a termination
        self.capacity, self.size, self.at = capacity, 0, 0

    def add(self, obs, act, ret, next_obs, discount) -> None:
        i = self.at
        self.obs[i], self.act[i], self.ret[i], self.next_obs[i], self.discount[i] = obs, act, ret, next_obs, discount
        self.at = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, rng: np.random.Generator, n: int):
        idx = rng.integers(0, self.size, n)
        return (torch.from_numpy(self.obs[idx]), torch.from_numpy(self.act[idx]),
                torch.from_numpy(self.ret[idx]), torch.from_numpy(self.next_obs[idx]),
                torch.from_numpy(self.discount[idx]))


class NStep:
    """Per-env n-step returns; a finished episode flushes its shorter tails."""

    def __init__(self, envs: int, n: int, gamma: float, replay: Replay) -> None:
        self.queues = [collections.deque() for _ in range(envs)]
        self.n, self.gamma, self.replay = n, gamma, replay

    def _emit(self, q, next_obs, terminal: bool) -> None:
        ret = sum(self.gamma**k * r for k, (_, _, r) in enumerate(q))
        obs, act, _ = q[0]
        discount = 0.0 if terminal else self.gamma ** len(q)
        self.replay.add(obs, act, ret, next_obs, discount)
        q.popleft()

    def add(self, i: int, obs, act, reward: float, next_obs, terminated: bool, truncated: bool) -> None:
        q = self.queues[i]
        q.append((obs, act, reward))
        if terminated or truncated:
            while q:
                self._emit(q, next_obs, terminated)
        elif len(q) == self.n:
            self._emit(q, next_obs, False)


def evaluate(actor: Actor, norm: RunningNorm, config: str, episodes: int, seed: int) -> dict:
    env = freefloat.make(config=config, evaluation=True)
    successes, final_d = 0, []
    with torch.no_grad():
        for i in range(episodes):
            obs, _ = env.reset(options={"episode_seed": freefloat.derive_seed(seed, i)})
            done = False
            while not done:
                action = actor(norm(torch.from_numpy(obs)[None]))[0].numpy()
                obs, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
            successes += bool(info["success"])
            final_d.append(info["d"])
    return {"success_rate": successes / episodes, "final_d_mean": float(np.mean(final_d))}


def main() -> int:
    args = parse_args()
    torch.set_num_threads(args.torch_threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    pool = freefloat.EnvPool(config=args.config, num_envs=args.envs, threads=args.threads, seed=args.seed)
    obs_size, act_size = pool.single_observation_space.shape[0], pool.single_action_space.shape[0]
    actor, critic = Actor(obs_size, act_size, args.hidden), TwinCritic(obs_size + act_size, args.hidden)
    actor_target, critic_target = Actor(obs_size, act_size, args.hidden), TwinCritic(obs_size + act_size, args.hidden)
    actor_target.load_state_dict(actor.state_dict())
    critic_target.load_state_dict(critic.state_dict())
    actor_opt = torch.optim.Adam(actor.parameters(), lr=args.actor_lr)
    critic_opt = torch.optim.Adam(critic.parameters(), lr=args.critic_lr)
    replay = Replay(args.replay, obs_size, act_size)
    nstep = NStep(args.envs, args.n_step, args.gamma, replay)
    norm = RunningNorm(obs_size)

    obs, _ = pool.reset()
    norm.update(obs)
    env_steps, updates, owed, episodes, recent = 0, 0, 0.0, 0, collections.deque(maxlen=100)
    start = last_report = time.time()
    while env_steps < args.env_steps:
        if env_steps < args.random_steps:
            actions = rng.uniform(-1, 1, (args.envs, act_size)).astype(np.float32)
        else:
            with torch.no_grad():
                actions = actor(norm(torch.from_numpy(obs))).numpy()
            actions = np.clip(actions + rng.normal(0, args.noise, actions.shape), -1, 1).astype(np.float32)
        next_obs, rewards, terminated, truncated, infos = pool.step(actions)
        final = infos["final_observation"]
        for i in range(args.envs):
            nstep.add(i, obs[i], actions[i], float(rewards[i]), final[i], bool(terminated[i]), bool(truncated[i]))
            if terminated[i] or truncated[i]:
                episodes += 1
                recent.append(bool(infos["success"][i]))
        norm.update(next_obs)
        obs = next_obs
        env_steps += args.envs
        if env_steps < args.random_steps:
            continue
        owed += args.envs * args.updates_per_env_step
        while owed >= 1.0:
            owed -= 1.0
            updates += 1
            o, a, ret, o2, discount = replay.sample(rng, args.batch)
            o, o2 = norm(o), norm(o2)
            with torch.no_grad():
                smoothing = (torch.randn_like(a) * 0.2).clamp(-0.5, 0.5)
                a2 = (actor_target(o2) + smoothing).clamp(-1, 1)
                target = ret + discount * critic_target(o2, a2).min(dim=0).values
            q = critic(o, a)
            critic_loss = ((q - target) ** 2).mean()
            critic_opt.zero_grad()
            critic_loss.backward()
            critic_opt.step()
            if updates % 2 == 0:  # TD3's delayed actor and target updates
                actor_loss = -critic(o, actor(o))[0].mean()
                actor_opt.zero_grad()
                actor_loss.backward()
                actor_opt.step()
                with torch.no_grad():
                    for net, tgt in ((actor, actor_target), (critic, critic_target)):
                        for p, tp in zip(net.parameters(), tgt.parameters()):
                            tp.mul_(1 - args.tau).add_(p, alpha=args.tau)
        if time.time() - last_report > 10:
            last_report = time.time()
            rate = f"{100 * np.mean(recent):.0f} %" if recent else "-"
            print(f"[td3] {last_report - start:5.0f} s  env steps {env_steps}  updates {updates}  "
                  f"episodes {episodes}  success (last 100) {rate}", file=sys.stderr, flush=True)
    train_seconds = time.time() - start
    result = evaluate(actor, norm, args.config, args.eval_episodes, args.eval_seed)
    if args.save:
        torch.save({"actor": actor.state_dict(), "obs_mean": norm.mean, "obs_m2": norm.m2,
                    "obs_count": norm.count}, args.save)
    result.update(example="td3_reach", env_steps=env_steps, updates=updates, episodes=episodes,
                  train_seconds=round(train_seconds, 1), seed=args.seed,
                  eval_episodes=args.eval_episodes, eval_seed=args.eval_seed)
    print(f"[td3] final policy: {100 * result['success_rate']:.0f} % success on {args.eval_episodes} "
          f"fresh episodes (suite seed {args.eval_seed})", file=sys.stderr)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
