"""The car's early stop (``sweep --vehicle full --early-stop``) checked against the full
horizon: for each design and bump pattern the sweep with and without it, the a*, X(0,5)
and largest X over 5-9 cm of the worst corner, the largest difference of any corner's
X(a) over the grid, and the time each took (native FMUs; one run, side by side).

    python benchmarks/car_early_stop.py [--designs paper-C2fs tuned-m2] [--out FILE]

Writes benchmarks/results/car_early_stop.json; asserts nothing (the tests check one
pattern, tests/cli/test_vehicle_flags.py)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from fuzzyride.cosim.scenarios import DEFAULT_AMPLITUDES, parse_amplitudes, sweep
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.fmus.vehicle import BUMP_PATTERNS

OUT = Path(__file__).parent / "results" / "car_early_stop.json"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--designs", nargs="+", default=["paper-C2fs", "tuned-m2", "paper-C3fs"])
    p.add_argument("--amplitudes", default=DEFAULT_AMPLITUDES)
    p.add_argument("--out", type=Path, default=OUT)
    args = p.parse_args()
    fmus = ensure_fmus(kind="native")
    grid = parse_amplitudes(args.amplitudes)
    rows = []
    print(f"{'design':12s} {'pattern':9s} {'a* full':>9s} {'a* early':>9s} {'X05 full':>9s} "
          f"{'X05 early':>9s} {'max|dX|':>9s} {'t full':>7s} {'t early':>7s}")
    for name in args.designs:
        for pattern in BUMP_PATTERNS:
            out = {}
            for early in (False, True):
                t0 = time.perf_counter()
                s = sweep(name, grid, vehicle=Vehicle.car(), pattern=pattern, fmus=fmus,
                          early_stop=early)
                out[early] = (s, time.perf_counter() - t0)
            (full, tf), (short, te) = out[False], out[True]
            dx = max(float(np.nanmax(np.abs(full.X_corners[k] - short.X_corners[k])))
                     for k in full.X_corners)
            row = {"design": name, "pattern": pattern, "a_star": full.a_star,
                   "a_star_early": short.a_star, "X_0_5": full.X_0_5,
                   "X_0_5_early": short.X_0_5, "X_max_mid": full.X_max_mid,
                   "X_max_mid_early": short.X_max_mid, "max_abs_dX": dx,
                   "seconds": tf, "seconds_early": te}
            rows.append(row)
            print(f"{name:12s} {pattern:9s} {100 * full.a_star:9.4f} {100 * short.a_star:9.4f}"
                  f" {full.X_0_5:9.5f} {short.X_0_5:9.5f} {dx:9.2e} {tf:7.1f} {te:7.1f}")
    same = sum(r["a_star"] == r["a_star_early"] for r in rows)
    print(f"a* equal in {same} of {len(rows)} sweeps; largest |dX| "
          f"{max(r['max_abs_dX'] for r in rows):.3g}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"amplitudes": args.amplitudes, "rows": rows}, indent=1)
                        + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
