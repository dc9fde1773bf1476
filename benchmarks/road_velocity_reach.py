"""What one rule of each family can reach on the ISO road (issue 26): the linear loop's
RMS a_w (Wk-weighted body acceleration) against its RMS tire load ratio over the ISO 8608
band, class C at 20 m/s, for

- the road-velocity family's rules: lam in 0.5 ... 1, rho in 3e-3 ... 1, mu in 0 ... 0.4
  (z3 the tire deflection);
- the paper's family's rules: lam in 0.5 ... 1, rho in 1 ... 1000 (z3 = x_w);
- paper-C2fs's two rules as they are, and the same gains fed the tire deflection instead
  of x_w (F = K z with z3 = x_w - r: the paper's law without its K3 r).

    python benchmarks/road_velocity_reach.py [--out benchmarks/results/road_velocity/reach.json]
                                             [--plot docs/road_velocity_reach.png]

Each point is the rule alone in its linear loop (ideal inner loop, no stop, no blending),
by quadrature over the band (synthesis.predicted.band_rms), not the Gramian: the paper's
family feeds back x_w, whose variance under a white road velocity is infinite. Prints, per
family, its front's a_w at paper-C2fs rule 1's tire load ratio (interpolated between the
front's two neighbouring rules), and writes both fronts. About 2 minutes.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from fuzzyride.cosim.comfort import wk_gain
from fuzzyride.synthesis.design import resolve_design
from fuzzyride.synthesis.disturbance import Formulation
from fuzzyride.synthesis.gh2 import GH2Synthesizer
from fuzzyride.synthesis.predicted import band_rms

ROAD = ("C", 20.0)
LAMS = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5)
RV_RHOS = tuple(np.geomspace(3e-3, 1.0, 16))
RV_MUS = tuple(np.linspace(0.0, 0.4, 17))
PAPER_RHOS = tuple(np.geomspace(1.0, 1000.0, 31))
KEYS = ("aw", "acc", "tire_load_ratio", "travel", "force")


def point(gain, z3: str) -> dict:
    r = band_rms(gain, z3=z3, road_class=ROAD[0], speed=ROAD[1], points=1500,
                 acc_weight=wk_gain)
    return {k: r[k] for k in KEYS}


def scan(formulation: Formulation | None, rhos, mus) -> list[dict]:
    synth = GH2Synthesizer(formulation=formulation) if formulation else GH2Synthesizer()
    z3 = "tire_deflection" if formulation else "x_w"
    rows = []
    for lam in LAMS:
        for rho in rhos:
            for mu in mus:
                sol = synth.solve(lam, float(rho), float(mu))
                rows.append({"lam": lam, "rho": float(rho), "mu": float(mu),
                             "K": [float(k) for k in np.ravel(sol.K)], **point(sol.K, z3)})
    return rows


def front(rows: list[dict]) -> list[dict]:
    """The rows no other row beats on both a_w and tire load, by tire load."""
    out, best = [], math.inf
    for r in sorted(rows, key=lambda r: (r["tire_load_ratio"], r["aw"])):
        if r["aw"] < best:
            out.append(r)
            best = r["aw"]
    return out


def front_aw(rows: list[dict], tire_load: float) -> float:
    """The front's a_w at ``tire_load``, linearly between its two neighbouring rules (the
    lowest a_w a rule of the family reaches at that tire load, to the grid's resolution)."""
    f = front(rows)
    return float(np.interp(tire_load, [r["tire_load_ratio"] for r in f], [r["aw"] for r in f]))


def main(argv=None) -> int:
    here = Path(__file__).parent
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=here / "results" / "road_velocity" / "reach.json")
    ap.add_argument("--plot", type=Path, default=None, help="a PNG of both families' points")
    args = ap.parse_args(argv)
    c2fs = resolve_design("paper-C2fs")
    ref = {"passive": point(None, "x_w")}
    for i, k in enumerate(c2fs.gains, start=1):
        ref[f"paper-C2fs rule {i}"] = point(k, "x_w")
        ref[f"paper-C2fs rule {i}, z3 = tire deflection"] = point(k, "tire_deflection")
    rv = scan(Formulation("road-velocity", *ROAD), RV_RHOS, RV_MUS)
    paper = scan(None, PAPER_RHOS, (0.0,))
    bar = ref["paper-C2fs rule 1"]["tire_load_ratio"]
    print(f"class {ROAD[0]} at {ROAD[1]:g} m/s, ISO band, linear loops of one rule")
    print("| loop | a_w [m/s²] | RMS acc [m/s²] | RMS tire load ratio | RMS travel [cm] "
          "| RMS force [N] |")
    print("|---|---|---|---|---|---|")

    def line(label, r):
        print(f"| {label} | {r['aw']:.4f} | {r['acc']:.4f} | {r['tire_load_ratio']:.4f} | "
              f"{100 * r['travel']:.3f} | {r['force']:.0f} |")

    for label, r in ref.items():
        line(label, r)
    best = {name: front_aw(rows, bar) for name, rows in (("road-velocity", rv),
                                                          ("paper", paper))}
    for name, aw in best.items():
        print(f"{name} family's front at paper-C2fs rule 1's tire load ratio {bar:.4f}: "
              f"a_w {aw:.4f} m/s² ({100 * (aw / ref['paper-C2fs rule 1']['aw'] - 1):+.1f} % "
              f"against the rule)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "road": list(ROAD), "reference": ref, "front_aw_at_paper_C2fs_rule_1": best,
        "rules": {"road_velocity": len(rv), "paper": len(paper)},
        "front": {"road_velocity": front(rv), "paper": front(paper)}}, indent=1) + "\n")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6.4, 4.6))
        for rows, label, style in ((rv, "road-velocity family", "C0"),
                                   (paper, "paper's family", "C1")):
            ax.scatter([r["tire_load_ratio"] for r in rows], [r["aw"] for r in rows], s=4,
                       color=style, alpha=0.25)
            f = front(rows)
            ax.plot([r["tire_load_ratio"] for r in f], [r["aw"] for r in f], color=style,
                    label=f"{label}: front of {len(rows)} rules")
        for label, marker in (("passive", "ks"), ("paper-C2fs rule 1", "r*"),
                              ("paper-C2fs rule 1, z3 = tire deflection", "m^")):
            r = ref[label]
            ax.plot(r["tire_load_ratio"], r["aw"], marker, ms=9, label=label)
        ax.set_xlim(0.2, 0.8)
        ax.set_ylim(0.4, 1.4)
        ax.set_xlabel("RMS dynamic tire load / static load [-]")
        ax.set_ylabel("a_w (Wk) [m/s²]")
        ax.set_title(f"One rule's linear loop, ISO 8608 class {ROAD[0]}, {ROAD[1]:g} m/s")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f"wrote {args.plot}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
