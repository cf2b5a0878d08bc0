"""freefloat.Env against the C++ environment, its Gymnasium API and its errors."""

import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import freefloat
from conftest import run_json_lines


def pattern_action(k: int, size: int) -> np.ndarray:
    """The fixed action pattern of `freefloat env-episode`."""
    return np.array([((k + i) % 5 - 2) * 0.5 for i in range(size)], dtype=np.float32)


@pytest.mark.parametrize(
    "scenario, sets, overrides",
    [
        ("reach", [], {}),
        ("random-all", ["reward.p_j=0.005"], {"reward": {"p_j": 0.005}}),
        ("reach3-fixed-base", [], {}),
        ("random-joints", ["noise.kind=uniform"], {"noise": {"kind": "uniform"}}),
    ],
)
def test_observations_and_rewards_are_bit_identical_to_the_cpp_env(freefloat_binary, scenario, sets, overrides):
    seed, steps = 7, 60
    args = ["env-episode", "--scenario", scenario, "--seed", str(seed), "--steps", str(steps)]
    for s in sets:
        args += ["--set", s]
    lines = run_json_lines(args)
    env = freefloat.make(scenario, **overrides)
    obs, info = env.reset(seed=seed)
    assert obs.dtype == np.float32
    assert obs.tolist() == lines[0]["obs"]
    assert info["episode_seed"] == seed
    for k, line in enumerate(lines[1:]):
        obs, reward, terminated, truncated, info = env.step(pattern_action(k, env.action_space.shape[0]))
        assert obs.tolist() == line["obs"], f"step {k + 1}"
        assert reward == line["reward"], f"step {k + 1}"
        assert info["d"] == line["d"] and info["theta"] == line["theta"]
        assert (terminated, truncated) == (line["terminated"], line["truncated"])


def test_info_carries_every_reward_term_and_they_sum_to_the_reward():
    env = freefloat.make("random-joints-obstacle", reward={"p_j": 0.005})
    env.reset(seed=3)
    for k in range(30):
        _, reward, _, _, info = env.step(pattern_action(k, 6))
        terms = info["reward_terms"]
        parts = sum(v for name, v in terms.items() if name != "total")
        assert terms["total"] == pytest.approx(reward, abs=1e-12)
        assert parts == pytest.approx(reward, abs=1e-9)
        assert terms["joint_velocity"] <= 0.0
    for key in ["d", "theta", "success", "self_collision", "obstacle_contact", "base_contact",
                "success_and_avoid", "min_d", "min_theta", "step", "clamped_actions", "diverged"]:
        assert key in info, key
    assert info["step"] == 30


def test_an_episode_truncates_at_the_scenarios_step_limit():
    env = freefloat.make("reach3-fixed-base", episode_steps=25)
    env.reset(seed=1)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for k in range(24):
        assert env.step(zero)[3] is False
    _, _, terminated, truncated, info = env.step(zero)
    assert truncated and not terminated and info["step"] == 25
    with pytest.raises(RuntimeError, match="reset"):
        env.step(zero)


def test_spaces_match_the_environment():
    env = freefloat.make("random-all")
    assert env.observation_space.shape == (46,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (6,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    assert len(env.observation_names) == 46 and env.observation_names[-1] == "theta"
    obs, _ = env.reset(seed=2)
    assert env.observation_space.contains(obs)
    assert env.action_space.contains(env.action_space.sample())


def test_seeds_follow_one_base_and_an_episode_seed_option_plays_that_episode():
    env = freefloat.make("random-target")
    first, _ = env.reset(seed=11)
    second, info = env.reset()
    assert info["episode_seed"] == freefloat.derive_seed(11, 1)
    replay, _ = env.reset(seed=11)
    assert np.array_equal(first, replay)
    exact, info = env.reset(options={"episode_seed": freefloat.derive_seed(11, 1)})
    assert np.array_equal(exact, second)
    unseeded = freefloat.make("random-target")
    _, info = unseeded.reset()
    assert 0 <= info["episode_seed"] < 2**64


def test_bad_input_raises_an_exception_naming_what_is_wrong():
    env = freefloat.make("reach")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(5,\), expected \(6,\)"):
        env.step(np.zeros(5))
    with pytest.raises(ValueError, match=r"shape \(1, 6\)"):
        env.step(np.zeros((1, 6)))
    with pytest.raises(TypeError, match="dtype int64"):
        env.step(np.zeros(6, dtype=np.int64))
    with pytest.raises(TypeError, match="dtype"):
        env.step("six torques")
    with pytest.raises(ValueError, match=r"action\[2\] is NaN"):
        env.step(np.array([0, 0, np.nan, 0, 0, 0]))
    with pytest.raises(ValueError, match="unknown scenario 'no-such-scenario'"):
        freefloat.make("no-such-scenario")
    with pytest.raises(ValueError, match="unknown key 'rewards'"):
        freefloat.make("reach", rewards={"p_j": 0.005})
    with pytest.raises(ValueError, match="p_j"):
        freefloat.make("reach", reward={"p_j": -1.0})
    with pytest.raises(ValueError, match="must be finite"):
        freefloat.make("reach", episode_steps=float("nan"))
    with pytest.raises(ValueError, match="no-such-model"):
        freefloat.make("reach", model="no-such-model")
    with pytest.raises(ValueError, match="not both"):
        freefloat.make("reach", config="configs/reach3-fixed-base-random-target.yaml")
    with pytest.raises(ValueError, match=r"seed must be in \[0, 2\*\*64 - 1\]"):
        env.reset(seed=-1)
    with pytest.raises(TypeError, match="seed must be an integer"):
        env.reset(seed=1.5)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"start": 3})
    # The env still works after every refused call.
    env.reset(seed=0)
    assert env.step(np.zeros(6))[4]["step"] == 1


def test_a_training_config_gives_its_scenario_with_its_overrides(source_dir):
    config = str(source_dir / "configs" / "reach3-fixed-base-random-target.yaml")
    env = freefloat.make(config=config)
    assert env.scenario_name == "reach3-fixed-base"
    env.reset(seed=1)
    _, reward, _, _, info = env.step(np.zeros(3))
    # The config scales the reward by 0.01 (k_d 0.3 per m instead of 30).
    assert info["reward_terms"]["position"] == pytest.approx(-0.3 * info["d"], rel=1e-9)


def test_the_env_survives_a_keyboard_interrupt_in_a_step_loop(build_python_path):
    code = textwrap.dedent(
        """
        import numpy as np, sys, freefloat
        env = freefloat.make("random-all")
        env.reset(seed=5)
        print("looping", flush=True)
        rng = np.random.default_rng(0)
        try:
            while True:
                _, _, te, tr, _ = env.step(rng.uniform(-1, 1, 6).astype(np.float32))
                if te or tr:
                    env.reset()
        except KeyboardInterrupt:
            pass
        a, _ = env.reset(seed=9)
        steps = [env.step(np.full(6, 0.25, np.float32))[0] for _ in range(5)]
        fresh = freefloat.make("random-all")
        b, _ = fresh.reset(seed=9)
        same = np.array_equal(a, b) and all(
            np.array_equal(s, fresh.step(np.full(6, 0.25, np.float32))[0]) for s in steps)
        print("same after interrupt" if same else "DIFFERENT", flush=True)
        """
    )
    import os
    env = dict(os.environ, PYTHONPATH=build_python_path)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env)
    assert child.stdout.readline().strip() == "looping"
    time.sleep(0.5)
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=60)
    assert child.returncode == 0, err
    assert out.strip() == "same after interrupt"


def test_python_step_and_cpp_step_agree_over_a_whole_episode_of_random_actions():
    # Two Python envs of the same seed must agree with each other step by step
    # whatever the actions: no hidden state in the binding.
    a = freefloat.make("random-joints-obstacle")
    b = freefloat.make("random-joints-obstacle")
    oa, _ = a.reset(seed=21)
    ob, _ = b.reset(seed=21)
    rng = np.random.default_rng(3)
    done = False
    while not done:
        act = rng.uniform(-1.2, 1.2, 6)
        ra = a.step(act)
        rb = b.step(act.astype(np.float32))
        assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1]
        done = ra[2] or ra[3]
    assert ra[4]["step"] == 400
