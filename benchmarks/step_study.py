"""How small must the communication step be? Peaks of a bump co-simulation at several
steps against a fine-step reference (the monolithic scipy solution, rtol 1e-10).

    python benchmarks/step_study.py [--design paper-C2fs] [--out benchmarks/results/step.json]

Prints a table and writes JSON; not a test (figures depend on the machine only for the
wall times).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from fuzzyride.cosim.monolithic import simulate_monolithic
from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.synthesis.design import resolve_design

STEPS = (1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default="paper-C2fs")
    ap.add_argument("--amplitudes", default="0.05,0.11")
    ap.add_argument("--stop-time", type=float, default=1.5)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/step_study.json"))
    args = ap.parse_args()
    design = resolve_design(args.design)
    rows = []
    for a in (float(x) for x in args.amplitudes.split(",")):
        ref = simulate_monolithic(design, a, stop_time=args.stop_time, rtol=1e-10)
        for h in STEPS:
            with BumpRunner(design, step=h, stop_time=args.stop_time) as r:
                t = time.perf_counter()
                res = r.run(a)
                wall = time.perf_counter() - t
            row = {
                "amplitude": a, "step": h,
                "peak_body_acc": res.peak_body_acc, "ref_peak_body_acc": ref.peak_body_acc,
                "err_body_acc": res.peak_body_acc / ref.peak_body_acc - 1,
                "err_travel": res.peak_travel / ref.peak_travel - 1,
                "err_force": res.peak_force / ref.peak_force - 1,
                "cosim_seconds": res.cosim_seconds, "wall_seconds": wall,
            }
            rows.append(row)
            print(f"a={a:.3f} m  h={h:.0e} s  err acc {100 * row['err_body_acc']:+.3f} %  "
                  f"travel {100 * row['err_travel']:+.3f} %  force {100 * row['err_force']:+.3f} %"
                  f"  cosim {res.cosim_seconds:.2f} s", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"design": design.name, "rows": rows}, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
