"""The full car in the tuning (``tune --vehicle full``, issue 24): its settings, its
scores and its runs.

With :class:`CarTuning` in the settings (``TuningSettings(car=...)``) every bump scenario
``bump:A`` is a run of the full car (cosim/car.py, :class:`~fuzzyride.cosim.car.CarRunner`)
over the axle bump of amplitude A [m] at the car's speed: both front wheels meet the
paper's bump, the rear ones a wheelbase later. Its score (:class:`CarBumpScore`) is the
worst corner's: X the largest of the four corners' X, each against the passive car's same
corner on the same bump, and the peak travel the largest of any corner, so the paper's J
(fitness.py, unchanged) judges the worst corner. A ride scenario ``ride:CLASS,SPEED,
LENGTH,SEED`` is the car on two correlated ISO 8608 tracks (cosim/tracks.py) measured as
``fuzzyride ride --vehicle full`` measures it (:class:`CarRideScore`: the seat's a_w and
the vibration total value, the worst corner's road holding).

One design runs on all four corners or, ``per_axle``, the front design on the front axle
and the rear design on the rear axle (the genes: space.AxleSpace). Plant variants and
the early stop are the quarter car's only.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

from fuzzyride.checks import check_positive
from fuzzyride.cosim.car import (
    BODY_PEAKS,
    DEFAULT_SPEED,
    CarResult,
    CarRunner,
    check_pattern,
    check_vehicle,
)
from fuzzyride.cosim.master import FIXED_STEP
from fuzzyride.cosim.ride import CarRideMeter
from fuzzyride.cosim.stepping import fixed_step
from fuzzyride.cosim.tracks import car_road_from_spec
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.errors import FMUError, StepAccuracyWarning
from fuzzyride.fmus.build import FMUPaths
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.fmus.vehicle import CORNERS, VehicleParameters
from fuzzyride.synthesis.design import Design

from .scenario_set import Scenario

#: The bump pattern of the car's tuning: both front wheels, then both rear ones.
PATTERN = "axle"


@dataclass(frozen=True)
class CarTuning:
    """What a tuning run on the full car adds to its settings.

    Attributes:
        vehicle: the body and its geometry (VehicleParameters); its ``corner`` must be the
            settings' plant (TuningSettings checks), the corner of all four wheels
        speed: the car's speed over the bumps [m/s]: the rear wheels meet a bump
            (a + b) / speed after the front ones
        per_axle: a front and a rear design (the genes twice) instead of one design on
            all four corners
        pattern: the bump pattern of every bump scenario (default axle)
    """

    vehicle: VehicleParameters = field(default_factory=VehicleParameters)
    speed: float = DEFAULT_SPEED
    per_axle: bool = False
    pattern: str = PATTERN

    def __post_init__(self):
        check_vehicle(self.vehicle)  # ValueError (one line)
        object.__setattr__(self, "speed", check_positive("speed", self.speed, "m/s"))
        check_pattern(self.pattern)

    def describe(self) -> dict:
        """JSON-able (the run's settings, the checkpoint's check)."""
        return {"model": "full", "body": self.vehicle.as_dict(), "speed": self.speed,
                "pattern": self.pattern, "per_axle": self.per_axle}


@dataclass(frozen=True)
class CarBumpScore:
    """Metrics of a candidate on one of the car's bump scenarios: the worst corner's X
    (closed/open-loop peak |x_b''| at the corner's body point, 1), its peak body
    acceleration [m/s^2], the largest peak travel [m] and force [N] of any corner, whether
    any corner hit its stop; each corner's X and peak travel; the body's peaks (heave and
    seat [m/s^2], pitch and roll [rad/s^2])."""

    X: float
    peak_body_acc: float
    peak_travel: float
    peak_force: float
    limit_hit: bool
    worst_corner: str
    X_corners: dict[str, float]
    peak_travel_corners: dict[str, float]
    peak_heave_acc: float
    peak_pitch_acc: float
    peak_roll_acc: float
    peak_seat_acc: float

    @classmethod
    def of(cls, result: CarResult, open_loop_peaks: Sequence[float]) -> CarBumpScore:
        """The score of a car run against the passive car's peak |x_b''| [m/s^2] of each
        corner (CORNERS order). The worst corner is the one of largest X (the first in
        CORNERS order of equal ones)."""
        X = {k: result.corners[k].peak_body_acc / p
             for k, p in zip(CORNERS, open_loop_peaks, strict=True)}
        worst = max(CORNERS, key=lambda k: X[k])
        corners = result.corners.values()
        return cls(X=X[worst], peak_body_acc=result.corners[worst].peak_body_acc,
                   peak_travel=max(r.peak_travel for r in corners),
                   peak_force=max(r.peak_force for r in corners),
                   limit_hit=result.limit_hit, worst_corner=worst, X_corners=X,
                   peak_travel_corners={k: r.peak_travel for k, r in result.corners.items()},
                   **{f"peak_{name}": result.body[name] for name in BODY_PEAKS})


@dataclass(frozen=True)
class CarRideScore:
    """Metrics of a candidate on one of the car's rides (docs/ride.md, "The car's ride
    metrics"): the seat's a_w (Wk) [m/s^2] and the vibration total value [m/s^2], the
    body's pitch and roll a_w (We) [rad/s^2]; the worst corner's a_w at its body point
    [m/s^2], RMS dynamic tire load ratio [1] and lift-off fraction [1] (each the largest
    of the four), the largest travel [m], the stop contacts of all corners and the corner
    of the largest tire load ratio. The names the robust fitness reads are the quarter
    car's (``aw_body_acc``, ``rms_tire_load_ratio``, ``lift_off_fraction``)."""

    aw_seat: float
    av_total: float
    aw_pitch: float
    aw_roll: float
    aw_body_acc: float
    rms_tire_load_ratio: float
    lift_off_fraction: float
    max_travel: float
    stop_contacts: int
    tire_load_corner: str

    @classmethod
    def of(cls, m) -> CarRideScore:
        """The score of a :class:`~fuzzyride.cosim.ride.CarRideMetrics`."""
        c = m.corners
        worst = max(CORNERS, key=lambda k: c[k]["rms_tire_load_ratio"])
        return cls(aw_seat=m.aw_seat, av_total=m.av_total, aw_pitch=m.aw_pitch,
                   aw_roll=m.aw_roll, aw_body_acc=max(c[k]["aw_body_acc"] for k in CORNERS),
                   rms_tire_load_ratio=c[worst]["rms_tire_load_ratio"],
                   lift_off_fraction=max(c[k]["lift_off_fraction"] for k in CORNERS),
                   max_travel=max(c[k]["max_travel"] for k in CORNERS),
                   stop_contacts=int(m.stop_contacts), tire_load_corner=worst)


def car_on(car: CarTuning, plant: PlantParameters, variant=()
           ) -> tuple[CarTuning, PlantParameters]:
    """The car and its corner on a plant ``variant`` (name-value pairs: the body's mass,
    Ixx, ... and the corners' parameters but Mb); ValueError (one line) for a bad one."""
    if not variant:
        return car, plant
    v = Vehicle.car(car.vehicle, plant, car.speed).with_changes(dict(variant))
    return dataclasses.replace(car, vehicle=v.body), v.corner


def car_open_loop_peaks(car: CarTuning, plant: PlantParameters, fmus: FMUPaths | None = None,
                        *, step, stop_time: float, amplitudes: Sequence[float],
                        early_stop: bool = False) -> tuple[tuple[float, ...], ...]:
    """The passive car's peak |x_b''| [m/s^2] of each corner (CORNERS order) on the bump
    (``car.pattern``) of each amplitude [m]; ValueError where a corner does not move."""
    with CarRunner(None, vehicle=car.vehicle, plant=plant, fmus=fmus, step=step,
                   stop_time=stop_time, speed=car.speed, early_stop=early_stop) as passive:
        out = []
        for a in amplitudes:
            r = passive.run(a, car.pattern)
            peaks = tuple(r.corners[k].peak_body_acc for k in CORNERS)
            if not all(p > 0 and math.isfinite(p) for p in peaks):
                raise ValueError(f"the passive car's corners do not all move on the "
                                 f"{a!r} m {car.pattern} bump: peaks {peaks}")
            out.append(peaks)
    return tuple(out)


class CarRuns:
    """The car's runs of one evaluator process: one CarRunner for the bumps (the five FMU
    instances kept across candidates: a candidate changes only the controllers' start
    values) and one per ride speed (a fixed step, the road's grid), with the roads made
    once. Not thread-safe."""

    def __init__(self, car: CarTuning, plant: PlantParameters, fmus: FMUPaths, *, step,
                 stop_time: float, early_stop: bool = False):
        self.car, self.plant, self.fmus = car, plant, fmus
        self.step, self.stop_time, self.early_stop = step, stop_time, early_stop
        self._bumps: dict = {}  # plant variant -> CarRunner
        self._rides: dict = {}  # (speed, plant variant) -> CarRunner
        self._roads: dict[str, object] = {}

    def _runner(self, runner: CarRunner | None, front: Design, rear: Design | None,
                step, speed: float, early_stop: bool = False, variant=()) -> CarRunner:
        rear = rear or front
        if runner is None:
            car, plant = car_on(self.car, self.plant, variant)
            with warnings.catch_warnings():  # the settings have warned once already
                warnings.simplefilter("ignore", StepAccuracyWarning)
                return CarRunner(front, rear_design=rear, vehicle=car.vehicle,
                                 plant=plant, fmus=self.fmus, step=step,
                                 stop_time=self.stop_time, speed=speed,
                                 early_stop=early_stop)
        if runner.design is not front or runner.rear_design is not rear:
            runner.use(front, rear)  # the same instances, the candidate's start values
        return runner

    def bump(self, front: Design, rear: Design | None, scenario: Scenario) -> CarResult:
        """The car (on the scenario's plant variant) with ``front`` on the front axle and
        ``rear`` (None: ``front``) on the rear axle over the bump (``car.pattern``) of the
        scenario's amplitude [m]."""
        v = scenario.variant
        runner = self._bumps[v] = self._runner(self._bumps.get(v), front, rear, self.step,
                                               self.car.speed, self.early_stop, v)
        return runner.run(scenario.amplitude, self.car.pattern)

    def ride(self, front: Design, rear: Design | None, scenario: Scenario) -> CarRideScore:
        """The car over the ride ``scenario`` (ISO 8608 class, speed, length, road seed)
        at a fixed step (the settings' or the default), measured as ``car_ride``."""
        step = fixed_step(self.step, FIXED_STEP)  # a road run keeps its uniform grid
        road = self._roads.get(scenario.name)
        if road is None:
            road = self._roads[scenario.name] = car_road_from_spec(
                f"iso8608:{scenario.road_class}",
                vehicle=car_on(self.car, self.plant, scenario.variant)[0].vehicle,
                speed=scenario.speed, length=scenario.length, step=step,
                seed=scenario.road_seed)
        key = (scenario.speed, scenario.variant)
        runner = self._runner(self._rides.get(key), front, rear, step, scenario.speed,
                              variant=scenario.variant)
        self._rides[key] = runner
        meter = CarRideMeter(step, road.measure_from, spectra=False)
        trace = runner.drive(road, meter)
        return CarRideScore.of(meter.metrics(trace.corner_contacts, trace.cosim_seconds))

    def close(self) -> None:
        """Free the FMU instances (new ones are made on the next run)."""
        runners = [*self._bumps.values(), *self._rides.values()]
        self._bumps, self._rides = {}, {}
        for r in runners:
            try:
                r.close()
            except FMUError:
                pass
