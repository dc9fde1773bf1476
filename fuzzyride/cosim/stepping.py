"""Step control of the master: the communication step chosen at every point for accuracy.

The error of a co-simulation of these FMUs is the error of the zero-order hold: the
controller's output u is held over a step while the plant moves, and the controller sees
the plant only at the communication points. Over a step h a signal y that changes by
Δy is misrepresented by about Δy / 2 (the hold lags by h / 2), so the master keeps the
change per step of a few watched signals (actuator force F, body acceleration, travel z1,
force command F_cmd, and the held valve input u itself) below ``2 * tolerance`` of each
signal's scale (its peak so far, not less than a floor): after each step it takes the
next one

    h_next = h * min(growth, max(shrink, 0.9 / e)),   e = max_j |Δy_j| / (2 tol scale_j),

bounded by ``min_step`` and ``max_step`` - and by the controller's own hint, its output
``step_limit``: the largest step its sampled loops are accurate for at the present
inputs (h * lambda_t <= 1 while the force is tracked, h * k_c * lambda_c <= 1 near
saturation, 0.2 while the piston pumps the force past the valve's supply limit;
fuzzyride/fmus/control_law.py). That second bound is what keeps the sampled
anti-saturation loop stable: a change-based estimate alone sees its chatter only once it
has started. The evidence (every shipped design and passive, 0.5-12 cm, against 1e-5 s
fixed steps) is in docs/cosim.md, "Step control".

No step is rejected or repeated, so the FMUs need no fmi2GetFMUstate; they only need to
accept a variable communication step (canHandleVariableCommunicationStepSize, as both
do). Under a fixed-step master they run as before.
"""

from __future__ import annotations

import math
import time as _time
from ctypes import c_double
from dataclasses import dataclass

import numpy as np

from .interrupts import POLL_EVERY, REQUEST, leave
from .wiring import controller_calls

#: The step setting that selects step control with the defaults of :class:`StepControl`.
AUTO = "auto"
#: The controller output bounding the step (fuzzyride/fmus/control_law.py).
HINT = "step_limit"
#: The plant output bounding the step near the bump stop's engagement and release.
PLANT_HINT = "stop_step_limit"


@dataclass(frozen=True)
class StepControl:
    """Settings of the master's step control (see the module's text).

    ``tolerance``: largest lag error of the hold per step, as a fraction of each watched
    signal's scale; ``watch``: (signal, floor of its scale in its unit) pairs, plant or
    controller outputs (a name the run lacks, e.g. F_cmd without a controller, is
    skipped). The defaults put every shipped design's peaks within 0.5 % of a 1e-5 s
    fixed-step run (docs/cosim.md)."""

    tolerance: float = 0.0025
    first_step: float = 5e-5  # s
    min_step: float = 5e-6  # s
    max_step: float = 1e-3  # s
    growth: float = 2.0
    shrink: float = 0.2
    watch: tuple[tuple[str, float], ...] = (("F", 10.0), ("body_acc", 0.05), ("z1", 5e-4),
                                            ("F_cmd", 10.0), ("u", 1e-3))
    use_hint: bool = True

    def __post_init__(self):
        steps = (self.first_step, self.min_step, self.max_step)
        if not all(math.isfinite(x) and x > 0 for x in (self.tolerance, *steps)):
            raise ValueError(f"step control needs a tolerance and steps that are finite "
                             f"numbers > 0, not {self}")
        if not self.min_step <= self.max_step:
            raise ValueError(f"min_step {self.min_step:g} s is beyond max_step "
                             f"{self.max_step:g} s")
        if not (self.growth > 1.0 and 0.0 < self.shrink < 1.0):
            raise ValueError(f"growth must be > 1 and shrink in (0, 1), not {self}")
        if not all(f > 0 for _, f in self.watch):
            raise ValueError("every watched signal needs a floor > 0")

    def describe(self) -> str:
        return (f"step control (tolerance {self.tolerance:g}, {self.min_step:g}-"
                f"{self.max_step:g} s)")


def step_control(step) -> StepControl | None:
    """The StepControl a ``step`` setting asks for: None for a fixed step (a number)."""
    if isinstance(step, StepControl):
        return step
    if isinstance(step, str):
        if step != AUTO:
            raise ValueError(f"step {step!r} must be a number of seconds or {AUTO!r}")
        return StepControl()
    return None


def describe_step(step) -> str:
    """A step setting in words: ``5e-05 s`` or the step control's settings."""
    control = step_control(step)
    return f"{step:g} s" if control is None else control.describe()


def fixed_step(step, default: float) -> float:
    """The fixed step [s] of a run that needs one (a road: its record is filtered and its
    input sampled on a uniform grid): ``step`` itself if it is a number, else
    ``default``."""
    return default if step_control(step) is not None else step


def adaptive_loop(plant, ctrls, t0: float, t_end: float, control: StepControl,
                  wiring, c_names: list, stop=None):
    """Step the plant and its controllers (instances initialised; ``wiring`` a
    :class:`~fuzzyride.cosim.wiring.Wiring`) from t0 to t_end under step control. Returns
    (record rows, stopped early, wall seconds); raises the FMUError of a failed call.
    ``c_names``: the controller outputs recorded (with the hint and the watched outputs);
    ``stop``: the master's early-stop rule, checked here every ``window`` seconds of
    simulated time over the rows of the last window. A watched signal is watched on every
    corner (``F`` on the car: F_fl ... F_rr); the step is the smallest any asks for."""
    names = list(wiring.outputs)
    clock, hstep = c_double(t0), c_double(control.first_step)
    p_get, p_set, p_step, p_val, p_arr = plant.fast_calls(names, wiring.valve, hstep, clock)
    reads, steps, gather, u_in, c_vals = controller_calls(ctrls, c_names, wiring, p_val,
                                                          hstep, clock)
    np_ = len(names)
    cols = 1 + np_ + len(c_vals) * len(c_names)
    # the watched signals: (ctypes array, index, floor of the scale), on every corner
    watched = []
    for s, f in control.watch:
        on_plant = [names.index(s + sfx) for sfx in wiring.suffix if s + sfx in names]
        watched += [(p_val, i, f) for i in on_plant]
        if not on_plant and s in c_names:
            watched += [(c_val, c_names.index(s), f) for c_val in c_vals]
    use = control.use_hint
    hints = [(c_val, c_names.index(HINT)) for c_val in c_vals] if use else []
    p_hint = names.index(PLANT_HINT) if use and PLANT_HINT in names else None
    floor_step = control.min_step / 8.0  # the plant's hint may go this far below min_step
    nw = len(watched)
    last = [0.0] * nw
    peak = [0.0] * nw
    inv = 1.0 / (2.0 * control.tolerance)
    growth, shrink = control.growth, control.shrink
    lo, hi = control.min_step, control.max_step
    cap = max(1024, int(1.5 * (t_end - t0) / control.first_step))
    rec = np.empty((cap, cols))
    check_at = stop.rule.after + stop.rule.window if stop else math.inf
    poll_at = POLL_EVERY
    end_slack = 1e-12 * (1.0 + abs(t_end))  # the end is reached (rounding of the sum t)

    t, h, k, failed, status, stopped = t0, control.first_step, 0, None, 0, False
    wall = _time.perf_counter()
    while True:
        clock.value = t
        if (status := p_get()) > 1:
            failed = plant, "fmi2GetReal"
            break
        if k == cap:
            grown = np.empty((2 * cap, cols))
            grown[:cap] = rec
            rec, cap = grown, 2 * cap
        row = rec[k]
        row[0] = t
        row[1 : 1 + np_] = p_arr
        for ctrl, c_set, c_get, c_arr, col0, col1 in reads:
            if (status := c_set()) > 1:
                failed = ctrl, "fmi2SetReal"
                break
            if (status := c_get()) > 1:
                failed = ctrl, "fmi2GetReal"
                break
            row[col0:col1] = c_arr
        if failed:
            break
        remaining = t_end - t
        if remaining <= end_slack:
            break
        # the change of the watched signals over the step just taken
        worst = 0.0
        for j in range(nw):
            arr, i, floor = watched[j]
            v = arr[i]
            d = v - last[j]
            last[j] = v
            a = v if v >= 0.0 else -v
            if a > peak[j]:
                peak[j] = a
            s = peak[j] if peak[j] > floor else floor
            d = (d if d >= 0.0 else -d) / s
            if d > worst:
                worst = d
        if k > 0:
            e = worst * inv
            f = 0.9 / e if e > 0.0 else growth
            h *= growth if f > growth else (shrink if f < shrink else f)
            h = lo if h < lo else (hi if h > hi else h)
        for c_val, i in hints:
            limit = c_val[i]
            if h > limit:
                h = limit
        if p_hint is not None:
            limit = p_val[p_hint]
            if h > limit:
                h = limit if limit > floor_step else floor_step
        if k >= poll_at:
            poll_at += POLL_EVERY
            if REQUEST.requested:
                leave()
        if t >= check_at:
            window = stop.rule.window
            first = int(np.searchsorted(rec[: k + 1, 0], t - window, side="right"))
            if stop.settled(rec, k, first):
                stopped = True
                break
            check_at = t + window
        if h >= remaining * (1.0 - 1e-9):
            h = remaining
        hstep.value = h
        if steps:
            for i, c_val in gather:  # the car: each controller's u into the plant's
                u_in[i] = c_val[0]
            if (status := p_set(u_in)) > 1:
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
        t += h
        k += 1
    wall = _time.perf_counter() - wall
    if failed:
        who, fname = failed
        raise who.status_error(fname, status, t)
    return rec[: k + 1], stopped, wall
