"""Fitness of a candidate: a function of its metrics per named scenario (SPEC §8).

An evaluation maps scenario names (``bump:0.05``, ``bump:0.11``, ...) to metrics; a
fitness names the scenarios it reads (``scenarios``) and turns their metrics into J (to be
maximised) and its terms. :class:`PaperFitness` is the paper's J and the default; any
frozen, picklable object with the same two members can replace it (``TuningSettings``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from fuzzyride.cosim.scenarios import bump_scenario, scenario_amplitude

#: Bump amplitudes of the paper's fitness [m].
SMALL_BUMP = 0.05
LARGE_BUMP = 0.11


class ScenarioMetrics(Protocol):
    """What a fitness reads of one scenario: X (closed/open-loop peak |x_b''|, 1) and the
    peak travel [m]."""

    X: float
    peak_travel: float


class Fitness(Protocol):
    """A fitness over named scenarios (see the module docstring)."""

    @property
    def scenarios(self) -> tuple[str, ...]: ...

    def __call__(self, metrics: Mapping[str, ScenarioMetrics], z1_max: float
                 ) -> tuple[float, tuple[float, ...]]: ...

    def describe(self) -> dict: ...


def fitness_terms(X5: float, X11: float, Z1: float, z1_max: float) -> tuple[float, float, float]:
    """(J1, J2, J3) of SPEC §8 for X(5 cm), X(11 cm) (closed/open-loop peak |x_b''|
    ratios, 1) and the peak travel Z1 [m] at 11 cm, with rattle-space limit z1_max [m]."""
    for name, v in (("X5", X5), ("X11", X11), ("Z1", Z1)):
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"{name} = {v!r} must be a finite number >= 0")
    if not (math.isfinite(z1_max) and z1_max > 0.0):
        raise ValueError(f"z1_max = {z1_max!r} m must be a finite number > 0")
    J1 = 1500.0 * X5 if X5 < 1.0 / 3.0 else (1500.0 / 3.0) * (3.0 * X5) ** 4
    J2 = 0.0 if X11 <= 2.0 / 3.0 else 100.0 * (1.5 * X11 - 1.0)
    J3 = 1e6 if z1_max - Z1 < 1e-4 * z1_max else 0.0
    return J1, J2, J3


def fitness(X5: float, X11: float, Z1: float, z1_max: float) -> float:
    """The paper's fitness J = 1 / (J1 + J2 + J3) (SPEC §8), to be maximised.

    The exact forms of J1 and J2 are read from a garbled PDF; this reading makes both
    continuous (J1 = 500 and J2 = 0 at the thresholds X = 1/3 and X = 2/3). Any
    module-level function with this signature can replace it (``PaperFitness(function=)``).
    """
    total = math.fsum(fitness_terms(X5, X11, Z1, z1_max))
    return math.inf if total == 0.0 else 1.0 / total


def check_small_bumps(bumps: Sequence[float]) -> None:
    """Raise ValueError unless every small bump is a finite amplitude in (0, 11 cm) [m]."""
    for a in bumps:
        if not (math.isfinite(a) and 0.0 < a < LARGE_BUMP):
            raise ValueError(f"small bump {a!r} m must be > 0 and < {LARGE_BUMP} m")


@dataclass(frozen=True)
class PaperFitness:
    """The paper's J over bump scenarios: J1 of the largest X over ``small`` (the 5 cm bump;
    with extra small bumps, closer to X(0,5)), J2 of X at ``large`` (11 cm), J3 of the
    peak travel at ``large``. ``function`` J(X_small, X_large, Z1, z1_max) is a module-level
    function (picklable); its terms are always :func:`fitness_terms`'s."""

    small: tuple[str, ...] = (bump_scenario(SMALL_BUMP),)
    large: str = bump_scenario(LARGE_BUMP)
    function: Callable[[float, float, float, float], float] = fitness

    def __post_init__(self):
        if not self.small:
            raise ValueError("the paper's fitness needs at least one small-bump scenario")
        for name in (*self.small, self.large):
            scenario_amplitude(name)  # ValueError for a name that is not a bump
        check_small_bumps([scenario_amplitude(n) for n in self.small])

    @classmethod
    def with_small_bumps(cls, amplitudes: Sequence[float] = (),
                         function: Callable[[float, float, float, float], float] = fitness
                         ) -> PaperFitness:
        """The paper's J, with extra small bumps [m] whose X joins X(5 cm) in J1 (the
        largest counts); () is the paper's J."""
        check_small_bumps(amplitudes)
        small = (bump_scenario(SMALL_BUMP), *(bump_scenario(a) for a in amplitudes))
        return cls(small=small, function=function)

    @property
    def scenarios(self) -> tuple[str, ...]:
        """The scenarios to simulate, in order: 5 cm, 11 cm, then the extra small bumps."""
        return (self.small[0], self.large, *self.small[1:])

    @property
    def small_bumps(self) -> tuple[float, ...]:
        """The extra small-bump amplitudes [m] (beyond 5 cm)."""
        return tuple(scenario_amplitude(n) for n in self.small[1:])

    def __call__(self, metrics: Mapping[str, ScenarioMetrics], z1_max: float
                 ) -> tuple[float, tuple[float, float, float]]:
        """(J, (J1, J2, J3)) of the metrics by scenario name; ValueError or ArithmeticError
        for metrics the fitness cannot judge."""
        X_small = max(metrics[n].X for n in self.small)
        large = metrics[self.large]
        J = float(self.function(X_small, large.X, large.peak_travel, z1_max))
        return J, fitness_terms(X_small, large.X, large.peak_travel, z1_max)

    def describe(self) -> dict:
        f = self.function
        out = {"fitness_function": f"{f.__module__}.{f.__qualname__}"}
        if self.small_bumps:  # only when on, as the paper's J has none
            out["small_bumps"] = list(self.small_bumps)
        return out
