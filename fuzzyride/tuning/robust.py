"""Robustness study: one design over sampled plant variants, on the tuning executors.

For every plant variant (the nominal car with the varied parameters set; the controller
keeps its nominal gains) a sample measures, with the variant's own passive car as the open
loop of X(a):

* ``X_0_5`` - the largest X(a) over the small bumps (a <= 5 cm);
* ``X_max_mid`` - the largest X(a) over 5 cm < a <= the passive a* of that plant (the range
  where the passive car clears the stop and the travel rules work hardest);
* ``a_star`` and ``passive_a_star`` [m] (grid, then bisection to A_STAR_TOL);
* ``stop_contacts_11cm`` - the stop contacts of the 11 cm bump;
* with a road, the ride metrics of :mod:`fuzzyride.cosim.ride` (``ride_*`` keys).

Samples: ``samples`` uniform draws over each parameter's range (numpy's PCG64 from
``seed``), or ``grid`` K points per parameter (all combinations). The study writes
``samples.jsonl`` (a header line with its settings, one line per finished sample, flushed
and fsynced) into its folder as it goes; ``resume`` reads the finished samples back and
runs only the others, so a stopped study loses nothing and gives the same result.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fuzzyride.cosim.scenarios import PassiveResults, as_design, parse_amplitudes, sweep
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.errors import TuningError
from fuzzyride.fmus.build import FMUPaths
from fuzzyride.fmus.vehicle import VehicleParameters

from .executors import Executor, ShipsFMUs

SAMPLES_FILE = "samples.jsonl"
FORMAT = "fuzzyride-robust-study"
#: The amplitude grid of each sample's sweep (a* is refined by bisection beyond it).
GRID = "0.005:0.12:0.005"
STOP_AMPLITUDE = 0.11
#: Summary keys: (name, which way is worse).
SUMMARY = (("X_0_5", "max"), ("X_max_mid", "max"), ("a_star", "min"),
           ("stop_contacts_11cm", "max"))


def parse_range(name: str, text: str, vehicle: Vehicle | None = None
                ) -> tuple[float, float]:
    """``LO:HI`` in SI units, or ``-P%:+P%`` of the nominal value -> (lo, hi); ValueError
    (one line) otherwise. On the car (``vehicle``) the body's parameters too (mass, Ixx,
    Iyy, a, b, ...), and the corners' but Mb."""
    vehicle = vehicle or Vehicle.quarter()
    lo_text, sep, hi_text = text.partition(":")
    if not sep:
        raise ValueError(f"--vary {name}={text}: need LO:HI in SI units or -P%:+P%, e.g. "
                         "Mb=250:350 or Kt=-10%:+10%")
    lo, hi = (vehicle.value(name, part.strip()) for part in (lo_text, hi_text))
    if not lo <= hi:
        raise ValueError(f"--vary {name}={text}: the range runs from {lo:g} up to {hi:g}?")
    vehicle.with_changes({name: lo})  # both ends checked as the plant checks them
    vehicle.with_changes({name: hi})
    return lo, hi


def study_vehicle(vehicle: str = "quarter", body: dict | None = None,
                  speed: float = 20.0) -> Vehicle:
    """The vehicle a study's variants change: the nominal quarter car, or ("full") the car
    of ``body`` (VehicleParameters' values by name) at ``speed`` [m/s]."""
    if vehicle != "full":
        return Vehicle.quarter()
    return Vehicle.car(VehicleParameters().replace(**(body or {})), speed=speed)


@dataclass(frozen=True)
class RobustSettings:
    """What a study measures: the design (a shipped name or a design file), the ranges of
    the varied plant parameters, the sampling, an optional road and the step [s]."""

    design: str
    vary: dict[str, tuple[float, float]]
    samples: int = 0
    seed: int = 1
    grid: int = 0
    road: str | None = None
    speed: float = 20.0
    length: float = 200.0
    road_seed: int = 1
    step: float = 5e-5
    amplitudes: str = GRID
    #: the car's: "full" (every variant the car of ``body`` (VehicleParameters' values by
    #: name) at ``speed`` over the bump ``pattern``), "quarter" (default) the quarter car
    vehicle: str = "quarter"
    body: dict = field(default_factory=dict)
    pattern: str = "axle"

    def __post_init__(self):
        if not self.vary:
            raise ValueError("a robustness study needs at least one --vary NAME=LO:HI")
        if (self.samples > 0) == (self.grid > 0):
            raise ValueError("give either --samples N (random) or --grid K (K points per "
                             "parameter)")

    def variants(self) -> list[dict[str, float]]:
        """The plant variants, in order (the study's sample indices)."""
        names = list(self.vary)
        if self.grid:
            axes = [np.linspace(*self.vary[n], self.grid) if self.grid > 1
                    else np.array([0.5 * sum(self.vary[n])]) for n in names]
            return [dict(zip(names, map(float, p), strict=True))
                    for p in itertools.product(*axes)]
        rng = np.random.default_rng(self.seed)
        lo = np.array([self.vary[n][0] for n in names])
        hi = np.array([self.vary[n][1] for n in names])
        draws = lo + (hi - lo) * rng.random((self.samples, len(names)))
        return [dict(zip(names, map(float, row), strict=True)) for row in draws]

    def base(self) -> Vehicle:
        """The vehicle every variant changes (:func:`study_vehicle`)."""
        return study_vehicle(self.vehicle, self.body, self.speed)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["vary"] = {k: list(v) for k, v in self.vary.items()}
        if self.vehicle != "full":  # the quarter car's settings as they always were
            for key in ("vehicle", "body", "pattern"):
                d.pop(key)
        return d


@dataclass(frozen=True)
class RobustSample(ShipsFMUs):
    """The task the executors run: ``task(x)`` measures the variant x (the varied
    parameters' values, in the settings' order); ``failure`` its result when it failed."""

    settings: RobustSettings
    fmus: FMUPaths
    names: tuple[str, ...] = field(default=())

    def __call__(self, x: Sequence[float]) -> dict:
        return measure_variant(self.settings, self.fmus, dict(zip(self.names, x,
                                                                  strict=True)))

    def failure(self, x: Sequence[float], message: str) -> dict:
        return {"plant": dict(zip(self.names, map(float, x), strict=True)),
                "error": message}


def measure_variant(settings: RobustSettings, fmus: FMUPaths,
                    changes: dict[str, float]) -> dict:
    """The metrics of one plant variant (module docstring)."""
    vehicle = settings.base().with_changes(changes)
    car = vehicle.is_car
    pattern = settings.pattern if car else None
    design = as_design(settings.design)  # once for the sweep and the ride
    grid = parse_amplitudes(settings.amplitudes)
    passive = PassiveResults(fmus=fmus, vehicle=vehicle, step=settings.step, pattern=pattern)
    closed = sweep(design, grid, fmus=fmus, vehicle=vehicle, step=settings.step,
                   open_loop=passive, pattern=pattern)
    open_sweep = sweep(None, grid, fmus=fmus, vehicle=vehicle, step=settings.step,
                       open_loop=passive, pattern=pattern)
    at_stop = int(np.argmin(np.abs(closed.amplitudes - STOP_AMPLITUDE)))
    out: dict[str, Any] = {
        "plant": dict(changes),
        "X_0_5": _finite(closed.X_0_5),
        "X_max_mid": _finite(closed.X_max_over(0.05, open_sweep.a_star)),
        "a_star": closed.a_star, "a_star_found": closed.a_star_found,
        "passive_a_star": open_sweep.a_star,
        "stop_contacts_11cm": closed.closed[at_stop].stop_contacts,
        "step_too_coarse_at": list(closed.coarse),
    }
    if car:
        out["X_0_5_corners"] = {k: _finite(closed.X_0_5_of(k)) for k in closed.X_corners}
    if settings.road:
        out.update(_ride(settings, vehicle, design, fmus))
    return out


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _ride(settings: RobustSettings, vehicle: Vehicle, design, fmus: FMUPaths) -> dict:
    """The ride metrics on the study's road (the car's on two tracks): the quarter car's
    METRICS; the car's seat a_w, a_v and the worst corner's RMS tire load ratio, lift-off
    fraction and travel."""
    from fuzzyride.cosim.ride import METRICS, ride
    from fuzzyride.cosim.tracks import road_for

    road = road_for(vehicle, settings.road, speed=settings.speed, length=settings.length,
                    seed=settings.road_seed, step=settings.step)
    m = ride(design, road, vehicle=vehicle, fmus=fmus, step=settings.step, spectra=False)
    if not vehicle.is_car:
        metrics = m.as_dict()
        return {f"ride_{k}": metrics[k] for k in METRICS}
    return {"ride_aw_seat": m.aw_seat, "ride_av_total": m.av_total,
            **{f"ride_{key}": m.worst(key)[1]
               for key in ("rms_tire_load_ratio", "lift_off_fraction", "max_travel")}}


class StudyLog:
    """samples.jsonl: the header line (format, settings), then one line per sample."""

    def __init__(self, folder: str | Path, settings: RobustSettings, resume: bool):
        self.path = Path(folder) / SAMPLES_FILE
        self.done: dict[int, dict] = {}
        header = {"format": FORMAT, "version": 1, "settings": settings.to_dict()}
        if resume and self.path.is_file():
            lines = self.path.read_text().splitlines()
            first = json.loads(lines[0]) if lines else {}
            if first.get("format") != FORMAT or first.get("settings") != header["settings"]:
                raise TuningError(f"{self.path}: a study of other settings; resume it with "
                                  "the same options, or start it in another folder")
            for line in lines[1:]:
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:  # a line cut by a kill: run that sample again
                    continue
                self.done[row["index"]] = row
            self._file = open(self.path, "a", encoding="utf-8")  # noqa: SIM115
        else:
            if self.path.is_file() and not resume:
                raise TuningError(f"{self.path} exists: --resume it or choose another --out")
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "w", encoding="utf-8")  # noqa: SIM115
            self._write(header)

    def _write(self, row: dict) -> None:
        self._file.write(json.dumps(row) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def add(self, index: int, row: dict) -> None:
        row = {"index": index, **row}
        self.done[index] = row
        self._write(row)

    def close(self) -> None:
        self._file.close()


def run_study(settings: RobustSettings, executor: Executor, fmus: FMUPaths,
              folder: str | Path, *, resume: bool = False,
              progress: Callable[[int, int], None] | None = None) -> dict:
    """Measure every variant not measured yet on ``executor``; returns the study (its
    settings, every sample in order, the summary). Written to ``folder`` as it goes."""
    variants = settings.variants()
    names = tuple(settings.vary)
    log = StudyLog(folder, settings, resume)
    try:
        todo = [i for i in range(len(variants)) if i not in log.done]
        if progress:
            progress(len(variants) - len(todo), len(variants))
        if todo:
            executor.start(RobustSample(settings, fmus, names))

            def on_result(k: int, row: dict) -> None:
                log.add(todo[k], row)
                if progress:
                    progress(len(log.done), len(variants))

            executor.map([tuple(variants[i][n] for n in names) for i in todo],
                         on_result=on_result)
    finally:
        log.close()
    samples = [log.done[i] for i in range(len(variants))]
    return {"settings": settings.to_dict(), "samples": samples,
            "summary": summarize(samples)}


def summarize(samples: list[dict]) -> dict:
    """min/median/max of each summary metric, the worst sample of each, the fraction of
    samples that hit the stop at 11 cm, and the failed samples."""
    ok = [s for s in samples if not s.get("error")]
    out: dict[str, Any] = {"samples": len(samples), "failed": len(samples) - len(ok)}
    keys = [k for k, _ in SUMMARY] + sorted({k for s in ok for k in s if k.startswith("ride_")})
    for key in keys:
        worse = dict(SUMMARY).get(key, "max")
        vals = [(s[key], s) for s in ok if s.get(key) is not None]
        if not vals:
            continue
        x = np.array([v for v, _ in vals], dtype=float)
        worst = max(vals, key=lambda t: t[0]) if worse == "max" else min(vals,
                                                                         key=lambda t: t[0])
        out[key] = {"min": float(x.min()), "median": float(np.median(x)),
                    "max": float(x.max()), "worst_plant": worst[1]["plant"]}
    if ok:
        out["stop_hit_fraction_11cm"] = float(np.mean([s["stop_contacts_11cm"] > 0
                                                       for s in ok]))
    return out
