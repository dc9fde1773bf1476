"""Step convergence of the ride metrics: the passive car and the six shipped designs on an
ISO 8608 class C road at 20 m/s, 200 m, seed 1, at the fixed step road runs use (5e-5 s)
against 1e-5 s.

    python benchmarks/ride_step.py [--out benchmarks/results/ride_step.json] [--length 200]

Prints, per design, a_w, the RMS dynamic tire load ratio and the lift-off fraction at both
steps and their relative differences; writes them as JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from fuzzyride.cosim.master import ClosedLoop
from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.fmus.build import ensure_fmus

DESIGNS = (None, "paper-C2fs", "paper-C3fs", "paper-C4fs", "tuned-m2", "tuned-m3",
           "tuned-m4")
KEYS = ("aw_body_acc", "rms_tire_load_ratio", "lift_off_fraction", "max_travel")
STEPS = (5e-5, 1e-5)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).parent / "results" / "ride_step.json")
    ap.add_argument("--length", type=float, default=200.0)
    args = ap.parse_args(argv)
    fmus = ensure_fmus()
    rows = []
    for design in DESIGNS:
        got = {}
        for step in STEPS:
            road = road_from_spec("iso8608:C", speed=20.0, length=args.length, step=step,
                                  seed=1)
            with ClosedLoop(fmus.plant, fmus.controller) as loop:
                m = ride(design, road, fmus=fmus, step=step, loop=loop, spectra=False)
            got[step] = {k: float(getattr(m, k)) for k in KEYS}
        diff = {k: (got[STEPS[0]][k] / got[STEPS[1]][k] - 1.0) if got[STEPS[1]][k] else None
                for k in KEYS}
        row = {"design": design or "passive", "5e-5": got[STEPS[0]], "1e-5": got[STEPS[1]],
               "rel_diff": diff}
        rows.append(row)
        print(f"{row['design']:11s} " + "  ".join(
            f"{k} {got[STEPS[0]][k]:.4g}/{got[STEPS[1]][k]:.4g} "
            + ("-" if diff[k] is None else f"{100 * diff[k]:+.2f}%") for k in KEYS),
            flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
