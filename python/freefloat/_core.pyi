"""Type stubs of the compiled core (freefloat._core); use the `freefloat` package."""

from typing import Any, Dict, List, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class SnapshotError(ValueError):
    """A policy snapshot file that is missing, not a snapshot, torn, of a newer format or invalid."""

def derive_seed(base: int, stream: int) -> int:
    """The seed of stream `stream` under `base` (suite episode i: derive_seed(suite_seed, i))."""

def scenarios() -> List[str]:
    """The built-in scenario names."""

class Env:
    def __init__(self, scenario: str, model: str, config: str, overrides_json: str, evaluation: bool) -> None: ...
    def reset(self, seed: int) -> Tuple[npt.NDArray[np.float32], Dict[str, Any]]: ...
    def step(self, action: npt.ArrayLike) -> Tuple[npt.NDArray[np.float32], float, bool, bool, Dict[str, Any]]: ...
    @property
    def observation_size(self) -> int: ...
    @property
    def action_size(self) -> int: ...
    @property
    def observation_names(self) -> List[str]: ...
    @property
    def scenario_name(self) -> str: ...
    @property
    def model_name(self) -> str: ...
    @property
    def episode_steps(self) -> int: ...
    @property
    def torque_limits(self) -> List[float]: ...

class EnvPool:
    def __init__(
        self,
        scenario: str,
        model: str,
        config: str,
        overrides_json: str,
        evaluation: bool,
        num_envs: int,
        threads: int,
        seed: int,
    ) -> None: ...
    def reseed(self, seed: int) -> None: ...
    def reset(self) -> Tuple[npt.NDArray[np.float32], Dict[str, Any]]: ...
    def step(
        self, actions: npt.ArrayLike
    ) -> Tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float32],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        Dict[str, Any],
    ]: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def threads(self) -> int: ...
    @property
    def observation_size(self) -> int: ...
    @property
    def action_size(self) -> int: ...
    @property
    def observation_names(self) -> List[str]: ...
    @property
    def episodes_done(self) -> int: ...
    @property
    def diverged_episodes(self) -> int: ...
    @property
    def scenario_name(self) -> str: ...

class Controller:
    """A policy run through one episode: with a decision interval K > 1 the
    network decides on every K-th call and its decision is held in between
    (the rate feedback acts on every call)."""

    def reset(self) -> None: ...
    def act(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    def torques(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    @property
    def decides_next(self) -> bool: ...

class Policy:
    """A verified policy snapshot (docs/policy.md): normaliser, network, rate
    feedback, torque limits. act/torques/decide take one observation
    (obs_size,) or a batch (N, obs_size) of float32 or float64."""

    @staticmethod
    def load(path: str) -> "Policy": ...
    def act(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """Actions in [-1, 1] (the decision interval is not applied: see controller())."""
    def torques(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """Joint torques in N·m: act(obs) times the torque limits."""
    def decide(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """The network's tanh output alone, without rate feedback."""
    def controller(self) -> Controller: ...
    @property
    def observation_size(self) -> int: ...
    @property
    def action_size(self) -> int: ...
    @property
    def decision_interval(self) -> int: ...
    @property
    def observation_names(self) -> List[str]: ...
    @property
    def action_names(self) -> List[str]: ...
    @property
    def torque_limits(self) -> List[float]: ...
    @property
    def metadata(self) -> Dict[str, Any]: ...
    @property
    def observation_features(self) -> Dict[str, bool]:
        """The appended observation features it reads, as make() keyword values:
        make(scenario, observation=policy.observation_features)."""

def pull(requests_endpoint: str, out: str, best: bool, version: int, timeout_s: float) -> int: ...
