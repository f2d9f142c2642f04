"""Sweep specifications: how each swept parameter is drawn."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

__all__ = ["Grid", "Normal", "Uniform", "Values", "to_engine"]


@dataclass(frozen=True)
class Uniform:
    """Uniform draws on ``[lo, hi]`` (the parameter's SI unit); needs ``samples=``."""

    lo: float
    hi: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lo) and math.isfinite(self.hi)) or self.hi < self.lo:
            raise ValueError(f"Uniform({self.lo}, {self.hi}): needs finite lo <= hi")


@dataclass(frozen=True)
class Normal:
    """Normal draws of ``mean`` and standard deviation ``std``; needs ``samples=``."""

    mean: float
    std: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mean) and math.isfinite(self.std)) or self.std < 0:
            raise ValueError(f"Normal({self.mean}, {self.std}): needs a finite mean and std >= 0")


@dataclass(frozen=True, init=False)
class Values:
    """Given values: a grid axis without ``samples=``, drawn from (uniformly) with it."""

    values: tuple[float, ...]

    def __init__(self, values: Sequence[float] | np.ndarray) -> None:
        v = tuple(float(x) for x in np.atleast_1d(np.asarray(values, dtype=float)))
        if not v:
            raise ValueError("Values([]): at least one value is needed")
        object.__setattr__(self, "values", v)


@dataclass(frozen=True)
class Grid:
    """``n`` evenly spaced values from ``lo`` to ``hi`` (both included): a grid axis."""

    lo: float
    hi: float
    n: int

    def __post_init__(self) -> None:
        if self.n < 2:
            raise ValueError(f"Grid({self.lo}, {self.hi}, {self.n}): needs n >= 2 points")

    @property
    def values(self) -> tuple[float, ...]:
        """The grid's values, ``lo`` to ``hi``."""
        return tuple(float(x) for x in np.linspace(self.lo, self.hi, self.n))


def to_engine(path: str, spec: Any, samples: int | None) -> Any:
    """The engine's form of one parameter's spec (a tagged tuple)."""
    if isinstance(spec, Uniform):
        return ("uniform", float(spec.lo), float(spec.hi))
    if isinstance(spec, Normal):
        return ("normal", float(spec.mean), float(spec.std))
    if isinstance(spec, (Values, Grid)):
        return ("values", list(spec.values))
    if isinstance(spec, tuple) and len(spec) == 2:
        return ("uniform", float(spec[0]), float(spec[1]))
    if isinstance(spec, (list, np.ndarray)):
        if samples is not None:
            raise ValueError(
                f"params[{path!r}]: a plain list or array with samples= is ambiguous (it would "
                "draw only those values); give bbcore.Values([...]) to draw from them, "
                "bbcore.Uniform(lo, hi) or a (lo, hi) tuple for a range"
            )
        return ("values", [float(x) for x in np.atleast_1d(np.asarray(spec, dtype=float))])
    raise ValueError(
        f"params[{path!r}]: give bbcore.Uniform(lo, hi), bbcore.Normal(mean, std), "
        f"bbcore.Values([...]), bbcore.Grid(lo, hi, n) or a (lo, hi) tuple, not {spec!r}"
    )
