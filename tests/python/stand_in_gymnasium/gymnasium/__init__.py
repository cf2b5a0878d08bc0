"""A minimal stand-in of gymnasium's interface (Env, spaces.Box, register, make),
for testing freefloat's Gymnasium path where the real package is not installed.
It has only what freefloat uses and what a Gymnasium user calls."""

import importlib

import numpy as np

from . import spaces  # noqa: F401

registry = {}


class Env:
    metadata = {"render_modes": []}
    np_random = None

    def reset(self, *, seed=None, options=None):
        if seed is not None or self.np_random is None:
            self.np_random = np.random.default_rng(seed)

    @property
    def unwrapped(self):
        return self


class EnvSpec:
    def __init__(self, id, entry_point, kwargs):
        self.id, self.entry_point, self.kwargs = id, entry_point, dict(kwargs or {})


def register(id, entry_point, kwargs=None, **_):
    if id in registry:
        raise ValueError(f"{id} is already registered")
    registry[id] = EnvSpec(id, entry_point, kwargs)


def make(id, **kwargs):
    spec = registry[id]
    module, _, attr = spec.entry_point.partition(":")
    cls = getattr(importlib.import_module(module), attr)
    env = cls(**{**spec.kwargs, **kwargs})
    env.spec = spec
    return env
