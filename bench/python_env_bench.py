#!/usr/bin/env python3
"""The Python package's overhead over the C++ environment, measured side by side.

    PYTHONPATH=build/python python3 bench/python_env_bench.py [--binary build/app/freefloat]
        [--scenario reach] [--envs 64] [--threads 1,2] [--seconds 4] [--rounds 3]

Two figures, each as a ratio of runs made in this one process, alternating
C++ and Python so that load on the machine hits both alike:
- pool: `freefloat.EnvPool(envs)` stepped from Python against `freefloat
  bench env --envs N --threads T` (same scenario, threads, uniform random
  actions): Python's env steps/s as a fraction of C++'s;
- single: one `freefloat.Env.step` from Python against one C++ step
  (`bench env --envs 1 --threads 1`): the extra microseconds per step.
Prints one JSON object per measurement and one summary object per figure.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import freefloat

ROOT = Path(__file__).resolve().parents[1]


def cpp_bench(binary: str, scenario: str, envs: int, threads: int, seconds: float) -> dict:
    done = subprocess.run(
        [binary, "bench", "env", "--scenario", scenario, "--envs", str(envs), "--threads", str(threads),
         "--seconds", str(seconds)], check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def python_pool(scenario: str, envs: int, threads: int, seconds: float) -> dict:
    pool = freefloat.EnvPool(scenario, num_envs=envs, threads=threads, seed=1)
    pool.reset()
    # Fresh uniform draws, made before timing (a bank of 2 000 steps: drawing
    # inside the loop would time numpy's generator, not the binding).
    bank = np.random.default_rng(1).uniform(-1, 1, (2000, envs, pool.single_action_space.shape[0])).astype(np.float32)
    for k in range(20):
        pool.step(bank[k])
    steps, k = 0, 0
    start = time.perf_counter()
    until = start + seconds
    now = start
    while now < until:
        for _ in range(10):
            pool.step(bank[k % len(bank)])
            k += 1
        steps += 10 * envs
        now = time.perf_counter()
    elapsed = now - start
    return {"env_steps": steps, "seconds": elapsed, "env_steps_per_s": steps / elapsed}


def python_single(scenario: str, seconds: float) -> dict:
    env = freefloat.make(scenario)
    env.reset(seed=1)
    bank = np.random.default_rng(2).uniform(-1, 1, (100_000, env.action_space.shape[0])).astype(np.float32)
    steps = 0
    start = time.perf_counter()
    until = start + seconds
    now = start
    while now < until:
        for _ in range(100):
            _, _, terminated, truncated, _ = env.step(bank[steps % len(bank)])
            steps += 1
            if terminated or truncated:
                env.reset()
        now = time.perf_counter()
    elapsed = now - start
    return {"env_steps": steps, "seconds": elapsed, "us_per_step": 1e6 * elapsed / steps}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--binary", default=str(ROOT / "build" / "app" / "freefloat"))
    p.add_argument("--scenario", default="reach")
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--rounds", type=int, default=3, help="C++/Python alternations per figure")
    args = p.parse_args()

    for threads in [int(t) for t in args.threads.split(",")]:
        ratios = []
        for r in range(args.rounds):
            cpp = cpp_bench(args.binary, args.scenario, args.envs, threads, args.seconds)
            py = python_pool(args.scenario, args.envs, threads, args.seconds)
            ratio = py["env_steps_per_s"] / cpp["env_steps_per_s"]
            ratios.append(ratio)
            print(json.dumps({"bench": "python_pool", "round": r, "scenario": args.scenario, "envs": args.envs,
                              "threads": threads, "cpp_env_steps_per_s": cpp["env_steps_per_s"],
                              "python_env_steps_per_s": py["env_steps_per_s"], "ratio": ratio}), flush=True)
        print(json.dumps({"bench": "python_pool_summary", "scenario": args.scenario, "envs": args.envs,
                          "threads": threads, "ratio_median": statistics.median(ratios),
                          "ratio_min": min(ratios), "ratio_max": max(ratios)}), flush=True)

    extras = []
    for r in range(args.rounds):
        cpp = cpp_bench(args.binary, args.scenario, 1, 1, args.seconds)
        py = python_single(args.scenario, args.seconds)
        cpp_us = 1e6 / cpp["env_steps_per_s"]
        extras.append(py["us_per_step"] - cpp_us)
        print(json.dumps({"bench": "python_single", "round": r, "scenario": args.scenario,
                          "cpp_us_per_step": cpp_us, "python_us_per_step": py["us_per_step"],
                          "extra_us_per_step": extras[-1]}), flush=True)
    print(json.dumps({"bench": "python_single_summary", "scenario": args.scenario,
                      "extra_us_median": statistics.median(extras), "extra_us_min": min(extras),
                      "extra_us_max": max(extras)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
