"""Wall time of the default sweep (paper-C2fs, 0.25-12 cm in 0.25 cm steps, a* bisected)
in this process and on 2 worker processes, side by side in one run, alternating, the
median of ``--rounds``; the results compared bit for bit (wall times aside).

    python benchmarks/bench_sweep.py [--rounds 2] [--out benchmarks/results/sweep.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from fuzzyride.cosim.scenarios import sweep
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.synthesis.design import resolve_design
from fuzzyride.tuning.executors import ProcessExecutor
from fuzzyride.tuning.parallel import executor_runs


def one(design, fmus, workers: int):
    t = time.perf_counter()
    if workers == 1:
        result = sweep(design, fmus=fmus)
    else:
        with ProcessExecutor(workers) as ex:
            result = sweep(design, fmus=fmus, runs=executor_runs(ex, design, fmus))
    return time.perf_counter() - t, result


def strip(result) -> dict:
    d = result.to_dict()
    for row in d["curve"]:
        row.pop("cosim_seconds", None)
    return d


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/sweep.json"))
    args = p.parse_args()
    fmus = ensure_fmus()
    design = resolve_design("paper-C2fs")
    times = {1: [], 2: []}
    same = True
    for _ in range(args.rounds):
        (t1, r1), (t2, r2) = one(design, fmus, 1), one(design, fmus, 2)
        times[1].append(t1)
        times[2].append(t2)
        same &= strip(r1) == strip(r2)
    med = {w: statistics.median(v) for w, v in times.items()}
    out = {"design": "paper-C2fs", "runs_in_grid": 2 * 48, "rounds": args.rounds,
           "wall_seconds": {str(w): v for w, v in times.items()},
           "median_seconds": {str(w): m for w, m in med.items()},
           "speedup_2_workers": med[1] / med[2], "bit_for_bit": same}
    print(f"default sweep of paper-C2fs: 1 process {med[1]:.1f} s, 2 workers {med[2]:.1f} s "
          f"({med[1] / med[2]:.2f}x); same results: {same}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
