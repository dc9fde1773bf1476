"""Throughput of GA evaluations (synthesis + the fitness's scenarios + fitness); a
benchmark, not a test.

    PYTHONPATH=. python benchmarks/bench_tuning.py [--out benchmarks/results/tuning.json]
        [--candidates 12] [--rules 2] [--stop-time S] [--step S] [--seed 0]
        [--objective paper|robust]

``--objective paper`` (default): the paper's J, 5 cm and 11 cm bumps. ``robust``: the
robust objectives of ``tune --pareto``/``--objective robust`` with their defaults and
the 50 m class C ride (bumps 3, 5, 6.5, 8 and 11 cm on the nominal car, 11 cm at
Mb = 250 and 350 kg), written to results/tuning_robust.json unless --out is given.

Measures evaluations per second for: 1 local worker process, 2 local worker processes, and
a Dask LocalCluster of 2 worker processes (loopback), plus the in-process evaluator for
reference. Each executor first evaluates one warm-up candidate per worker (worker start,
FMU extraction, LMI compilation: reported as ``warmup_s``), then the same ``--candidates``
random candidates of an m-rule search space (the cost of a candidate varies: one that
diverges stops early), timed (``evals_per_s``). Horizon and step default to the
library's (master.DEFAULT_STOP_TIME, master.DEFAULT_STEP); the JSON records them.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from fuzzyride.cosim.master import DEFAULT_STEP, DEFAULT_STOP_TIME
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.tuning.evaluation import EvaluateCandidate, TuningSettings
from fuzzyride.tuning.executors import DaskExecutor, InlineExecutor, ProcessExecutor
from fuzzyride.tuning.fitness import DEFAULT_RIDE, PaperFitness, RobustFitness
from fuzzyride.tuning.space import SearchSpace


def measure(label: str, executor, settings, fmus, warmup, xs) -> dict:
    t0 = time.perf_counter()
    executor.start(EvaluateCandidate(settings, fmus))
    executor.map(warmup)
    warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    evs = executor.map(xs)
    wall = time.perf_counter() - t0
    statuses = {s: sum(e.status == s for e in evs) for s in {e.status for e in evs}}
    row = {"executor": label, "workers": len(warmup), "candidates": len(xs),
           "warmup_s": warm, "wall_s": wall, "evals_per_s": len(xs) / wall,
           "mean_eval_s": float(np.mean([e.seconds for e in evs])), "statuses": statuses}
    print(f"{label:28s} {row['evals_per_s']:6.3f} eval/s  (wall {wall:6.2f} s, warm-up "
          f"{warm:5.2f} s, mean evaluation {row['mean_eval_s']:.3f} s)")
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--objective", choices=("paper", "robust"), default="paper")
    ap.add_argument("--candidates", type=int, default=12)
    ap.add_argument("--rules", type=int, default=2)
    ap.add_argument("--stop-time", type=float, default=DEFAULT_STOP_TIME)
    ap.add_argument("--step", type=lambda v: v if v == "auto" else float(v),
                    default=DEFAULT_STEP)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.out is None:
        name = "tuning.json" if args.objective == "paper" else "tuning_robust.json"
        args.out = Path(__file__).parent / "results" / name

    load_before = os.getloadavg()
    fmus = ensure_fmus()
    sim = {"stop_time": args.stop_time, "step": args.step}
    space = SearchSpace(args.rules)
    fitness = (PaperFitness() if args.objective == "paper"
               else RobustFitness(ride=DEFAULT_RIDE, objectives=("X_0_5", "aw", "tire_load")))
    # the robust runs end each bump once it has died out (tune --early-stop), as shipped
    settings = TuningSettings(space=space, fitness=fitness,
                              early_stop=args.objective == "robust", **sim).with_open_loop(fmus)
    rng = np.random.default_rng(args.seed)

    def draw(n):
        return list(space.xl + (space.xu - space.xl) * rng.random((n, space.n_var)))

    xs = draw(args.candidates)
    rows = []
    with InlineExecutor() as ex:
        rows.append(measure("in process", ex, settings, fmus, draw(1), xs))
    for n in (1, 2):
        with ProcessExecutor(n) as ex:
            rows.append(measure(f"{n} local worker process(es)", ex, settings, fmus, draw(n),
                                xs))
    from distributed import Client, LocalCluster

    t0 = time.perf_counter()
    import dask

    with tempfile.TemporaryDirectory() as scratch, \
            dask.config.set({"temporary-directory": scratch}), \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                         dashboard_address=None, silence_logs=40,
                         local_directory=scratch) as cluster, \
            Client(cluster, set_as_default=False) as client:  # scratch removed at the end
        start = time.perf_counter() - t0
        with DaskExecutor(client=client) as ex:
            row = measure("Dask LocalCluster, 2 workers", ex, settings, fmus, draw(2), xs)
        row["cluster_start_s"] = start
        rows.append(row)

    result = {
        "benchmark": "tuning evaluations per second",
        "rules": args.rules,
        "stop_time_s": args.stop_time,
        "step_s": args.step,
        "objective": args.objective,
        "scenarios_per_evaluation": list(settings.scenarios),
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                    "platform": platform.platform(),
                    # other work on the machine slows the multi-worker figures down
                    "loadavg_1_5_15_before": list(load_before)},
        "results": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
