"""Accuracy and cost of the master's step control against fixed steps, for every shipped
design and the passive suspension over the whole bump range.

    python benchmarks/step_control.py [--designs paper-C2fs,passive] [--amplitudes 0.5,11]
        [--tolerance 0.01] [--out benchmarks/results/step_control.json]

For each design and amplitude [cm]: the peaks (body acceleration, travel, force) of the
default run (``step="auto"``, from the bump on, 1.5 s) and of the fixed 5e-5 s step,
relative to a fixed 1e-5 s run (the reference of docs/cosim.md), with the number of
communication steps and the loop's wall time. Prints a table and writes JSON (the rows and
a summary: the worst error of each, the step counts).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fuzzyride.cosim.scenarios import BUMP_START, BumpRunner, bump_metrics  # noqa: E402
from fuzzyride.cosim.stepping import StepControl  # noqa: E402
from fuzzyride.synthesis.design import shipped_designs  # noqa: E402

AMPLITUDES_CM = (0.5, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12)
PEAKS = ("peak_body_acc", "peak_travel", "peak_force")


def run(design, amplitude: float, step) -> dict:
    """One bump from its start to 1.5 s (as every metric run): peaks, steps, wall."""
    with BumpRunner(design, step=step) as r:
        trace = r.trace(amplitude, start_time=BUMP_START, record_controller=("F_cmd",))
    res = bump_metrics(trace, amplitude, r.plant.z1_max)
    return {"peaks": [getattr(res, k) for k in PEAKS], "steps": len(trace.data) - 1,
            "wall": trace.cosim_seconds}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--designs", default=",".join([*shipped_designs(), "passive"]))
    ap.add_argument("--amplitudes", default=",".join(str(a) for a in AMPLITUDES_CM),
                    help="bump heights [cm]")
    ap.add_argument("--tolerance", type=float, default=StepControl().tolerance)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/step_control.json")
    args = ap.parse_args(argv)
    auto = StepControl(tolerance=args.tolerance)
    rows = []
    print(f"{'design':12s} {'a cm':>5s} | auto: acc travel force % steps | 5e-5: acc travel "
          "force % | 1e-5 steps")
    for name in args.designs.split(","):
        design = None if name == "passive" else name
        for a_cm in (float(x) for x in args.amplitudes.split(",")):
            a = a_cm / 100.0
            ref, fixed, ctl = (run(design, a, s) for s in (1e-5, 5e-5, auto))

            def rel(r, ref=ref):
                return [None if p0 == 0 else p / p0 - 1.0
                        for p, p0 in zip(r["peaks"], ref["peaks"], strict=True)]

            row = {"design": name, "amplitude_cm": a_cm, "reference": ref,
                   "fixed_5e-5": dict(fixed, error=rel(fixed)),
                   "auto": dict(ctl, error=rel(ctl))}
            rows.append(row)

            def pct(e):
                return " ".join("     -" if x is None else f"{100 * x:+6.3f}" for x in e)

            print(f"{name:12s} {a_cm:5.1f} | {pct(row['auto']['error'])} {ctl['steps']:6d} | "
                  f"{pct(row['fixed_5e-5']['error'])} | {ref['steps']}", flush=True)

    def worst(key):
        return max(abs(x) for r in rows for x in r[key]["error"] if x is not None)

    def beyond(key, limit=0.005):
        return sum(max(abs(x) for x in r[key]["error"] if x is not None) > limit
                   for r in rows)

    summary = {
        "tolerance": args.tolerance,
        "worst_error_auto": worst("auto"),
        "worst_error_fixed_5e-5": worst("fixed_5e-5"),
        "runs_beyond_0.5%_auto": beyond("auto"),
        "runs_beyond_0.5%_fixed_5e-5": beyond("fixed_5e-5"),
        "steps_auto": sum(r["auto"]["steps"] for r in rows),
        "steps_fixed_5e-5": sum(r["fixed_5e-5"]["steps"] for r in rows),
        "wall_auto": sum(r["auto"]["wall"] for r in rows),
        "wall_fixed_5e-5": sum(r["fixed_5e-5"]["wall"] for r in rows),
    }
    print(json.dumps(summary, indent=1))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"summary": summary, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
