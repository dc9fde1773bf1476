"""One bump run and its metrics (SPEC §8-9): the bump's constants and input checks, the
step's accuracy, scenario names, the result of a run (a vehicle's: per corner and for
the body where there is one) and the metrics of a trace.

* peak values are the largest magnitudes over the communication points of the horizon;
* the travel limit counts as hit when the peak travel reaches z1_max (1 - 1e-4), the
  J3 threshold of the paper's fitness.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fuzzyride.errors import StepAccuracyWarning
from fuzzyride.fmus.parameters import RoadBump
from fuzzyride.fmus.vehicle import CORNERS
from fuzzyride.synthesis.design import Design, resolve_design

from .master import DEFAULT_STOP_TIME, Trace
from .stepping import step_control

HIT_TOLERANCE = 1e-4  # relative: limit hit when peak travel >= z1_max (1 - 1e-4)
A_STAR_TOL = 5e-5  # m
SMALL_BUMP_LIMIT = 0.05  # m: the "a <= 5 cm" of X(0,5)
BUMP_START = RoadBump().start  # s: the plant FMU's default bump_start
BUMP_END = BUMP_START + RoadBump().duration  # s: where the early stop may begin
#: Largest bump amplitude a run accepts [m]: far beyond any road bump a quarter car meets
#: (the stop is hit from 9.4 cm passive); above it the input is taken for a unit mistake.
MAX_BUMP_AMPLITUDE = 0.5


def check_amplitude(amplitude: float) -> float:
    """``amplitude`` [m] as a float if it is finite and |a| <= MAX_BUMP_AMPLITUDE; else a
    ValueError with the hint that lengths are in metres."""
    a = float(amplitude)
    if not math.isfinite(a):
        raise ValueError(f"bump amplitude {amplitude!r} m is not finite")
    if abs(a) > MAX_BUMP_AMPLITUDE:
        raise ValueError(f"bump amplitude {a:g} m is beyond {MAX_BUMP_AMPLITUDE} m: lengths "
                         "are in metres (a 5 cm bump is 0.05)")
    return a


def as_design(design) -> Design | None:
    """A Design from a Design, a shipped design's name or a design file (gains synthesized
    when the design has none); None stays None (the passive suspension)."""
    if design is None or isinstance(design, Design):
        return design
    if isinstance(design, (str, Path)):
        return resolve_design(design)
    raise TypeError(f"design must be a Design, the name of a shipped design or a design "
                    f"file, or None for the passive suspension; not {type(design).__name__}")


#: Measured error of the peaks against the continuous-time reference (paper-C2fs, the
#: worse of 5 and 11 cm; docs/cosim.md, benchmarks/results/step_study.json): step [s] ->
#: (peak body acceleration, peak force), relative.
STEP_ACCURACY = ((5e-5, 0.0012, 0.0026), (1e-4, 0.058, 0.117), (2e-4, 0.126, 0.228),
                 (5e-4, 0.96, 0.37), (1e-3, 1.77, 0.82))
#: Largest step whose peaks are within 0.3 % (the default).
ACCURATE_STEP = STEP_ACCURACY[0][0]
#: A bump is sampled at least this many times, or the run is refused.
MIN_SAMPLES_PER_BUMP = 20
#: A force command that moves by more than this fraction of F1 in one communication step
#: marks a run whose peaks are not step-converged (tuned-m2 at 9 and 11 cm: 0.55-0.68 F1,
#: peaks +22-33 % against 1e-5 s; every other shipped design <= 0.36 F1 and <= 1.7 %).
COARSE_FCMD_JUMP = 0.5


def check_step(step: float, lam_t: float | None) -> None:
    """Refuse a step [s] no bump run can be trusted with, warn beyond the accuracy table.

    Refused (ValueError): a step that samples the bump fewer than MIN_SAMPLES_PER_BUMP
    times, and for a controller (its inner-loop pole ``lam_t`` [1/s]; None: the passive
    suspension) a step at or beyond the stability limit of its sampled force-tracking
    loop, h * lam_t >= 2. Warned (StepAccuracyWarning): a controller step beyond
    ACCURATE_STEP, with the error the table gives for it. ``"auto"`` (step control, the
    default) or a StepControl: nothing to check here (its steps are bounded by its own
    settings and the controller's hint)."""
    if step_control(step) is not None:
        return
    duration = RoadBump().duration
    if not (math.isfinite(step) and 0 < step <= duration / MIN_SAMPLES_PER_BUMP):
        raise ValueError(f"step {step:g} s samples the {duration:g} s bump fewer than "
                         f"{MIN_SAMPLES_PER_BUMP} times: the peaks would be missed; the "
                         f"largest accurate step is {ACCURATE_STEP:g} s")
    if lam_t is None or step <= ACCURATE_STEP:
        return
    if step * lam_t >= 2.0:
        raise ValueError(f"step {step:g} s is beyond the stability limit of the sampled "
                         f"force-tracking loop (h * lam_t = {step * lam_t:.3g} >= 2, "
                         f"h < {2.0 / lam_t:.3g} s): the largest accurate step is "
                         f"{ACCURATE_STEP:g} s (peaks within 0.3 %)")
    worse = [row for row in STEP_ACCURACY if row[0] >= step]
    acc, force = worse[0][1:] if worse else STEP_ACCURACY[-1][1:]
    more = "" if worse else "more than "
    warnings.warn(StepAccuracyWarning(
        f"step {step:g} s is beyond {ACCURATE_STEP:g} s, the largest step whose peaks are "
        f"within 0.3 %: expect errors up to {more}{100 * acc:.3g} % on the peak "
        f"acceleration and {more}{100 * force:.3g} % on the peak force once the actuator "
        "saturates (docs/cosim.md)"), stacklevel=3)


def check_bump_horizon(stop_time: float) -> None:
    """Refuse a horizon [s] that ends before the bump does (its peaks would all be 0)."""
    if not stop_time > BUMP_END:
        raise ValueError(f"stop time {stop_time:g} s ends before the bump does ({BUMP_START:g}-"
                         f"{BUMP_END:g} s): give a stop time > {BUMP_END:g} s (default "
                         f"{DEFAULT_STOP_TIME:g} s)")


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


#: The body's recorded signals whose peaks a car run reports.
BODY_PEAKS = ("heave_acc", "pitch_acc", "roll_acc", "seat_acc")


@dataclass(frozen=True)
class BumpResult:
    """Metrics of one bump run of a vehicle. SI units: m, m/s^2, rad/s^2, N, s.

    The quarter car's: its corner's peaks. The car's: per corner (``corners``: fl, fr, rl,
    rr, each the quarter car's metrics of its signals) and the body's peaks (``body``:
    heave_acc, pitch_acc, roll_acc, seat_acc), its bump ``pattern`` and ``speed``; the
    top-level peaks are then the largest over the corners, ``limit_hit`` any corner's and
    ``stop_contacts`` their sum."""

    amplitude: float
    peak_body_acc: float
    peak_travel: float
    peak_force: float
    limit_hit: bool
    stop_contacts: int
    cosim_seconds: float
    #: why the run has no metrics (an FMU refused it: the state diverged, ...); "" if it ran
    error: str = ""
    #: largest change of the force command F_cmd over one communication step [N] (NaN:
    #: passive, or not recorded); beyond COARSE_FCMD_JUMP * F1 the step is too coarse
    max_fcmd_step: float = math.nan
    #: the car's: its corners' metrics by corner, its body's peaks, its bump pattern and
    #: speed [m/s] (empty, "" and NaN on the quarter car)
    corners: dict = field(default_factory=dict, hash=False)
    body: dict = field(default_factory=dict, hash=False)
    pattern: str = ""
    speed: float = math.nan

    @classmethod
    def failed(cls, amplitude: float, error: str) -> BumpResult:
        """A run that ended in an FMU error: no peaks (NaN); counted as hitting the limit
        in the a* search, since its state left every bound."""
        nan = math.nan
        return cls(amplitude=amplitude, peak_body_acc=nan, peak_travel=nan, peak_force=nan,
                   limit_hit=True, stop_contacts=0, cosim_seconds=0.0, error=error)

    @classmethod
    def of_corners(cls, amplitude: float, corners: dict, body: dict, pattern: str,
                   speed: float, stop_contacts: int, cosim_seconds: float) -> BumpResult:
        """The car's result of its ``corners``' results and its ``body``'s peaks."""
        rs = corners.values()
        return cls(amplitude=amplitude, peak_body_acc=max(r.peak_body_acc for r in rs),
                   peak_travel=max(r.peak_travel for r in rs),
                   peak_force=max(r.peak_force for r in rs),
                   limit_hit=any(r.limit_hit for r in rs), stop_contacts=stop_contacts,
                   cosim_seconds=cosim_seconds,
                   max_fcmd_step=max(r.max_fcmd_step for r in rs), corners=dict(corners),
                   body=dict(body), pattern=pattern, speed=speed)

    def ratios(self, passive: BumpResult) -> dict[str, float]:
        """X of each corner (the quarter car's one: ""): its peak body acceleration over
        the passive vehicle's same corner on the same bump (NaN where it does not move)."""
        mine = self.corners or {"": self}
        theirs = passive.corners or {"": passive}
        return {k: (r.peak_body_acc / theirs[k].peak_body_acc
                    if theirs[k].peak_body_acc > 0 else math.nan) for k, r in mine.items()}

    def to_dict(self) -> dict:
        if self.corners:
            return self._car_dict()
        out = {
            "amplitude": self.amplitude, "peak_body_acc": _finite(self.peak_body_acc),
            "peak_travel": _finite(self.peak_travel), "peak_force": _finite(self.peak_force),
            "limit_hit": self.limit_hit, "stop_contacts": self.stop_contacts,
            "cosim_seconds": self.cosim_seconds,
        }
        if self.error:
            out["error"] = self.error
        if not math.isnan(self.max_fcmd_step):
            out["max_fcmd_step"] = self.max_fcmd_step
        return out

    def _car_dict(self) -> dict:
        return {
            "amplitude": self.amplitude, "pattern": self.pattern, "speed": self.speed,
            "corners": {k: {key: v for key, v in r.to_dict().items()
                            if key not in ("amplitude", "cosim_seconds")}
                        for k, r in self.corners.items()},
            **{f"peak_{name}": self.body[name] for name in BODY_PEAKS},
            "limit_hit": self.limit_hit, "stop_contacts": self.stop_contacts,
            "cosim_seconds": self.cosim_seconds,
        }


def _finite(x: float) -> float | None:
    """x, or None (JSON null) for NaN."""
    return None if math.isnan(x) else x


def bump_metrics(trace: Trace, amplitude: float, z1_max: float, corner: str = "",
                 stop_contacts: int | None = None) -> BumpResult:
    """The metrics of one corner's bump run: the quarter car's (``corner`` "") or a car's
    corner (``"_fl"``: its signals z1_fl, body_acc_fl, F_fl, F_cmd_fl) with its own count
    of stop contacts (default: the trace's)."""
    peak_travel = float(np.max(np.abs(trace[f"z1{corner}"])))
    fcmd = f"F_cmd{corner}"
    return BumpResult(
        amplitude=amplitude,
        peak_body_acc=float(np.max(np.abs(trace[f"body_acc{corner}"]))),
        peak_travel=peak_travel,
        peak_force=float(np.max(np.abs(trace[f"F{corner}"]))),
        limit_hit=bool(peak_travel >= z1_max * (1.0 - HIT_TOLERANCE)),
        stop_contacts=trace.stop_contacts if stop_contacts is None else stop_contacts,
        cosim_seconds=trace.cosim_seconds,
        max_fcmd_step=(float(np.max(np.abs(np.diff(trace[fcmd]))))
                       if fcmd in trace.names and len(trace.data) > 1 else math.nan),
    )


def car_metrics(trace: Trace, amplitude: float, pattern: str, speed: float,
                z1_max: float) -> BumpResult:
    """The metrics of a car run's trace: per corner the quarter car's metrics of its
    signals, the body's peaks."""
    corners = {k: bump_metrics(trace, amplitude, z1_max, corner=f"_{k}",
                               stop_contacts=trace.corner_contacts.get(k, 0))
               for k in CORNERS}
    body = {s: float(np.max(np.abs(trace[s]))) for s in BODY_PEAKS}
    return BumpResult.of_corners(amplitude, corners, body, pattern, speed,
                                 trace.stop_contacts, trace.cosim_seconds)
