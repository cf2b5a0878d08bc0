"""The PyTorch TD3 example learns the 3-DOF reach (label slow: a learning run of minutes)."""

import importlib.util
import json
import os
import subprocess
import sys

import pytest


@pytest.mark.skipif(importlib.util.find_spec("torch") is None,
                    reason="needs PyTorch (Debian python3-torch; scripts/install-deps.sh installs it)")
def test_the_td3_example_reaches_90_percent_on_fresh_episodes(source_dir, build_python_path):
    example = source_dir / "examples" / "python" / "td3_reach.py"
    env = dict(os.environ, PYTHONPATH=build_python_path)
    done = subprocess.run([sys.executable, str(example), "--seed", "1"], env=env, capture_output=True,
                          text=True, timeout=1700)
    assert done.returncode == 0, done.stderr[-4000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["eval_episodes"] == 100 and result["eval_seed"] == 424242
    assert result["success_rate"] >= 0.9, result
