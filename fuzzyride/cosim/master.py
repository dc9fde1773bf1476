"""The co-simulation master: plant and controller FMUs stepped together with fmpy.

Two levels, like FMPy's own ``FMU2Slave``:

* :class:`ClosedLoop` holds the two instances and runs the explicit loop in
  :meth:`ClosedLoop.run` - read it to see exactly what happens at each communication
  point;
* :func:`simulate` is the one-call function on top.

Order at each communication point t (Gauss-Seidel, no one-step delay): read the plant's
outputs y(t) -> set them as the controller's inputs -> read u(t), which the controller
computes from those inputs (direct feedthrough) -> set u(t) on the plant -> step the
controller and the plant from t to t + h. The plant has no direct feedthrough, so this
order has no algebraic loop.

The FMI calls of the loop are each instance's fast path (fmu.py,
:meth:`~fuzzyride.cosim.fmu.FMUInstance.fast_calls`): value references, value buffers and
the other arguments prepared once per run, the FMI functions' ctypes entry points called
with no Python wrapper. The loop checks the status each returns and writes into a
preallocated record.
"""

from __future__ import annotations

import math
import time as _time
from ctypes import byref, c_double
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fuzzyride.errors import FMUError, FMUFileError
from fuzzyride.fmus import interface
from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.fmus.vehicle import CORNERS

from .fmu import FMUInstance, load_fmu
from .interrupts import POLL_EVERY, REQUEST, leave
from .stepping import AUTO, HINT, StepControl, adaptive_loop, fixed_step, step_control
from .wiring import PLANT_SIGNALS, QUARTER_CAR, Wiring, controller_calls

#: Controller outputs recorded at every communication point (u first: it feeds the plant).
CONTROLLER_SIGNALS = tuple(s.name for s in interface.CONTROLLER_OUTPUTS)
UNITS = interface.units()
#: The fixed communication step of the FMUs' default experiment and of road runs [s].
FIXED_STEP = interface.DEFAULT_STEP
#: The step setting of every bump run unless a fixed step is asked for: step control.
DEFAULT_STEP = AUTO
DEFAULT_STOP_TIME = interface.DEFAULT_STOP_TIME  # s
#: Largest record a run may allocate [bytes] (one float64 per signal and communication
#: point): 2 GiB holds 15 min of a closed loop at the default step; refused above.
MAX_RECORD_BYTES = 2 * 2**30


@dataclass(frozen=True)
class EarlyStop:
    """Stop the stepping once the response has died out (an option; off by default).

    From ``after`` [s] on (the end of the excitation: the bump's end), checked every
    ``window`` [s]: the run stops when over the last window each of |z1|, |body_acc| and
    |F| stayed below ``fraction`` of its peak so far. Checked, not proven: on 52 runs (the
    three paper designs and the passive suspension, 0.5-12 cm) no peak of the full
    horizon came after such a stop even with fraction 0.5 (docs/cosim.md); the default
    0.3 keeps a margin. Off by default for that reason.
    """

    after: float
    window: float = 0.05
    fraction: float = 0.3
    signals: tuple[str, ...] = ("z1", "body_acc", "F")

    def __post_init__(self):
        if not (math.isfinite(self.after) and math.isfinite(self.window) and self.window > 0
                and 0.0 < self.fraction < 1.0):
            raise ValueError(f"early stop needs finite after, window > 0 s and 0 < fraction "
                             f"< 1, not {self}")


class _StopRule:
    """EarlyStop evaluated on the record of a run (columns ``names`` after time), for a
    fixed step (checked every ``every`` rows from row ``first``) and for step control
    (checked by time, fuzzyride/cosim/stepping.py)."""

    def __init__(self, rule: EarlyStop, names, h: float | None = None, t0: float = 0.0):
        self.rule = rule
        self.cols = [1 + names.index(s) for s in rule.signals]
        if h is not None:
            self.every = max(1, int(round(rule.window / h)))
            self.first = max(self.every,
                             int(math.ceil((rule.after - t0) / h - 1e-9)) + self.every)
        self.fraction = rule.fraction
        self.peak = np.zeros(len(self.cols))  # peaks of the rows up to the last check
        self.seen = 0  # rows folded into ``peak``

    def settled(self, rec: np.ndarray, k: int, first: int) -> bool:
        """At row k of ``rec``: the rows since the last check join the running peaks; True
        when rows ``first``..k all stay below ``fraction`` of them."""
        new = np.abs(rec[self.seen : k + 1, self.cols])
        self.peak = np.maximum(self.peak, new.max(axis=0))
        self.seen = k + 1
        recent = np.abs(rec[first : k + 1, self.cols]).max(axis=0)
        return bool(np.all(recent <= self.fraction * self.peak))


@dataclass(frozen=True)
class Trace:
    """Recorded signals of one co-simulation.

    ``data`` is a structured array with one row per communication point and one field per
    signal (``time`` first); ``units`` maps each field to its unit. ``stop_contacts`` is
    the plant's count of contacts with the rattle-space stop; ``cosim_seconds`` the wall
    time of the stepping loop alone.
    """

    data: np.ndarray
    units: dict[str, str]
    stop_contacts: int
    cosim_seconds: float
    step: float
    stopped_early: bool = False
    #: the StepControl of a run whose master chose the steps (``step`` is then its first
    #: step and the rows are at the points taken), None for a fixed step
    step_control: object = None
    #: the car's stop contacts by corner (``fl`` ...; ``stop_contacts`` is their sum),
    #: empty for the quarter car
    corner_contacts: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    @property
    def names(self) -> tuple[str, ...]:
        return self.data.dtype.names

    def to_csv(self, path: str | Path, interval: float | None = None) -> None:
        """Write the trace as CSV with a header line of names and units: every
        communication point, or one row every ``interval`` [s] (a multiple of the step,
        rounded; the first and the last point always)."""
        rows = self.data.view((np.float64, len(self.names)))
        if interval is not None and self.step_control is not None:
            # variable steps: the first point at or after each multiple of the interval
            check_interval(interval)
            t = rows[:, 0]
            grid = t[0] + interval * np.arange(int((t[-1] - t[0]) / interval) + 1)
            keep = np.unique(np.r_[np.searchsorted(t, grid - 1e-12), len(rows) - 1])
            rows = rows[keep[keep < len(rows)]]
        elif interval is not None:
            every = output_every(interval, self.step)
            keep = np.unique(np.r_[np.arange(0, len(rows), every), len(rows) - 1])
            rows = rows[keep]
        np.savetxt(path, rows, delimiter=",", header=csv_header(self.names, self.units),
                   comments="", fmt="%.10g")


def csv_header(names, units: dict[str, str] = UNITS) -> str:
    """The header line of a CSV of signals: ``name [unit]``, comma separated."""
    return ",".join(f"{n} [{units.get(n, '')}]" for n in names)


def check_interval(interval: float) -> None:
    """ValueError (one line) for an output interval [s] that is not a finite number > 0."""
    if not (math.isfinite(interval) and interval > 0):
        raise ValueError(f"output interval {interval!r} s must be a finite number > 0")


def output_every(interval: float, step: float) -> int:
    """Communication points per output row of ``interval`` [s] at ``step`` [s] (rounded,
    at least 1); ValueError (one line) for an interval that is not a number > 0."""
    check_interval(interval)
    return max(1, int(round(interval / step)))


@dataclass
class ClosedLoop:
    """The plant FMU and (unless ``controller`` is None) one controller instance per
    corner of ``wiring`` (one for the quarter car, four for the car), instantiated once and
    reset between runs. Use as a context manager so instances are always freed."""

    plant_fmu: Path
    controller_fmu: Path | None = None
    wiring: Wiring = QUARTER_CAR
    _plant: FMUInstance | None = field(default=None, init=False, repr=False)
    _ctrls: list = field(default_factory=list, init=False, repr=False)
    _used: bool = field(default=False, init=False, repr=False)

    def _instances(self) -> tuple[FMUInstance, list[FMUInstance]]:
        if not self._used:  # a swapped pair would fail later on a variable it lacks
            _check_model(self.plant_fmu, self.wiring.plant_model, "plant")
            if self.controller_fmu is not None:
                _check_model(self.controller_fmu, interface.CONTROLLER_MODEL, "controller")
        if self._plant is None:
            self._plant = FMUInstance(self.plant_fmu, role=self.wiring.plant_model)
        if self.controller_fmu is not None and not self._ctrls:
            k = self.wiring.controllers
            self._ctrls = [FMUInstance(self.controller_fmu, role=interface.CONTROLLER_MODEL
                                       + (f" {sfx.lstrip('_')}" if k > 1 else ""))
                           for sfx in self.wiring.suffix]
        if self._used:
            self._plant.reset()
            for ctrl in self._ctrls:
                ctrl.reset()
        self._used = True
        return self._plant, self._ctrls

    def close(self) -> None:
        for inst in (*self._ctrls, self._plant):
            if inst is not None:
                inst.free()
        self._plant, self._ctrls = None, []
        self._used = False

    def __enter__(self) -> ClosedLoop:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _controller_values(self, values) -> list[dict]:
        """One dict of start values per controller: ``values`` a dict (every controller)
        or a sequence of one per controller."""
        k = self.wiring.controllers
        if values is None or isinstance(values, dict):
            return [dict(values or {}) for _ in range(k)]
        values = [dict(v or {}) for v in values]
        if len(values) != k:
            raise ValueError(f"{len(values)} sets of controller start values for {k} "
                             "controllers")
        return values

    def run(
        self,
        plant_values: dict | None = None,
        controller_values: dict | None = None,
        *,
        stop_time: float = DEFAULT_STOP_TIME,
        step: float = DEFAULT_STEP,
        start_time: float = 0.0,
        eta_signals: int = 0,
        early_stop: EarlyStop | None = None,
        record_controller: bool | tuple[str, ...] = True,
        road=None,
        sink=None,
        chunk: int = 1 << 16,
    ) -> Trace:
        """Co-simulate from ``start_time`` to ``stop_time`` [s] with communication step
        ``step`` [s]. ``plant_values`` / ``controller_values`` are start values by variable
        name. Without a controller FMU the plant's input u stays 0. ``eta_signals`` records
        the first that many normalised memberships eta[i] too. ``early_stop`` may end the
        run before ``stop_time`` once the response has died out (see EarlyStop).
        ``record_controller`` False reads only u from the controller, a tuple of names u
        and those outputs (the metric runs read u and F_cmd), True all of them.

        ``road``: an object with ``at(t)`` driving the plant's road inputs (``wiring.road``):
        the quarter car's ``road_in`` from a :class:`~fuzzyride.cosim.roads.Road` (at(t) of
        n times: n values), the car's road_in_fl ... road_in_rr from a
        :class:`~fuzzyride.cosim.tracks.CarRoad` (at(t): shape (n, 4), CORNERS order). Its
        value at t0 is the start value, then over each step from t to t + h its value at
        the midpoint t + h/2 (held over the step, as FMI 2.0 inputs are; the midpoint makes
        the hold second-order accurate): one fmi2SetReal of all of them per step.

        ``sink``: stream the record instead of holding it: ``sink(rows, names)`` gets every
        ``chunk`` rows as a (rows, 1 + signals) array (time first, columns ``names``) the
        moment they are filled, and the rest at the end; the array is refilled after the
        call (a sink that keeps rows copies them). The returned Trace then holds only the
        last chunk. Not with ``early_stop``.

        ``step`` ``"auto"`` (or a :class:`~fuzzyride.cosim.stepping.StepControl`): the
        master chooses every step for accuracy (fuzzyride/cosim/stepping.py); the record's
        rows are then at the communication points taken, not on a uniform grid. A run
        with a road or a streamed record takes the fixed step FIXED_STEP instead (the road
        is sampled and the ride metrics filter on a uniform grid)."""
        control = step_control(step)
        if control is not None and (road is not None or sink is not None):
            step, control = fixed_step(step, FIXED_STEP), None  # a uniform grid for the road
        if not (math.isfinite(stop_time) and math.isfinite(start_time) and stop_time > start_time):
            raise ValueError(
                f"stop time {stop_time!r} s must be finite and after start time {start_time!r} s"
            )
        controller_values = (self._controller_values(controller_values)
                             if self.controller_fmu is not None else [])
        # each controller's z3 wired as its start values say (interface.Z3_SOURCES)
        w = self.wiring.reading([v.get("z3_source", 0) for v in controller_values]
                                or [0] * self.wiring.controllers)
        c_names = _controller_columns(self.controller_fmu, eta_signals, record_controller)
        if control is not None and self.controller_fmu is not None:
            # the step hint and the watched controller outputs are read in any case
            wanted = (HINT, *(name for name, _ in control.watch))
            c_names += [s for s in wanted if s in CONTROLLER_SIGNALS and s not in c_names]
        k_ctrl = w.controllers if self.controller_fmu is not None else 0
        columns = 1 + len(w.outputs) + k_ctrl * len(c_names)
        if control is None:
            if not (math.isfinite(step) and step > 0.0):
                raise ValueError(f"communication step {step!r} s must be a finite number > 0")
            n = int(round((stop_time - start_time) / step))
            if n < 1:
                raise ValueError(f"stop time {stop_time} s gives no step of {step} s")
            if sink is not None:
                if early_stop is not None:
                    raise ValueError("a streamed run (sink) cannot stop early")
                if not (isinstance(chunk, int) and chunk >= 1):
                    raise ValueError(f"chunk {chunk!r} must be a whole number of rows >= 1")
            points = n + 1
            size = (points if sink is None else min(points, chunk)) * columns * 8
            at = f"at a step of {step:g} s is {points:.3g}"
        else:  # at least one point per max_step
            points = int((stop_time - start_time) / control.max_step) + 1
            size = points * columns * 8
            at = f"under step control is at least {points:.3g}"
        if size > MAX_RECORD_BYTES:
            raise ValueError(
                f"{stop_time - start_time:g} s {at} communication points: their record "
                f"would take {size / 2**30:.3g} GiB, more than the "
                f"{MAX_RECORD_BYTES / 2**30:g} GiB a run may hold; shorten the horizon (the "
                "bump's response is over by 1.5 s)")
        try:
            plant, ctrls = self._instances()
            plant_values = dict(plant_values or {})
            if control is not None:
                return self._controlled(plant, ctrls, plant_values, controller_values,
                                        control, start_time, stop_time, c_names, early_stop,
                                        w)
            road_in = None
            if road is not None:
                plant_values.update(zip(w.road, _road_values(road, [start_time], w),
                                        strict=True))
                road_in = _road_values(road, start_time + step * (np.arange(n) + 0.5), w)
            return self._loop(plant, ctrls, plant_values, controller_values,
                              start_time, step, n, eta_signals, early_stop,
                              record_controller, road_in, sink, chunk, w)
        except BaseException:
            self.close()  # an instance after an error is in an unknown state
            raise

    def _controlled(self, plant, ctrls, plant_values, controller_values, control, t0, t_end,
                    c_names, early_stop, w: Wiring) -> Trace:
        """A run under step control (fuzzyride/cosim/stepping.py), wired as ``w``."""
        plant.initialize(plant_values, t0, t_end)
        for ctrl, values in zip(ctrls, controller_values, strict=True):
            ctrl.initialize(values, t0, t_end)
        names = list(w.outputs)
        all_names = ["time", *names, *(w.controller_columns(c_names) if ctrls else ())]
        stop = _StopRule(early_stop, all_names[1:]) if early_stop else None
        rec, stopped, wall = adaptive_loop(plant, ctrls, t0, t_end, control, w, c_names,
                                           stop)
        return _finish(plant, ctrls, rec, all_names, wall, control.first_step, stopped,
                       control)

    # The explicit loop: everything the master does, in order.
    def _loop(self, plant, ctrls, plant_values, controller_values, t0, h, n, eta_signals,
              early_stop=None, record_controller=True, road_in=None, sink=None,
              chunk=None, w: Wiring = QUARTER_CAR):
        stop_time = t0 + n * h
        plant.initialize(plant_values, t0, stop_time)
        for ctrl, values in zip(ctrls, controller_values, strict=True):
            ctrl.initialize(values, t0, stop_time)
        names = list(w.outputs)
        c_names = _controller_columns(ctrls[0] if ctrls else None, eta_signals,
                                      record_controller)
        clock = c_double(t0)  # the time all steps start from, moved at each point
        p_get, p_set, p_step, p_val, p_arr = plant.fast_calls(names, w.valve, h, clock)
        reads, steps, gather, u_in, _ = controller_calls(ctrls, c_names, w, p_val, h, clock)
        if road_in is not None:  # fmi2SetReal of the road inputs straight from their array
            r_set = plant.fast_calls([], list(w.road), h, clock).set
            r_buf = np.ctypeslib.as_ctypes(road_in)
            r_row = 8 * len(w.road)  # bytes per step: the k-th step's values at k r_row
        np_ = len(names)
        all_names = ["time", *names, *(w.controller_columns(c_names) if ctrls else ())]
        rows = n + 1 if sink is None else min(n + 1, chunk)
        rec = _record(t0, h, rows - 1, len(all_names) - 1)
        base = 0  # the step of the record's first row (moves on as chunks are streamed)
        stop_rule = _StopRule(early_stop, names, h, t0) if early_stop else None
        check_at = stop_rule.first if stop_rule else n + 1
        poll_at = POLL_EVERY  # a deferred Ctrl-C is raised here, between FMI calls
        flush_at = rows - 1 if sink is not None else n + 1  # the last row of a chunk
        next_look = min(check_at, poll_at, flush_at)  # one comparison per step for all

        # Each call returns the FMI status; > 1 (discard, error, fatal) ends the loop and
        # is raised below, naming the FMU, the function and the time.
        k, failed, status = 0, None, 0
        wall = _time.perf_counter()
        for k in range(n + 1):
            clock.value = t0 + k * h
            if (status := p_get()) > 1:  # y(t)
                failed = plant, "fmi2GetReal"
                break
            row = rec[k - base]
            row[1 : 1 + np_] = p_arr
            for ctrl, c_set, c_get, c_arr, col0, col1 in reads:
                if (status := c_set()) > 1:  # z1..z4, F of its corner, from the plant's
                    failed = ctrl, "fmi2SetReal"
                    break
                if (status := c_get()) > 1:  # u(t) from y(t), no delay
                    failed = ctrl, "fmi2GetReal"
                    break
                row[col0:col1] = c_arr
            if failed:
                break
            if k == n:
                break
            if k == next_look:
                if k == poll_at:
                    poll_at += POLL_EVERY
                    if REQUEST.requested:
                        leave()
                if k == check_at:
                    if stop_rule.settled(rec, k - base, k - base + 1 - stop_rule.every):
                        break
                    check_at += stop_rule.every
                if k == flush_at:  # a full chunk: streamed, the record reused
                    sink(rec, all_names)
                    base = k + 1
                    flush_at = base + rows - 1
                    rec[:, 0] = t0 + h * (base + np.arange(rows))
                next_look = min(check_at, poll_at, flush_at)
            if road_in is not None:
                if (status := r_set(byref(r_buf, r_row * k))) > 1:  # roads over [t, t + h]
                    failed = plant, "fmi2SetReal"
                    break
            if steps:
                for i, c_val in gather:  # the car: each controller's u into the plant's
                    u_in[i] = c_val[0]
                if (status := p_set(u_in)) > 1:  # u: each controller's first output
                    failed = plant, "fmi2SetReal"
                    break
                for ctrl, c_step in steps:
                    if (status := c_step()) > 1:
                        failed = ctrl, "fmi2DoStep"
                        break
                if failed:
                    break
            if (status := p_step()) > 1:
                failed = plant, "fmi2DoStep"
                break
        wall = _time.perf_counter() - wall
        if failed:
            who, fname = failed
            raise who.status_error(fname, status, t0 + k * h)
        rec = rec[: k + 1 - base]
        if sink is not None and len(rec):
            sink(rec, all_names)
        return _finish(plant, ctrls, rec, all_names, wall, h, k < n)


def _road_values(road, times, wiring: Wiring) -> np.ndarray:
    """The road inputs' values at ``times`` [s], one row of len(wiring.road) per time,
    flattened C-contiguous (the loop sets row k from byte offset 8 len(road) k);
    ValueError (one line) for a road of another number of tracks or values that are not
    finite."""
    m = len(wiring.road)
    values = np.asarray(road.at(np.asarray(times, dtype=float)), dtype=float)
    width = 1 if values.ndim == 1 else values.shape[-1]
    if width != m or values.size != m * len(times):
        what = "one road" if width == 1 else f"{width} road columns"
        raise ValueError(f"{what} for the {wiring.plant_model}'s {m} road input"
                         f"{'s' if m > 1 else ''} ({', '.join(wiring.road)}): a quarter car "
                         "takes a Road, the car a CarRoad (fuzzyride/cosim/tracks.py)")
    if not np.all(np.isfinite(values)):
        raise ValueError("the road has values that are not finite numbers")
    return np.ascontiguousarray(values.reshape(-1))


def _check_model(path: Path, model: str, role: str) -> None:
    """FMUFileError unless the FMU at ``path`` is a ``model`` (naming a swapped pair)."""
    found = load_fmu(path)[1].modelName
    if found != model:
        swapped = (" (plant and controller swapped?)"
                   if {found, model} == {interface.PLANT_MODEL, interface.CONTROLLER_MODEL}
                   else "")
        raise FMUFileError(f"{path}: a {found} FMU given as the {role}, which must be a "
                           f"{model}{swapped}")


def _controller_columns(ctrl, eta_signals: int, record_controller) -> list[str]:
    """The controller outputs a run reads and records, u first (it feeds the plant);
    ``ctrl`` the controller instance or FMU path, None for the plant alone."""
    if ctrl is None:
        return []
    if isinstance(record_controller, tuple):
        return ["u", *(s for s in record_controller if s != "u")]
    if not record_controller:
        return ["u"]
    return [*CONTROLLER_SIGNALS, *(interface.eta_name(i + 1) for i in range(eta_signals))]


def _record(t0: float, h: float, n: int, signals: int) -> np.ndarray:
    """The record of a run of n steps: one row per communication point, the time first
    (filled here), then ``signals`` columns for the loop to fill."""
    rec = np.empty((n + 1, 1 + signals))
    rec[:, 0] = t0 + h * np.arange(n + 1)
    return rec


def _finish(plant, ctrls, rec, all_names, wall, h, stopped_early, control=None) -> Trace:
    """Read the stop counts, terminate every instance, and wrap the record in a Trace."""
    contacts = plant.get_integer(["stop_contacts"])[0]
    corner_contacts = {}
    if plant.model == interface.VEHICLE_PLANT_MODEL:
        counts = plant.get_integer([interface.corner_signal("stop_contacts", k)
                                    for k in CORNERS])
        corner_contacts = {k: int(n) for k, n in zip(CORNERS, counts, strict=True)}
    for inst in (plant, *ctrls):
        inst.call("terminate")
    dtype = np.dtype([(s, np.float64) for s in all_names])
    data = np.ascontiguousarray(rec).view(dtype).reshape(len(rec))
    units = {s: unit_of(s) for s in all_names}
    return Trace(data=data, units=units, stop_contacts=int(contacts), cosim_seconds=wall,
                 step=h, stopped_early=stopped_early, step_control=control,
                 corner_contacts=corner_contacts)


def unit_of(name: str) -> str:
    """The unit of a recorded signal, a controller's output on a corner (``F_cmd_fl``)
    included; "1" when it has none."""
    if name in UNITS:
        return UNITS[name]
    base, _, corner = name.rpartition("_")
    return UNITS.get(base, "1") if corner in CORNERS else "1"


def simulate(
    plant_values: dict | None = None,
    controller_values: dict | None = None,
    *,
    fmus: FMUPaths | None = None,
    passive: bool | None = None,
    stop_time: float = DEFAULT_STOP_TIME,
    step: float = DEFAULT_STEP,
    eta_signals: int = 0,
) -> Trace:
    """One call: build the FMUs if needed, co-simulate once, free everything.

    With ``controller_values`` None the plant runs alone (u = 0); set ``passive`` to remove
    the actuator (the paper's open loop).
    """
    fmus = fmus or ensure_fmus()
    values = dict(plant_values or {})
    if passive is not None:
        values["passive"] = passive
    ctrl = fmus.controller if controller_values is not None else None
    with ClosedLoop(fmus.plant, ctrl) as loop:
        return loop.run(values, controller_values, stop_time=stop_time, step=step,
                        eta_signals=eta_signals)


__all__ = [
    "AUTO", "ClosedLoop", "EarlyStop", "FMUError", "StepControl", "Trace", "simulate",
    "PLANT_SIGNALS",
    "CONTROLLER_SIGNALS",
]
