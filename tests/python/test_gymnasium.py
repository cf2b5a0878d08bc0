"""freefloat with and without gymnasium: the stand-in of tests/python/stand_in_gymnasium
takes gymnasium's place where the real package is not installed."""

import importlib.util
import json
import textwrap
from pathlib import Path

import pytest

from conftest import run_python

STAND_IN = Path(__file__).resolve().parent / "stand_in_gymnasium"

PROBE = textwrap.dedent(
    """
    import json, numpy as np, gymnasium, freefloat
    env = gymnasium.make("freefloat/random-target-v0")
    obs, info = env.reset(seed=4)
    out = {
        "has_gymnasium": freefloat.HAS_GYMNASIUM,
        "is_env": isinstance(env.unwrapped, gymnasium.Env),
        "box": type(env.observation_space).__module__ + "." + type(env.observation_space).__name__,
        "action_box": isinstance(env.action_space, gymnasium.spaces.Box),
        "np_random": env.unwrapped.np_random is not None,
        "scenario": env.unwrapped.scenario_name,
        "obs": obs.tolist(),
        "step_len": len(env.step(np.zeros(6, np.float32))),
        "ids": sorted(i for i in gymnasium.registry if str(i).startswith("freefloat/")),
    }
    print(json.dumps(out))
    """
)


def probe(build_python_path, extra):
    paths = [str(p) for p in extra] + [build_python_path]
    import os
    done = run_python(PROBE, extra_path=os.pathsep.join(paths))
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_with_a_gymnasium_the_env_is_a_gymnasium_env_and_the_scenarios_are_registered(build_python_path):
    out = probe(build_python_path, [STAND_IN])
    assert out["has_gymnasium"] and out["is_env"] and out["action_box"] and out["np_random"]
    assert out["box"] == "gymnasium.spaces.Box"
    assert out["scenario"] == "random-target" and out["step_len"] == 5
    assert "freefloat/random-target-v0" in out["ids"] and "freefloat/reach3-fixed-base-v0" in out["ids"]
    import freefloat
    direct, _ = freefloat.make("random-target").reset(seed=4)
    assert out["obs"] == direct.tolist()


def test_without_gymnasium_the_same_api_has_freefloats_own_box(build_python_path, tmp_path):
    # A `gymnasium` that fails to import stands for "not installed".
    blocker = tmp_path / "gymnasium"
    blocker.mkdir()
    (blocker / "__init__.py").write_text("raise ImportError('gymnasium is not installed here')\n")
    code = textwrap.dedent(
        """
        import json, numpy as np, freefloat
        env = freefloat.make("reach")
        obs, info = env.reset(seed=1)
        a = env.action_space.sample()
        print(json.dumps({"has": freefloat.HAS_GYMNASIUM, "box": type(env.action_space).__module__,
                          "ok": bool(env.action_space.contains(a)), "shape": list(a.shape),
                          "dtype": str(a.dtype), "obs": list(env.observation_space.shape)}))
        """
    )
    import os
    done = run_python(code, extra_path=os.pathsep.join([str(tmp_path), build_python_path]))
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out == {"has": False, "box": "freefloat.spaces", "ok": True, "shape": [6],
                   "dtype": "float32", "obs": [43]}


@pytest.mark.skipif(importlib.util.find_spec("gymnasium") is None, reason="gymnasium is not installed")
def test_with_the_real_gymnasium(build_python_path):
    out = probe(build_python_path, [])
    assert out["has_gymnasium"] and out["is_env"] and out["action_box"]
    assert "freefloat/random-target-v0" in out["ids"]
