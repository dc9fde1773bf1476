"""Bump scenarios and their metrics: one bump run, amplitude sweeps, X(a), a* and X(0,5).

Definitions (SPEC §8-9):

* peak values are the largest magnitudes over the communication points of the horizon;
* the travel limit counts as hit when the peak travel reaches z1_max (1 - 1e-4), the
  J3 threshold of the paper's fitness;
* X(a) = closed-loop peak |x_b''| / open-loop (passive, F = 0) peak |x_b''| at bump a;
* a* = the largest amplitude that does not hit the limit, bracketed by bisection to
  ``a_star_tol`` (default 0.05 mm) after a grid scan;
* X(0,5) = the largest X(a) over the grid amplitudes 0 < a <= 5 cm.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from fuzzyride.errors import DesignError, FMUError, Interrupted, StepAccuracyWarning
from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.fmus.membership import check_abscissas
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis.design import Design

from .bumps import (  # noqa: F401 - the bump run's pieces, re-exported for the callers
    A_STAR_TOL,
    ACCURATE_STEP,
    BUMP_END,
    BUMP_START,
    COARSE_FCMD_JUMP,
    HIT_TOLERANCE,
    MAX_BUMP_AMPLITUDE,
    MIN_SAMPLES_PER_BUMP,
    SMALL_BUMP_LIMIT,
    STEP_ACCURACY,
    BumpResult,
    _finite,
    as_design,
    bump_metrics,
    bump_scenario,
    check_amplitude,
    check_bump_horizon,
    check_step,
    scenario_amplitude,
)
from .master import DEFAULT_STEP, DEFAULT_STOP_TIME
from .plants import plant_changes
from .runner import BumpRunner  # noqa: F401 - re-exported
from .vehicles import Vehicle


class PassiveResults:
    """Passive (open-loop, F = 0) bump results by amplitude [m] for one plant, step,
    horizon and early-stop choice (``key``), each amplitude simulated once; a fill runs
    the missing amplitudes on one passive runner. Share one between the sweeps, tunings
    and studies of the same settings (the open loop of X(a))."""

    def __init__(self, *, fmus: FMUPaths | None = None, plant: PlantParameters | None = None,
                 step: float = DEFAULT_STEP, stop_time: float = DEFAULT_STOP_TIME,
                 early_stop: bool = False,
                 runner_factory: Callable[[], BumpRunner] | None = None,
                 vehicle: Vehicle | None = None, pattern: str | None = None):
        self.key = passive_key(vehicle or Vehicle.quarter(plant), step, stop_time, early_stop,
                               pattern)
        self.pattern = pattern
        self._factory = runner_factory or (lambda: BumpRunner(
            None, fmus=fmus, plant=plant, vehicle=vehicle, step=step, stop_time=stop_time,
            early_stop=early_stop))
        self._results: dict[float, BumpResult] = {}

    def missing(self, amplitudes: Iterable[float]) -> list[float]:
        return [float(a) for a in amplitudes if float(a) not in self._results]

    def fill(self, amplitudes: Iterable[float],
             on_run: Callable[[], None] | None = None) -> None:
        """Simulate the amplitudes [m] not held yet (``on_run`` after each run)."""
        todo = list(dict.fromkeys(self.missing(amplitudes)))
        if not todo:
            return
        with self._factory() as runner:
            for a in todo:
                self._results[a] = runner.run(a, self.pattern)
                if on_run is not None:
                    on_run()

    def add(self, amplitudes: Iterable[float], results: Iterable[BumpResult]) -> None:
        """Hold results simulated elsewhere (the same settings, :attr:`key`)."""
        for a, r in zip(amplitudes, results, strict=True):
            self._results[float(a)] = r

    def __getitem__(self, amplitude: float) -> BumpResult:
        a = float(amplitude)
        if a not in self._results:
            self.fill([a])
        return self._results[a]

    def peak(self, amplitude: float) -> float:
        """Passive peak |x_b''| [m/s^2] at ``amplitude`` [m]."""
        return self[amplitude].peak_body_acc


def passive_key(vehicle: Vehicle, step, stop_time: float, early_stop: bool,
                pattern: str | None) -> tuple:
    """What passive results of the same settings share: the quarter car's plant, the
    step, the horizon and the early stop; the car's body, speed and bump pattern too."""
    key = (vehicle.corner.as_dict(), step, stop_time, early_stop)
    return key + ((vehicle.body.as_dict(), vehicle.speed, pattern or "axle")
                  if vehicle.is_car else ())


def find_a_star(
    run: Callable[[float], BumpResult], below: float, above: float, tol: float = A_STAR_TOL
) -> tuple[float, float]:
    """Bisect between an amplitude that does not hit (``below``) and one that does
    (``above``) until they are ``tol`` apart; return the bracket (no hit, hit)."""
    while above - below > tol:
        mid = 0.5 * (below + above)
        if run(mid).limit_hit:
            above = mid
        else:
            below = mid
    return below, above


def warn_coarse(amplitudes: Sequence[float], results: Sequence[BumpResult], design: Design,
                step: float) -> None:
    """One StepAccuracyWarning for the runs of ``design`` that are not step-converged."""
    jump = max(r.max_fcmd_step for r in results)
    at = ", ".join(f"{100 * a:.4g}" for a in amplitudes)
    warnings.warn(StepAccuracyWarning(
        f"{design.name} at {at} cm: the force command moved by up to {jump:.0f} N "
        f"({jump / design.inner.F1:.2f} F1) in one step of {step:g} s, so these peaks are "
        "not step-converged (tuned-m2 at 11 cm: +33 % against 1e-5 s); a smaller --step "
        "(1e-5 s) gives them (docs/cosim.md)"), stacklevel=3)


def bracket_a_star(
    run: Callable[[float], BumpResult],
    hits: Mapping[float, bool],
    tol: float = A_STAR_TOL,
    *,
    next_above: Callable[[float], float] = lambda a: 1.25 * a,
    limit: float = 0.5,
) -> tuple[tuple[float, float], bool]:
    """The (no hit, hit) bracket of a* [m] and whether a hit was found, from the limit hits
    already known at some amplitudes (``hits``: amplitude [m] -> hit).

    With a hit among them: bisection between the first hit and the largest amplitude below
    it that does not hit (0 if none). Without: amplitudes above the largest are tried in
    turn (``next_above``, default +25 %) up to ``limit`` [m] until one hits, then bisection;
    none up to the limit gives ((largest tried, inf), False)."""
    if not hits:
        raise ValueError("a* needs the limit hits of at least one amplitude")
    first = min((a for a, hit in hits.items() if hit), default=None)
    if first is not None:
        below = max([0.0, *(a for a, hit in hits.items() if not hit and a < first)])
        return find_a_star(run, below, first, tol), True
    below = max(hits)
    a = next_above(below)
    while a <= limit + 1e-12:
        if run(a).limit_hit:
            return find_a_star(run, below, a, tol), True
        below, a = a, next_above(a)
    return (below, math.inf), False


@dataclass(frozen=True)
class SweepResult:
    """X(a) over an amplitude grid, with a* and X(0,5). Amplitudes in m, peaks in SI.

    The car's: ``X_corners`` the X(a) of each corner against the passive car's same
    corner, ``X`` the worst corner's at each amplitude, ``X_0_5`` the worst corner's; a*
    the largest amplitude at which no corner hits its stop."""

    design: str
    amplitudes: np.ndarray
    closed: tuple[BumpResult, ...]
    open_loop: tuple[BumpResult, ...]
    X: np.ndarray
    a_star: float
    a_star_bracket: tuple[float, float]
    X_0_5: float
    a_star_found: bool
    #: amplitudes [m] whose runs are not step-converged (see BumpRunner.coarse)
    coarse: tuple[float, ...] = ()
    #: the plant parameters that differ from the nominal car (a plant variant), by name
    plant: dict = field(default_factory=dict)
    #: the car's: X(a) by corner, the rear axle's design, the bump pattern, the speed [m/s]
    X_corners: dict = field(default_factory=dict)
    rear_design: str = ""
    pattern: str = ""
    speed: float = math.nan

    def X_0_5_of(self, corner: str | None = None) -> float:
        """The largest X over 0 < a <= 5 cm of the car's ``corner`` (None: the worst)."""
        if corner is None:
            return self.X_0_5
        return _small_max(self.amplitudes, self.X_corners[corner])

    @property
    def X_max_mid(self) -> float:
        """The largest X(a) over MID_BAND (5 cm < a <= 9 cm, where the travel rules work
        hardest); NaN when the grid has no finite point there."""
        return self.X_max_over(*MID_BAND)

    def X_max_over(self, lo: float, hi: float) -> float:
        """The largest finite X(a) over lo < a <= hi [m] of the grid; NaN if none."""
        band = (self.amplitudes > lo + 1e-12) & (self.amplitudes <= hi + 1e-12)
        x = self.X[band]
        x = x[np.isfinite(x)]
        return float(np.max(x)) if x.size else float("nan")

    def to_dict(self) -> dict:
        if self.X_corners:
            return self._car_dict()
        return {
            "design": self.design,
            "plant": dict(self.plant),
            "a_star": self.a_star,
            "a_star_bracket": list(self.a_star_bracket),
            "a_star_found": self.a_star_found,
            "X_0_5": self.X_0_5,
            "X_max_mid": _finite(self.X_max_mid),
            "curve": [
                {"amplitude": float(a), "X": _finite(float(x)),
                 "peak_body_acc": _finite(c.peak_body_acc),
                 "open_loop_peak_body_acc": o.peak_body_acc,
                 "peak_travel": _finite(c.peak_travel), "peak_force": _finite(c.peak_force),
                 "limit_hit": c.limit_hit, **({"error": c.error} if c.error else {})}
                for a, x, c, o in zip(self.amplitudes, self.X, self.closed, self.open_loop,
                                      strict=True)
            ],
            "failed": [float(c.amplitude) for c in self.closed if c.error],
            "step_too_coarse_at": list(self.coarse),
        }

    def _car_dict(self) -> dict:
        return {
            "design": self.design, "rear_design": self.rear_design, "pattern": self.pattern,
            "speed": self.speed, "amplitudes": self.amplitudes.tolist(),
            "X": {k: [None if not math.isfinite(v) else v for v in x]
                  for k, x in self.X_corners.items()},
            "X_0_5": {k: self.X_0_5_of(k) for k in self.X_corners},
            "X_0_5_worst": self.X_0_5,
            "a_star": self.a_star, "a_star_bracket": list(self.a_star_bracket),
            "a_star_found": self.a_star_found,
            "failed": [float(c.amplitude) for c in self.closed if c.error],
            "step_too_coarse_at": list(self.coarse),
            "plant": dict(self.plant),
        }


def _small_max(amplitudes: np.ndarray, X: np.ndarray) -> float:
    """The largest finite X over 0 < a <= 5 cm (NaN if none): X(0,5)."""
    small = (amplitudes <= SMALL_BUMP_LIMIT + 1e-12) & np.isfinite(X)
    return float(np.max(X[small])) if np.any(small) else float("nan")


def parse_amplitudes(spec: str) -> np.ndarray:
    """'START:STOP:STEP' in metres (STOP included) -> grid. Raises ValueError."""
    try:
        start, stop, step = (float(x) for x in spec.split(":"))
    except ValueError:
        raise ValueError(f"amplitudes {spec!r} must be START:STOP:STEP in metres") from None
    if not all(math.isfinite(x) for x in (start, stop, step)) or step <= 0 or stop < start:
        raise ValueError(f"amplitudes {spec!r}: need finite START <= STOP and STEP > 0")
    if start < 0:
        raise ValueError(f"amplitudes {spec!r}: START must be >= 0 m")
    if stop > MAX_BUMP_AMPLITUDE:
        raise ValueError(f"amplitudes {spec!r}: STOP {stop:g} m is beyond "
                         f"{MAX_BUMP_AMPLITUDE} m: lengths are in metres (5 cm is 0.05)")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    grid = start + step * np.arange(n)
    return grid[grid > 0.0]


DEFAULT_AMPLITUDES = "0.0025:0.12:0.0025"
#: The band of X_max_mid [m]: above the paper's 5 cm and up to 9 cm.
MID_BAND = (0.05, 0.09)


def sweep(
    design: Design | None,
    amplitudes: Iterable[float] | None = None,
    *,
    fmus: FMUPaths | None = None,
    plant: PlantParameters | None = None,
    step: float = DEFAULT_STEP,
    stop_time: float = DEFAULT_STOP_TIME,
    a_star_tol: float = A_STAR_TOL,
    progress: Callable[[int, int], None] | None = None,
    open_loop: PassiveResults | None = None,
    early_stop: bool = False,
    runs: Callable[[Design | None, list[float], Callable[[], None]], list[BumpResult]]
    | None = None,
    vehicle: Vehicle | None = None,
    rear_design: Design | None = None,
    pattern: str | None = None,
) -> SweepResult:
    """Bump sweep of a design (None: the passive suspension) over ``amplitudes`` [m], on
    the quarter car of ``plant`` or on ``vehicle`` (the car: ``rear_design`` on its rear
    axle, the bump in ``pattern``, default axle; X per corner, a* on any corner's stop).

    DesignError before any run for abscissas the plant's controller would refuse
    (beyond z1_max, out of order). ``open_loop`` may hold passive results of earlier runs
    with the same plant, step, horizon and early stop (a ValueError otherwise); they are
    reused instead of simulated again, and the ones simulated here are added to it.
    ``early_stop`` ends each run once the response has died out (master.EarlyStop; off by
    default). ``runs(design, amplitudes, tick)`` runs the grid's bumps elsewhere (the
    tuning executors: fuzzyride.tuning.parallel) and returns their results in order,
    calling ``tick`` after each; the a* bisection after the grid runs here. Every run
    starts from reset FMU instances, so the results are those of the serial sweep, bit
    for bit (wall times aside)."""
    design, rear_design = as_design(design), as_design(rear_design)
    check_bump_horizon(stop_time)
    if vehicle is not None and plant is not None:
        raise ValueError("give the plant as the vehicle's corner")
    vehicle = vehicle or Vehicle.quarter(plant)
    vehicle.bump_values(pattern)  # a pattern on the quarter car, an unknown one: refused
    grid = np.asarray(
        list(amplitudes) if amplitudes is not None else parse_amplitudes(DEFAULT_AMPLITUDES),
        dtype=float,
    )
    if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid <= 0):
        raise ValueError("amplitudes must be a non-empty list of finite values > 0 m")
    for a in grid:
        check_amplitude(a)
    grid = np.sort(grid)
    plant = vehicle.corner
    # the controller would refuse such a design at every run, which the sweep records as
    # failed runs (NaN X, a* 0): say why once instead
    reason = design and check_abscissas(design.c, design.d, plant.z1_max)
    if reason:
        raise DesignError(reason, field="c/d", source=design.name)
    fmus = fmus or ensure_fmus()
    cache = open_loop or PassiveResults(fmus=fmus, vehicle=vehicle, step=step,
                                        stop_time=stop_time, early_stop=early_stop,
                                        pattern=pattern)
    if cache.key != passive_key(vehicle, step, stop_time, early_stop, pattern):
        raise ValueError("open_loop holds passive results of other settings (plant, step, "
                         "horizon, early stop, the car's body, speed or pattern) than this "
                         "sweep's")
    missing = cache.missing(grid)
    total = len(missing) + (grid.size if design is not None else 0)
    done = 0

    def tick():
        nonlocal done
        done += 1
        if progress:
            progress(done, total)

    if runs is not None and missing:
        cache.add(missing, runs(None, list(missing), tick))
    cache.fill(missing, on_run=tick)
    opened = [cache[a] for a in grid]
    runner = BumpRunner(design, vehicle=vehicle, rear_design=rear_design, fmus=fmus,
                        step=step, stop_time=stop_time, early_stop=early_stop)

    def run(a: float) -> BumpResult:
        """A closed-loop run; one an FMU refuses (a diverged state) is recorded as failed
        and the sweep goes on (the runner makes fresh instances for the next run)."""
        try:
            return runner.run(a, pattern)
        except FMUError as exc:
            return BumpResult.failed(a, str(exc))

    closed = list(opened) if design is None else []
    try:
        if design is not None and runs is not None:
            closed = list(runs(design, [float(a) for a in grid], tick))
        elif design is not None:
            for a in grid:
                closed.append(run(float(a)))
                tick()
        bracket, found = bracket_a_star(
            run, {float(a): r.limit_hit for a, r in zip(grid, closed, strict=True)},
            a_star_tol)
    except KeyboardInterrupt:
        done = [{"amplitude": r.amplitude, "X": _x_of(r, o, vehicle, json=True),
                 **r.to_dict()} for r, o in zip(closed, opened, strict=False)]
        raise Interrupted(f"sweep interrupted after {len(done)} of {grid.size} amplitudes",
                          {"design": design.name if design else "passive",
                           "interrupted": True, "curve": done}) from None
    finally:
        runner.close()
    ratios = [_x_of(c, o, vehicle) for c, o in zip(closed, opened, strict=True)]
    if vehicle.is_car:
        X_corners = {k: np.array([x[k] for x in ratios]) for k in vehicle.corners}
        X = np.fmax.reduce(np.array(list(X_corners.values())), axis=0)
    else:
        X_corners = {}
        X = np.array(ratios)
    X_0_5 = _small_max(grid, X)
    too_coarse = [c for c in closed if runner.coarse(c)]
    coarse = tuple(float(c.amplitude) for c in too_coarse)
    if coarse:
        warn_coarse(coarse, too_coarse, design, step)
    return SweepResult(
        coarse=coarse,
        design=design.name if design else "passive", amplitudes=grid, closed=tuple(closed),
        open_loop=tuple(opened), X=X, a_star=bracket[0], a_star_bracket=bracket,
        X_0_5=X_0_5, a_star_found=found, plant=plant_changes(plant), X_corners=X_corners,
        **({"rear_design": runner.rear_design.name if runner.rear_design else "passive",
            "pattern": pattern or "axle", "speed": vehicle.speed} if vehicle.is_car else {}),
    )


def _x_of(closed: BumpResult, opened: BumpResult, vehicle: Vehicle, json: bool = False):
    """X of a run: the quarter car's one number, the car's by corner (NaN where the run
    failed); ``json``: NaN as None."""
    if not vehicle.is_car:
        x = closed.peak_body_acc / opened.peak_body_acc
        return _finite(x) if json else x
    x = ({k: math.nan for k in vehicle.corners} if closed.error
         else closed.ratios(opened))
    return {k: _finite(v) for k, v in x.items()} if json else x
