#!/usr/bin/env python3
"""The update of `freefloat bench learner`, in PyTorch, for a side-by-side figure.

One DDPG update (Table 4.1): sample 128 transitions uniformly from a full
50 000-entry buffer, critic step on y = r + discount * Q'(s', mu'(s')), actor
step on -Q(s, mu(s)) through the updated critic, soft updates of both targets
(tau = 0.001). Networks as the C++ learner: actor obs -> 400 relu -> 300 relu
-> act tanh, critic [s, a] -> 400 relu -> 300 relu -> 1; Adam lr 1e-3.
Written the way a PyTorch user would (autograd, torch.optim.Adam with its
default foreach path, torch._foreach ops for the soft update).

Prints one JSON line like the C++ benchmark; without torch it prints
{"skipped": "torch not installed"} and exits 0.

  /usr/bin/python3 bench/torch_ddpg_bench.py --threads 1 --seconds 10
(Debian's torch uses OpenBLAS; see docs/performance.md for the environment.)
"""
import argparse
import json
import sys
import time


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--obs-dim", type=int, default=32)
    p.add_argument("--act-dim", type=int, default=6)
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--capacity", type=int, default=50000)
    p.add_argument("--hidden", type=int, nargs="+", default=[400, 300])
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    # torch.set_num_threads does not reach a "generic" (libblas.so.3) BLAS:
    # give OpenBLAS the same thread count, read when it loads.
    import os
    os.environ.setdefault("OPENBLAS_NUM_THREADS", str(a.threads))
    try:
        import torch
        from torch import nn
    except ImportError:
        print(json.dumps({"bench": "learner", "impl": "torch", "skipped": "torch not installed"}))
        return 0

    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)

    def mlp(n_in, n_out, out_act):
        layers, k = [], n_in
        for h in a.hidden:
            layers += [nn.Linear(k, h), nn.ReLU()]
            k = h
        layers.append(nn.Linear(k, n_out))
        if out_act is not None:
            layers.append(out_act)
        return nn.Sequential(*layers)

    actor = mlp(a.obs_dim, a.act_dim, nn.Tanh())
    critic = mlp(a.obs_dim + a.act_dim, 1, None)
    actor_t = mlp(a.obs_dim, a.act_dim, nn.Tanh())
    critic_t = mlp(a.obs_dim + a.act_dim, 1, None)
    actor_t.load_state_dict(actor.state_dict())
    critic_t.load_state_dict(critic.state_dict())
    for m in (actor_t, critic_t):
        m.requires_grad_(False)
    aopt = torch.optim.Adam(actor.parameters(), lr=1e-3)
    copt = torch.optim.Adam(critic.parameters(), lr=1e-3)
    tau, n = 0.001, a.capacity
    S = torch.randn(n, a.obs_dim)
    S2 = torch.randn(n, a.obs_dim)
    A = torch.rand(n, a.act_dim) * 2 - 1
    R = torch.randn(n, 1)
    D = torch.where(torch.rand(n, 1) < 0.01, 0.0, 0.99)
    online = list(actor.parameters()) + list(critic.parameters())
    target = list(actor_t.parameters()) + list(critic_t.parameters())

    def update():
        idx = torch.randint(0, n, (a.batch,))
        s, a_, r, s2, d = S[idx], A[idx], R[idx], S2[idx], D[idx]
        with torch.no_grad():
            y = r + d * critic_t(torch.cat([s2, actor_t(s2)], 1))
        q = critic(torch.cat([s, a_], 1))
        lc = ((q - y) ** 2).mean()
        copt.zero_grad(set_to_none=True)
        lc.backward()
        copt.step()
        la = -critic(torch.cat([s, actor(s)], 1)).mean()
        aopt.zero_grad(set_to_none=True)
        la.backward()
        aopt.step()
        with torch.no_grad():
            torch._foreach_mul_(target, 1 - tau)
            torch._foreach_add_(target, online, alpha=tau)
        return lc

    warm_end = time.perf_counter() + min(1.0, a.seconds / 5)
    while time.perf_counter() < warm_end:
        update()
    count, t0, cpu0 = 0, time.perf_counter(), time.process_time()
    end = t0 + a.seconds
    now = t0
    while now < end:
        loss = update()
        count += 1
        now = time.perf_counter()
    dt = now - t0
    cpu = time.process_time() - cpu0
    # Debian builds with BLAS_INFO=generic: libblas.so.3, whichever alternative
    # is installed (OpenBLAS once libopenblas0-pthread is).
    cfg = torch.__config__.show()
    blas = cfg.split("BLAS_INFO=")[1].split(",")[0] if "BLAS_INFO=" in cfg else "?"
    print(json.dumps({
        "bench": "learner", "impl": "torch", "torch": torch.__version__, "blas": blas,
        "algorithm": "ddpg", "obs_dim": a.obs_dim, "act_dim": a.act_dim, "batch": a.batch,
        "hidden": a.hidden, "capacity": a.capacity, "threads": a.threads, "updates": count,
        "seconds": dt, "updates_per_s": count / dt, "ms_per_update": 1000 * dt / count,
        "cpu_seconds": cpu, "updates_per_cpu_s": count / cpu,
        "last_critic_loss": float(loss),
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
