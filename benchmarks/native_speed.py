"""Native C FMUs against the pythonfmu FMUs in our master, and the native co-simulation
against the monolithic scipy reference at equal accuracy; a benchmark, not a test.

    python benchmarks/native_speed.py [--repeats 3] [--quick] [--fmu-dir DIR]
                                      [--out benchmarks/results/native_speed.json]

``--fmu-dir`` (or $FUZZYRIDE_FMU_DIR): where both kinds of FMUs are built and unpacked for
the run; give a folder of its own while other processes build, unpack and prune FMUs in
the default one (~/.cache/fuzzyride/fmus), or they may remove this run's unpacked FMUs
under it.

Side by side in one run, the same steps at the same moment of this shared machine: every
case is run ``--repeats`` times, the python and the native repeat of a case one after the
other (their order swapped every round), and the median of the repeats is reported; a
repeat of a short case is a batch of calls (as many as make the native ones last 0.25 s,
the same number for both kinds), timed per call:

1. the quarter car's 11 cm bump, paper-C2fs (``BumpRunner.run``), at the default step
   setting (step control) and at the fixed 5e-5 s step;
2. the car's axle bump (``BumpRunner.run`` on ``Vehicle.car``, 0.11 m, 20 m/s, paper-C2fs),
   at both steps;
3. the car's ride over 200 m of an ISO 8608 class C road at 20 m/s (``ride`` on the car, its
   fixed 5e-5 s step, the runner and its five instances made in the call);
4. one quarter-car GA evaluation and 5. one car GA evaluation: paper-C2fs's genes as the
   candidate, called as the GA calls it (``EvaluateCandidate(settings, fmus)(x)``, the
   process's evaluator kept, the settings' open-loop peaks simulated on that kind), as a
   new candidate (its two GH2 solves in the time: the gain cache emptied first) and with
   its gains cached (the co-simulation and J alone).

Each case's results of the two kinds are compared (peaks, car and ride metrics, the
evaluation's J, terms and per-scenario metrics; for the bumps also the whole trace, bit
for bit) and the table says whether they are identical.

6. The native co-simulation against the monolithic scipy simulation of the same equations
   (fuzzyride.cosim.monolithic, monolithic_vehicle: solve_ivp, LSODA) at equal accuracy,
   on the quarter car's 11 cm bump and on the car's axle bump: the peaks (the quarter car's
   body acceleration, travel and force; the car's the same at each of its four corners)
   against the fine reference of benchmarks/step_study.py (the monolithic solution at rtol
   1e-10; sampled here every 1e-5 s), the co-simulation at its default step, the monolithic one
   (sampled every 5e-5 s, as bench_suite.py) at the loosest tolerance of a scan whose
   largest peak error is no larger than the co-simulation's. Their times (interleaved
   repeats, medians) and the ratio native / monolithic. Then where the native run's time
   goes: cProfile of one native car bump (top entries; ctypes calls made through the
   fast path's functools.partial objects are invisible to cProfile, their time is in the
   loop's own time), and the loop split without a profiler by replaying the run's
   communication points: the FMI calls alone (the same calls, in the same order, on fresh
   instances), those plus the recording of every row, the master's full loop (step
   control) and the runner around it; the cost of one FMI call that does no work; the
   same split for the pythonfmu FMUs, which says what bounds the ratio python / native.

Printed as tables and written to benchmarks/results/native_speed.json (every repeat's
time, the machine). ``--quick``: one repeat and a 50 m ride, a smoke run.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import os
import platform
import pstats
import statistics
import subprocess
import time
import warnings
from ctypes import c_double
from pathlib import Path

import numpy as np

from fuzzyride.cosim.fmu import FMUInstance
from fuzzyride.cosim.master import DEFAULT_STEP
from fuzzyride.cosim.monolithic import simulate_monolithic
from fuzzyride.cosim.monolithic_vehicle import simulate_vehicle_monolithic
from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.scenarios import BUMP_START, BumpRunner
from fuzzyride.cosim.tracks import car_road_from_spec
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.cosim.wiring import QUARTER_CAR, VEHICLE, controller_calls
from fuzzyride.errors import StepAccuracyWarning
from fuzzyride.fmus import interface
from fuzzyride.fmus import vehicle as vh
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.synthesis.design import resolve_design, synthesize_design
from fuzzyride.tuning.car import CarTuning
from fuzzyride.tuning.evaluation import EvaluateCandidate, TuningSettings, process_evaluator
from fuzzyride.tuning.space import SearchSpace

DESIGN = "paper-C2fs"
AMPLITUDE = 0.11  # m
FIXED = 5e-5  # s
SPEED = 20.0  # m/s
RIDE = "iso8608:C"
RIDE_LENGTH = 200.0  # m
QUICK_RIDE_LENGTH = 50.0  # m
KINDS = ("python", "native")
PEAKS = ("peak_body_acc", "peak_travel", "peak_force")
REF_RTOL = 1e-10
REF_SAMPLE = 1e-5  # s
MONO_SAMPLE = 5e-5  # s
#: A repeat of a case is as many calls as make the native ones last this long [s].
BATCH = 0.25
RTOLS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
#: The controller outputs the bump runs read (u, F_cmd for the metrics, the step hint).
C_NAMES = ["u", "F_cmd", "step_limit"]
OUT = Path(__file__).parent / "results" / "native_speed.json"


# -- timing in rounds -------------------------------------------------------------------------
def in_rounds(cases: dict, repeats: int, calls: dict | None = None) -> tuple[dict, dict]:
    """Run every case's callables (by kind) once per round, the kinds of a case one after
    the other, their order swapped every round; a repeat of a case is ``calls[case]``
    calls in a row (default 1). Per case and kind the wall seconds per call, one per
    round, and every result."""
    walls = {c: {k: [] for k in fns} for c, fns in cases.items()}
    outs = {c: {k: [] for k in fns} for c, fns in cases.items()}
    for r in range(repeats):
        for c, fns in cases.items():
            m = (calls or {}).get(c, 1)
            order = list(fns) if r % 2 == 0 else list(fns)[::-1]
            for k in order:
                fn, got = fns[k], outs[c][k]
                t = time.perf_counter()
                for _ in range(m):
                    got.append(fn())
                walls[c][k].append((time.perf_counter() - t) / m)
    return walls, outs


def batch_sizes(cases: dict, kind: str, least: float) -> dict:
    """Calls per repeat of each case: as many as make ``kind``'s calls (the faster kind's)
    last at least ``least`` seconds, from one timed call (so that a repeat of a short case
    is not one time slice of this shared machine)."""
    out = {}
    for c, fns in cases.items():
        t = time.perf_counter()
        fns[kind]()
        out[c] = max(1, math.ceil(least / (time.perf_counter() - t)))
    return out


def med(xs) -> float:
    return statistics.median(xs)


def ratio_in_rounds(num, den) -> float:
    """Median over the rounds of num/den within each round."""
    return statistics.median(a / b for a, b in zip(num, den, strict=True))


def canon(d: dict, drop=("cosim_seconds", "wall_seconds", "seconds")) -> str:
    """A result as a JSON string without its timings (NaN-safe equality)."""
    def strip(v):
        if isinstance(v, dict):
            return {k: strip(x) for k, x in v.items() if k not in drop}
        if isinstance(v, (list, tuple)):
            return [strip(x) for x in v]
        return v
    return json.dumps(strip(d), sort_keys=True)


def result_dict(r) -> dict:
    if hasattr(r, "to_dict"):
        return r.to_dict()
    return r.as_dict()


def identical(outs: dict) -> bool:
    """Whether every result of every kind (every round) is the same."""
    keys = {canon(result_dict(r)) for rs in outs.values() for r in rs}
    return len(keys) == 1


def same_trace(a, b) -> bool:
    return a.names == b.names and all(np.array_equal(a[n], b[n]) for n in a.names)


# -- (6): accuracy ----------------------------------------------------------------------------
def quarter_peaks(r) -> dict:
    return {p: getattr(r, p) for p in PEAKS}


def car_peaks(r) -> dict:
    return {f"{p}_{k}": getattr(r.corners[k], p) for k in vh.CORNERS for p in PEAKS}


def mono_quarter_peaks(m) -> dict:
    return {"peak_body_acc": m.peak_body_acc, "peak_travel": m.peak_travel,
            "peak_force": m.peak_force}


def mono_car_peaks(m) -> dict:
    p = m.peaks()
    names = {"peak_body_acc": "body_acc", "peak_travel": "z1", "peak_force": "F"}
    return {f"{q}_{k}": p[f"{names[q]}_{k}"] for k in vh.CORNERS for q in PEAKS}


def rel_errors(p: dict, ref: dict) -> dict:
    return {k: (p[k] - ref[k]) / ref[k] for k in ref}


def worst(err: dict) -> float:
    return max(abs(v) for v in err.values())


def matched_monolithic(simulate, peaks_of, ref: dict, target: float) -> tuple[float, list]:
    """The loosest rtol of RTOLS whose largest peak error against ``ref`` is <= target
    (None: none is), and the scan."""
    scan, chosen = [], None
    for rtol in RTOLS:
        t = time.perf_counter()
        m = simulate(rtol, MONO_SAMPLE)
        wall = time.perf_counter() - t
        err = rel_errors(peaks_of(m), ref)
        scan.append({"rtol": rtol, "wall_s": wall, "worst_rel_err": worst(err),
                     "rel_err": err})
        if chosen is None and worst(err) <= target:
            chosen = rtol
            break
    return chosen, scan


# -- where the time goes ------------------------------------------------------------------------
def replay(fmus, car: bool, runner, trace, repeats: int) -> dict:
    """The run of ``trace`` replayed on fresh instances of ``fmus``: the same FMI calls at
    the same communication points, in the master's order, without its step control;
    ``calls`` alone and ``recorded`` (each row copied into a record as the master does).
    Median wall seconds of the loops, the calls per step and the largest relative
    difference of the recorded replay from the run."""
    wiring = VEHICLE if car else QUARTER_CAR
    ctrl_values = runner.controller_values if car else [runner.controller_values]
    w = wiring.reading([v.get("z3_source", 0) for v in ctrl_values])
    if car:
        plant_values = dict(runner.plant_values, bump_amplitude=AMPLITUDE,
                            bump_pattern=interface.BUMP_PATTERN_CODES["axle"])
    else:
        plant_values = dict(runner.plant_values, bump_amplitude=AMPLITUDE)
    times = [float(t) for t in trace["time"]]
    hs = [b - a for a, b in zip(times[:-1], times[1:], strict=True)]
    n = len(hs)
    plant = FMUInstance(fmus.vehicle if car else fmus.plant)
    ctrls = [FMUInstance(fmus.controller) for _ in ctrl_values]
    names = list(w.outputs)
    np_ = len(names)
    cols = 1 + np_ + len(ctrls) * len(C_NAMES)

    def once(record: bool):
        t0, t_end = times[0], times[-1]
        plant.initialize(plant_values, t0, t_end)
        for c, v in zip(ctrls, ctrl_values, strict=True):
            c.initialize(v, t0, t_end)
        clock, hstep = c_double(t0), c_double(hs[0])
        p_get, p_set, p_step, p_val, p_arr = plant.fast_calls(names, w.valve, hstep, clock)
        reads, steps, gather, u_in, _ = controller_calls(ctrls, C_NAMES, w, p_val, hstep,
                                                         clock)
        rec = np.empty((n + 1, cols))
        wall = time.perf_counter()
        for k in range(n + 1):
            t = times[k]
            clock.value = t
            p_get()
            if record:
                row = rec[k]
                row[0] = t
                row[1 : 1 + np_] = p_arr
            for _, c_set, c_get, c_arr, col0, col1 in reads:
                c_set()
                c_get()
                if record:
                    row[col0:col1] = c_arr
            if k == n:
                break
            hstep.value = hs[k]
            for i, c_val in gather:
                u_in[i] = c_val[0]
            p_set(u_in)
            for _, c_step in steps:
                c_step()
            p_step()
        wall = time.perf_counter() - wall
        for inst in (plant, *ctrls):
            inst.call("terminate")
            inst.reset()
        return wall, rec

    try:
        walls = {"calls": [], "recorded": []}
        rec = None
        for _ in range(repeats):
            for key in walls:
                wall, r = once(key == "recorded")
                walls[key].append(wall)
                if key == "recorded":
                    rec = r
    finally:
        for inst in (plant, *ctrls):
            inst.free()
    run_cols = ["time", *names, *w.controller_columns(C_NAMES)]
    diff = math.nan
    if tuple(run_cols) == tuple(trace.names):
        ran = np.column_stack([trace[s] for s in run_cols])
        scale = np.maximum(np.max(np.abs(ran), axis=0), 1e-300)
        diff = float(np.max(np.abs(rec - ran) / scale))
    k = len(ctrls)
    return {"steps": n, "calls_s": med(walls["calls"]), "recorded_s": med(walls["recorded"]),
            "calls_times_s": walls["calls"], "recorded_times_s": walls["recorded"],
            "fmi_calls_per_step": 3 + 3 * k,
            "replay_max_rel_diff_to_run": diff}


def call_floor(fmus, calls: int = 20000, repeats: int = 3) -> float:
    """Seconds per fmi2GetReal of one controller parameter through the fast path (a
    functools.partial of the ctypes function): what any FMI call of the loop costs before
    the model works."""
    with FMUInstance(fmus.controller) as inst:
        inst.initialize({"n_rules": 1}, 0.0, 1.0)
        get = inst.fast_calls(["lam_t"], [], 1e-5).get
        best = math.inf
        for _ in range(repeats):
            t = time.perf_counter()
            for _ in range(calls):
                get()
            best = min(best, (time.perf_counter() - t) / calls)
    return best


def split(kind: str, fmus, car: bool, runner, repeats: int, floor: float) -> dict:
    """Where one bump run's time goes (default step): the runner's call, its loop, the
    replayed calls with and without the recording, µs per communication step."""
    trace = runner.trace(AMPLITUDE, "axle" if car else None, start_time=BUMP_START,
                         record_controller=("F_cmd",))
    runs, loops = [], []
    for _ in range(repeats):
        t = time.perf_counter()
        r = runner.run(AMPLITUDE)
        runs.append(time.perf_counter() - t)
        loops.append(r.cosim_seconds)
    rp = replay(fmus, car, runner, trace, repeats)
    n = rp["steps"]
    run_s, loop_s = med(runs), med(loops)
    us = 1e6 / n
    out = {
        "kind": kind, "vehicle": "car" if car else "quarter", "steps": n,
        "run_s": run_s, "loop_s": loop_s, "runs_s": runs, "loops_s": loops,
        "us_per_step": {
            "run": run_s * us,
            "outside_loop": (run_s - loop_s) * us,
            "step_control_and_loop_logic": (loop_s - rp["recorded_s"]) * us,
            "recording": (rp["recorded_s"] - rp["calls_s"]) * us,
            "fmi_calls": rp["calls_s"] * us,
            "fmi_call_floor_x_calls": floor * rp["fmi_calls_per_step"] * 1e6,
        },
        "fmi_call_floor_us": floor * 1e6, "replay": rp,
    }
    u = out["us_per_step"]
    u["fmi_calls_beyond_floor"] = u["fmi_calls"] - u["fmi_call_floor_x_calls"]
    return out


def profile_run(fn, top: int) -> tuple[str, dict, float]:
    """cProfile of ``fn()``: the top entries by own time (text), own time by file, total."""
    prof = cProfile.Profile()
    prof.enable()
    fn()
    prof.disable()
    buf = io.StringIO()
    st = pstats.Stats(prof, stream=buf)
    st.sort_stats("tottime").print_stats(top)
    by_file: dict[str, float] = {}
    total = 0.0
    for (fname, _line, _func), (_cc, _nc, tt, _ct, _callers) in st.stats.items():
        total += tt
        key = _file_group(fname)
        by_file[key] = by_file.get(key, 0.0) + tt
    text = buf.getvalue()
    body = text[text.find("   ncalls"):] if "   ncalls" in text else text
    return body.rstrip(), dict(sorted(by_file.items(), key=lambda kv: -kv[1])), total


def _file_group(fname: str) -> str:
    if "fuzzyride" in fname:
        return "fuzzyride/" + fname.rsplit("fuzzyride/", 1)[-1]
    for lib in ("fmpy", "numpy", "scipy", "ctypes"):
        if f"/{lib}/" in fname:
            return lib
    if fname.startswith("~") or fname.startswith("<"):
        return "builtins (C)"
    return "other Python"


# -- main ---------------------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--repeats", type=int, default=3,
                    help="runs of every case and kind; medians are reported (default 3)")
    ap.add_argument("--quick", action="store_true",
                    help="a smoke run: one repeat, a 50 m ride")
    ap.add_argument("--fmu-dir", type=Path, default=None,
                    help="build and unpack the FMUs here (sets $FUZZYRIDE_FMU_DIR for the "
                         "run; default: $FUZZYRIDE_FMU_DIR or ~/.cache/fuzzyride/fmus)")
    args = ap.parse_args(argv)
    if args.fmu_dir is not None:
        os.environ["FUZZYRIDE_FMU_DIR"] = str(args.fmu_dir.resolve())
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    reps = 1 if args.quick else args.repeats
    length = QUICK_RIDE_LENGTH if args.quick else RIDE_LENGTH
    t_start = time.perf_counter()
    load_before = os.getloadavg()
    warnings.simplefilter("ignore", StepAccuracyWarning)  # the same for both kinds
    fmus = {k: ensure_fmus(kind=k) for k in KINDS}  # built once: paths fixed for the run
    design = synthesize_design(resolve_design(DESIGN))
    res: dict = {"benchmark": "native C FMUs against pythonfmu FMUs", "design": DESIGN,
                 "amplitude_m": AMPLITUDE, "repeats": reps, "quick": args.quick,
                 "fmus": {k: {r: str(getattr(f, r)) for r in ("plant", "controller",
                                                              "vehicle")}
                          for k, f in fmus.items()}}

    # runners, instances made and warmed up once (as a sweep or a GA worker keeps them)
    steps = {"default": DEFAULT_STEP, "5e-5": FIXED}
    quarter = {(s, k): BumpRunner(design, fmus=fmus[k], step=h)
               for s, h in steps.items() for k in KINDS}
    cars = {(s, k): BumpRunner(design, vehicle=Vehicle.car(speed=SPEED), fmus=fmus[k], step=h)
            for s, h in steps.items() for k in KINDS}
    for r in (*quarter.values(), *cars.values()):
        r.run(AMPLITUDE)
    road = car_road_from_spec(RIDE, speed=SPEED, length=length)

    # the GA's settings (the CLI's defaults: the paper's J, step control), their open-loop
    # peaks simulated on each kind, and paper-C2fs's genes
    space = SearchSpace(2)
    x = space.encode(design.c, design.d, design.lam, design.rho)
    car_tuning = CarTuning(speed=SPEED)
    base = {"quarter": TuningSettings(space=space),
            "car": TuningSettings(space=space, car=car_tuning, plant=car_tuning.vehicle.corner)}
    settings = {(v, k): s.with_open_loop(fmus[k]) for v, s in base.items() for k in KINDS}
    open_loop_same = {v: settings[(v, "python")].open_loop == settings[(v, "native")].open_loop
                      for v in base}
    tasks = {key: EvaluateCandidate(s, fmus[key[1]]) for key, s in settings.items()}
    for task in tasks.values():
        task(x)  # the process's evaluator: instances made, the LMI compiled

    def fresh(key):
        def call():  # a new candidate: its GH2 solves in the evaluation
            process_evaluator(settings[key], fmus[key[1]])._gain_cache.clear()
            return tasks[key](x)
        return call

    ride_label = f"car ride {RIDE.split(':')[1]} {length:g} m {SPEED:g} m/s (5e-5 s)"
    cases = {
        "quarter bump 11 cm (default step)": {k: (lambda k=k: quarter[("default", k)]
                                                  .run(AMPLITUDE)) for k in KINDS},
        "quarter bump 11 cm (5e-5 s)": {k: (lambda k=k: quarter[("5e-5", k)].run(AMPLITUDE))
                                        for k in KINDS},
        "car axle bump 11 cm (default step)": {k: (lambda k=k: cars[("default", k)]
                                                   .run(AMPLITUDE)) for k in KINDS},
        "car axle bump 11 cm (5e-5 s)": {k: (lambda k=k: cars[("5e-5", k)].run(AMPLITUDE))
                                         for k in KINDS},
        ride_label: {k: (lambda k=k: ride(design, road, vehicle=Vehicle.car(speed=SPEED),
                                          fmus=fmus[k])) for k in KINDS},
        "quarter GA evaluation (new candidate)": {k: fresh(("quarter", k)) for k in KINDS},
        "quarter GA evaluation (gains cached)": {k: (lambda k=k: tasks[("quarter", k)](x))
                                                 for k in KINDS},
        "car GA evaluation (new candidate)": {k: fresh(("car", k)) for k in KINDS},
        "car GA evaluation (gains cached)": {k: (lambda k=k: tasks[("car", k)](x))
                                             for k in KINDS},
    }
    calls = batch_sizes(cases, "native", BATCH)
    walls, outs = in_rounds(cases, reps, calls)

    # the bumps' whole traces, bit for bit, and their communication steps
    traces = {}
    for label, runners, car in (("quarter", quarter, False), ("car", cars, True)):
        for s in steps:
            tr = {k: runners[(s, k)].trace(AMPLITUDE, "axle" if car else None,
                                           start_time=BUMP_START, record_controller=("F_cmd",))
                  for k in KINDS}
            traces[(label, s)] = {"same": same_trace(tr["python"], tr["native"]),
                                  "steps": len(tr["native"]["time"]) - 1}

    rows = []
    res["cases"] = {}
    for case in cases:
        w = walls[case]
        same = identical(outs[case])
        tkey = None
        if "bump" in case:
            tkey = ("quarter" if case.startswith("quarter") else "car",
                    "default" if "default" in case else "5e-5")
        entry = {"python_s": med(w["python"]), "native_s": med(w["native"]),
                 "python_times_s": w["python"], "native_times_s": w["native"],
                 "ratio_python_over_native": ratio_in_rounds(w["python"], w["native"]),
                 "ratio_of_medians": med(w["python"]) / med(w["native"]),
                 "results_identical": same, "calls_per_repeat": calls[case]}
        first = outs[case]["native"][0]
        if tkey:
            entry["trace_identical"] = traces[tkey]["same"]
            entry["communication_steps"] = traces[tkey]["steps"]
            entry["loop_s"] = {k: med([r.cosim_seconds for r in outs[case][k]])
                               for k in KINDS}
            if case.startswith("quarter"):
                entry["peaks"] = quarter_peaks(first)
            else:
                entry["peaks"] = car_peaks(first)
        elif "ride" in case:
            entry["aw_seat"] = first.aw_seat
            entry["av_total"] = first.av_total
            entry["loop_s"] = {k: med([r.cosim_seconds for r in outs[case][k]])
                               for k in KINDS}
        else:
            entry["J"] = first.J
            entry["cost"] = first.cost
            entry["status"] = first.status
            entry["open_loop_peaks_identical"] = open_loop_same[
                "quarter" if case.startswith("quarter") else "car"]
        res["cases"][case] = entry
        rows.append((case, entry))

    print(f"native against pythonfmu FMUs, {DESIGN}, median of {reps} interleaved "
          f"repeat{'s' if reps > 1 else ''} (wall seconds per call; a repeat is as many "
          f"calls as make the native ones last {BATCH:g} s, the number in brackets)")
    width = max(len(c) for c in cases)
    print(f"{'case':<{width}}  {'calls':>5}  {'python s':>9}  {'native s':>9}  {'py/nat':>7}"
          "  identical")
    for case, e in rows:
        same = e["results_identical"] and e.get("trace_identical", True) and e.get(
            "open_loop_peaks_identical", True)
        what = ("yes" if same else "NO") + (
            f" (peaks, trace of {e['communication_steps']} steps)" if "trace_identical" in e
            else " (metrics)" if "aw_seat" in e else f" (J {e['J']:.6g})")
        print(f"{case:<{width}}  {'(' + str(e['calls_per_repeat']) + ')':>5}  "
              f"{e['python_s']:>9.4f}  {e['native_s']:>9.4f}  "
              f"{e['ratio_python_over_native']:>7.2f}  {what}")
    print("(py/nat: the median over the rounds of the ratio within a round)")

    # -- (6) native against the monolithic reference at equal accuracy ------------------------
    print()
    print("native co-simulation against the monolithic scipy reference (LSODA) at equal "
          "accuracy")
    bumps = vh.corner_bumps(AMPLITUDE, "axle", SPEED, vh.VehicleParameters())
    mono = {
        "quarter": (lambda rtol, sample: simulate_monolithic(
            design, AMPLITUDE, sample_step=sample, rtol=rtol, atol_scale=rtol, f_cmd=False),
            mono_quarter_peaks, quarter[("default", "native")], quarter_peaks),
        "car": (lambda rtol, sample: simulate_vehicle_monolithic(
            design, bumps, sample_step=sample, rtol=rtol, atol_scale=rtol),
            mono_car_peaks, cars[("default", "native")], car_peaks),
    }
    res["monolithic"] = {}
    for label, (simulate, mpeaks, runner, cpeaks) in mono.items():
        t = time.perf_counter()
        ref = mpeaks(simulate(REF_RTOL, REF_SAMPLE))
        ref_wall = time.perf_counter() - t
        c_err = rel_errors(cpeaks(runner.run(AMPLITUDE)), ref)
        target = worst(c_err)
        chosen, scan = matched_monolithic(simulate, mpeaks, ref, target)
        rtol = chosen if chosen is not None else RTOLS[-1]
        pair = {"m": {"native": lambda r=runner: r.run(AMPLITUDE),
                      "monolithic": lambda rt=rtol, f=simulate: f(rt, MONO_SAMPLE)}}
        m_calls = batch_sizes(pair, "native", BATCH)
        w, o = in_rounds(pair, reps, m_calls)
        w = w["m"]
        m_err = rel_errors(mpeaks(o["m"]["monolithic"][-1]), ref)
        entry = {
            "reference": {"rtol": REF_RTOL, "sample_step_s": REF_SAMPLE, "wall_s": ref_wall,
                          "peaks": ref},
            "native_default_step": {"wall_s": med(w["native"]), "times_s": w["native"],
                                    "worst_rel_err": target, "rel_err": c_err},
            "monolithic": {"rtol": rtol, "atol_scale": rtol, "matched": chosen is not None,
                           "sample_step_s": MONO_SAMPLE, "wall_s": med(w["monolithic"]),
                           "times_s": w["monolithic"], "worst_rel_err": worst(m_err),
                           "rel_err": m_err, "scan": scan},
            "ratio_native_over_monolithic": ratio_in_rounds(w["native"], w["monolithic"]),
            "calls_per_repeat": m_calls["m"],
        }
        res["monolithic"][label] = entry
        what = "quarter bump 11 cm" if label == "quarter" else "car axle bump 11 cm"
        print(f"  {what}: native (default step) {entry['native_default_step']['wall_s']:.4f} s,"
              f" worst peak error {target * 100:.4f} %; monolithic rtol {rtol:g}"
              f"{'' if chosen is not None else ' (NOT matched: the tightest scanned)'} "
              f"{entry['monolithic']['wall_s']:.4f} s, worst peak error "
              f"{worst(m_err) * 100:.4f} %; native / monolithic "
              f"{entry['ratio_native_over_monolithic']:.3f}")
        print("    scan: " + ", ".join(f"rtol {s['rtol']:g} {s['worst_rel_err'] * 100:.4f} %"
                                       for s in scan))
    print(f"  (reference: monolithic LSODA rtol {REF_RTOL:g}, sampled every {REF_SAMPLE:g} s;"
          f" the scanned ones sampled every {MONO_SAMPLE:g} s; peak errors over the body "
          "acceleration, travel and force, the car's at every corner)")

    # -- where the native run's time goes ---------------------------------------------------
    print()
    floors = {k: call_floor(fmus[k]) for k in KINDS}
    res["fmi_call_floor_us"] = {k: v * 1e6 for k, v in floors.items()}
    res["split"] = {}
    print("where a bump run's time goes (default step, us per communication step, medians "
          f"of {reps}; replayed calls on fresh instances)")
    head = {"run": "run", "outside_loop": "outside loop",
            "step_control_and_loop_logic": "step control", "recording": "recording",
            "fmi_calls": "FMI calls", "fmi_call_floor_x_calls": "of which floor"}
    print(f"  {'':<16} {'steps':>6} " + " ".join(f"{h:>14}" for h in head.values()))
    for car in (False, True):
        for k in KINDS:
            r = cars[("default", k)] if car else quarter[("default", k)]
            s = split(k, fmus[k], car, r, reps, floors[k])
            label = f"{'car' if car else 'quarter'} {k}"
            res["split"][label] = s
            u = s["us_per_step"]
            print(f"  {label:<16} {s['steps']:>6} " + " ".join(f"{u[h]:>14.2f}" for h in head))
    print("  (run: BumpRunner.run; outside loop: the runner around the stepping "
          "loop (initialize, terminate, metrics); step control: the loop's own logic (the "
          "watched signals, the hints, the next step); recording: copying each row into the "
          "record; FMI calls: the same calls replayed alone; of which floor: calls per step "
          "x the cost of one call that does no work)")
    print(f"  (one FMI call that does no work: python {floors['python'] * 1e6:.2f} us, native "
          f"{floors['native'] * 1e6:.3f} us; calls per step 6 on the quarter car, 15 on the "
          "car; replays match their runs to " + ", ".join(
              f"{v['replay']['replay_max_rel_diff_to_run']:.1e}"
              for v in res["split"].values()) + ")")

    print()
    top = 14
    prof = {}
    for s in steps:
        runner = cars[(s, "native")]
        text, by_file, total = profile_run(lambda r=runner: r.run(AMPLITUDE), top)
        prof[s] = {"top": text, "own_time_by_file_s": by_file, "total_own_time_s": total}
        print(f"cProfile of one native car axle bump, step {s} (own time {total:.3f} s "
              "under the profiler), by file:")
        for f, tt in list(by_file.items())[:8]:
            print(f"  {f:<40} {tt:8.4f} s  {100 * tt / total:5.1f} %")
        if s == "default":
            print(f"top {top} by own time:")
            print("\n".join("  " + line for line in text.splitlines()))
    res["profile_native_car_bump"] = prof
    print("(cProfile does not see the ctypes calls through the fast path's functools.partial "
          "objects: their time is the loop's own time, stepping.py:adaptive_loop under step "
          "control, master.py:_loop at a fixed step; the replay split above separates them)")

    res["machine"] = {
        "python": platform.python_version(), "nproc": os.cpu_count(),
        "affinity": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "platform": platform.platform(), "processor": platform.processor(),
        "loadavg_1_5_15_before": list(load_before),
        "loadavg_1_5_15_after": list(os.getloadavg()),
        "versions": _versions(), "commit": _commit(),
    }
    res["wall_s"] = time.perf_counter() - t_start
    for r in (*quarter.values(), *cars.values()):
        r.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=2) + "\n")
    print(f"\nwrote {args.out} ({res['wall_s']:.0f} s)")
    return 0


def _versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for p in ("fmpy", "pythonfmu", "numpy", "scipy"):
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = None
    return out


def _commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                              capture_output=True, text=True, timeout=10).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


if __name__ == "__main__":
    raise SystemExit(main())
