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

from fuzzyride.checks import check_positive
from fuzzyride.fmus import interface
from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.fmus.vehicle import BUMP_PATTERNS, CORNERS, VehicleParameters, vehicle_refusal
from fuzzyride.synthesis.design import Design

from .master import DEFAULT_STEP, DEFAULT_STOP_TIME, ClosedLoop, Trace
from .scenarios import (
    A_STAR_TOL,
    BUMP_START,
    SMALL_BUMP_LIMIT,
    BumpResult,
    as_design,
    bracket_a_star,
    bump_metrics,
    check_amplitude,
    check_bump_horizon,
    check_step,
)
from .wiring import VEHICLE

#: The car's default forward speed [m/s] on a bump: 20 m/s = 72 km/h, the rear wheels
#: meet the bump (a + b)/V = 0.14 s after the front ones (default car).
DEFAULT_SPEED = 20.0
#: The body's recorded signals whose peaks a car run reports.
BODY_PEAKS = ("heave_acc", "pitch_acc", "roll_acc", "seat_acc")


def vehicle_values(vehicle: VehicleParameters, plant: PlantParameters) -> dict:
    """The vehicle plant's start values of ``vehicle`` and the corner ``plant`` (Mb, the
    quarter car's body, is not a corner parameter of the car: the body is ``mass``)."""
    values = vehicle.as_dict()
    values.update({k: v for k, v in plant.as_dict().items() if k != "Mb"})
    return values


def check_vehicle(vehicle: VehicleParameters) -> VehicleParameters:
    """``vehicle`` if every value is one the plant takes, else ValueError (one line)."""
    reason = vehicle_refusal(vehicle.as_dict())
    if reason:
        raise ValueError(f"vehicle: {reason}")
    return vehicle


def check_pattern(pattern: str) -> str:
    if pattern not in BUMP_PATTERNS:
        raise ValueError(f"bump pattern {pattern!r} must be one of {', '.join(BUMP_PATTERNS)}")
    return pattern


@dataclass(frozen=True)
class CarResult:
    """Metrics of one car run over a bump: per corner (``fl`` ...) the quarter car's, and
    the body's peaks. SI units: m, m/s^2, rad/s^2, N, s."""

    amplitude: float
    pattern: str
    speed: float
    corners: dict[str, BumpResult]
    peak_heave_acc: float
    peak_pitch_acc: float
    peak_roll_acc: float
    peak_seat_acc: float
    stop_contacts: int
    cosim_seconds: float

    @property
    def limit_hit(self) -> bool:
        """Whether any corner reached its stop."""
        return any(r.limit_hit for r in self.corners.values())

    def ratios(self, passive: CarResult) -> dict[str, float]:
        """X of each corner: its peak body acceleration over the passive car's same
        corner on the same bump (NaN where the passive corner does not move)."""
        return {k: (r.peak_body_acc / passive.corners[k].peak_body_acc
                    if passive.corners[k].peak_body_acc > 0 else math.nan)
                for k, r in self.corners.items()}

    def to_dict(self) -> dict:
        return {
            "amplitude": self.amplitude, "pattern": self.pattern, "speed": self.speed,
            "corners": {k: {key: v for key, v in r.to_dict().items()
                            if key not in ("amplitude", "cosim_seconds")}
                        for k, r in self.corners.items()},
            "peak_heave_acc": self.peak_heave_acc, "peak_pitch_acc": self.peak_pitch_acc,
            "peak_roll_acc": self.peak_roll_acc, "peak_seat_acc": self.peak_seat_acc,
            "limit_hit": self.limit_hit, "stop_contacts": self.stop_contacts,
            "cosim_seconds": self.cosim_seconds,
        }


def car_metrics(trace: Trace, amplitude: float, pattern: str, speed: float,
                z1_max: float) -> CarResult:
    """The metrics of a car run's trace."""
    corners = {k: bump_metrics(trace, amplitude, z1_max, corner=f"_{k}",
                               stop_contacts=trace.corner_contacts.get(k, 0))
               for k in CORNERS}
    peaks = {s: float(np.max(np.abs(trace[s]))) for s in BODY_PEAKS}
    return CarResult(amplitude=amplitude, pattern=pattern, speed=speed, corners=corners,
                     peak_heave_acc=peaks["heave_acc"], peak_pitch_acc=peaks["pitch_acc"],
                     peak_roll_acc=peaks["roll_acc"], peak_seat_acc=peaks["seat_acc"],
                     stop_contacts=trace.stop_contacts, cosim_seconds=trace.cosim_seconds)


class CarRunner:
    """Runs the car over bumps with ``design`` on every corner (``rear_design`` on the rear
    axle, default the same), or passive (``design`` None), reusing the five FMU
    instances across runs."""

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
        design, rear = as_design(design), as_design(rear_design)
        if rear is not None and design is None:
            raise ValueError("a rear design needs a design on the front axle (--design)")
        rear = rear or design
        check_bump_horizon(stop_time)
        for d in {id(design): design, id(rear): rear}.values():
            check_step(step, d.inner.lam_t if d is not None else None)
        speed = check_positive("speed", speed, "m/s")
        self.design, self.rear_design = design, rear
        vehicle = vehicle or VehicleParameters()
        self.plant = plant or vehicle.corner  # the corner of all four wheels
        if self.plant.Mb != PlantParameters().Mb:
            raise ValueError(f"plant Mb = {self.plant.Mb!r} kg: the car has no Mb; its "
                             "sprung mass is the vehicle's mass (each corner carries its "
                             "share)")
        self.vehicle = check_vehicle(vehicle.replace(corner=self.plant))
        self.speed = speed
        self.step = step
        self.stop_time = stop_time
        self.fmus = fmus or ensure_fmus()
        self.plant_values = vehicle_values(self.vehicle, self.plant)
        self.plant_values.update(passive=design is None, speed=self.speed)
        self.controller_values = None
        if design is not None:
            self.use(design, rear)
        self.loop = ClosedLoop(self.fmus.vehicle, self.fmus.controller if design else None,
                               wiring=VEHICLE)

    def use(self, design: Design, rear_design: Design | None = None) -> None:
        """Run ``design`` on the front axle and ``rear_design`` (None: ``design``) on the
        rear from the next run on, on the same FMU instances (a runner made with a
        design: a passive runner has no controllers)."""
        self.design, self.rear_design = design, rear_design or design
        front = design.controller_start_values()
        back = self.rear_design.controller_start_values()
        self.controller_values = [front if k.startswith("f") else back for k in CORNERS]

    def trace(self, amplitude: float, pattern: str = "axle", start_time: float = 0.0,
              record_controller: bool | tuple[str, ...] = True) -> Trace:
        """Co-simulate one bump of ``amplitude`` [m] in ``pattern`` from ``start_time``."""
        values = dict(self.plant_values, bump_amplitude=check_amplitude(amplitude),
                      bump_pattern=interface.BUMP_PATTERN_CODES[check_pattern(pattern)])
        return self.loop.run(values, self.controller_values, stop_time=self.stop_time,
                             step=self.step, start_time=start_time,
                             record_controller=record_controller)

    def drive(self, road, sink=None, plant: dict | None = None) -> Trace:
        """Co-simulate the car over ``road`` (a CarRoad: each corner's road_in at the step
        midpoints, no built-in bump) from 0 to its end, the record streamed to ``sink``;
        ``plant``: more start values of every corner (``tire_lift_off``)."""
        values = dict(self.plant_values, **(plant or {}))
        return self.loop.run(values, self.controller_values, stop_time=road.duration,
                             step=self.step, road=road, sink=sink, record_controller=False)

    def run(self, amplitude: float, pattern: str = "axle") -> CarResult:
        """Peaks of one bump, stepping from the bump's start (before it the car is at
        rest, as the quarter car's run)."""
        start = BUMP_START if self.stop_time > BUMP_START else 0.0
        trace = self.trace(amplitude, pattern, start_time=start, record_controller=("F_cmd",))
        return car_metrics(trace, amplitude, pattern, self.speed, self.plant.z1_max)

    def close(self) -> None:
        self.loop.close()

    def __enter__(self) -> CarRunner:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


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
