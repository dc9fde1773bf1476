"""Does a short ride rank designs like a long one? The passive car, the six shipped designs
and random two-rule candidates of the tuning's search space on an ISO 8608 class C road
at 20 m/s, seed 1, over 50 m (the robust objectives' default ride) and 200 m (the ride
tables').

    python benchmarks/ride_length.py [--random 10] [--short 50] [--long 200]
                                     [--out benchmarks/results/ride_length.json]

Prints each design's a_w, RMS dynamic tire load ratio and lift-off fraction on both
rides, the Spearman and Kendall rank correlations of the two orders for each metric and
the wall time of each ride; writes them as JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np
from scipy import stats

from fuzzyride.cosim.master import FIXED_STEP, ClosedLoop
from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.errors import SynthesisError
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.fmus.membership import check_abscissas
from fuzzyride.synthesis.design import resolve_design, synthesize_design
from fuzzyride.tuning.evaluation import TuningSettings
from fuzzyride.tuning.space import SearchSpace

SHIPPED = (None, "paper-C2fs", "paper-C3fs", "paper-C4fs", "tuned-m2", "tuned-m3",
           "tuned-m4")
KEYS = ("aw_body_acc", "rms_tire_load_ratio", "lift_off_fraction")


def random_designs(n: int, seed: int = 7) -> list:
    """n random two-rule candidates whose abscissas are ordered and whose LMI is feasible."""
    settings = TuningSettings(space=SearchSpace(2))
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        x = rng.uniform(settings.space.xl, settings.space.xu)
        d = settings.design(x)
        if check_abscissas(d.c, d.d, 0.08):
            continue
        try:
            out.append(synthesize_design(dataclasses.replace(d, name=f"random-{len(out)}")))
        except (SynthesisError, ValueError):
            continue
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--random", type=int, default=10)
    ap.add_argument("--short", type=float, default=50.0)
    ap.add_argument("--long", type=float, default=200.0)
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).parent / "results" / "ride_length.json")
    args = ap.parse_args(argv)
    fmus = ensure_fmus()
    designs = [resolve_design(d) if d else None for d in SHIPPED] + random_designs(args.random)
    lengths = (args.short, args.long)
    roads = {L: road_from_spec("iso8608:C", speed=20.0, length=L, step=FIXED_STEP, seed=1)
             for L in lengths}
    rows, wall = [], {L: 0.0 for L in lengths}
    with ClosedLoop(fmus.plant, fmus.controller) as loop:
        for d in designs:
            row = {"design": d.name if d else "passive"}
            for L in lengths:
                t0 = time.perf_counter()
                m = ride(d, roads[L], fmus=fmus, loop=loop, spectra=False)
                wall[L] += time.perf_counter() - t0
                row[f"{L:g} m"] = {k: float(getattr(m, k)) for k in KEYS}
            rows.append(row)
            print(f"{row['design']:12s} " + "  ".join(
                f"{k} {row[f'{lengths[0]:g} m'][k]:.4g}/{row[f'{lengths[1]:g} m'][k]:.4g}"
                for k in KEYS), flush=True)
    ranks = {}
    for k in KEYS:
        a = [r[f"{lengths[0]:g} m"][k] for r in rows]
        b = [r[f"{lengths[1]:g} m"][k] for r in rows]
        ranks[k] = {"spearman": float(stats.spearmanr(a, b).statistic),
                    "kendall": float(stats.kendalltau(a, b).statistic)}
        print(f"{k:22s} Spearman {ranks[k]['spearman']:.3f}  Kendall "
              f"{ranks[k]['kendall']:.3f}")
    print("wall per ride: " + ", ".join(f"{L:g} m {wall[L] / len(rows):.2f} s" for L in lengths))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "rank_correlation": ranks,
                                    "wall_seconds_per_ride": {f"{L:g} m": wall[L] / len(rows)
                                                              for L in lengths},
                                    "road": "iso8608:C, 20 m/s, seed 1"}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
