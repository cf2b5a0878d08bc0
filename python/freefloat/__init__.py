"""freefloat: free-floating space manipulator environments and policies for Python.

The same C++ environments, seeded scenarios, rewards and policy snapshots as
the freefloat cluster, with Gymnasium's API (docs/python.md)::

    import freefloat
    env = freefloat.make("random-target")
    obs, info = env.reset(seed=1)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

    pool = freefloat.EnvPool("reach3-fixed-base", num_envs=64, threads=2, seed=1)
    obs, infos = pool.reset()                       # (64, obs_dim) float32
    obs, rewards, terminated, truncated, infos = pool.step(actions)  # actions (64, act_dim)

    policy = freefloat.Policy.load("policies/s5.3.1-reach/policy.pb")
    action = policy.act(obs)                        # (obs_dim,) or (N, obs_dim)

When the ``gymnasium`` package can be imported, ``Env`` is a
``gymnasium.Env``, its spaces are ``gymnasium.spaces.Box`` and every built-in
scenario is registered as ``freefloat/<scenario>-v0``.
"""

from __future__ import annotations

import json
import math
import secrets
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from . import _core
from ._core import Controller, Policy, SnapshotError, derive_seed, scenarios

__version__: str = _core.__version__

try:  # Gymnasium is optional: without it the same API, with freefloat.spaces.Box.
    import gymnasium as _gym
    from gymnasium.spaces import Box as _Box

    _EnvBase: Any = _gym.Env
    HAS_GYMNASIUM = True
except ImportError:  # pragma: no cover - depends on the interpreter
    _gym = None
    from .spaces import Box as _Box

    _EnvBase = object
    HAS_GYMNASIUM = False

__all__ = [
    "Env",
    "EnvPool",
    "Policy",
    "Controller",
    "SnapshotError",
    "make",
    "evaluate",
    "pull",
    "derive_seed",
    "scenarios",
    "HAS_GYMNASIUM",
    "__version__",
]

_MAX_SEED = 2**64 - 1


def _overrides_json(overrides: Dict[str, Any]) -> str:
    """The keyword overrides as JSON (which the scenario parser reads as YAML)."""

    def plain(value: Any) -> Any:
        if isinstance(value, (np.generic, np.ndarray)):
            return value.tolist()
        raise TypeError(
            f"scenario override value {value!r} ({type(value).__name__}) is not a number, "
            "string, bool, list or dict"
        )

    for key, value in overrides.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"scenario override {key}={value}: must be finite")
    return json.dumps(overrides, default=plain) if overrides else ""


def _check_seed(seed: Any, what: str) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"{what} must be an integer, got {type(seed).__name__}")
    value = int(seed)
    if value < 0 or value > _MAX_SEED:
        raise ValueError(f"{what} must be in [0, 2**64 - 1], got {value}")
    return value


def _observation_box(size: int) -> Any:
    return _Box(low=-np.inf, high=np.inf, shape=(size,), dtype=np.float32)


def _action_box(size: int) -> Any:
    return _Box(low=-1.0, high=1.0, shape=(size,), dtype=np.float32)


class Env(_EnvBase):
    """One free-floating manipulator environment with Gymnasium's API.

    ``reset(seed=s)`` plays the episode with seed ``s`` (the one
    ``freefloat env-episode --seed s`` prints); later resets without a seed
    play ``derive_seed(s, 1)``, ``derive_seed(s, 2)``, ... The first reset
    without any seed draws one at random. ``reset(options={"episode_seed": e})``
    plays episode seed ``e`` exactly (evaluation suite episode ``i`` has
    ``derive_seed(suite_seed, i)``).

    Observations are float32 (docs/observation.md names every entry: see
    ``observation_names``), actions float in [-1, 1] per joint (scaled by the
    model's torque limits; values outside are clamped and counted in
    ``info["clamped_actions"]``). ``info`` holds d, ϑ (``theta``, rad), the
    collision flags, ``success`` and every reward term (``info["reward_terms"]``).
    """

    metadata: Dict[str, Any] = {"render_modes": []}
    render_mode = None

    def __init__(
        self,
        scenario: Optional[str] = None,
        model: Optional[str] = None,
        config: Optional[str] = None,
        evaluation: bool = False,
        **overrides: Any,
    ) -> None:
        self._core = _core.Env(
            scenario or "", model or "", config or "", _overrides_json(overrides), bool(evaluation)
        )
        self.observation_space = _observation_box(self._core.observation_size)
        self.action_space = _action_box(self._core.action_size)
        self._base_seed: Optional[int] = None
        self._episode = 0

    # -- Gymnasium API ------------------------------------------------------
    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        if HAS_GYMNASIUM:
            super().reset(seed=seed)
        episode_seed = self._next_episode_seed(seed, options)
        return self._core.reset(episode_seed)

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        return self._core.step(action)

    def close(self) -> None:
        pass

    def render(self) -> None:
        return None

    # -- what the environment is ---------------------------------------------
    @property
    def observation_names(self) -> List[str]:
        return self._core.observation_names

    @property
    def scenario_name(self) -> str:
        return self._core.scenario_name

    @property
    def model_name(self) -> str:
        return self._core.model_name

    @property
    def episode_steps(self) -> int:
        return self._core.episode_steps

    @property
    def torque_limits(self) -> List[float]:
        return self._core.torque_limits

    def __repr__(self) -> str:
        return f"freefloat.Env({self.scenario_name!r}, model={self.model_name!r})"

    def _next_episode_seed(self, seed: Optional[int], options: Optional[Dict[str, Any]]) -> int:
        if options:
            unknown = sorted(set(options) - {"episode_seed"})
            if unknown:
                raise ValueError(f"unknown reset option(s) {unknown}: the one option is 'episode_seed'")
            if "episode_seed" in options:
                return _check_seed(options["episode_seed"], "options['episode_seed']")
        if seed is not None:
            self._base_seed = _check_seed(seed, "seed")
            self._episode = 0
        elif self._base_seed is None:
            self._base_seed = secrets.randbits(64)
            self._episode = 0
        k = self._episode
        self._episode += 1
        return self._base_seed if k == 0 else derive_seed(self._base_seed, k)


def make(
    scenario: Optional[str] = None,
    model: Optional[str] = None,
    config: Optional[str] = None,
    *,
    evaluation: bool = False,
    **overrides: Any,
) -> Env:
    """An environment of ``scenario`` (a built-in name, see ``scenarios()``, or
    a scenario file), or of a training config's scenario (``config=FILE``, e.g.
    ``RUN_DIR/config.yaml``: its scenario with its ``scenario_overrides``).

    ``model`` names a built-in model or a model file; keyword arguments are
    scenario overrides with the keys of a scenario file
    (docs/scenarios.md), e.g. ``reward={"p_j": 0.005}``, ``episode_steps=200``,
    ``noise={"kind": "uniform"}``. ``evaluation=True`` leaves out the
    training-only starts, as the evaluator does. Every bad name, key or value
    raises ``ValueError`` naming it.
    """
    return Env(scenario, model=model, config=config, evaluation=evaluation, **overrides)


class EnvPool:
    """``num_envs`` environments of one scenario stepped together in C++, with
    ``threads`` threads and the GIL released (the vector API's shapes).

    Env ``i`` is seeded with ``derive_seed(seed, i)``; its ``k``-th episode with
    ``derive_seed(derive_seed(seed, i), k)`` (the same episodes as the C++
    ``EnvPool`` and the actors). An env whose episode ends is reset inside
    ``step()``: its row of the returned observations is the first of the next
    episode, and ``infos["final_observation"]`` holds the last of the one
    that ended. Every returned array is a fresh copy (one per call, not one
    per env), so keeping it across steps is safe.
    """

    def __init__(
        self,
        scenario: Optional[str] = None,
        num_envs: int = 1,
        threads: int = 1,
        seed: int = 0,
        model: Optional[str] = None,
        config: Optional[str] = None,
        evaluation: bool = False,
        **overrides: Any,
    ) -> None:
        self._core = _core.EnvPool(
            scenario or "",
            model or "",
            config or "",
            _overrides_json(overrides),
            bool(evaluation),
            int(num_envs),
            int(threads),
            _check_seed(seed, "seed"),
        )
        self.num_envs: int = self._core.num_envs
        self.single_observation_space = _observation_box(self._core.observation_size)
        self.single_action_space = _action_box(self._core.action_size)
        self.observation_space = _Box(
            low=-np.inf, high=np.inf, shape=(self.num_envs, self._core.observation_size), dtype=np.float32
        )
        self.action_space = _Box(
            low=-1.0, high=1.0, shape=(self.num_envs, self._core.action_size), dtype=np.float32
        )

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        """Starts episode 0 of every env (of a new base seed when given)."""
        if options:
            raise ValueError(f"EnvPool.reset takes no options, got {sorted(options)}")
        if seed is not None:
            self._core.reseed(_check_seed(seed, "seed"))
        return self._core.reset()

    def step(
        self, actions: Any
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Dict[str, Any]]:
        """``actions``: (num_envs, action_size) floats in [-1, 1]. Returns
        observations (num_envs, obs_size) float32, rewards (num_envs,) float32,
        terminated and truncated (num_envs,) bool, and infos: a dict of
        (num_envs,) arrays plus ``final_observation``."""
        return self._core.step(actions)

    def close(self) -> None:
        pass

    @property
    def threads(self) -> int:
        return self._core.threads

    @property
    def observation_names(self) -> List[str]:
        return self._core.observation_names

    @property
    def episodes_done(self) -> int:
        return self._core.episodes_done

    @property
    def diverged_episodes(self) -> int:
        return self._core.diverged_episodes

    @property
    def scenario_name(self) -> str:
        return self._core.scenario_name

    def __repr__(self) -> str:
        return f"freefloat.EnvPool({self.scenario_name!r}, num_envs={self.num_envs}, threads={self.threads})"


def evaluate(
    policy: Any,
    scenario: Optional[str] = None,
    config: Optional[str] = None,
    episodes: int = 100,
    seed: int = 0,
    **overrides: Any,
) -> Dict[str, Any]:
    """Scores a policy (a ``Policy`` or a snapshot path) on a seeded suite as
    ``freefloat evaluate`` does: episode ``i`` has seed ``derive_seed(seed, i)``,
    no exploration, the training-only starts left out, the observation
    features the policy was trained with. Returns ``success_rate``,
    ``capture_avoid_rate``, ``final_d_mean``, ``min_d_mean`` and the
    per-episode ``results``."""
    if not isinstance(policy, Policy):
        policy = Policy.load(str(policy))
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if scenario is None and config is None:
        scenario = policy.metadata["scenario_name"]
        if not scenario:
            raise ValueError("the snapshot names no scenario: pass scenario= or config=")
    overrides = dict(overrides)
    overrides.setdefault("observation", policy.observation_features)
    env = make(scenario, config=config, evaluation=True, **overrides)
    controller = policy.controller()
    results = []
    for i in range(episodes):
        obs, info = env.reset(options={"episode_seed": derive_seed(_check_seed(seed, "seed"), i)})
        controller.reset()
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(controller.act(obs))
            done = terminated or truncated
        results.append(
            {
                "success": info["success"],
                "capture_avoid": info["success_and_avoid"],
                "final_d": info["d"],
                "min_d": info["min_d"],
                "final_theta": info["theta"],
                "diverged": info["diverged"],
            }
        )
    n = len(results)
    return {
        "episodes": n,
        "success_rate": sum(r["success"] for r in results) / n,
        "capture_avoid_rate": sum(r["capture_avoid"] for r in results) / n,
        "final_d_mean": sum(r["final_d"] for r in results) / n,
        "min_d_mean": sum(r["min_d"] for r in results) / n,
        "scenario": env.scenario_name,
        "results": results,
    }


def pull(
    learner: str,
    out: str,
    best: bool = False,
    version: Optional[int] = None,
    timeout: float = 5.0,
) -> int:
    """Fetches a snapshot from a running learner and writes it to ``out``
    (verified, atomically), as ``freefloat pull`` does; returns its version.

    ``learner`` is ``HOST`` or ``HOST:BASE`` (requests at BASE + 2, BASE 5555
    by default) or the request socket's address ``tcp://HOST:PORT``.
    ``best=True`` asks for the run's best-ranked snapshot, ``version`` for
    one version (default: the latest). Raises ``RuntimeError`` when the
    learner does not answer within ``timeout`` seconds (3 attempts)."""
    return _core.pull(_requests_endpoint(learner), str(out), bool(best), int(version or 0), float(timeout))


def _requests_endpoint(learner: str) -> str:
    if learner.startswith("tcp://"):
        return learner
    host, sep, base_text = learner.rpartition(":")
    if not sep or ":" in host:
        host, base = learner, 5555
    else:
        if not base_text.isdigit() or not 1 <= int(base_text) <= 65533:
            raise ValueError(
                f"learner {learner!r}: the base port must be a number in 1..65533 "
                "(HOST or HOST:BASE; requests at BASE + 2)"
            )
        base = int(base_text)
    if not host or "/" in host:
        raise ValueError(f"learner {learner!r}: expected HOST, HOST:BASE or tcp://HOST:PORT")
    return f"tcp://{host}:{base + 2}"


def _register_with_gymnasium() -> None:
    registered = getattr(_gym, "registry", {})
    for name in scenarios():
        env_id = f"freefloat/{name}-v0"
        if env_id not in registered:
            _gym.register(id=env_id, entry_point="freefloat:Env", kwargs={"scenario": name})


if HAS_GYMNASIUM:
    _register_with_gymnasium()
