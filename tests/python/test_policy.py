"""freefloat.Policy, Controller, evaluate and pull against the C++ tools."""

import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import freefloat
from conftest import run_json_lines


def zoo(source_dir: Path, name: str) -> Path:
    return source_dir / "policies" / name


def test_single_and_batched_actions_agree_and_follow_the_snapshot(source_dir):
    policy = freefloat.Policy.load(str(zoo(source_dir, "s6.3.1-random-joints") / "policy.pb"))
    assert policy.observation_size == len(policy.observation_names)
    assert policy.action_size == 6 and len(policy.torque_limits) == 6
    assert policy.metadata["model_name"] == "ffsm6"
    rng = np.random.default_rng(0)
    batch = rng.normal(size=(7, policy.observation_size)).astype(np.float32)
    actions = policy.act(batch)
    assert actions.shape == (7, 6) and actions.dtype == np.float32
    assert np.all(np.abs(actions) <= 1)
    for i in range(7):
        np.testing.assert_allclose(policy.act(batch[i]), actions[i], rtol=1e-5, atol=1e-6)
    torques = policy.torques(batch)
    np.testing.assert_allclose(torques, actions * np.array(policy.torque_limits, np.float32), rtol=1e-6)
    np.testing.assert_allclose(policy.act(batch.astype(np.float64)), actions, rtol=1e-6, atol=1e-7)


def test_bad_observations_and_files_raise_errors_naming_what_is_wrong(source_dir, tmp_path):
    policy = freefloat.Policy.load(str(zoo(source_dir, "s5.3.1-reach") / "policy.pb"))
    n = policy.observation_size
    with pytest.raises(ValueError, match=rf"shape \(3,\), expected \({n},\)"):
        policy.act(np.zeros(3))
    with pytest.raises(ValueError, match=rf"shape \(2, 3\), expected \(N, {n}\)"):
        policy.act(np.zeros((2, 3)))
    with pytest.raises(TypeError, match="dtype int"):
        policy.act(np.zeros(n, dtype=np.int32))
    obs = np.zeros(n)
    obs[4] = np.nan
    with pytest.raises(ValueError, match="NaN|non-finite|nan"):
        policy.act(obs)
    with pytest.raises(freefloat.SnapshotError, match="no such snapshot file"):
        freefloat.Policy.load(str(tmp_path / "missing.pb"))
    bad = tmp_path / "bad.pb"
    bad.write_bytes(b"not a policy at all")
    with pytest.raises(freefloat.SnapshotError, match="magic"):
        freefloat.Policy.load(str(bad))
    good = (zoo(source_dir, "s5.3.1-reach") / "policy.pb").read_bytes()
    torn = tmp_path / "torn.pb"
    torn.write_bytes(good[: len(good) // 2])
    with pytest.raises(ValueError):
        freefloat.Policy.load(str(torn))


@pytest.mark.parametrize("name", ["s5.3.1-reach", "s6.3.2-random-joints-obstacle-velocity-penalty"])
def test_evaluate_scores_a_zoo_snapshot_as_the_cli_does(freefloat_binary, source_dir, name):
    path = zoo(source_dir, name)
    episodes, seed = 4, 424242
    cli = run_json_lines(["evaluate", "--policy", str(path / "policy.pb"), "--config",
                          str(path / "config.yaml"), "--episodes", str(episodes), "--seed", str(seed),
                          "--json", "--per-episode"])[0]
    ours = freefloat.evaluate(str(path / "policy.pb"), config=str(path / "config.yaml"),
                              episodes=episodes, seed=seed)
    assert ours["success_rate"] == cli["success_rate"]
    assert ours["capture_avoid_rate"] == cli["capture_avoid_rate"]
    assert ours["final_d_mean"] == pytest.approx(cli["final_d_mean"], rel=1e-12)
    assert ours["min_d_mean"] == pytest.approx(cli["min_d_mean"], rel=1e-12)


def test_a_controller_holds_decisions_for_the_snapshots_decision_interval(source_dir):
    policy = freefloat.Policy.load(
        str(zoo(source_dir, "s6.3.2-random-joints-obstacle-velocity-penalty") / "policy.pb"))
    k = policy.decision_interval
    assert k == 4
    env = freefloat.make("random-joints-obstacle", evaluation=True,
                         observation=policy.observation_features)
    obs, _ = env.reset(seed=1)
    controller = policy.controller()
    decided = []
    for _ in range(2 * k):
        decided.append(controller.decides_next)
        obs, *_ = env.step(controller.act(obs))
    assert decided == [True, False, False, False] * 2
    controller.reset()
    assert controller.decides_next


def test_pull_reports_a_learner_that_does_not_answer_or_has_no_snapshot(freefloat_binary, tmp_path, source_dir):
    with pytest.raises(RuntimeError, match="127.0.0.1:1"):
        freefloat.pull("tcp://127.0.0.1:1", str(tmp_path / "p.pb"), timeout=0.2)
    with pytest.raises(ValueError, match="base port"):
        freefloat.pull("localhost:http", str(tmp_path / "p.pb"))
    with pytest.raises(ValueError, match="not both"):
        freefloat.pull("localhost", str(tmp_path / "p.pb"), best=True, version=3)
    run_dir = tmp_path / "run"
    learner = subprocess.Popen(
        [freefloat_binary, "learner", "--config",
         str(source_dir / "configs" / "reach3-fixed-base-random-target.yaml"), "--run-dir", str(run_dir),
         "--ingest", "tcp://127.0.0.1:*", "--broadcast", "tcp://127.0.0.1:*", "--requests",
         "tcp://127.0.0.1:*"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        endpoints = run_dir / "endpoints.json"
        for _ in range(200):
            if endpoints.exists():
                break
            time.sleep(0.05)
        requests = json.loads(endpoints.read_text())["requests"]
        with pytest.raises(RuntimeError, match="no snapshot written yet"):
            freefloat.pull(requests, str(tmp_path / "p.pb"))
        assert not (tmp_path / "p.pb").exists()
    finally:
        learner.terminate()
        learner.wait(timeout=30)
