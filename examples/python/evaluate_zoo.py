#!/usr/bin/env python3
"""Scores a shipped policy snapshot of policies/ from Python.

    PYTHONPATH=build/python python3 examples/python/evaluate_zoo.py                  # every zoo entry, 20 episodes
    PYTHONPATH=build/python python3 examples/python/evaluate_zoo.py s5.3.1-reach --episodes 100

Each snapshot plays the seeded suite (seed 424242 unless --seed) of its
training config's scenario, as `freefloat evaluate --config` does, and the
result is printed beside the success rate policies/zoo.yaml documents. One
JSON object per snapshot on stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import freefloat

ZOO = Path(__file__).resolve().parents[2] / "policies"


def documented_rates() -> dict:
    """name -> success_pct from policies/zoo.yaml (read without a YAML library)."""
    rates, name = {}, None
    for line in (ZOO / "zoo.yaml").read_text().splitlines():
        text = line.strip()
        if text.startswith("- name:"):
            name = text.split(":", 1)[1].strip()
        elif text.startswith("success_pct:") and name:
            rates[name] = float(text.split(":", 1)[1])
    return rates


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("names", nargs="*", help="zoo entries (default: all)")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=424242)
    args = p.parse_args()
    rates = documented_rates()
    names = args.names or sorted(rates)
    for name in names:
        folder = ZOO / name
        if not (folder / "policy.pb").exists():
            print(f"evaluate_zoo: no snapshot {folder / 'policy.pb'} (zoo entries: {', '.join(sorted(rates))})",
                  file=sys.stderr)
            return 2
        policy = freefloat.Policy.load(str(folder / "policy.pb"))
        result = freefloat.evaluate(policy, config=str(folder / "config.yaml"), episodes=args.episodes,
                                    seed=args.seed)
        line = {"name": name, "success_pct": 100 * result["success_rate"],
                "capture_avoid_pct": 100 * result["capture_avoid_rate"],
                "documented_success_pct": rates.get(name), "episodes": args.episodes, "seed": args.seed,
                "decision_interval": policy.decision_interval}
        print(json.dumps(line), flush=True)
        print(f"{name}: {line['success_pct']:.0f} % success over {args.episodes} episodes "
              f"(documented {rates.get(name)} %)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
