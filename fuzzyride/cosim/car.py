"""The full car on bumps: the vehicle plant FMU and one controller instance per corner.

A corner is measured as the quarter car is (:func:`~fuzzyride.cosim.scenarios.bump_metrics`
on its signals: peak body acceleration at the corner's point, peak travel, peak force,
stop contacts, limit hit); the body adds its peak heave, pitch and roll accelerations and
the seat's vertical one. X(a) of a corner is its peak against the passive car's same
corner on the same road (:meth:`CarResult.ratios`).

Bump patterns (the plant's built-in bump, fuzzyride/fmus/vehicle.py): ``axle`` (both
front wheels meet the paper's bump at 0.5-0.75 s, the rear ones a wheelbase later at the
car's speed), ``left``/``right`` (one track), ``diagonal`` (front left, then rear right).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fuzzyride.fmus.build import FMUPaths
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.fmus.vehicle import CORNERS, VehicleParameters
from fuzzyride.synthesis.design import Design

from .bumps import BODY_PEAKS, CarResult, car_metrics  # noqa: F401 - re-exported
from .master import DEFAULT_STEP, DEFAULT_STOP_TIME, Trace
from .runner import BumpRunner
from .scenarios import (
    A_STAR_TOL,
    SMALL_BUMP_LIMIT,
    bracket_a_star,
)
from .vehicles import (  # noqa: F401 - the car's pieces, here too for this module's callers
    DEFAULT_SPEED,
    Vehicle,
    check_pattern,
    check_vehicle,
    vehicle_values,
)


class CarRunner(BumpRunner):
    """The BumpRunner of the car (``Vehicle.car(vehicle, plant, speed)``) with the car's
    signatures: ``trace(amplitude, pattern)`` and ``run(amplitude, pattern)``."""

    def __init__(
        self,
        design: Design | str | None = None,
        *,
        rear_design: Design | str | None = None,
        vehicle: VehicleParameters | None = None,
        plant: PlantParameters | None = None,
        fmus: FMUPaths | None = None,
        step: float = DEFAULT_STEP,
        stop_time: float = DEFAULT_STOP_TIME,
        speed: float = DEFAULT_SPEED,
    ):
        if rear_design is not None and design is None:
            raise ValueError("a rear design needs a design on the front axle (--design)")
        super().__init__(design, vehicle=Vehicle.car(vehicle, plant, speed),
                         rear_design=rear_design, fmus=fmus, step=step, stop_time=stop_time)

    def trace(self, amplitude: float, pattern: str = "axle", start_time: float = 0.0,
              record_controller: bool | tuple[str, ...] = True) -> Trace:
        """Co-simulate one bump of ``amplitude`` [m] in ``pattern`` from ``start_time``."""
        return super().trace(amplitude, start_time=start_time,
                             record_controller=record_controller, pattern=pattern)

    def run(self, amplitude: float, pattern: str = "axle") -> CarResult:
        """Peaks of one bump, stepping from the bump's start (before it the car is at
        rest, as the quarter car's run)."""
        return super().run(amplitude, pattern)


@dataclass(frozen=True)
class CarSweepResult:
    """X(a) of every corner over an amplitude grid for one bump pattern, with the car's
    a* (the largest amplitude at which no corner hits its stop) and X(0,5) per corner.
    Amplitudes in m."""

    design: str
    rear_design: str
    pattern: str
    speed: float
    amplitudes: np.ndarray
    closed: tuple[CarResult, ...]
    open_loop: tuple[CarResult, ...]
    #: corner -> X(a) over the grid
    X: dict[str, np.ndarray]
    a_star: float
    a_star_bracket: tuple[float, float]
    a_star_found: bool

    def X_0_5(self, corner: str | None = None) -> float:
        """The largest X over 0 < a <= 5 cm of ``corner``, or of the worst corner (None)."""
        small = self.amplitudes <= SMALL_BUMP_LIMIT + 1e-12
        corners = [corner] if corner else list(self.X)
        values = [x for k in corners for x in self.X[k][small] if math.isfinite(x)]
        return max(values) if values else math.nan

    def to_dict(self) -> dict:
        return {
            "design": self.design, "rear_design": self.rear_design, "pattern": self.pattern,
            "speed": self.speed, "amplitudes": self.amplitudes.tolist(),
            "X": {k: [None if not math.isfinite(v) else v for v in x]
                  for k, x in self.X.items()},
            "X_0_5": {k: self.X_0_5(k) for k in self.X}, "X_0_5_worst": self.X_0_5(),
            "a_star": self.a_star, "a_star_bracket": list(self.a_star_bracket),
            "a_star_found": self.a_star_found,
        }


def car_sweep(design, amplitudes, pattern: str = "axle", *, rear_design=None,
              vehicle: VehicleParameters | None = None, plant: PlantParameters | None = None,
              fmus: FMUPaths | None = None, step: float = DEFAULT_STEP,
              speed: float = DEFAULT_SPEED, a_star_tol: float = A_STAR_TOL,
              stop_time: float = DEFAULT_STOP_TIME, progress=None) -> CarSweepResult:
    """The car's bump sweep of ``design`` (front; ``rear_design`` on the rear axle) and of
    the passive car over ``amplitudes`` [m] in ``pattern``: X(a) per corner against the
    passive car's same corner, a* by the quarter car's bracket and bisection
    (scenarios.bracket_a_star) on "any corner hits its stop". ``progress(done, total)``
    after each run of the grid; ``stop_time`` [s] ends each run."""
    grid = np.asarray(sorted(float(a) for a in amplitudes))
    opts = dict(vehicle=vehicle, plant=plant, fmus=fmus, step=step, speed=speed,
                stop_time=stop_time)
    total, done = 2 * len(grid), 0
    with CarRunner(design, rear_design=rear_design, **opts) as car, \
            CarRunner(None, **opts) as passive:
        closed, open_ = [], []
        for a in grid:
            for runner, out in ((car, closed), (passive, open_)):
                out.append(runner.run(a, pattern))
                done += 1
                if progress is not None:
                    progress(done, total)
        hits = {float(a): r.limit_hit for a, r in zip(grid, closed, strict=True)}
        (below, above), found = bracket_a_star(lambda a: car.run(a, pattern), hits,
                                               a_star_tol)
    X = {k: np.array([c.ratios(p)[k] for c, p in zip(closed, open_, strict=True)])
         for k in CORNERS}
    front = car.design.name if car.design else "passive"
    rear = car.rear_design.name if car.rear_design else front
    return CarSweepResult(design=front, rear_design=rear, pattern=pattern, speed=car.speed,
                          amplitudes=grid, closed=tuple(closed), open_loop=tuple(open_),
                          X=X, a_star=below, a_star_bracket=(below, above),
                          a_star_found=found)
