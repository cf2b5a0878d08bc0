"""The PyTorch TD3 example trains, scores its policy on fresh episodes and prints its JSON line.

A short run (a few thousand env steps): the example's learning result, 100 % after its default
200 000 env steps, is a measurement of minutes recorded in docs/python.md with its command, not a test.
"""

import importlib.util
import json
import math
import os
import subprocess
import sys

import pytest


@pytest.mark.skipif(importlib.util.find_spec("torch") is None,
                    reason="needs PyTorch (Debian python3-torch; scripts/install-deps.sh installs it)")
def test_the_td3_example_trains_and_scores_its_policy_on_fresh_episodes(source_dir, build_python_path):
    example = source_dir / "examples" / "python" / "td3_reach.py"
    env = dict(os.environ, PYTHONPATH=build_python_path)
    done = subprocess.run([sys.executable, str(example), "--seed", "1", "--env-steps", "4000",
                           "--random-steps", "1000", "--eval-episodes", "5", "--eval-seed", "77"],
                          env=env, capture_output=True, text=True, timeout=500)
    assert done.returncode == 0, done.stderr[-4000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["example"] == "td3_reach"
    assert result["env_steps"] >= 4000 and result["updates"] > 0 and result["episodes"] > 0
    assert result["eval_episodes"] == 5 and result["eval_seed"] == 77
    assert 0.0 <= result["success_rate"] <= 1.0
    assert math.isfinite(result["final_d_mean"]) and result["final_d_mean"] >= 0.0
    assert "final policy" in done.stderr
