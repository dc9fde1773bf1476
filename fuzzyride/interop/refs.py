"""Reference results of the FMUs in the FMI cross-check layout.

``generate_refs(out)`` writes, for each FMU, into ``out/<model>/``:

* ``<model>_in.csv``: the inputs (time and one column per input, values at the
  communication points, held over each step);
* ``<model>_ref.csv``: the outputs, simulated by fmpy's ``simulate_fmu`` from those inputs
  with every start value at its default;
* ``<model>_ref.opt``: StartTime, StopTime, StepSize (and the RelTol a checking tool may use).

The models: QuarterCarPlant (the library's FMU; inputs u and road_in: a valve pulse and a
road dip, the built-in bump off) and SuspensionController exported for paper-C2fs (its
start values are the design's; inputs z1..z4, F: the plant's outputs over a 5 cm bump
under the same controller, from our master). With ``vehicle`` also the vehicle plant
(VehiclePlant, the model name of its modelDescription; inputs u_fl..u_rr and
road_in_fl..road_in_rr: valve pulses on two corners and the quarter car's dip on the left
track, the rear wheel meeting it a wheelbase later at 20 m/s, the built-in bump off;
outputs its 52 Real outputs). CSV headers are quoted names, as the cross-check's files
have them. The quarter car's two are shipped in docs/refs/; ``fuzzyride refs`` regenerates
them (``--vehicle full``: the three).

Reading is fmpy's (``read_csv`` is ``fmpy.util.read_csv``; the .opt files are what
``fmpy.util.read_ref_opt_file`` reads). Writing is ours: ``fmpy.util.write_csv`` writes every
value with ``str`` (shortest round-trip, ``0.0``, ``0.6980000000000001``), not the 12
significant digits (``%.12g``) the shipped files have.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
from fmpy.util import read_csv  # re-exported: reads this layout

from fuzzyride.fmus import interface

START, STOP = interface.DEFAULT_START_TIME, interface.DEFAULT_STOP_TIME  # s
STEP = 1e-3  # s: the cross-check's sampling of inputs and outputs
REL_TOL = 1e-6
PLANT_OUTPUTS = tuple(s.name for s in interface.PLANT_OUTPUTS)
CONTROLLER_INPUTS = interface.STATE_SIGNALS
CONTROLLER_OUTPUTS = tuple(s.name for s in interface.CONTROLLER_OUTPUTS)
CONTROLLER_DESIGN = "paper-C2fs"
VEHICLE_INPUTS = tuple(s.name for s in interface.VEHICLE_INPUTS)
VEHICLE_OUTPUTS = tuple(s.name for s in interface.VEHICLE_OUTPUTS)
VEHICLE_SPEED = 20.0  # m/s: the rear wheels meet the left track's dip a wheelbase later


def _grid() -> np.ndarray:
    return START + STEP * np.arange(int(round((STOP - START) / STEP)) + 1)


def _pulse(t: np.ndarray, start: float, stop: float, value: float) -> np.ndarray:
    """``value`` on the rows from ``start`` to ``stop`` [s] (that one excluded), 0 elsewhere."""
    return np.where((t >= start - 1e-12) & (t < stop - 1e-12), value, 0.0)


def _dip(t: np.ndarray, start: float, duration: float = 0.25) -> np.ndarray:
    """A 2 cm (1 - cos) dip of the road from ``start`` over ``duration`` [s]."""
    x = np.clip(t - start, 0.0, duration)
    return np.where((t >= start) & (t <= start + duration),
                    -0.01 * (1 - np.cos(2 * math.pi * x / duration)), 0.0)


def plant_inputs() -> np.ndarray:
    """u: 5e-7 from 0.1 to 0.2 s (about 800 N of actuator force); road_in: a 2 cm
    (1 - cos) dip from 0.6 to 0.85 s."""
    t = _grid()
    return _table(t, {"u": _pulse(t, 0.1, 0.2, 5e-7), "road_in": _dip(t, 0.6)})


def vehicle_inputs() -> np.ndarray:
    """The vehicle plant's inputs, in its order (u_fl..u_rr, road_in_fl..road_in_rr): u_fl
    5e-7 from 0.1 to 0.2 s and u_rr -5e-7 from 0.3 to 0.4 s (the quarter car's pulse on
    the front left corner, the opposite one on the rear right: heave, pitch and roll);
    road_in_fl the quarter car's 2 cm dip from 0.6 s, road_in_rl the same dip a wheelbase
    (a + b of the nominal car) later at VEHICLE_SPEED; the right track's roads 0."""
    from fuzzyride.fmus.vehicle import VehicleParameters

    t = _grid()
    delay = VehicleParameters().wheelbase / VEHICLE_SPEED
    cols = dict.fromkeys(VEHICLE_INPUTS, np.zeros(t.size))
    cols.update({"u_fl": _pulse(t, 0.1, 0.2, 5e-7), "u_rr": _pulse(t, 0.3, 0.4, -5e-7),
                 "road_in_fl": _dip(t, 0.6), "road_in_rl": _dip(t, 0.6 + delay)})
    return _table(t, cols)


def controller_inputs(fmus) -> np.ndarray:
    """The plant's outputs over a 5 cm bump under the paper-C2fs controller (our master
    at 5e-5 s), sampled every STEP."""
    from fuzzyride.cosim.master import FIXED_STEP
    from fuzzyride.cosim.scenarios import BumpRunner
    from fuzzyride.synthesis.design import resolve_design

    # a fixed step: under step control the steps taken follow the last digits of the
    # gains, which the LMI solver gives a little differently on each machine
    with BumpRunner(resolve_design(CONTROLLER_DESIGN), fmus=fmus, stop_time=STOP,
                    step=FIXED_STEP) as r:
        tr = r.trace(0.05)
    t = _grid()
    return _table(t, {s: np.interp(t, tr["time"], tr[s]) for s in CONTROLLER_INPUTS})


def _table(t: np.ndarray, cols: dict[str, np.ndarray]) -> np.ndarray:
    dtype = [("time", np.float64)] + [(n, np.float64) for n in cols]
    out = np.zeros(t.size, dtype=dtype)
    out["time"] = t
    for n, v in cols.items():
        out[n] = v
    return out


def write_csv(path: str | Path, table: np.ndarray) -> None:
    """A structured array as a CSV of this layout: quoted names, values ``%.12g`` (the
    shipped files' format; ``fmpy.util.write_csv`` writes the same header but full
    precision, see the module docstring). ``read_csv`` reads it back."""
    header = ",".join(f'"{n}"' for n in table.dtype.names)
    rows = np.column_stack([table[n] for n in table.dtype.names])
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt="%.12g")


def _simulate(fmu: Path, inputs: np.ndarray, outputs) -> np.ndarray:
    from fmpy import simulate_fmu

    # a piecewise-constant input: fmpy interpolates continuous inputs linearly between
    # rows, so each value is repeated at the end of its step (an event row)
    t = inputs["time"]
    rows = np.empty(2 * t.size - 1, dtype=inputs.dtype)
    rows[0::2] = inputs
    rows[1::2] = inputs[:-1]
    rows["time"][1::2] = t[1:]
    res = simulate_fmu(str(fmu), start_time=START, stop_time=STOP, step_size=STEP,
                       output_interval=STEP, input=rows, output=list(outputs),
                       validate=False)
    return _table(res["time"], {n: res[n] for n in outputs})


def write_reference(out: str | Path, model: str, fmu: Path, inputs: np.ndarray,
                    outputs) -> list[Path]:
    """Simulate ``fmu`` from ``inputs`` and write the three files of ``model`` into
    ``out/<model>/``; return them."""
    folder = Path(out) / model
    folder.mkdir(parents=True, exist_ok=True)
    write_csv(folder / f"{model}_in.csv", inputs)
    write_csv(folder / f"{model}_ref.csv", _simulate(fmu, inputs, outputs))
    (folder / f"{model}_ref.opt").write_text(
        f"StartTime, {START!r}\nStopTime, {STOP!r}\nStepSize, {STEP!r}\n"
        f"RelTol, {REL_TOL!r}\n")
    return [folder / f"{model}_{k}" for k in ("in.csv", "ref.csv", "ref.opt")]


def vehicle_job(fmu: str | Path) -> tuple[str, Path, np.ndarray, tuple[str, ...]]:
    """(model, fmu, inputs, outputs) of the vehicle plant's reference: ValueError (one
    line) for an FMU without the vehicle plant's inputs and outputs."""
    from fmpy import read_model_description

    fmu = Path(fmu)
    md = read_model_description(str(fmu))
    names = {v.name for v in md.modelVariables}
    missing = [n for n in VEHICLE_INPUTS + VEHICLE_OUTPUTS if n not in names]
    if missing:
        raise ValueError(f"{fmu} is not a vehicle plant FMU: it has no {', '.join(missing[:3])}"
                         + (" ..." if len(missing) > 3 else ""))
    return md.modelName, fmu, vehicle_inputs(), VEHICLE_OUTPUTS


def generate_refs(out: str | Path, fmus=None, vehicle: bool = False) -> list[Path]:
    """Write the reference runs of the quarter car's two FMUs and (``vehicle``) of the
    vehicle plant (``fmus.vehicle``) into ``out`` (see the module docstring); return the
    files written."""
    from fuzzyride.fmus.build import ensure_fmus
    from fuzzyride.interop.export import export_design

    out = Path(out)
    fmus = fmus or ensure_fmus()
    if vehicle and fmus.vehicle is None:
        raise ValueError("no vehicle plant FMU given for the vehicle's reference")
    car = vehicle_job(fmus.vehicle) if vehicle else None  # checked before any run
    written = []
    with tempfile.TemporaryDirectory(prefix="fuzzyride_refs_") as tmp:
        ctrl = export_design(CONTROLLER_DESIGN, tmp, fmus=fmus).controller
        jobs = [(interface.PLANT_MODEL, fmus.plant, plant_inputs(), PLANT_OUTPUTS),
                (interface.CONTROLLER_MODEL, ctrl, controller_inputs(fmus), CONTROLLER_OUTPUTS)]
        for job in jobs + ([car] if car else []):
            written += write_reference(out, *job)
    return written


def compare(ref: str | Path, new: str | Path, rel_tol: float = REL_TOL) -> list[str]:
    """Differences of two reference CSVs: per column, the largest |new - ref| must stay
    within rel_tol times the column's largest |ref| (plus 1e-12). Returns the failures."""
    a, b = read_csv(ref), read_csv(new)
    if a.dtype.names != b.dtype.names or a.size != b.size:
        return [f"{new}: columns or rows differ from {ref}"]
    bad = []
    for n in a.dtype.names:
        scale = float(np.max(np.abs(a[n])))
        err = float(np.max(np.abs(a[n] - b[n])))
        if err > rel_tol * scale + 1e-12:
            bad.append(f"{n}: max |diff| {err:.3g} > {rel_tol:g} x {scale:.3g}")
    return bad
