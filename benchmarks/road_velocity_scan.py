"""The road-velocity family on the bump counts (issue 26): what its comfort rule does on
the small bumps, against the paper family's, and what the travel rule's force budget and
road-holding weight, and where it comes in, do to X(0,5), X_max_mid and a*.

    python benchmarks/road_velocity_scan.py [--part comfort|travel|travel-soft|third-rule|all|none]
                                            [--out benchmarks/results/road_velocity/scan.json]
                                            [--plot docs/road_velocity_scan.png]

``--plot``: X(0,5) against a* of every design in the JSON's travel parts, with the
issue's target corner (X(0,5) <= 0.426, a* >= 11 cm) and the designs measured by
benchmarks/robust_targets.py in benchmarks/results/road_velocity/*-targets.json (the
quarter car, nominal); ``--part none --plot F`` draws it from the JSON without running anything.

Part "comfort": what a comfort rule alone does on the small bumps, in each family: X at
1, 3 and 5 cm (the largest of the three) of a design whose two rules are the same rule
(so the blend is that rule), lam 1, for the road-velocity family's rho in 0.003 ... 1 and
mu in {0, 0.1, 0.2} and the paper family's rho in 5 ... 200 (paper-C2fs's rule 1: 34.75),
beside the rule's linear a_w and tire load ratio over the ISO band (class C, 20 m/s;
synthesis.predicted.band_rms). About 1 minute.

Parts "travel", "travel-soft", "third-rule" (TRAVEL_PARTS): designs of two or three rules.
"travel": rule 1 a comfort rule (lam 1, rho 0.02, mu 0), rule 2 a travel rule (lam 0)
with rho in 0.01 ... 0.3 (6 values, log) and mu in {0, 0.4}, the transition from c = 3 or
4.5 cm to d = 7.5 cm (paper-C2fs: 4.45 / 7.56 cm). "travel-soft": rule 1 the comfort rule
(1, 0.05, 0.18), rule 2 rho 0.02 or 0.03, mu 0.4 or 1, c 3.5 or 4.5 cm, d 6.5 or 7.5 cm.
"third-rule": those two rules and a third, stiffer one (rho 0.03 ... 0.12) up to the stop.
Class C at 20 m/s is the named road. Each design swept over 0.5 ... 12 cm in 0.5 cm steps
with the early stop (a* by bisection to the sweep's tolerance), about 10 s a design
alone. Prints a row per design as it is measured and writes the rows after each one (a
stopped run keeps what it measured). A benchmark: nothing asserted.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from fuzzyride.cosim.comfort import wk_gain
from fuzzyride.cosim.scenarios import PassiveResults, sweep
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.synthesis.design import Design, synthesize_design
from fuzzyride.synthesis.predicted import band_rms

# the travel parts: name -> the rules (lam, rho, mu) and abscissas [m] of each design
COMFORT_RULE = (1.0, 0.02, 0.0)
SOFT_RULE = (1.0, 0.05, 0.18)  # X 0.41 on small bumps alone (the comfort part)
TRAVEL_PARTS = {
    # rule 2's force budget and weight, and where it comes in
    "travel": [((COMFORT_RULE, (0.0, float(r2), m2)), (c,), (0.075,))
               for r2 in np.geomspace(0.01, 0.3, 6) for m2 in (0.0, 0.4) for c in (0.03, 0.045)],
    # the same with the comfort rule of the small-bump figure, and the transition's end
    "travel-soft": [((SOFT_RULE, (0.0, r2, m2)), (c,), (d,))
                    for r2 in (0.02, 0.03) for m2 in (0.4, 1.0) for c in (0.035, 0.045)
                    for d in (0.065, 0.075)],
    # a third, stiffer rule up to the stop (abscissas <= z1_max = 8 cm)
    "third-rule": [((SOFT_RULE, (0.0, 0.02, 0.4), (0.0, r3, m3)), (0.045, c2), (d1, d2))
                   for r3 in (0.03, 0.06, 0.12) for m3 in (0.4, 1.0)
                   for d1, c2, d2 in ((0.075, 0.076, 0.08), (0.06, 0.065, 0.08),
                                      (0.065, 0.07, 0.078))],
}
GRID = tuple(float(a) for a in np.arange(0.005, 0.1201, 0.005))
SMALL = (0.01, 0.03, 0.05)  # m: the comfort part's bumps
RV_RHO1 = tuple(float(r) for r in np.geomspace(0.003, 1.0, 8))
RV_MU1 = (0.0, 0.1, 0.2)
PAPER_RHO1 = tuple(float(r) for r in np.geomspace(5.0, 200.0, 8))


def design(name: str, rules, c, d) -> Design:
    lam, rho, mu = (tuple(float(r[k]) for r in rules) for k in range(3))
    return synthesize_design(Design(name=name, c=c, d=d, lam=lam, rho=rho, mu=mu,
                                    disturbance="road-velocity", road_class="C", speed=20.0))


def travel_part(name: str, fmus, passive: PassiveResults, data: dict, out: Path) -> None:
    rows, t0 = [], time.perf_counter()
    print(f"part {name}\n| rules (lam, rho, mu) | c [cm] | d [cm] | X(0,5) | X_max_mid | "
          "a* [cm] |\n|---|---|---|---|---|---|")
    for i, (rules, c, d) in enumerate(TRAVEL_PARTS[name]):
        sw = sweep(design(f"{name}{i}", rules, c, d), list(GRID), fmus=fmus,
                   open_loop=passive, early_stop=True)
        rows.append({"rules": [list(r) for r in rules], "c": list(c), "d": list(d),
                     "X_0_5": sw.X_0_5, "X_max_mid": sw.X_max_mid, "a_star": sw.a_star})
        cm = lambda xs: ", ".join(f"{100 * x:.1f}" for x in xs)  # noqa: E731
        print(f"| {'; '.join(f'{r[0]:g}, {r[1]:.4g}, {r[2]:g}' for r in rules)} | {cm(c)} "
              f"| {cm(d)} | {sw.X_0_5:.3f} | {sw.X_max_mid:.3f} | {100 * sw.a_star:.2f} |",
              flush=True)
        data[name] = {"grid_m": list(GRID), "rows": rows, "seconds": time.perf_counter() - t0}
        out.write_text(json.dumps(data, indent=1) + "\n")


def comfort_rule(family: str, rho: float, mu: float) -> Design:
    """A two-rule design whose rules are both (lam 1, rho, mu): the blend is that rule."""
    kw = {}
    if family == "road-velocity":
        kw = dict(mu=(mu, mu), disturbance="road-velocity", road_class="C", speed=20.0)
    return synthesize_design(Design(name=f"{family} rho {rho:.4g} mu {mu:g}", c=(0.04,),
                                    d=(0.08,), lam=(1.0, 1.0), rho=(rho, rho), **kw))


def comfort_part(fmus, passive: PassiveResults) -> list[dict]:
    rows = []
    print("| family | rho_1 | mu_1 | largest X at 1, 3, 5 cm | a_w (linear, band) [m/s²] "
          "| tire load ratio (linear, band) |")
    print("|---|---|---|---|---|---|")
    cases = [("road-velocity", r, m) for m in RV_MU1 for r in RV_RHO1]
    cases += [("paper", r, 0.0) for r in PAPER_RHO1]
    for family, rho, mu in cases:
        d = comfort_rule(family, rho, mu)
        sw = sweep(d, list(SMALL), fmus=fmus, open_loop=passive, early_stop=True)
        lin = band_rms(d.gains[0], z3=d.controller_z3, acc_weight=wk_gain)
        row = {"family": family, "rho1": rho, "mu1": mu,
               "X_small": float(np.nanmax(sw.X)), "aw_linear": lin["aw"],
               "tire_load_linear": lin["tire_load_ratio"]}
        rows.append(row)
        print(f"| {family} | {rho:.4g} | {mu:g} | {row['X_small']:.3f} | "
              f"{row['aw_linear']:.4f} | {row['tire_load_linear']:.4f} |", flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", choices=("comfort", *TRAVEL_PARTS, "all", "none"),
                    default="all")
    ap.add_argument("--plot", type=Path, default=None, help="a PNG of X(0,5) against a*")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results"
                    / "road_velocity" / "scan.json")
    args = ap.parse_args(argv)
    data = json.loads(args.out.read_text()) if args.out.exists() else {}
    if args.part == "none":
        if args.plot:
            plot(data, args.out.parent, args.plot)
        return 0
    fmus = ensure_fmus()
    passive = PassiveResults(fmus=fmus, early_stop=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.part in ("comfort", "all"):
        data["comfort"] = comfort_part(fmus, passive)
        args.out.write_text(json.dumps(data, indent=1) + "\n")
    for name in TRAVEL_PARTS:
        if args.part in (name, "all"):
            travel_part(name, fmus, passive, data, args.out)
    if args.plot:
        plot(data, args.out.parent, args.plot)
    return 0


def plot(data: dict, results: Path, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.6, 4.6))
    ax.fill_between([11.0, 13.0], 0.0, 0.426, color="C2", alpha=0.15,
                    label="the target: X(0,5) <= 0.426, a* >= 11 cm")
    for (name, part), marker in zip(((n, data[n]) for n in TRAVEL_PARTS if n in data),
                                    "o^s", strict=False):
        rows = part["rows"]
        ax.scatter([100 * r["a_star"] for r in rows], [r["X_0_5"] for r in rows], s=18,
                   marker=marker, alpha=0.7, label=f"scan: {name} ({len(rows)} designs)")
    seen = set()  # paper-C2fs is in every file: drawn once
    for f in sorted(results.glob("*-targets.json")):
        rows = json.loads(f.read_text())
        if f.name.startswith("car-"):
            continue  # the full car's
        for row in rows if isinstance(rows, list) else [rows]:
            name = Path(row["design"]).name
            label = (f"pareto #{name.split('#')[1]}" if "#" in name
                     else name.removesuffix(".toml"))
            if label in seen:
                continue
            seen.add(label)
            n = row["Mb=290"]
            ax.plot(100 * n["a_star"], n["X_0_5"], "k*" if label == "paper-C2fs" else "rD",
                    ms=9 if label == "paper-C2fs" else 6)
            ax.annotate(label, (100 * n["a_star"], n["X_0_5"]), fontsize=7,
                        xytext=(4, 3), textcoords="offset points")
    ax.set_xlim(8.5, 12.5)
    ax.set_ylim(0.0, 2.0)
    ax.set_xlabel("a* [cm] (nominal car)")
    ax.set_ylabel("X(0,5)")
    ax.set_title("Road-velocity designs on the bump counts (class C, 20 m/s named road)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    raise SystemExit(main())
