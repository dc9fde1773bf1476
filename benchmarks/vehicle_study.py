"""The full-car study (issue 24): do the quarter-car designs carry over to the car?

    nice -n 10 python benchmarks/vehicle_study.py [--out benchmarks/results]
        [--figure docs/vehicle_study.png] [--quick] [--only bumps|rides|mechanism|evidence]

Cells, each run once and appended to vehicle_study.json as it finishes (a stopped run
resumes by skipping the cells already there; vehicle_study.md and the figure are written
again from the JSON after every cell):

* bumps: the passive car and the shipped designs (paper-C2fs/C3fs/C4fs, tuned-m2/m3/m4,
  robust-m2/m3) on every corner of the default car at 20 m/s, bump patterns axle, left
  and diagonal: X(a) of every corner against the passive car's same corner on the grid
  AMPLITUDES, X(0,5) per corner and of the worst corner, a* (the largest amplitude at which
  no corner reaches its stop, by the library's bracket and bisection to A_STAR_TOL) and the
  corners that are on their stop at the upper end of a*'s bracket; beside them the quarter
  car's X(a), X(0,5) and a* of the same design on the same grid (scenarios.sweep).
  Both at the library's default step (step control, as ``sweep``).
* rides: passive, paper-C2fs, tuned-m2, robust-m2 on iso8608 classes A-D at 10, 20,
  30 m/s, LENGTH m each, seed 1 for every cell (the car's left track is the quarter car's
  road, bit for bit): the car's aw_seat, aw_pitch, aw_roll, av_total, worst-corner RMS
  tire load ratio, lift-off, stop contacts; the quarter car's a_w, RMS tire load ratio,
  lift-off and stop contacts on the same road. Fixed step 5e-5 s (the rides' default).
* mechanism: paper-C2fs and tuned-m2 on two variants of the car that take one cause away
  at a time: ``even`` (a = b = 1.407 m, every corner carries 290 kg as the quarter car;
  pitch and roll inertias kept) and ``even-nopitch`` (also Iyy = m a b: front and rear
  uncoupled in pitch, only roll left); X(0,5) and a* as in the bumps.
* evidence: paper-C2fs and tuned-m2 at 5 cm in each pattern: per corner the time and
  value of its peak body acceleration, split into heave, pitch (x_i theta'') and roll
  (y_i phi'') parts at that instant, and the time of its peak travel.

``--quick``: a tiny check (two designs, two amplitudes, one ride of 20 m), written to
/tmp/vehicle_study_quick/ unless --out is given. Progress lines go to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.cosim.scenarios import (
    BUMP_START,
    SMALL_BUMP_LIMIT,
    BumpRunner,
    PassiveResults,
    bracket_a_star,
    sweep,
)
from fuzzyride.cosim.tracks import car_road_from_spec
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.fmus.vehicle import CORNERS, VehicleParameters

BUMP_DESIGNS = ("passive", "paper-C2fs", "paper-C3fs", "paper-C4fs", "tuned-m2", "tuned-m3",
                "tuned-m4", "robust-m2", "robust-m3")
PATTERNS = ("axle", "left", "diagonal")
SPEED = 20.0
#: The car's grid: X(0,5) over 0.5 cm steps up to 5 cm, in m. a* is then searched from
#: 5 cm up in 1 cm steps (A_STEP) until a corner hits its stop, then bisected to
#: A_STAR_TOL; X(a) is also reported at those 1 cm steps. The quarter car: the same grid
#: and the 1 cm steps up to 12 cm as its grid (it costs a fifth of the car's runs).
AMPLITUDES = tuple(round(0.005 * i, 4) for i in range(1, 11))
A_STEP = 0.01
QUARTER_EXTRA = tuple(round(0.01 * i, 4) for i in range(6, 13))
A_STAR_TOL = 1e-4  # m: a*'s bracket width (the library's default is 5e-5 m)
RIDE_DESIGNS = ("passive", "paper-C2fs", "tuned-m2", "robust-m2")
CLASSES = ("A", "B", "C", "D")
RIDE_SPEEDS = (20.0, 10.0, 30.0)  # 20 m/s first: the default speed of the bumps
LENGTH = 100.0  # m of measured road per ride (after the 1 s lead-in)
SEED = 1
MECHANISM_DESIGNS = ("paper-C2fs", "tuned-m2")
MECHANISM_AMPLITUDES = (0.05,)
EVIDENCE_DESIGNS = ("paper-C2fs", "tuned-m2")


def variants() -> dict[str, VehicleParameters]:
    """The default car and the mechanism's variants (one cause taken away at a time)."""
    car = VehicleParameters()
    half = 0.5 * car.wheelbase
    even = car.replace(a=half, b=half)
    return {"default": car, "even": even,
            "even-nopitch": even.replace(Iyy=car.mass * half * half)}


def log(msg: str) -> None:
    print(f"{time.strftime('%H:%M:%S')} {msg}", file=sys.stderr, flush=True)


def finite(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def design_arg(name: str):
    return None if name == "passive" else name


# -- bumps ---------------------------------------------------------------------------------
class PassiveCar:
    """The passive car's bump results by (variant, pattern, amplitude), each run once."""

    def __init__(self, fmus):
        self.fmus, self.runners, self.results = fmus, {}, {}

    def __call__(self, variant: str, pattern: str, a: float):
        key = (variant, pattern, float(a))
        if key not in self.results:
            if variant not in self.runners:
                self.runners[variant] = BumpRunner(
                    None, vehicle=Vehicle.car(variants()[variant], speed=SPEED),
                    fmus=self.fmus)
            self.results[key] = self.runners[variant].run(a, pattern)
        return self.results[key]

    def close(self):
        for r in self.runners.values():
            r.close()


def corner_summary(r) -> dict:
    return {k: {"peak_body_acc": c.peak_body_acc, "peak_travel": c.peak_travel,
                "peak_force": c.peak_force, "limit_hit": c.limit_hit,
                "stop_contacts": c.stop_contacts} for k, c in r.corners.items()}


def body_summary(r) -> dict:
    return {"peak_heave_acc": r.body["heave_acc"], "peak_pitch_acc": r.body["pitch_acc"],
            "peak_roll_acc": r.body["roll_acc"], "peak_seat_acc": r.body["seat_acc"]}


def car_bump_cell(design: str, pattern: str, grid, tol: float, fmus, passive: PassiveCar,
                  variant: str = "default") -> dict:
    """The car's sweep of ``design`` in ``pattern`` (the definitions of scenarios.sweep on
    Vehicle.car, with the passive car's runs shared between designs)."""
    grid = sorted(float(a) for a in grid)
    t0 = time.perf_counter()
    runs = 0
    with BumpRunner(design_arg(design), vehicle=Vehicle.car(variants()[variant], speed=SPEED),
                    fmus=fmus) as car:
        tried = {}

        def run(a):
            nonlocal runs
            runs += 1
            tried[float(a)] = r = car.run(a, pattern)
            return r

        for a in grid:
            run(a)
        (below, above), found = bracket_a_star(
            run, {a: tried[a].limit_hit for a in grid}, tol,
            next_above=lambda a: round(a + A_STEP, 6))
    # X(a) on the grid and at the 1 cm steps of the a* search (not at bisection points)
    grid = sorted(set(grid) | {a for a in tried if a > max(grid)
                               and abs(a / A_STEP - round(a / A_STEP)) < 1e-6})
    closed = [tried[a] for a in grid]
    open_ = [passive(variant, pattern, a) for a in grid]
    X = {k: [finite(c.ratios(p)[k]) for c, p in zip(closed, open_, strict=True)]
         for k in CORNERS}
    small = [i for i, a in enumerate(grid) if a <= SMALL_BUMP_LIMIT + 1e-12]
    x05 = {k: max((X[k][i] for i in small if X[k][i] is not None), default=None)
           for k in CORNERS}
    worst = max((k for k in CORNERS if x05[k] is not None), key=lambda k: x05[k],
                default=None)
    at = None
    if worst is not None:
        at = grid[max(small, key=lambda i: X[worst][i] if X[worst][i] is not None else -1)]
    hit_run = tried.get(above) if found else None
    below_run = tried.get(below)
    i5 = grid.index(0.05) if 0.05 in grid else None
    cell = {
        "kind": "car", "design": design, "pattern": pattern, "variant": variant,
        "speed": SPEED, "amplitudes": grid, "X": X, "X_0_5": x05,
        "X_0_5_worst": x05[worst] if worst else None, "X_0_5_worst_corner": worst,
        "X_0_5_worst_at": at,
        "a_star": below, "a_star_bracket": [below, finite(above)], "a_star_found": found,
        "first_on_stop": ([k for k, c in hit_run.corners.items() if c.limit_hit]
                          if hit_run else []),
        "at_a_star_upper": ({"corners": corner_summary(hit_run), **body_summary(hit_run)}
                            if hit_run else None),
        "at_a_star": ({"corners": corner_summary(below_run), **body_summary(below_run)}
                      if below_run else None),
        "peak_travel": {k: [c.corners[k].peak_travel for c in closed] for k in CORNERS},
        "limit_hit": [c.limit_hit for c in closed],
        "runs": runs, "wall_seconds": time.perf_counter() - t0,
    }
    if i5 is not None:
        cell["at_5cm"] = {"corners": corner_summary(closed[i5]), **body_summary(closed[i5]),
                          "passive": {"corners": corner_summary(open_[i5]),
                                      **body_summary(open_[i5])}}
    return cell


def quarter_bump_cell(design: str, grid, tol: float, fmus, cache: PassiveResults) -> dict:
    t0 = time.perf_counter()
    r = sweep(design_arg(design), sorted(set(grid) | set(QUARTER_EXTRA)), fmus=fmus,
              a_star_tol=tol, open_loop=cache)
    return {"kind": "quarter", "design": design, "amplitudes": [float(a) for a in r.amplitudes],
            "X": [finite(float(x)) for x in r.X], "X_0_5": finite(r.X_0_5),
            "a_star": r.a_star, "a_star_bracket": [r.a_star_bracket[0],
                                                   finite(r.a_star_bracket[1])],
            "a_star_found": r.a_star_found,
            "peak_travel": [c.peak_travel for c in r.closed],
            "peak_body_acc": [c.peak_body_acc for c in r.closed],
            "wall_seconds": time.perf_counter() - t0}


# -- rides ---------------------------------------------------------------------------------
def car_ride_cell(design: str, cls: str, speed: float, length: float, fmus) -> dict:
    road = car_road_from_spec(f"iso8608:{cls}", speed=speed, length=length, seed=SEED)
    m = ride(design_arg(design), road, vehicle=Vehicle.car(), fmus=fmus).as_dict()
    corners = m["corners"]
    tire = max(CORNERS, key=lambda k: corners[k]["rms_tire_load_ratio"])
    lift = max(CORNERS, key=lambda k: corners[k]["lift_off_fraction"])
    keep = ("aw_seat", "vdv_seat", "aw_pitch", "aw_roll", "av_total", "stop_contacts",
            "measured_seconds", "cosim_seconds", "wall_seconds")
    body = {k: v for k, v in m.items() if k.startswith(("rms_", "peak_"))}
    return {"kind": "car", "design": design, "class": cls, "speed": speed, "length": length,
            "seed": SEED, **{k: m[k] for k in keep}, **body, "corners": corners,
            "rms_tire_load_ratio_worst": corners[tire]["rms_tire_load_ratio"],
            "rms_tire_load_ratio_worst_corner": tire,
            "lift_off_fraction_worst": corners[lift]["lift_off_fraction"],
            "lift_off_worst_corner": lift,
            "max_travel_worst": max(c["max_travel"] for c in corners.values())}


def quarter_ride_cell(design: str, cls: str, speed: float, length: float, fmus) -> dict:
    road = road_from_spec(f"iso8608:{cls}", speed=speed, length=length, seed=SEED)
    m = ride(design_arg(design), road, fmus=fmus, spectra=False).as_dict()
    keep = ("aw_body_acc", "rms_body_acc", "vdv", "rms_tire_load_ratio",
            "max_tire_load_ratio", "lift_off_fraction", "rms_travel", "max_travel",
            "stop_contacts", "cosim_seconds")
    return {"kind": "quarter", "design": design, "class": cls, "speed": speed,
            "length": length, "seed": SEED, **{k: m[k] for k in keep}}


# -- evidence ------------------------------------------------------------------------------
def evidence_cell(design: str, pattern: str, amplitude: float, fmus) -> dict:
    """Per corner: its peak |body_acc| split into heave, pitch and roll parts at that
    instant, and when its travel peaks; the passive car's the same."""
    car = VehicleParameters()
    out = {"design": design, "pattern": pattern, "amplitude": amplitude}
    for name, d in (("closed", design), ("passive", None)):
        with BumpRunner(design_arg(d) if d else None, vehicle=Vehicle.car(car, speed=SPEED),
                        fmus=fmus) as runner:
            tr = runner.trace(amplitude, pattern, start_time=BUMP_START,
                              record_controller=False)
        t = tr["time"]
        per = {}
        for k, (x, y) in zip(CORNERS, car.positions(), strict=True):
            acc = tr[f"body_acc_{k}"]
            i = int(np.argmax(np.abs(acc)))
            j = int(np.argmax(np.abs(tr[f"z1_{k}"])))
            per[k] = {"t_peak_acc": float(t[i]), "peak_acc": float(acc[i]),
                      "heave": float(tr["heave_acc"][i]),
                      "pitch": float(x * tr["pitch_acc"][i]),
                      "roll": float(y * tr["roll_acc"][i]),
                      "t_peak_travel": float(t[j]), "peak_travel": float(tr[f"z1_{k}"][j]),
                      "stop_contacts": tr.corner_contacts.get(k, 0)}
        out[name] = {"corners": per,
                     "peak_pitch_acc": float(np.max(np.abs(tr["pitch_acc"]))),
                     "peak_roll_acc": float(np.max(np.abs(tr["roll_acc"]))),
                     "peak_heave_acc": float(np.max(np.abs(tr["heave_acc"]))),
                     "peak_seat_acc": float(np.max(np.abs(tr["seat_acc"])))}
    return out


# -- tables and figure ---------------------------------------------------------------------
def f3(x, scale=1.0, fmt=".3f"):
    return "–" if x is None else format(scale * x, fmt)


def markdown(data: dict) -> str:
    s = data["settings"]
    bumps, rides = data["bumps"], data["rides"]
    grid_cm = ", ".join(f"{100 * a:g}" for a in s["amplitudes"])
    out = ["# The full-car study (benchmarks/vehicle_study.py)", "",
           f"Default car, {s['speed']:g} m/s. Bump grid {grid_cm} cm, "
           f"then {100 * s['a_step']:g} cm steps up to the first stop hit (the quarter car: "
           f"the grid and {', '.join(f'{100 * a:g}' for a in s['quarter_extra'])} cm); "
           f"a* bisected to {1000 * s['a_star_tol']:g} mm; rides {s['length']:g} m after a 1 s "
           f"lead-in, seed {s['seed']}. X(0,5): the largest X over the grid's a ≤ 5 cm; "
           "car: X of each corner against the passive car's same corner, worst corner in "
           "brackets; a*: no corner on its stop. 'on stop': the corners on their stop at "
           "the upper end of a*'s bracket.", ""]
    out += ["## Bumps", "",
            "| design | quarter X(0,5) | quarter a* [cm] | pattern | car X(0,5) worst | "
            "X(0,5) fl / fr / rl / rr | car a* [cm] | Δa* [cm] | on stop |",
            "|---|---:|---:|---|---:|---|---:|---:|---|"]
    for d in s["bump_designs"]:
        q = bumps.get(f"quarter|{d}")
        for p in s["patterns"]:
            c = bumps.get(f"car|default|{d}|{p}")
            if c is None:
                continue
            per = " / ".join(f3(c["X_0_5"][k]) for k in CORNERS)
            da = (f"{100 * (c['a_star'] - q['a_star']):+.2f}" if q else "–")
            out.append(
                f"| {d} | {f3(q['X_0_5']) if q else '–'} | "
                f"{f3(q['a_star'], 100, '.2f') if q else '–'} | {p} | "
                f"{f3(c['X_0_5_worst'])} ({c['X_0_5_worst_corner']}) | {per} | "
                f"{f3(c['a_star'], 100, '.2f')}{'' if c['a_star_found'] else ' (≥)'} | "
                f"{da} | {', '.join(c['first_on_stop']) or '–'} |")
    mech = [k for k in bumps if k.startswith("car|") and not k.startswith("car|default|")]
    if mech:
        out += ["", "## Mechanism: one cause taken away at a time", "",
                "`even`: a = b = 1.407 m (290 kg on every corner, the quarter car's load; "
                "Iyy, Ixx kept: the pitch index Iyy/(m a b) is 0.85, the default car's "
                "0.92). `even-nopitch`: also Iyy = m a b (front and rear "
                "uncoupled in pitch; roll left). Axle bump on `even-nopitch` is the "
                "quarter car exactly (docs/vehicle.md, the decoupling oracle).", "",
                "| design | pattern | variant | X(0.05) worst | car a* [cm] | "
                "quarter a* [cm] | on stop |",
                "|---|---|---|---:|---:|---:|---|"]
        for d in data["settings"]["mechanism_designs"]:
            q = bumps.get(f"quarter|{d}")
            for p in s["patterns"]:
                for v in ("default", "even", "even-nopitch"):
                    c = bumps.get(f"car|{v}|{d}|{p}")
                    if c is None:
                        continue
                    i = c["amplitudes"].index(0.05) if 0.05 in c["amplitudes"] else None
                    x5 = (max(c["X"][k][i] for k in CORNERS if c["X"][k][i] is not None)
                          if i is not None else None)
                    out.append(f"| {d} | {p} | {v} | {f3(x5)} | "
                               f"{f3(c['a_star'], 100, '.2f')} | "
                               f"{f3(q['a_star'], 100, '.2f') if q else '–'} | "
                               f"{', '.join(c['first_on_stop']) or '–'} |")
    if data.get("evidence"):
        out += ["", "## Evidence at 5 cm: each corner's peak body acceleration, split", "",
                "body_acc_i = heave + x_i θ'' + y_i φ'' at the instant of corner i's peak "
                "[m/s²]; t in s from the start of the run (the front bump starts at 0.5 s).",
                "", "| design | pattern | corner | t peak acc | peak acc | heave | pitch | "
                "roll | t peak travel | peak travel [cm] | passive peak acc |",
                "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for e in data["evidence"].values():
            for k in CORNERS:
                c, p = e["closed"]["corners"][k], e["passive"]["corners"][k]
                out.append(f"| {e['design']} | {e['pattern']} | {k} | {c['t_peak_acc']:.3f} | "
                           f"{c['peak_acc']:+.2f} | {c['heave']:+.2f} | {c['pitch']:+.2f} | "
                           f"{c['roll']:+.2f} | {c['t_peak_travel']:.3f} | "
                           f"{100 * c['peak_travel']:+.2f} | {p['peak_acc']:+.2f} |")
    out += ["", "## Rides", "",
            "Car: aw_seat (Wk) [m/s²], aw_pitch, aw_roll (We) [rad/s²], av_total [m/s²], "
            "the worst corner's RMS tire load ratio (against its own static load), the "
            "largest lift-off fraction of a corner, the stop contacts of all four. Quarter "
            "car on the car's left track (the same road): a_w, RMS tire load ratio, "
            "lift-off, stop contacts. 'vs passive': the design's a_w over the passive "
            "car's (seat for the car).", "",
            "| class | V [m/s] | design | aw_seat | vs passive | aw_pitch | aw_roll | "
            "av_total | tire RMS worst | lift-off [%] | stops | quarter a_w | vs passive | "
            "quarter tire RMS | quarter lift-off [%] | quarter stops |",
            "|---|---:|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for v in sorted(s["ride_speeds"]):
        for cls in s["classes"]:
            pc = rides.get(f"car|passive|{cls}|{v:g}")
            pq = rides.get(f"quarter|passive|{cls}|{v:g}")
            for d in s["ride_designs"]:
                c = rides.get(f"car|{d}|{cls}|{v:g}")
                q = rides.get(f"quarter|{d}|{cls}|{v:g}")
                if c is None and q is None:
                    continue
                cells = [cls, f"{v:g}", d]
                if c:
                    cells += [f3(c["aw_seat"]),
                              f3(c["aw_seat"] / pc["aw_seat"], 1, ".2f") if pc else "–",
                              f3(c["aw_pitch"]), f3(c["aw_roll"]), f3(c["av_total"]),
                              f"{c['rms_tire_load_ratio_worst']:.3f} "
                              f"({c['rms_tire_load_ratio_worst_corner']})",
                              f3(c["lift_off_fraction_worst"], 100, ".2f"),
                              str(c["stop_contacts"])]
                else:
                    cells += ["–"] * 8
                if q:
                    cells += [f3(q["aw_body_acc"]),
                              f3(q["aw_body_acc"] / pq["aw_body_acc"], 1, ".2f") if pq else "–",
                              f3(q["rms_tire_load_ratio"]),
                              f3(q["lift_off_fraction"], 100, ".2f"), str(q["stop_contacts"])]
                else:
                    cells += ["–"] * 5
                out.append("| " + " | ".join(cells) + " |")
    out += ["", f"Wall time of the cells so far: {data.get('wall_seconds', 0):.0f} s "
            "(sum over the runs that made them)."]
    return "\n".join(out) + "\n"


def figure(data: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s, bumps = data["settings"], data["bumps"]
    designs = [d for d in s["bump_designs"] if f"quarter|{d}" in bumps]
    if not designs:
        return
    def getter(prefix: str, suffix: str = ""):
        return lambda d: bumps.get(f"{prefix}|{d}{suffix}")

    series = [("quarter car", getter("quarter"), "0.4")] + [
        (f"car, {p}", getter("car|default", f"|{p}"), c)
        for p, c in zip(s["patterns"], ("tab:blue", "tab:orange", "tab:red"), strict=False)]
    fig, axes = plt.subplots(3, 1, figsize=(10, 11))
    x = np.arange(len(designs))
    w = 0.8 / len(series)
    for j, (label, get, color) in enumerate(series):
        astar = [100 * get(d)["a_star"] if get(d) else np.nan for d in designs]
        x05 = [(get(d)["X_0_5"] if label == "quarter car" else get(d)["X_0_5_worst"])
               if get(d) else np.nan for d in designs]
        x05 = [np.nan if v is None else v for v in x05]
        off = (j - 0.5 * (len(series) - 1)) * w
        axes[0].bar(x + off, astar, w, label=label, color=color)
        axes[1].bar(x + off, x05, w, label=label, color=color)
    axes[0].set_ylabel("a* [cm] (no corner on its stop)")
    axes[1].set_ylabel("X(0,5), worst corner")
    axes[1].axhline(1.0, color="k", lw=0.5, ls=":")
    for ax in axes[:2]:
        ax.set_xticks(x, designs, rotation=20)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(ncol=4, fontsize=8)
    axes[0].set_title(f"Quarter-car designs on the car at {s['speed']:g} m/s: a* and X(0,5)")
    ax = axes[2]
    for d, ls in (("paper-C2fs", "-"), ("tuned-m2", "--")):
        q = bumps.get(f"quarter|{d}")
        if q:
            ax.plot(100 * np.array(q["amplitudes"]),
                    [np.nan if v is None else v for v in q["X"]], ls, color="0.4",
                    label=f"{d}, quarter car")
        for p, color in zip(s["patterns"], ("tab:blue", "tab:orange", "tab:red"),
                            strict=False):
            c = bumps.get(f"car|default|{d}|{p}")
            if not c:
                continue
            worst = [max((c["X"][k][i] for k in CORNERS if c["X"][k][i] is not None),
                         default=np.nan) for i in range(len(c["amplitudes"]))]
            ax.plot(100 * np.array(c["amplitudes"]), worst, ls, color=color,
                    label=f"{d}, car {p}")
    ax.set_xlabel("bump amplitude a [cm]")
    ax.set_ylabel("X(a), worst corner")
    ax.axhline(1.0, color="k", lw=0.5, ls=":")
    ax.grid(alpha=0.3)
    ax.legend(ncol=2, fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- main ----------------------------------------------------------------------------------
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None,
                    help="results folder (default benchmarks/results; --quick: "
                    "/tmp/vehicle_study_quick)")
    ap.add_argument("--figure", type=Path, default=None,
                    help="the PNG (default docs/vehicle_study.png; --quick: in --out)")
    ap.add_argument("--quick", action="store_true", help="a tiny check of every kind of cell")
    ap.add_argument("--only", choices=("bumps", "rides", "mechanism", "evidence"),
                    action="append", help="run only these parts (repeatable)")
    ap.add_argument("--tables-only", action="store_true",
                    help="write the tables and the figure from the JSON, run nothing")
    args = ap.parse_args()
    if args.quick:
        out = args.out or Path("/tmp/vehicle_study_quick")
        fig_path = args.figure or out / "vehicle_study.png"
        settings = {"speed": SPEED, "amplitudes": [0.03, 0.05], "a_star_tol": 2e-3,
                    "a_step": A_STEP, "quarter_extra": list(QUARTER_EXTRA),
                    "length": 20.0, "seed": SEED, "bump_designs": ["passive", "paper-C2fs"],
                    "patterns": ["diagonal"], "ride_designs": ["passive", "paper-C2fs"],
                    "classes": ["C"], "ride_speeds": [20.0],
                    "mechanism_designs": ["paper-C2fs"],
                    "mechanism_amplitudes": [0.05, 0.08], "evidence_designs": ["paper-C2fs"]}
    else:
        out = args.out or Path("benchmarks/results")
        fig_path = args.figure or Path("docs/vehicle_study.png")
        settings = {"speed": SPEED, "amplitudes": list(AMPLITUDES), "a_star_tol": A_STAR_TOL,
                    "a_step": A_STEP, "quarter_extra": list(QUARTER_EXTRA),
                    "length": LENGTH, "seed": SEED, "bump_designs": list(BUMP_DESIGNS),
                    "patterns": list(PATTERNS), "ride_designs": list(RIDE_DESIGNS),
                    "classes": list(CLASSES), "ride_speeds": list(RIDE_SPEEDS),
                    "mechanism_designs": list(MECHANISM_DESIGNS),
                    "mechanism_amplitudes": list(MECHANISM_AMPLITUDES),
                    "evidence_designs": list(EVIDENCE_DESIGNS)}
    out.mkdir(parents=True, exist_ok=True)
    json_path, md_path = out / "vehicle_study.json", out / "vehicle_study.md"
    data = {"settings": settings, "bumps": {}, "rides": {}, "evidence": {},
            "wall_seconds": 0.0}
    if json_path.exists():
        old = json.loads(json_path.read_text())
        if old.get("settings") != settings:
            sys.exit(f"{json_path} holds a study of other settings: move it away to start "
                     "again")
        data = old
        log(f"resuming: {len(data['bumps'])} bump cells, {len(data['rides'])} ride cells, "
            f"{len(data['evidence'])} evidence cells already in {json_path}")

    def save():
        write_json(json_path, data)
        md_path.write_text(markdown(data))

    if args.tables_only:
        save()
        figure(data, fig_path)
        return
    parts = set(args.only or ("bumps", "rides", "mechanism", "evidence"))
    fmus = ensure_fmus()
    grid, tol = settings["amplitudes"], settings["a_star_tol"]
    start = time.perf_counter()

    def done(store: str, key: str, cell: dict, seconds: float, line: str):
        data[store][key] = cell
        data["wall_seconds"] += seconds
        save()
        log(f"{line}  ({seconds:.0f} s; {time.perf_counter() - start:.0f} s this run)")

    passive = PassiveCar(fmus)
    try:
        if "bumps" in parts:
            qcache = PassiveResults(fmus=fmus)
            for d in settings["bump_designs"]:
                key = f"quarter|{d}"
                if key not in data["bumps"]:
                    t = time.perf_counter()
                    c = quarter_bump_cell(d, grid, tol, fmus, qcache)
                    done("bumps", key, c, time.perf_counter() - t,
                         f"bump quarter {d}: X(0,5) {f3(c['X_0_5'])} a* {100 * c['a_star']:.2f} cm")
                for p in settings["patterns"]:
                    key = f"car|default|{d}|{p}"
                    if key in data["bumps"]:
                        continue
                    t = time.perf_counter()
                    c = car_bump_cell(d, p, grid, tol, fmus, passive)
                    done("bumps", key, c, time.perf_counter() - t,
                         f"bump car {d} {p}: X(0,5) {f3(c['X_0_5_worst'])} "
                         f"({c['X_0_5_worst_corner']}) a* {100 * c['a_star']:.2f} cm, on stop "
                         f"{','.join(c['first_on_stop'])}, {c['runs']} runs")
        if "evidence" in parts:
            for d in settings["evidence_designs"]:
                for p in settings["patterns"]:
                    key = f"{d}|{p}|0.05"
                    if key in data["evidence"]:
                        continue
                    t = time.perf_counter()
                    e = evidence_cell(d, p, 0.05, fmus)
                    done("evidence", key, e, time.perf_counter() - t, f"evidence {key}")
        if "rides" in parts:
            for v in settings["ride_speeds"]:
                for cls in settings["classes"]:
                    for d in settings["ride_designs"]:
                        for kind, fn in (("car", car_ride_cell), ("quarter", quarter_ride_cell)):
                            key = f"{kind}|{d}|{cls}|{v:g}"
                            if key in data["rides"]:
                                continue
                            t = time.perf_counter()
                            c = fn(d, cls, v, settings["length"], fmus)
                            line = (f"ride {kind} {d} {cls} {v:g} m/s: " + (
                                f"aw_seat {c['aw_seat']:.3f} pitch {c['aw_pitch']:.3f} roll "
                                f"{c['aw_roll']:.3f} tire {c['rms_tire_load_ratio_worst']:.3f} "
                                f"({c['rms_tire_load_ratio_worst_corner']}) stops "
                                f"{c['stop_contacts']}" if kind == "car" else
                                f"a_w {c['aw_body_acc']:.3f} tire {c['rms_tire_load_ratio']:.3f}"
                                f" stops {c['stop_contacts']}"))
                            done("rides", key, c, time.perf_counter() - t, line)
        if "mechanism" in parts:
            mgrid = settings["mechanism_amplitudes"]
            for d in settings["mechanism_designs"]:
                for v in ("even", "even-nopitch"):
                    for p in settings["patterns"]:
                        if v == "even-nopitch" and p == "axle":
                            continue  # the quarter car exactly (the decoupling oracle)
                        key = f"car|{v}|{d}|{p}"
                        if key in data["bumps"]:
                            continue
                        t = time.perf_counter()
                        c = car_bump_cell(d, p, mgrid, tol, fmus, passive, variant=v)
                        done("bumps", key, c, time.perf_counter() - t,
                             f"mechanism {v} {d} {p}: a* {100 * c['a_star']:.2f} cm, on stop "
                             f"{','.join(c['first_on_stop'])}")
    finally:
        passive.close()
        save()
        figure(data, fig_path)
    log(f"finished in {time.perf_counter() - start:.0f} s -> {json_path}, {md_path}, {fig_path}")


if __name__ == "__main__":
    main()
