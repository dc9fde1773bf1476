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

from fuzzyride.fmus.build import FMUPaths
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.fmus.vehicle import VehicleParameters
from fuzzyride.synthesis.design import Design

from .bumps import BODY_PEAKS, CarResult, car_metrics  # noqa: F401 - re-exported
from .master import DEFAULT_STEP, DEFAULT_STOP_TIME, Trace
from .runner import BumpRunner
from .scenarios import A_STAR_TOL, SweepResult, sweep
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
        early_stop: bool = False,
    ):
        super().__init__(design, vehicle=Vehicle.car(vehicle, plant, speed),
                         rear_design=rear_design, fmus=fmus, step=step, stop_time=stop_time,
                         early_stop=early_stop)

    def trace(self, amplitude: float, pattern: str = "axle", start_time: float = 0.0,
              record_controller: bool | tuple[str, ...] = True) -> Trace:
        """Co-simulate one bump of ``amplitude`` [m] in ``pattern`` from ``start_time``."""
        return super().trace(amplitude, start_time=start_time,
                             record_controller=record_controller, pattern=pattern)

    def run(self, amplitude: float, pattern: str = "axle") -> CarResult:
        """Peaks of one bump, stepping from the bump's start (before it the car is at
        rest, as the quarter car's run)."""
        return super().run(amplitude, pattern)


def car_sweep(design, amplitudes, pattern: str = "axle", *, rear_design=None,
              vehicle: VehicleParameters | None = None, plant: PlantParameters | None = None,
              fmus: FMUPaths | None = None, step: float = DEFAULT_STEP,
              speed: float = DEFAULT_SPEED, a_star_tol: float = A_STAR_TOL,
              stop_time: float = DEFAULT_STOP_TIME, progress=None, runs=None,
              open_loop=None) -> SweepResult:
    """The sweep (scenarios.sweep) of ``design`` (front; ``rear_design`` on the rear axle)
    and of the passive car over ``amplitudes`` [m] in ``pattern`` on the car of
    ``vehicle``, ``plant`` and ``speed``: X(a) per corner against the passive car's same
    corner (``X_corners``), a* on "any corner hits its stop"."""
    return sweep(design, amplitudes, vehicle=Vehicle.car(vehicle, plant, speed),
                 rear_design=rear_design, pattern=pattern, fmus=fmus, step=step,
                 stop_time=stop_time, a_star_tol=a_star_tol, progress=progress, runs=runs,
                 open_loop=open_loop)
