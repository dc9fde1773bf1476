"""Co-simulation benchmark suite: our master against what a user would write instead;
a benchmark, not a test.

    python benchmarks/bench_suite.py [--out benchmarks/results/suite.json] [--quick]

On one 5 cm bump with a paper design (default paper-C2fs), side by side in one run:

(a) a monolithic scipy simulation of the same equations (fuzzyride.cosim.monolithic:
    solve_ivp, LSODA), at the loosest tolerance of a scan whose three peaks are within
    0.1 % of the fine-step reference;
(b) a plain fmpy loop over the same two FMUs: fmpy's FMU2Slave with getReal/setReal by
    lists of value references and doStep at every communication point, results appended
    to a list - what fmpy's own examples show;
(c) our master (fuzzyride.cosim.master.ClosedLoop): over the same horizon and step, and
    with the horizon savings (from the bump on, the early stop), also at 1e-4 s.

(b) and (c) step the same FMUs over the same horizon with the same step (5e-5 s) and
both record all eight plant outputs and the controller's u, F_cmd, dF_cmd, h, zc. They run
in ``--repeats`` rounds, each round running (a), (b) and every variant of (c) one after
the other; times are medians over the rounds and each ratio is the median of the ratios
within a round (this machine is shared: a slow spell then hits both sides alike). The
fine-step reference is our master at 1e-5 s. Printed and written as JSON: wall times, the
ratios (c)/(a) and (b)/(c), microseconds per communication step split into model work
(the same plain functions the FMUs run, called in a Python loop without the FMI boundary)
and the rest (FMI traffic: ctypes, pythonfmu's C++ layer, the slaves' adapters), peak
errors of (b) and (c) against the reference, seconds per GH2 solve, seconds per GA
evaluation, and how the time grows with the horizon, the number of rules, the number of
evaluations and of workers (1 and 2 workers used in turns, the median of the rounds).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from fuzzyride.cosim.master import (
    CONTROLLER_INPUTS,
    CONTROLLER_SIGNALS,
    PLANT_SIGNALS,
    ClosedLoop,
    EarlyStop,
)
from fuzzyride.cosim.monolithic import simulate_monolithic
from fuzzyride.cosim.scenarios import BUMP_END, BUMP_START
from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.fmus.control_law import ControllerConfig, ControllerCore
from fuzzyride.fmus.parameters import PlantParameters, RoadBump
from fuzzyride.synthesis.design import resolve_design, synthesize_design

PEAKS = ("body_acc", "z1", "F")
STEP = 5e-5
REF_STEP = 1e-5
COARSE = 1e-4  # s: the larger step, used only where its error is measured
STOP = 1.5
RTOLS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
MONO_TARGET = 1e-3  # (a) within 0.1 % of the reference on all three peaks


def peaks_of(get) -> dict:
    return {s: float(np.max(np.abs(get(s)))) for s in PEAKS}


def rel_errors(p: dict, ref: dict) -> dict:
    return {s: (p[s] - ref[s]) / ref[s] for s in PEAKS}


def in_rounds(cases: dict, rounds: int) -> tuple[dict, dict]:
    """Run every case once per round, the cases in turn, so that a slow spell of this
    shared machine hits all of them alike: per case, the wall times and the results, one
    per round."""
    walls, outs = {k: [] for k in cases}, {k: [] for k in cases}
    for _ in range(rounds):
        for k, fn in cases.items():
            t = time.perf_counter()
            outs[k].append(fn())
            walls[k].append(time.perf_counter() - t)
    return walls, outs


# -- (b): the plain fmpy loop a user would write -------------------------------------------
class PlainFMU:
    """fmpy's FMU2Slave, set up the way fmpy's examples do."""

    def __init__(self, path: Path, name: str):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()

    def start(self, values: dict, t0: float) -> None:
        f = self.fmu
        f.reset()
        f.setupExperiment(startTime=t0)
        f.enterInitializationMode()
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Real":
                f.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                f.setInteger([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                f.setBoolean([v.valueReference], [bool(value)])
        f.exitInitializationMode()

    def vr(self, names) -> list[int]:
        return [self.vars[n].valueReference for n in names]

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def plain_loop(plant: PlainFMU, ctrl: PlainFMU, plant_values, ctrl_values, t0, stop, h):
    plant.start(plant_values, t0)
    ctrl.start(ctrl_values, t0)
    p_out = plant.vr(PLANT_SIGNALS)
    c_in = ctrl.vr(CONTROLLER_INPUTS)
    c_out = ctrl.vr(CONTROLLER_SIGNALS)
    u_vr = plant.vr(["u"])
    P, C = plant.fmu, ctrl.fmu
    rows = []
    n = int(round((stop - t0) / h))
    wall = time.perf_counter()
    for k in range(n + 1):
        t = t0 + k * h
        y = P.getReal(p_out)
        C.setReal(c_in, y[:5])
        u = C.getReal(c_out)
        rows.append([t] + y + u)
        if k == n:
            break
        P.setReal(u_vr, u[:1])
        C.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        P.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    wall = time.perf_counter() - wall
    data = np.array(rows)
    names = ["time", *PLANT_SIGNALS, *CONTROLLER_SIGNALS]
    return wall, {s: data[:, names.index(s)] for s in names}


# -- model work alone: the FMUs' plain functions in a Python loop ---------------------------
def model_work(design, amplitude, t0, stop, h) -> tuple[float, dict]:
    """The same physics and control law the FMUs run, stepped in one Python loop with no
    FMI boundary: the model's share of a communication step."""
    p = PlantParameters()
    c = qc.PlantConstants(p, False)
    bump = RoadBump(amplitude=amplitude)
    bump_t = (amplitude, bump.start, bump.duration)
    core = ControllerCore(ControllerConfig(
        gains=design.gains, c=design.c, d=design.d, inner=design.inner, plant=p,
        envelope_tau=design.envelope_tau,
        fcmd_derivative=design.controller_start_values()["fcmd_derivative"]))
    x = (0.0, 0.0, 0.0, 0.0, 0.0)
    n = int(round((stop - t0) / h))
    acc = np.empty(n + 1)
    z1 = np.empty(n + 1)
    F = np.empty(n + 1)
    wall = time.perf_counter()
    for k in range(n + 1):
        t = t0 + k * h
        acc[k] = qc.body_acceleration(x[0], x[1], x[4], c)
        z1[k] = x[0]
        F[k] = x[4]
        u = core.evaluate(*x)
        if k == n:
            break
        core.advance(h)
        x = qc.integrate(x, t, h, u, 0.0, bump_t, c, 1e-4)
    wall = time.perf_counter() - wall
    return wall, {"body_acc": acc, "z1": z1, "F": F}


# -- the floor: one FMI call that does no work ------------------------------------------------
def fmi_call_floor(fmus, calls: int = 20000, repeats: int = 3) -> float:
    """Seconds per fmi2GetReal of one parameter of the controller FMU (its getter returns
    a stored float), called the way our loop calls: what any FMI call through pythonfmu
    costs before the model does anything."""
    from ctypes import c_double, c_size_t, c_uint, c_void_p

    from fuzzyride.cosim.fmu import FMUInstance, loop_functions

    with FMUInstance(fmus.controller) as inst:
        inst.initialize({"n_rules": 1}, 0.0, 1.0)
        get = loop_functions(inst.fmu)[0]
        comp, one = c_void_p(inst.fmu.component), c_size_t(1)
        vr, val = (c_uint * 1)(inst.vr("lam_t")), (c_double * 1)()
        best = float("inf")
        for _ in range(repeats):
            t = time.perf_counter()
            for _ in range(calls):
                get(comp, vr, one, val)
            best = min(best, (time.perf_counter() - t) / calls)
        assert val[0] == 1260.0
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).parent / "results" / "suite.json")
    ap.add_argument("--design", default="paper-C2fs")
    ap.add_argument("--amplitude", type=float, default=0.05)
    ap.add_argument("--repeats", type=int, default=5,
                    help="rounds of (a), (b) and (c); medians are reported")
    ap.add_argument("--quick", action="store_true",
                    help="a smoke run: one repeat, short scaling studies")
    args = ap.parse_args(argv)
    reps = 1 if args.quick else args.repeats
    load_before = os.getloadavg()
    fmus = ensure_fmus()
    design = synthesize_design(resolve_design(args.design))
    a = args.amplitude
    pv = {"bump_amplitude": a, "passive": False}
    cv = design.controller_start_values()
    res: dict = {"benchmark": "co-simulation suite", "design": design.name, "amplitude_m": a,
                 "step_s": STEP, "horizon_s": [0.0, STOP], "repeats": reps}

    # reference: our master at a fine step
    with ClosedLoop(fmus.plant, fmus.controller) as loop:
        ref_tr = loop.run(pv, cv, stop_time=STOP, step=REF_STEP)
    ref = peaks_of(lambda s: ref_tr[s])
    res["reference"] = {"what": f"our master at {REF_STEP:g} s", "peaks": ref}
    print(f"reference (master, h = {REF_STEP:g} s): " +
          ", ".join(f"{s} {v:.6g}" for s, v in ref.items()))

    # (a) monolithic: loosest tolerance within 0.1 %
    scan = []
    chosen = None
    for rtol in RTOLS:
        m = simulate_monolithic(design, a, stop_time=STOP, sample_step=STEP, rtol=rtol,
                                atol_scale=rtol, f_cmd=False)
        pk = {"body_acc": m.peak_body_acc, "z1": m.peak_travel, "F": m.peak_force}
        err = rel_errors(pk, ref)
        ok = max(abs(e) for e in err.values()) <= MONO_TARGET
        scan.append({"rtol": rtol, "rel_err": err, "within_0.1%": ok})
        if ok and chosen is None:
            chosen = rtol
    if chosen is None:
        chosen = RTOLS[-1]
    n_steps = int(round(STOP / STEP))

    def mono(stop):
        return simulate_monolithic(design, a, stop_time=stop, sample_step=STEP, rtol=chosen,
                                   atol_scale=chosen, f_cmd=False)

    # (a), (b) and every variant of (c) in rounds; each ratio is taken within a round and
    # the median over the rounds is reported
    P, C = PlainFMU(fmus.plant, "plant"), PlainFMU(fmus.controller, "controller")
    loop = ClosedLoop(fmus.plant, fmus.controller)
    early = EarlyStop(after=BUMP_END)
    try:
        loop.run(pv, cv, stop_time=0.01, step=STEP)  # instances made, as in a sweep
        t_end = float(loop.run(pv, cv, stop_time=STOP, step=STEP, start_time=BUMP_START,
                               early_stop=early)["time"][-1])
        variants = {
            "a": lambda: mono(STOP),
            "a_window": lambda: mono(t_end),  # (a) over the early-stop run's window
            "b": lambda: plain_loop(P, C, pv, cv, 0.0, STOP, STEP),
            "c": lambda: loop.run(pv, cv, stop_time=STOP, step=STEP),
            "c_bump": lambda: loop.run(pv, cv, stop_time=STOP, step=STEP,
                                       start_time=BUMP_START),
            "c_save": lambda: loop.run(pv, cv, stop_time=STOP, step=STEP,
                                       start_time=BUMP_START, early_stop=early),
            # a 1e-4 s step where its error is measured: fine at this bump (below F1; the
            # step study shows 6-12 % at 11 cm, where the default stays 5e-5 s)
            "c_coarse": lambda: loop.run(pv, cv, stop_time=STOP, step=COARSE,
                                         start_time=BUMP_START, early_stop=early),
            # the default of every bump run: step control, same horizon as (a)
            "c_auto": lambda: loop.run(pv, cv, stop_time=STOP, step="auto"),
            "c_auto_bump": lambda: loop.run(pv, cv, stop_time=STOP, step="auto",
                                            start_time=BUMP_START),
        }
        wall, outs = in_rounds(variants, reps)
    finally:
        loop.close()
        P.free()
        C.free()

    out = {k: v[-1] for k, v in outs.items()}
    loop_b = [r[0] for r in outs["b"]]
    loop_c = [r.cosim_seconds for r in outs["c"]]

    def med(k):
        return statistics.median(wall[k])

    def ratio(num, den):
        """Median over the rounds of num/den (lists of per-round times)."""
        return statistics.median(x / y for x, y in zip(num, den, strict=True))

    t_a, t_b, t_c = med("a"), statistics.median(loop_b), med("c")
    loop_c_med = statistics.median(loop_c)
    m = out["a"]
    pk_a = {"body_acc": m.peak_body_acc, "z1": m.peak_travel, "F": m.peak_force}
    res["a_monolithic"] = {"rtol": chosen, "atol_scale": chosen, "method": "LSODA",
                           "wall_s": t_a, "times_s": wall["a"],
                           "rel_err": rel_errors(pk_a, ref), "tolerance_scan": scan,
                           "same_window_as_c_early_stop_s": med("a_window")}
    print(f"(a) monolithic solve_ivp LSODA rtol {chosen:g}: {t_a:.3f} s")
    pk_b = peaks_of(lambda s: out["b"][1][s])
    res["b_plain_fmpy"] = {"loop_s": t_b, "times_s": loop_b,
                           "us_per_step": t_b / n_steps * 1e6, "rel_err": rel_errors(pk_b, ref)}
    print(f"(b) plain fmpy loop: {t_b:.3f} s ({t_b / n_steps * 1e6:.1f} us/step)")

    tr, tr_bump, tr_save, tr_coarse = (out[k] for k in ("c", "c_bump", "c_save", "c_coarse"))
    t_c_bump, t_c_save, t_c_coarse = med("c_bump"), med("c_save"), med("c_coarse")
    pk_c = peaks_of(lambda s: tr[s])
    pk_c_bump = peaks_of(lambda s: tr_bump[s])
    pk_c_coarse = peaks_of(lambda s: tr_coarse[s])
    pk_c_save = peaks_of(lambda s: tr_save[s])

    def max_rel(p, q):
        return max(abs(p[s] - q[s]) / q[s] for s in PEAKS)

    res["c_master"] = {
        "run_s": t_c, "times_s": wall["c"], "loop_s": loop_c_med,
        "us_per_step": loop_c_med / n_steps * 1e6, "rel_err": rel_errors(pk_c, ref),
        "from_bump": {"run_s": t_c_bump, "steps": len(tr_bump["time"]) - 1,
                      "peaks_max_rel_diff_to_full": max_rel(pk_c_bump, pk_c)},
        "from_bump_early_stop": {"run_s": t_c_save, "stopped_at_s": t_end,
                                 "steps": len(tr_save["time"]) - 1,
                                 "peaks_max_rel_diff_to_full": max_rel(pk_c_save, pk_c)},
    }
    print(f"(c) our master: run {t_c:.3f} s, loop {loop_c_med:.3f} s "
          f"({loop_c_med / n_steps * 1e6:.1f} us/step); from the bump on {t_c_bump:.3f} s, "
          f"and with the early stop (at {t_end:.3f} s) {t_c_save:.3f} s; peaks differ from "
          f"the full run by {max_rel(pk_c_bump, pk_c):.1e} / {max_rel(pk_c_save, pk_c):.1e}")
    res["c_master"]["step_1e-4_from_bump_early_stop"] = {
        "run_s": t_c_coarse, "stopped_at_s": float(tr_coarse["time"][-1]),
        "rel_err": rel_errors(pk_c_coarse, ref)}
    print(f"(c) at {COARSE:g} s from the bump on with the early stop: {t_c_coarse:.3f} s, "
          "peak errors vs reference " + ", ".join(
              f"{k} {v * 100:+.3f} %" for k, v in rel_errors(pk_c_coarse, ref).items()))

    tr_auto, tr_auto_bump = out["c_auto"], out["c_auto_bump"]
    pk_auto = peaks_of(lambda s: tr_auto[s])
    res["c_master"]["step_control"] = {
        "run_s": med("c_auto"), "loop_s": statistics.median(
            r.cosim_seconds for r in outs["c_auto"]),
        "steps": len(tr_auto["time"]) - 1, "rel_err": rel_errors(pk_auto, ref),
        "ratio_to_a_same_horizon": ratio(wall["c_auto"], wall["a"]),
        "from_bump": {"run_s": med("c_auto_bump"), "steps": len(tr_auto_bump["time"]) - 1,
                      "rel_err": rel_errors(peaks_of(lambda s: tr_auto_bump[s]), ref),
                      "ratio_to_a": ratio(wall["c_auto_bump"], wall["a"])},
        "ratio_b_to_c": ratio(loop_b, wall["c_auto"]),
    }
    sc = res["c_master"]["step_control"]
    print(f"(c) step control (the default), 0-{STOP:g} s: {sc['run_s']:.3f} s in "
          f"{sc['steps']} steps, (c)/(a) = {sc['ratio_to_a_same_horizon']:.2f}, (b)/(c) = "
          f"{sc['ratio_b_to_c']:.2f}; from the bump on {sc['from_bump']['run_s']:.3f} s, "
          f"(c)/(a) = {sc['from_bump']['ratio_to_a']:.2f}; peak errors vs reference " +
          ", ".join(f"{k} {v * 100:+.3f} %" for k, v in sc["rel_err"].items()))

    t_m, _ = min((model_work(design, a, 0.0, STOP, STEP) for _ in range(reps)),
                 key=lambda r: r[0])
    model_us = t_m / n_steps * 1e6
    floor = fmi_call_floor(fmus)
    res["fmi_call_floor"] = {
        "us_per_call": floor * 1e6, "calls_per_step": 6,
        "six_calls_full_horizon_s": 6 * floor * n_steps,
        "six_calls_full_horizon_over_a": 6 * floor * n_steps / t_a,
        "what": "fmi2GetReal of one parameter, min of 3 x 20000 calls: the cost of any "
                "pythonfmu call before the model works; a co-simulation step makes six"}
    print(f"FMI call floor: {floor * 1e6:.2f} us per call; six per step over the full "
          f"horizon: {6 * floor * n_steps:.3f} s = {6 * floor * n_steps / t_a:.2f} x (a)")
    res["per_step_us"] = {
        "model_work": model_us,
        "c_master_fmi_traffic": loop_c_med / n_steps * 1e6 - model_us,
        "b_plain_fmi_traffic": t_b / n_steps * 1e6 - model_us,
    }
    r = {
        "same_horizon": {"c_over_a": ratio(wall["c"], wall["a"]),
                         "b_over_c": ratio(loop_b, loop_c)},
        "c_with_horizon_savings": {
            "c_over_a_full": ratio(wall["c_save"], wall["a"]),
            "c_over_a_same_window": ratio(wall["c_save"], wall["a_window"]),
            "b_over_c": ratio(loop_b, wall["c_save"])},
        "c_step_1e-4_with_horizon_savings": {
            "c_over_a_full": ratio(wall["c_coarse"], wall["a"]),
            "b_over_c": ratio(loop_b, wall["c_coarse"])},
        "targets": {"c_over_a_max": 3.0, "b_over_c_min": 4.0},
        "how": "median over the rounds of the ratio within each round",
    }
    res["ratios"] = r
    print(f"per step: model work {model_us:.1f} us, FMI traffic (c) "
          f"{res['per_step_us']['c_master_fmi_traffic']:.1f} us, (b) "
          f"{res['per_step_us']['b_plain_fmi_traffic']:.1f} us")
    sh, sv, sc = (r[k] for k in ("same_horizon", "c_with_horizon_savings",
                                 "c_step_1e-4_with_horizon_savings"))
    print(f"ratios (median of {reps} rounds), same horizon and step: (c)/(a) = "
          f"{sh['c_over_a']:.2f} (target <= 3), (b)/(c) = {sh['b_over_c']:.2f} (target >= 4)")
    print(f"ratios, (c) from the bump on with the early stop: (c)/(a) = "
          f"{sv['c_over_a_full']:.2f} ((a) over the same window: "
          f"{sv['c_over_a_same_window']:.2f}), (b)/(c) = {sv['b_over_c']:.2f}")
    print(f"ratios, (c) at {COARSE:g} s from the bump on with the early stop: (c)/(a) = "
          f"{sc['c_over_a_full']:.2f}, (b)/(c) = {sc['b_over_c']:.2f}")
    for label, key in (("(a)", "a_monolithic"), ("(b)", "b_plain_fmpy"), ("(c)", "c_master")):
        e = res[key]["rel_err"]
        print(f"  {label} peak errors vs reference: " +
              ", ".join(f"{s} {v * 100:+.3f} %" for s, v in e.items()))

    # GH2 solves
    from fuzzyride.synthesis.gh2 import GH2Synthesizer

    rng = np.random.default_rng(0)
    pairs = [(float(rng.uniform(0, 1)), float(10 ** rng.uniform(1, 3)))
             for _ in range(10 if args.quick else 40)]
    t = time.perf_counter()
    synth = GH2Synthesizer()
    synth.solve(*pairs[0])
    first = time.perf_counter() - t
    gh2 = []
    for lam, rho in pairs:
        t = time.perf_counter()
        try:
            synth.solve(lam, rho)
        except Exception:  # noqa: BLE001 - an infeasible pair still costs its time
            pass
        gh2.append(time.perf_counter() - t)
    res["gh2_solve_s"] = {"first": first, "repeated_median": statistics.median(gh2)}
    print(f"GH2 solve: first {first * 1e3:.1f} ms, repeated median "
          f"{statistics.median(gh2) * 1e3:.1f} ms")

    # GA evaluations, in process
    from fuzzyride.tuning.evaluation import (
        CandidateEvaluator,
        EvaluateCandidate,
        TuningSettings,
    )
    from fuzzyride.tuning.space import SearchSpace

    space = SearchSpace(2)
    settings = TuningSettings(space=space).with_open_loop(fmus)
    xs = [space.encode(design.c, design.d, design.lam, design.rho)] * (2 if args.quick else 4)
    ev = CandidateEvaluator(settings, fmus)
    try:
        ev.evaluate(xs[0])
        t = time.perf_counter()
        for x in xs:
            ev.evaluate(x)
        per_eval = (time.perf_counter() - t) / len(xs)
    finally:
        ev.close()
    res["ga_evaluation_s"] = per_eval
    print(f"GA evaluation (GH2 x2, 5 and 11 cm bumps from the bump on, J): {per_eval:.3f} s")

    # growth with the horizon and with the number of rules: each in rounds over all its
    # cases, medians over the rounds (as above, so that a slow spell hits every case)
    horizons = (0.75, 1.5, 3.0) if args.quick else (0.75, 1.5, 3.0, 6.0)
    with ClosedLoop(fmus.plant, fmus.controller) as loop:
        loop.run(pv, cv, stop_time=0.01, step=STEP)
        _, outs = in_rounds({T: (lambda T=T: loop.run(pv, cv, stop_time=T, step=STEP))
                             for T in horizons}, reps)
    per_t = {T: [r.cosim_seconds for r in v] for T, v in outs.items()}
    grow = [{"horizon_s": T, "loop_s": statistics.median(v),
             "us_per_step": statistics.median(v) / (T / STEP) * 1e6} for T, v in per_t.items()]
    slope, icpt = np.polyfit([g["horizon_s"] for g in grow], [g["loop_s"] for g in grow], 1)
    res["growth_horizon"] = {"runs": grow, "fit_s_per_simulated_s": float(slope),
                             "fit_intercept_s": float(icpt)}
    print("horizon: " + ", ".join(f"{g['horizon_s']:g} s -> {g['loop_s']:.3f} s "
                                   f"({g['us_per_step']:.1f} us/step)" for g in grow))

    rule_designs = {}
    for m in (1, 2, 4, 8):
        if m == 1:
            rule_designs[m] = _one_rule(design)
        else:  # the middle of the m-rule search space: spread abscissas, rho 31.6
            sp = SearchSpace(m)
            rule_designs[m] = synthesize_design(
                TuningSettings(space=sp).design(np.full(sp.n_var, 0.5)))
    with ClosedLoop(fmus.plant, fmus.controller) as loop:
        loop.run(pv, cv, stop_time=0.01, step=STEP)
        values = {m: dm.controller_start_values() for m, dm in rule_designs.items()}
        _, outs = in_rounds({m: (lambda v=v: loop.run(pv, v, stop_time=STOP, step=STEP))
                             for m, v in values.items()}, reps)
    per_m = {m: [r.cosim_seconds for r in v] for m, v in outs.items()}
    rules = [{"rules": m, "loop_s": statistics.median(v),
              "us_per_step": statistics.median(v) / n_steps * 1e6} for m, v in per_m.items()]
    res["growth_rules"] = rules
    print("rules: " + ", ".join(f"m={r['rules']} {r['us_per_step']:.1f} us/step" for r in rules))

    # evaluations and workers
    from fuzzyride.tuning.executors import ProcessExecutor

    n_ev = 4 if args.quick else 8
    cand = [space.encode(design.c, design.d, design.lam, design.rho)] * (2 * n_ev)
    rounds = 1 if args.quick else 3
    workers, ratios = [], []
    # both pools kept up and used in turns, so that each round compares 1 and 2 workers
    # over the same minute of this shared machine
    with ProcessExecutor(1) as ex1, ProcessExecutor(2) as ex2:
        pools = {1: ex1, 2: ex2}
        for w, ex in pools.items():
            ex.start(EvaluateCandidate(settings, fmus))
            ex.map(cand[:w])  # warm-up: worker start, FMU extraction, LMI compilation
        for rnd in range(rounds):
            eps = {}
            for count in (n_ev, 2 * n_ev):
                for w, ex in pools.items():
                    t = time.perf_counter()
                    ex.map(cand[:count])
                    wall = time.perf_counter() - t
                    workers.append({"round": rnd, "workers": w, "evaluations": count,
                                    "wall_s": wall, "evals_per_s": count / wall})
                    eps.setdefault(w, []).append(count / wall)
            ratios.append(max(eps[2]) / max(eps[1]))
    res["growth_workers"] = workers
    res["speedup_2_over_1_workers"] = statistics.median(ratios)
    res["speedup_2_over_1_workers_by_round"] = ratios
    print("workers: " + ", ".join(f"{r['workers']} worker(s), {r['evaluations']} evals: "
                                   f"{r['wall_s']:.2f} s ({r['evals_per_s']:.2f}/s)"
                                   for r in workers)
          + f"; 2 over 1 by round: {', '.join(f'{x:.2f}' for x in ratios)}, median "
          f"{statistics.median(ratios):.2f}")

    res["machine"] = {"python": platform.python_version(), "cpus": os.cpu_count(),
                      "platform": platform.platform(),
                      "loadavg_1_5_15_before": list(load_before),
                      "loadavg_1_5_15_after": list(os.getloadavg())}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


def _one_rule(design):
    """A linear (one-rule) controller with the first rule's gains of ``design``."""
    from dataclasses import replace

    return replace(design, name="one-rule", c=(), d=(), lam=design.lam[:1],
                   rho=design.rho[:1], gains=design.gains[:1])


if __name__ == "__main__":
    raise SystemExit(main())
