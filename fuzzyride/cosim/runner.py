"""The one runner of bump runs: a design (or the passive suspension) on a vehicle, the
quarter car or the full car (fuzzyride/cosim/vehicles.py), reusing its FMU instances
across runs."""

from __future__ import annotations

import math

from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis.design import Design

from .bumps import (
    BUMP_END,
    BUMP_START,
    COARSE_FCMD_JUMP,
    BumpResult,
    as_design,
    bump_metrics,
    car_metrics,
    check_amplitude,
    check_bump_horizon,
    check_step,
)
from .master import DEFAULT_STEP, DEFAULT_STOP_TIME, ClosedLoop, Trace
from .stepping import step_control
from .vehicles import Vehicle


class BumpRunner:
    """Runs bumps for one controller (``design``) or for the passive suspension
    (``design`` None) on a ``vehicle`` (default the quarter car of ``plant``; the car:
    ``Vehicle.car(...)``, with ``rear_design`` on its rear axle, default ``design``),
    reusing the FMU instances (the plant and a controller per corner) across runs."""

    def __init__(
        self,
        design: Design | None = None,
        *,
        vehicle: Vehicle | None = None,
        rear_design: Design | None = None,
        fmus: FMUPaths | None = None,
        plant: PlantParameters | None = None,
        step: float = DEFAULT_STEP,
        stop_time: float = DEFAULT_STOP_TIME,
        start_at_bump: bool = True,
        early_stop: bool = False,
    ):
        design, rear = as_design(design), as_design(rear_design)
        if vehicle is not None and plant is not None:
            raise ValueError("give the plant as the vehicle's corner (Vehicle.quarter(plant), "
                             "Vehicle.car(body, plant))")
        vehicle = vehicle or Vehicle.quarter(plant)
        if rear is not None and not vehicle.is_car:
            raise ValueError("a rear design is the car's: the quarter car has one corner")
        if rear is not None and design is None:
            raise ValueError("a rear design needs a design on the front axle (--design)")
        rear = rear or (design if vehicle.is_car else None)
        check_bump_horizon(stop_time)
        for d in {id(design): design, id(rear): rear}.values():
            check_step(step, d.inner.lam_t if d is not None else None)
        self.vehicle = vehicle
        self.design, self.rear_design = design, rear
        self.start_at_bump = start_at_bump
        self.early_stop = vehicle.early_stop(BUMP_END) if early_stop else None
        self.fmus = fmus or ensure_fmus()
        self.plant = vehicle.corner
        self.step = step
        self.step_controlled = step_control(step) is not None
        self.stop_time = stop_time
        self.controller_values = vehicle.controller_values(design, rear)
        self.loop = ClosedLoop(vehicle.plant_fmu(self.fmus),
                               self.fmus.controller if design else None, wiring=vehicle.wiring)
        self.plant_values = vehicle.plant_values(passive=design is None)

    @property
    def speed(self) -> float:
        """The car's speed over a bump [m/s] (the quarter car has none: NaN)."""
        return self.vehicle.speed if self.vehicle.is_car else math.nan

    def use(self, design: Design, rear_design: Design | None = None) -> None:
        """Run ``design`` (and on the car's rear axle ``rear_design``, default ``design``)
        from the next run on, on the same FMU instances (a runner made with a design: a
        passive runner has no controllers); nothing to do for the designs it runs."""
        rear = (rear_design or design) if self.vehicle.is_car else None
        if design is self.design and rear is self.rear_design:
            return
        self.design, self.rear_design = design, rear
        self.controller_values = self.vehicle.controller_values(design, rear_design)

    def trace(self, amplitude: float, pattern: str | None = None, *, eta_signals: int = 0,
              start_time: float = 0.0,
              record_controller: bool | tuple[str, ...] = True) -> Trace:
        """Co-simulate one bump of ``amplitude`` [m] (on the car in ``pattern``, default
        axle; the quarter car has none) from ``start_time`` [s]; the full trace (of the
        controller only u unless ``record_controller``; ``eta_signals`` memberships of
        each controller)."""
        values = dict(self.plant_values, bump_amplitude=check_amplitude(amplitude),
                      **self.vehicle.bump_values(pattern))
        return self.loop.run(values, self.controller_values, stop_time=self.stop_time,
                             step=self.step, eta_signals=eta_signals, start_time=start_time,
                             early_stop=self.early_stop, record_controller=record_controller)

    def run(self, amplitude: float, pattern: str | None = None) -> BumpResult:
        """Peaks of one bump (on the car in ``pattern``, default axle). With
        ``start_at_bump`` (default) the stepping starts when the bump does: before it the
        road is flat, the initial state is zero and the controller commands nothing, so
        plant and controller are exactly at rest and the peaks are those of the full
        horizon (tests/cosim/test_closed_loop.py)."""
        start = BUMP_START if self.start_at_bump and self.stop_time > BUMP_START else 0.0
        trace = self.trace(amplitude, pattern, start_time=start, record_controller=("F_cmd",))
        return self.metrics(trace, amplitude, pattern)

    def metrics(self, trace: Trace, amplitude: float, pattern: str | None = None):
        """The metrics of a trace of this runner: the quarter car's BumpResult, the car's
        BumpResult with corners and a body."""
        if not self.vehicle.is_car:
            return bump_metrics(trace, amplitude, self.plant.z1_max)
        return car_metrics(trace, amplitude, pattern or "axle", self.speed,
                           self.plant.z1_max)

    def coarse(self, result: BumpResult) -> bool:
        """Whether ``result`` (a run of this runner) is not step-converged: its force
        command moved by more than COARSE_FCMD_JUMP * F1 in one step (on the car: at a
        corner)."""
        if self.design is None or self.step_controlled:
            return False
        return result.max_fcmd_step > COARSE_FCMD_JUMP * self.design.inner.F1  # of any corner

    def close(self) -> None:
        self.loop.close()

    def __enter__(self) -> BumpRunner:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
