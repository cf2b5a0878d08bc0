"""A small Box space, used where the ``gymnasium`` package is not installed.

It has the part of ``gymnasium.spaces.Box`` that environments and most
training scripts use: ``shape``, ``low``, ``high``, ``dtype``, ``sample()``,
``contains()`` and ``seed()``. With gymnasium installed, freefloat's spaces
are real ``gymnasium.spaces.Box`` objects instead.
"""

from __future__ import annotations

from typing import Any, Optional, Sequence, Union

import numpy as np

__all__ = ["Box"]


class Box:
    """A box in R^n: every component between ``low`` and ``high`` (which may be infinite)."""

    def __init__(
        self,
        low: Union[float, np.ndarray],
        high: Union[float, np.ndarray],
        shape: Optional[Sequence[int]] = None,
        dtype: Any = np.float32,
        seed: Optional[int] = None,
    ) -> None:
        self.dtype = np.dtype(dtype)
        if shape is None:
            shape = np.shape(low)
        self.shape = tuple(int(s) for s in shape)
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), self.shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), self.shape).copy()
        if np.any(self.low > self.high):
            raise ValueError("Box: low must not exceed high")
        self._rng = np.random.default_rng(seed)

    def seed(self, seed: Optional[int] = None) -> None:
        """Reseeds the generator behind ``sample()``."""
        self._rng = np.random.default_rng(seed)

    def sample(self) -> np.ndarray:
        """A uniform draw where both bounds are finite, a normal one where neither is,
        and a shifted exponential where one is (as gymnasium draws)."""
        low_finite = np.isfinite(self.low)
        high_finite = np.isfinite(self.high)
        out = np.empty(self.shape, dtype=np.float64)
        both = low_finite & high_finite
        out[both] = self._rng.uniform(self.low[both], self.high[both])
        neither = ~low_finite & ~high_finite
        out[neither] = self._rng.normal(size=int(neither.sum()))
        only_low = low_finite & ~high_finite
        out[only_low] = self.low[only_low] + self._rng.exponential(size=int(only_low.sum()))
        only_high = ~low_finite & high_finite
        out[only_high] = self.high[only_high] - self._rng.exponential(size=int(only_high.sum()))
        return out.astype(self.dtype)

    def contains(self, x: Any) -> bool:
        """Whether ``x`` has the box's shape and lies inside it."""
        a = np.asarray(x)
        return a.shape == self.shape and bool(np.all(a >= self.low) and np.all(a <= self.high))

    def __contains__(self, x: Any) -> bool:
        return self.contains(x)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Box)
            and self.shape == other.shape
            and self.dtype == other.dtype
            and np.array_equal(self.low, other.low)
            and np.array_equal(self.high, other.high)
        )

    def __repr__(self) -> str:
        low = self.low.min() if self.low.size else 0
        high = self.high.max() if self.high.size else 0
        return f"Box({low}, {high}, {self.shape}, {self.dtype})"
