"""Speed (and accuracy) figures of the GH2 gain synthesis; a benchmark, not a test.

    PYTHONPATH=. python benchmarks/bench_gh2.py [--out benchmarks/results/gh2.json]
        [--pairs 50] [--seed 0]

Measures, for each setting of ``rescale_passes``:

* ``first_solve_s``: construction of :class:`GH2Synthesizer` plus its first solve (the cvxpy
  DPP compilation happens there);
* ``repeated_median_s`` (and p90, max): repeated solves of the compiled problem over random
  (lam, rho) pairs, lam ~ U[0, 1], rho log-uniform on [10, 1000] (the paper's rho are 28-96);
* accuracy against Riccati references (the Lagrangian LQR for lam in {0, 1}: GH2 at
  rho = JF(mu) must return delta = J(K_mu)) for the three scalings of the first pass.

The target is 30 ms or less per repeated solve.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import scipy.linalg as sla

from fuzzyride.errors import SynthesisError
from fuzzyride.synthesis.frames import SCALINGS, h2_norm_sq
from fuzzyride.synthesis.gh2 import GH2Synthesizer
from fuzzyride.synthesis.linear_model import linear_model, performance_outputs

TARGET_S = 0.030


def timing(pairs: list[tuple[float, float]], rescale_passes: int) -> dict:
    t0 = time.perf_counter()
    synth = GH2Synthesizer(rescale_passes=rescale_passes)
    synth.solve(*pairs[0])
    first = time.perf_counter() - t0
    times, failures = [], 0
    for lam, rho in pairs:
        t = time.perf_counter()
        try:
            synth.solve(lam, rho)
        except SynthesisError:
            failures += 1
        times.append(time.perf_counter() - t)
    times.sort()
    return {
        "rescale_passes": rescale_passes,
        "first_solve_s": first,
        "repeated_median_s": statistics.median(times),
        "repeated_p90_s": times[int(0.9 * (len(times) - 1))],
        "repeated_max_s": times[-1],
        "failures": failures,
        "meets_target": statistics.median(times) <= TARGET_S,
    }


def lqr_reference(lam: float, mu: float) -> tuple[float, float]:
    model = linear_model()
    po = performance_outputs(lam, model)
    C = np.vstack([po.C1, po.C2])
    D = np.vstack([po.D1, po.D2])
    R = D.T @ D + mu * po.DF.T @ po.DF
    X = sla.solve_continuous_are(model.A, model.B2, C.T @ C, R, s=C.T @ D)
    K = -np.linalg.solve(R, model.B2.T @ X + D.T @ C)
    Acl = model.A + model.B2 @ K
    j = max(
        h2_norm_sq(Acl, model.B1, po.C1 + po.D1 @ K), h2_norm_sq(Acl, model.B1, po.C2 + po.D2 @ K)
    )
    return j, h2_norm_sq(Acl, model.B1, po.DF @ K)


def accuracy() -> list[dict]:
    mus = [1e1, 1e-1, 1e-3, 1e-5, 1e-7]
    refs = {(lam, mu): lqr_reference(lam, mu) for lam in (1.0, 0.0) for mu in mus}
    rows = []
    for scaling in SCALINGS:
        for passes in (0, 1):
            synth = GH2Synthesizer(scaling=scaling, rescale_passes=passes)
            for (lam, mu), (j, jF) in refs.items():
                try:
                    err = synth.solve(lam, jF).delta / j - 1.0
                except SynthesisError:
                    err = None
                rows.append(
                    {
                        "scaling": scaling,
                        "rescale_passes": passes,
                        "lam": lam,
                        "mu": mu,
                        "rho_eff": jF,
                        "delta_rel_err": err,
                    }
                )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/gh2.json"))
    parser.add_argument("--pairs", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    pairs = [
        (float(rng.uniform(0.0, 1.0)), float(10.0 ** rng.uniform(1.0, 3.0)))
        for _ in range(args.pairs)
    ]
    runs = [timing(pairs, passes) for passes in (1, 0)]
    for r in runs:
        print(
            f"rescale_passes={r['rescale_passes']}: first solve (incl. compile) "
            f"{r['first_solve_s'] * 1e3:.1f} ms, repeated median {r['repeated_median_s'] * 1e3:.1f}"
            f" ms (p90 {r['repeated_p90_s'] * 1e3:.1f}, max {r['repeated_max_s'] * 1e3:.1f}) over "
            f"{len(pairs)} pairs, failures {r['failures']}, target {TARGET_S * 1e3:.0f} ms "
            f"{'met' if r['meets_target'] else 'MISSED'}"
        )
    acc = accuracy()
    print(
        "delta relative error vs Riccati (lam, mu): "
        + ", ".join(f"{lam:g}/{mu:g}" for lam in (1.0, 0.0) for mu in (1e1, 1e-1, 1e-3, 1e-5, 1e-7))
    )
    for scaling in SCALINGS:
        for passes in (0, 1):
            errs = [
                "fail" if a["delta_rel_err"] is None else f"{a['delta_rel_err']:.0e}"
                for a in acc
                if a["scaling"] == scaling and a["rescale_passes"] == passes
            ]
            print(f"  {scaling:>8s} rescale={passes}: " + " ".join(errs))
    result = {
        "benchmark": "gh2",
        "python": platform.python_version(),
        "machine": platform.machine(),
        "seed": args.seed,
        "pairs": len(pairs),
        "target_s": TARGET_S,
        "timing": runs,
        "accuracy": acc,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
