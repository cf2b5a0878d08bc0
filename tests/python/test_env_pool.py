"""freefloat.EnvPool: the batched C++ pool from Python."""

import numpy as np
import pytest

import freefloat


def test_pool_rows_are_the_episodes_of_single_envs_with_derived_seeds():
    pool = freefloat.EnvPool("random-target", num_envs=4, threads=2, seed=5)
    obs, infos = pool.reset()
    assert obs.shape == (4, 43) and obs.dtype == np.float32
    singles = [freefloat.make("random-target") for _ in range(4)]
    for i, env in enumerate(singles):
        first, _ = env.reset(options={"episode_seed": freefloat.derive_seed(freefloat.derive_seed(5, i), 0)})
        assert np.array_equal(first, obs[i]), f"env {i}"
    rng = np.random.default_rng(1)
    for _ in range(20):
        actions = rng.uniform(-1, 1, (4, 6)).astype(np.float32)
        obs, rewards, terminated, truncated, infos = pool.step(actions)
        assert rewards.shape == (4,) and terminated.dtype == np.bool_ and truncated.shape == (4,)
        for i, env in enumerate(singles):
            o, r, te, tr, info = env.step(actions[i])
            assert np.array_equal(o, obs[i])
            assert np.float32(r) == rewards[i]
            assert info["d"] == infos["d"][i] and info["success"] == infos["success"][i]


def test_finished_episodes_reset_inside_step_with_the_final_observation_kept():
    # Random targets: the next episode's first observation differs from the last one.
    pool = freefloat.EnvPool("random-target", num_envs=3, threads=1, seed=2, episode_steps=10)
    obs, _ = pool.reset()
    zero = np.zeros((3, 6), dtype=np.float32)
    for k in range(9):
        obs, _, _, truncated, infos = pool.step(zero)
        assert not truncated.any()
        assert np.array_equal(infos["final_observation"], obs)
    obs, _, terminated, truncated, infos = pool.step(zero)
    assert truncated.all() and not terminated.any()
    assert (infos["step"] == 10).all()
    assert not np.array_equal(infos["final_observation"], obs)  # obs: the next episode's first
    assert pool.episodes_done == 3
    env = freefloat.make("random-target", episode_steps=10)
    first_of_next, _ = env.reset(options={"episode_seed": freefloat.derive_seed(freefloat.derive_seed(2, 1), 1)})
    assert np.array_equal(first_of_next, obs[1])


def test_returned_arrays_are_copies_that_later_steps_do_not_overwrite():
    pool = freefloat.EnvPool("reach", num_envs=2, seed=0)
    before, _ = pool.reset()
    kept = before.copy()
    after, *_ = pool.step(np.full((2, 6), 0.5, dtype=np.float32))
    assert np.array_equal(before, kept)
    assert not np.array_equal(before, after)


def test_threads_do_not_change_results():
    a = freefloat.EnvPool("random-all", num_envs=6, threads=1, seed=9)
    b = freefloat.EnvPool("random-all", num_envs=6, threads=3, seed=9)
    oa, _ = a.reset()
    ob, _ = b.reset()
    rng = np.random.default_rng(4)
    for _ in range(15):
        act = rng.uniform(-1, 1, (6, 6))
        ra, rb = a.step(act), b.step(act)
        assert np.array_equal(ra[0], rb[0]) and np.array_equal(ra[1], rb[1])


def test_reset_with_a_seed_starts_the_episodes_of_that_seed():
    pool = freefloat.EnvPool("random-target", num_envs=2, seed=1)
    one, _ = pool.reset()
    other, _ = pool.reset(seed=2)
    again, _ = pool.reset(seed=1)
    assert np.array_equal(one, again) and not np.array_equal(one, other)


def test_bad_input_raises_an_exception_naming_what_is_wrong():
    with pytest.raises(ValueError, match="num_envs must be at least 1"):
        freefloat.EnvPool("reach", num_envs=0)
    with pytest.raises(ValueError, match="threads must be at least 1"):
        freefloat.EnvPool("reach", num_envs=2, threads=0)
    with pytest.raises(ValueError, match="unknown scenario"):
        freefloat.EnvPool("nowhere", num_envs=2)
    pool = freefloat.EnvPool("reach", num_envs=2)
    pool.reset()
    with pytest.raises(ValueError, match=r"shape \(6,\), expected \(2, 6\)"):
        pool.step(np.zeros(6))
    with pytest.raises(TypeError, match="dtype bool"):
        pool.step(np.zeros((2, 6), dtype=bool))
    bad = np.zeros((2, 6))
    bad[1, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        pool.step(bad)
    with pytest.raises(ValueError, match="no options"):
        pool.reset(options={"x": 1})
    # Refused calls change nothing: the pool steps on.
    obs, *_ = pool.step(np.zeros((2, 6)))
    assert obs.shape == (2, 43)


def test_vector_spaces_have_the_batch_shape():
    pool = freefloat.EnvPool("random-joints-obstacle", num_envs=5)
    assert pool.single_observation_space.shape == (46,)
    assert pool.observation_space.shape == (5, 46)
    assert pool.action_space.shape == (5, 6) and pool.single_action_space.shape == (6,)
    assert pool.num_envs == 5 and len(pool.observation_names) == 46
