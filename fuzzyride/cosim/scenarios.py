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
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.fmus.parameters import PlantParameters, RoadBump
from fuzzyride.synthesis.design import Design

from .master import DEFAULT_STEP, DEFAULT_STOP_TIME, ClosedLoop, EarlyStop, Trace

HIT_TOLERANCE = 1e-4  # relative: limit hit when peak travel >= z1_max (1 - 1e-4)
A_STAR_TOL = 5e-5  # m
SMALL_BUMP_LIMIT = 0.05  # m: the "a <= 5 cm" of X(0,5)
BUMP_START = RoadBump().start  # s: the plant FMU's default bump_start
BUMP_END = BUMP_START + RoadBump().duration  # s: where the early stop may begin


def bump_scenario(amplitude: float) -> str:
    """The name of the bump scenario of ``amplitude`` [m]: ``bump:0.05`` (the amplitude as
    Python's repr, so the name gives back the exact float)."""
    return f"bump:{float(amplitude)!r}"


def scenario_amplitude(name: str) -> float:
    """The amplitude [m] of a bump scenario name (``bump:A``); ValueError otherwise."""
    kind, _, value = name.partition(":")
    try:
        amplitude = float(value)
    except ValueError:
        amplitude = math.nan
    if kind != "bump" or not math.isfinite(amplitude):
        raise ValueError(f"scenario {name!r} must be bump:AMPLITUDE (metres), e.g. bump:0.05")
    return amplitude


@dataclass(frozen=True)
class BumpResult:
    """Metrics of one bump run. SI units: m, m/s^2, N, s."""

    amplitude: float
    peak_body_acc: float
    peak_travel: float
    peak_force: float
    limit_hit: bool
    stop_contacts: int
    cosim_seconds: float

    def to_dict(self) -> dict:
        return {
            "amplitude": self.amplitude, "peak_body_acc": self.peak_body_acc,
            "peak_travel": self.peak_travel, "peak_force": self.peak_force,
            "limit_hit": self.limit_hit, "stop_contacts": self.stop_contacts,
            "cosim_seconds": self.cosim_seconds,
        }


def bump_metrics(trace: Trace, amplitude: float, z1_max: float) -> BumpResult:
    peak_travel = float(np.max(np.abs(trace["z1"])))
    return BumpResult(
        amplitude=amplitude,
        peak_body_acc=float(np.max(np.abs(trace["body_acc"]))),
        peak_travel=peak_travel,
        peak_force=float(np.max(np.abs(trace["F"]))),
        limit_hit=bool(peak_travel >= z1_max * (1.0 - HIT_TOLERANCE)),
        stop_contacts=trace.stop_contacts,
        cosim_seconds=trace.cosim_seconds,
    )


class BumpRunner:
    """Runs bumps for one controller (``design``) or for the passive suspension
    (``design`` None), reusing one pair of FMU instances across runs."""

    def __init__(
        self,
        design: Design | None = None,
        *,
        fmus: FMUPaths | None = None,
        plant: PlantParameters | None = None,
        step: float = DEFAULT_STEP,
        stop_time: float = DEFAULT_STOP_TIME,
        start_at_bump: bool = True,
        early_stop: bool = False,
    ):
        self.design = design
        self.start_at_bump = start_at_bump
        self.early_stop = EarlyStop(after=BUMP_END) if early_stop else None
        self.fmus = fmus or ensure_fmus()
        self.plant = plant or PlantParameters()
        self.step = step
        self.stop_time = stop_time
        self.controller_values = design.controller_start_values() if design else None
        self.loop = ClosedLoop(self.fmus.plant, self.fmus.controller if design else None)
        defaults = PlantParameters()
        self.plant_values = {k: v for k, v in self.plant.as_dict().items()
                             if v != getattr(defaults, k)}
        self.plant_values["passive"] = design is None

    def trace(self, amplitude: float, eta_signals: int = 0, start_time: float = 0.0,
              record_controller: bool = True) -> Trace:
        """Co-simulate one bump of ``amplitude`` [m] from ``start_time`` [s]; the full trace
        (of the controller only u unless ``record_controller``)."""
        if not math.isfinite(amplitude):
            raise ValueError(f"bump amplitude {amplitude!r} m is not finite")
        values = dict(self.plant_values, bump_amplitude=float(amplitude))
        return self.loop.run(values, self.controller_values, stop_time=self.stop_time,
                             step=self.step, eta_signals=eta_signals, start_time=start_time,
                             early_stop=self.early_stop, record_controller=record_controller)

    def run(self, amplitude: float) -> BumpResult:
        """Peaks of one bump. With ``start_at_bump`` (default) the stepping starts when the
        bump does: before it the road is flat, the initial state is zero and the controller
        commands nothing, so plant and controller are exactly at rest and the peaks are
        those of the full horizon (tests/cosim/test_closed_loop.py)."""
        start = BUMP_START if self.start_at_bump and self.stop_time > BUMP_START else 0.0
        return bump_metrics(self.trace(amplitude, start_time=start, record_controller=False),
                            amplitude, self.plant.z1_max)

    def close(self) -> None:
        self.loop.close()

    def __enter__(self) -> BumpRunner:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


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


@dataclass(frozen=True)
class SweepResult:
    """X(a) over an amplitude grid, with a* and X(0,5). Amplitudes in m, peaks in SI."""

    design: str
    amplitudes: np.ndarray
    closed: tuple[BumpResult, ...]
    open_loop: tuple[BumpResult, ...]
    X: np.ndarray
    a_star: float
    a_star_bracket: tuple[float, float]
    X_0_5: float
    a_star_found: bool

    def to_dict(self) -> dict:
        return {
            "design": self.design,
            "a_star": self.a_star,
            "a_star_bracket": list(self.a_star_bracket),
            "a_star_found": self.a_star_found,
            "X_0_5": self.X_0_5,
            "curve": [
                {"amplitude": float(a), "X": float(x), "peak_body_acc": c.peak_body_acc,
                 "open_loop_peak_body_acc": o.peak_body_acc, "peak_travel": c.peak_travel,
                 "peak_force": c.peak_force, "limit_hit": c.limit_hit}
                for a, x, c, o in zip(self.amplitudes, self.X, self.closed, self.open_loop,
                                      strict=True)
            ],
        }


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
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    grid = start + step * np.arange(n)
    return grid[grid > 0.0]


DEFAULT_AMPLITUDES = "0.0025:0.12:0.0025"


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
    open_loop: dict[float, BumpResult] | None = None,
    early_stop: bool = False,
) -> SweepResult:
    """Bump sweep of a design (None: the passive suspension) over ``amplitudes`` [m].

    ``open_loop`` may hold passive results by amplitude from an earlier sweep with the same
    plant, step and horizon; they are reused instead of simulated again, and the ones
    simulated here are added to it. ``early_stop`` ends each run once the response has
    died out (master.EarlyStop; off by default)."""
    grid = np.asarray(
        list(amplitudes) if amplitudes is not None else parse_amplitudes(DEFAULT_AMPLITUDES),
        dtype=float,
    )
    if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid <= 0):
        raise ValueError("amplitudes must be a non-empty list of finite values > 0 m")
    grid = np.sort(grid)
    fmus = fmus or ensure_fmus()
    plant = plant or PlantParameters()
    cache = open_loop if open_loop is not None else {}
    missing = [float(a) for a in grid if float(a) not in cache]
    total = len(missing) + (grid.size if design is not None else 0)
    done = 0

    def tick():
        nonlocal done
        done += 1
        if progress:
            progress(done, total)

    passive = BumpRunner(None, fmus=fmus, plant=plant, step=step, stop_time=stop_time,
                         early_stop=early_stop)
    runner = passive
    try:
        if design is not None:
            runner = BumpRunner(design, fmus=fmus, plant=plant, step=step, stop_time=stop_time,
                                early_stop=early_stop)
        for a in missing:
            cache[a] = passive.run(a)
            tick()
        opened = [cache[float(a)] for a in grid]
        closed = opened
        if design is not None:
            closed = []
            for a in grid:
                closed.append(runner.run(float(a)))
                tick()
        hits = [i for i, r in enumerate(closed) if r.limit_hit]
        if hits:
            i = hits[0]
            below = float(grid[i - 1]) if i > 0 else 0.0
            bracket = find_a_star(runner.run, below, float(grid[i]), a_star_tol)
            found = True
        else:
            bracket, found = _search_above(runner.run, float(grid[-1]), a_star_tol)
    finally:
        passive.close()
        runner.close()
    X = np.array([c.peak_body_acc / o.peak_body_acc for c, o in zip(closed, opened,
                                                                      strict=True)])
    small = grid <= SMALL_BUMP_LIMIT + 1e-12
    X_0_5 = float(np.max(X[small])) if np.any(small) else float("nan")
    return SweepResult(
        design=design.name if design else "passive", amplitudes=grid, closed=tuple(closed),
        open_loop=tuple(opened), X=X, a_star=bracket[0], a_star_bracket=bracket,
        X_0_5=X_0_5, a_star_found=found,
    )


def _search_above(run, start: float, tol: float, limit: float = 0.5):
    """No grid amplitude hit: grow the amplitude by 25 % until one hits (up to ``limit``)."""
    below = start
    a = start * 1.25
    while a <= limit:
        if run(a).limit_hit:
            return find_a_star(run, below, a, tol), True
        below, a = a, a * 1.25
    return (below, math.inf), False
