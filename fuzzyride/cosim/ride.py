"""Ride over a road: comfort (ISO 2631-1), road holding and travel of one run, streamed.

:class:`RideMeter` takes the record of a run chunk by chunk (the master's ``sink``), so a
long road needs no full trace; :func:`ride` runs a design (or the passive suspension) on a
vehicle (cosim/vehicles.py) over a road and returns the quarter car's :class:`RideMetrics`
with the Welch spectra of body acceleration and tire load, or the car's
:class:`CarRideMetrics`: per corner the same (a RideMeter on each corner's signals), and
the body's and the seat's comfort.

Definitions (docs/ride.md), over the measured part of the run (t >= ``measure_from``, after
a random road's lead-in); SI units, the unit in each name's docs:

* ``rms_body_acc`` RMS of x_b'' [m/s^2]; ``aw_body_acc`` RMS of the Wk-weighted x_b''
  (the filter runs from t = 0, so its start transient lies in the lead-in) [m/s^2];
  ``vdv`` (integral of a_w(t)^4 dt)^(1/4) [m/s^1.75]; ``crest_factor`` peak over RMS of
  the weighted acceleration [-];
* ``rms_tire_load_ratio`` / ``max_tire_load_ratio``: RMS and largest |dynamic tire load|
  over the static load (Mb + Mw) g [-]; ``lift_off_fraction``: the fraction of the time
  the total tire load is <= 0 (linear tire: when the wheel would have left the ground;
  with the plant's ``tire_lift_off``: when it did) [-];
* ``rms_travel`` / ``max_travel``: RMS and largest |z1| [m]; ``stop_contacts`` the plant's
  count over the whole run; ``rms_force`` RMS of the actuator force F [N].
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.fmus.vehicle import CORNERS

from . import comfort
from .master import FIXED_STEP, UNITS, ClosedLoop, csv_header, output_every, unit_of
from .roads import check_drive
from .scenarios import as_design
from .stepping import fixed_step
from .vehicles import Vehicle

#: The signals a ride run records (plant outputs; u is read from the controller too).
RIDE_SIGNALS = ("body_acc", "tire_force", "tire_load", "z1", "F", "road")
#: Rate the spectra are estimated at [Hz]: the record is block-averaged down to it.
SPECTRUM_RATE = 1000.0
#: Welch segment length [s] of the spectra (resolution 1/SEGMENT Hz).
SEGMENT = 4.0
#: The metrics' names, in the order of tables (units in the module docstring).
METRICS = ("rms_body_acc", "aw_body_acc", "vdv", "crest_factor", "rms_tire_load_ratio",
           "max_tire_load_ratio", "lift_off_fraction", "rms_travel", "max_travel",
           "stop_contacts", "rms_force")
METRIC_UNITS = {"rms_body_acc": "m/s2", "aw_body_acc": "m/s2", "vdv": "m/s1.75",
         "crest_factor": "1", "rms_tire_load_ratio": "1", "max_tire_load_ratio": "1",
         "lift_off_fraction": "1", "rms_travel": "m", "max_travel": "m",
         "stop_contacts": "1", "rms_force": "N", "cosim_seconds": "s"}


@dataclass
class Spectrum:
    """One-sided Welch PSD: frequencies [Hz] and densities [unit^2/Hz]."""

    freq: np.ndarray
    psd: np.ndarray


@dataclass
class RideMetrics:
    """The metrics of one ride (module docstring), the road's description, the wall time
    of the stepping loop [s] and the spectra of body acceleration and dynamic tire load."""

    rms_body_acc: float
    aw_body_acc: float
    vdv: float
    crest_factor: float
    rms_tire_load_ratio: float
    max_tire_load_ratio: float
    lift_off_fraction: float
    rms_travel: float
    max_travel: float
    stop_contacts: int
    rms_force: float
    static_tire_load: float
    measured_seconds: float
    cosim_seconds: float = math.nan
    wall_seconds: float = math.nan
    road: dict = field(default_factory=dict)
    design: str = "passive"
    #: plant start values of the run that are not the nominal car's (a variant, lift-off)
    plant: dict = field(default_factory=dict)
    body_acc_psd: Spectrum | None = None
    tire_force_psd: Spectrum | None = None
    #: the measured part at SPECTRUM_RATE for plots (RideMeter.series)
    series: dict | None = field(default=None, repr=False)

    def as_dict(self) -> dict:
        """The metrics, road and timings (no spectra, no series): JSON-ready."""
        return {k: getattr(self, k) for k in (*METRICS, "static_tire_load",
                                              "measured_seconds", "cosim_seconds",
                                              "wall_seconds", "design", "plant",
                                              "road")}


class RideMeter:
    """Accumulates the metrics over a run's record, fed chunk by chunk (``__call__`` is a
    master ``sink``). Sums in float64; the Wk filter keeps its state across chunks."""

    def __init__(self, step: float, measure_from: float = 0.0, spectra: bool = True,
                 suffix: str = ""):
        self.suffix = suffix  # the car's corner: its signals are body_acc_fl, ...
        self.h = step
        self.fs = 1.0 / step
        self.measure_from = measure_from
        self.comfort = comfort.WeightedAcceleration(self.fs)  # a_w, VDV, crest factor
        self.n = 0
        self.sums = dict.fromkeys(("acc2", "ft2", "z2", "f2"), 0.0)
        self.peaks = dict.fromkeys(("ft", "z1"), 0.0)
        self.lift = 0
        self.static = math.nan
        self.block = max(1, int(round(self.fs / SPECTRUM_RATE))) if spectra else 0
        self._carry = np.empty((0, 4))
        self._decimated: list[np.ndarray] = []

    def __call__(self, rows: np.ndarray, names) -> None:
        sfx = self.suffix
        col = {name.removesuffix(sfx): i for i, name in enumerate(names)
               if name.endswith(sfx)}
        t = rows[:, 0]
        acc = rows[:, col["body_acc"]]
        if math.isnan(self.static) and len(rows):
            self.static = float(rows[0, col["tire_load"]] - rows[0, col["tire_force"]])
        keep = t >= self.measure_from - 0.5 * self.h
        self.comfort.add(acc, keep)
        if not keep.any():
            return
        acc = acc[keep]
        ft = rows[keep, col["tire_force"]]
        z1 = rows[keep, col["z1"]]
        force = rows[keep, col["F"]]
        s = self.sums
        s["acc2"] += float(acc @ acc)
        s["ft2"] += float(ft @ ft)
        s["z2"] += float(z1 @ z1)
        s["f2"] += float(force @ force)
        p = self.peaks
        p["ft"] = max(p["ft"], float(np.max(np.abs(ft))))
        p["z1"] = max(p["z1"], float(np.max(np.abs(z1))))
        self.lift += int(np.count_nonzero(rows[keep, col["tire_load"]] <= 0.0))
        self.n += len(acc)
        if self.block:
            self._decimate(np.column_stack([t[keep], rows[keep, col["road"]], acc, ft]))

    def _decimate(self, cols: np.ndarray) -> None:
        """Block means of ``block`` rows (a mild anti-alias filter) of time, road, body
        acceleration and tire force into the record of the spectra and the plots, the rows
        of an unfinished block carried to the next chunk."""
        cols = np.concatenate([self._carry, cols]) if len(self._carry) else cols
        whole = len(cols) // self.block * self.block
        if whole:
            self._decimated.append(cols[:whole].reshape(-1, self.block, 4).mean(axis=1))
        self._carry = cols[whole:]

    def series(self) -> dict[str, np.ndarray] | None:
        """The measured part at SPECTRUM_RATE: time [s], road [m], body_acc [m/s^2],
        tire_force [N] (block means); None without spectra."""
        if not self._decimated:
            return None
        data = np.concatenate(self._decimated)
        return dict(zip(("time", "road", "body_acc", "tire_force"), data.T, strict=True))

    def spectra(self) -> tuple[Spectrum, Spectrum] | None:
        series = self.series()
        if series is None:
            return None
        fs = self.fs / self.block
        data = np.column_stack([series["body_acc"], series["tire_force"]])
        nper = min(len(data), int(SEGMENT * fs))
        f, p = signal.welch(data, fs=fs, nperseg=nper, axis=0)
        return Spectrum(f, p[:, 0]), Spectrum(f, p[:, 1])

    def measure(self, trace) -> RideMetrics:
        """The metrics of the run whose record this meter was fed (a master Trace)."""
        return self.metrics(trace.stop_contacts, trace.cosim_seconds)

    def metrics(self, stop_contacts: int, cosim_seconds: float = math.nan) -> RideMetrics:
        if self.n == 0:
            raise ValueError(f"the run has no point at or after t = {self.measure_from} s "
                             "to measure")
        n, s, p, c = self.n, self.sums, self.peaks, self.comfort
        spectra = self.spectra()
        return RideMetrics(
            rms_body_acc=math.sqrt(s["acc2"] / n),
            aw_body_acc=c.a_w,
            vdv=c.vdv,
            crest_factor=c.crest_factor,
            rms_tire_load_ratio=math.sqrt(s["ft2"] / n) / self.static,
            max_tire_load_ratio=p["ft"] / self.static,
            lift_off_fraction=self.lift / n,
            rms_travel=math.sqrt(s["z2"] / n),
            max_travel=p["z1"],
            stop_contacts=int(stop_contacts),
            rms_force=math.sqrt(s["f2"] / n),
            static_tire_load=self.static,
            measured_seconds=n * self.h,
            cosim_seconds=cosim_seconds,
            body_acc_psd=spectra[0] if spectra else None,
            tire_force_psd=spectra[1] if spectra else None,
            series=self.series(),
        )


def ride(design, road, *, vehicle: Vehicle | None = None, rear_design=None, fmus=None,
         step: float | str = FIXED_STEP, plant: dict | None = None,
         loop: ClosedLoop | None = None, csv=None, csv_interval: float | None = None,
         spectra: bool = True) -> RideMetrics | CarRideMetrics:
    """Run ``design`` (a Design, a shipped name or a design file; None: the passive
    suspension) on ``vehicle`` (default the quarter car; the car: ``Vehicle.car(...)``
    with ``rear_design`` on its rear axle, default ``design``) over ``road`` (the car's: a
    :class:`~fuzzyride.cosim.tracks.CarRoad`, see :func:`~fuzzyride.cosim.tracks.road_for`)
    and measure it: the quarter car's RideMetrics, the car's CarRideMetrics (per corner
    the quarter car's, and the body's and the seat's). ``plant``: more plant start values
    (``tire_lift_off``, a variant's; on the car every corner's); ``csv``: an open text
    file the record is written to as it streams (every communication point, or every
    ``csv_interval`` [s]). ``loop``: a ClosedLoop of this vehicle to reuse (its controllers
    are used only when a design is given). ``step``: a number [s], or ``"auto"`` for the
    default fixed step (a road run keeps a uniform grid: the Wk filter and the road's
    sampling need one). RoadError before any run for a road whose drive at ``step`` would
    take more than MAX_ROAD_BYTES (fuzzyride/cosim/roads.py)."""
    step = fixed_step(step, FIXED_STEP)
    check_drive(road, step)
    design, rear = as_design(design), as_design(rear_design)
    vehicle = vehicle or Vehicle.quarter()
    if vehicle.is_car and road.speed and road.speed != vehicle.speed:
        vehicle = dataclasses.replace(vehicle, speed=road.speed)
    if rear is not None and (design is None or not vehicle.is_car):
        raise ValueError("a rear design is the car's, beside a design on its front axle")
    values = dict(vehicle.plant_values(passive=design is None), **(plant or {}))
    meter = ride_meter(vehicle, step, road.measure_from, spectra)
    columns = ride_csv_columns(vehicle)
    sink = meter if csv is None else _Tee(meter, csv, step, csv_interval, columns,
                                          {c: unit_of(c) for c in columns})
    own = loop is None
    if own:
        fmus = fmus or ensure_fmus()
        loop = ClosedLoop(vehicle.plant_fmu(fmus),
                          fmus.controller if design is not None else None,
                          wiring=vehicle.wiring)
    wall = _time.perf_counter()
    try:
        trace = loop.run(values, vehicle.controller_values(design, rear),
                         stop_time=road.duration, step=step, road=road, sink=sink,
                         record_controller=False)
    finally:
        if own:
            loop.close()
    wall = _time.perf_counter() - wall
    out = meter.measure(trace)
    out.road = road.describe()
    out.design = design.name if design is not None else "passive"
    if vehicle.is_car:
        out.vehicle = values
        out.rear_design = (rear or design).name if design is not None else "passive"
    else:
        out.plant = {k: v for k, v in values.items() if k != "passive"}
    out.wall_seconds = wall
    return out


def ride_meter(vehicle: Vehicle, step: float, measure_from: float = 0.0,
               spectra: bool = True) -> RideMeter | CarRideMeter:
    """The meter of a ride of ``vehicle`` (a master ``sink``; ``measure(trace)`` gives
    its metrics): the quarter car's RideMeter, the car's CarRideMeter."""
    if vehicle.is_car:
        return CarRideMeter(step, measure_from, spectra=spectra)
    return RideMeter(step, measure_from, spectra=spectra)


def ride_csv_columns(vehicle: Vehicle) -> tuple[str, ...]:
    """The columns of a ride's CSV: the quarter car's _Tee.COLUMNS; the car's time, each
    of CORNER_CSV per corner, the body's BODY_SIGNALS."""
    if not vehicle.is_car:
        return _Tee.COLUMNS
    return ("time", *(f"{s}_{k}" for s in CORNER_CSV for k in CORNERS), *BODY_SIGNALS)


class _Tee:
    """A sink that feeds the meter and writes the CSV columns as the rows stream."""

    COLUMNS = ("time", "road", "body_acc", "z1", "tire_force", "tire_load", "F")

    def __init__(self, meter, out, step: float, interval: float | None,
                 columns: tuple[str, ...] = COLUMNS, units: dict | None = None):
        self.meter, self.out, self.columns = meter, out, columns
        self.units = UNITS if units is None else units
        self.every = 1 if interval is None else output_every(interval, step)
        self.row = 0
        self.header = False

    def __call__(self, rows: np.ndarray, names) -> None:
        self.meter(rows, names)
        col = [list(names).index(c) for c in self.columns]
        if not self.header:
            self.out.write(csv_header(self.columns, self.units) + "\n")
            self.header = True
        first = (-self.row) % self.every
        pick = rows[first :: self.every][:, col]
        self.row += len(rows)
        np.savetxt(self.out, pick, delimiter=",", fmt="%.10g")


# -- the car ------------------------------------------------------------------------------
#: The body's signals a car ride measures (RMS and peak), rad/s^2 for pitch and roll.
BODY_SIGNALS = ("heave_acc", "pitch_acc", "roll_acc", "seat_acc")
#: The car's ride CSV columns beside time (CORNER_CSV per corner, then the body).
CORNER_CSV = ("road", "z1", "body_acc", "F", "tire_force", "tire_load")
#: The metrics of a car corner: the quarter car's ride metrics (a RideMeter's, METRICS)
#: and the corner's static tire load [N].
CORNER_METRICS = (*METRICS, "static_tire_load")


@dataclass
class CarRideMetrics:
    """The metrics of one car ride: per corner (``fl`` ...) the quarter car's
    (CORNER_METRICS; ``spectra``: per corner its body acceleration's and dynamic tire
    load's PSD, as the quarter car's), and for the body and the seat: ``aw_seat`` (Wk on
    seat_acc) [m/s^2], ``vdv_seat`` [m/s^1.75], ``aw_pitch`` and ``aw_roll`` (We on
    pitch_acc, roll_acc) [rad/s^2], ``av_total`` sqrt(sum (k_j a_w,j)^2) with the
    seat-surface factors (comfort.K_Z, K_ROLL, K_PITCH) [m/s^2], RMS and peak of
    BODY_SIGNALS; the road."""

    corners: dict
    aw_seat: float
    vdv_seat: float
    aw_pitch: float
    aw_roll: float
    av_total: float
    body: dict
    stop_contacts: int
    measured_seconds: float
    design: str = "passive"
    rear_design: str = "passive"
    #: the vehicle plant's start values of the run (body, corner, speed)
    vehicle: dict = field(default_factory=dict)
    road: dict = field(default_factory=dict)
    cosim_seconds: float = math.nan
    wall_seconds: float = math.nan
    #: corner -> (body acceleration PSD, dynamic tire load PSD), None without spectra
    spectra: dict = field(default_factory=dict, repr=False)

    def worst(self, key: str) -> tuple[str, float]:
        """The corner of the largest ``key`` (one of CORNER_METRICS; the first in CORNERS
        order on a tie) and that value."""
        corner = max(CORNERS, key=lambda k: self.corners[k][key])
        return corner, self.corners[corner][key]

    def as_dict(self) -> dict:
        return {"vehicle": self.vehicle, "design": self.design,
                "rear_design": self.rear_design, "corners": self.corners,
                "aw_seat": self.aw_seat, "vdv_seat": self.vdv_seat,
                "aw_pitch": self.aw_pitch, "aw_roll": self.aw_roll,
                "av_total": self.av_total, **self.body,
                "stop_contacts": self.stop_contacts,
                "measured_seconds": self.measured_seconds,
                "cosim_seconds": self.cosim_seconds, "wall_seconds": self.wall_seconds,
                "road": self.road}


class CarRideMeter:
    """A car ride's metrics fed chunk by chunk (a master ``sink``): a RideMeter per corner
    on its suffixed signals, the seat's Wk and the body's pitch and roll We meters."""

    def __init__(self, step: float, measure_from: float = 0.0, spectra: bool = True):
        self.h, self.measure_from = step, measure_from
        self.corners = {k: RideMeter(step, measure_from, spectra=spectra, suffix=f"_{k}")
                        for k in CORNERS}
        fs = 1.0 / step
        self.weighted = {"seat_acc": comfort.WeightedAcceleration(fs, "k"),
                         "pitch_acc": comfort.WeightedAcceleration(fs, "e"),
                         "roll_acc": comfort.WeightedAcceleration(fs, "e")}
        self.sum2 = dict.fromkeys(BODY_SIGNALS, 0.0)
        self.peak = dict.fromkeys(BODY_SIGNALS, 0.0)

    def __call__(self, rows: np.ndarray, names) -> None:
        for meter in self.corners.values():
            meter(rows, names)
        col = {name: i for i, name in enumerate(names)}
        keep = rows[:, 0] >= self.measure_from - 0.5 * self.h
        for name, meter in self.weighted.items():
            meter.add(rows[:, col[name]], keep)
        for name in BODY_SIGNALS:
            x = rows[keep, col[name]]
            if x.size:
                self.sum2[name] += float(x @ x)
                self.peak[name] = max(self.peak[name], float(np.max(np.abs(x))))

    def measure(self, trace) -> CarRideMetrics:
        """The metrics of the run whose record this meter was fed (a master Trace)."""
        return self.metrics(trace.corner_contacts, trace.cosim_seconds)

    def metrics(self, corner_contacts: dict, cosim_seconds: float = math.nan
                ) -> CarRideMetrics:
        corners, spectra = {}, {}
        for k, meter in self.corners.items():
            metrics = meter.metrics(corner_contacts.get(k, 0))
            m = metrics.as_dict()
            corners[k] = {key: m[key] for key in CORNER_METRICS}
            spectra[k] = ((metrics.body_acc_psd, metrics.tire_force_psd)
                          if metrics.body_acc_psd is not None else None)
        n = self.corners[CORNERS[0]].n
        seat, pitch, roll = (self.weighted[s] for s in ("seat_acc", "pitch_acc", "roll_acc"))
        body = {}
        for name in BODY_SIGNALS:
            body[f"rms_{name}"] = math.sqrt(self.sum2[name] / n)
            body[f"peak_{name}"] = self.peak[name]
        return CarRideMetrics(
            corners=corners, aw_seat=seat.a_w, vdv_seat=seat.vdv, aw_pitch=pitch.a_w,
            aw_roll=roll.a_w, av_total=comfort.vibration_total_value(seat.a_w, roll.a_w,
                                                                     pitch.a_w),
            body=body, measured_seconds=n * self.h,
            stop_contacts=sum(corner_contacts.values()), cosim_seconds=cosim_seconds,
            spectra=spectra)
