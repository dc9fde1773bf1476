"""The Pareto fronts of the two synthesis formulations on one plot (issue 26).

    python benchmarks/road_velocity_front.py \
        --paper benchmarks/results/robust_runs/pareto-m3.front.json \
        --road-velocity benchmarks/results/road_velocity/pareto-m3.front.json

Each front is the ``front.json`` of a ``fuzzyride tune --pareto X_0_5,aw,tire_load``
run (objectives: X(0,5), a_w and RMS tire load ratio of the run's ride). Prints, per
front, its size, the best member on each objective and how many members dominate
paper-C2fs's point (no worse on all three); writes docs/road_velocity_front.png and
benchmarks/results/road_velocity/front_summary.json. A benchmark: nothing asserted.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from fuzzyride.plots import plot_fronts

ROOT = Path(__file__).resolve().parents[1]
FIGURE = ROOT / "docs" / "road_velocity_front.png"
SUMMARY = ROOT / "benchmarks" / "results" / "road_velocity" / "front_summary.json"


def summary(front: dict, reference: list[float]) -> dict:
    names = front["objectives"]
    rows = [m["objectives"] for m in front["members"]]
    best = {}
    for n in names:
        i = min(range(len(rows)), key=lambda k: rows[k][n])
        best[n] = {"index": i, **rows[i]}
    dominating = [k for k, r in enumerate(rows)
                  if all(r[n] <= ref for n, ref in zip(names, reference, strict=True))]
    return {"members": len(rows), "evaluations": front.get("evaluations"), "best": best,
            "dominating_paper_C2fs": dominating}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paper", type=Path, required=True, help="front.json, the paper's family")
    ap.add_argument("--road-velocity", type=Path, required=True,
                    help="front.json, the road-velocity family")
    args = ap.parse_args()
    fronts = {"paper's formulation": json.loads(args.paper.read_text()),
              "road-velocity": json.loads(args.road_velocity.read_text())}
    names = fronts["paper's formulation"]["objectives"]
    reference = fronts["paper's formulation"]["references"]["paper-C2fs"]
    out = {"objectives": names, "paper-C2fs": dict(zip(names, reference, strict=True))}
    for label, front in fronts.items():
        s = out[label] = summary(front, reference)
        print(f"{label}: {s['members']} members of {s['evaluations']} evaluations; "
              + "; ".join(f"best {n} {s['best'][n][n]:.4g} (#{s['best'][n]['index']})"
                          for n in names)
              + f"; {len(s['dominating_paper_C2fs'])} no worse than paper-C2fs on all three")
    rows = {label: [[m["objectives"][n] for n in names] for m in f["members"]]
            for label, f in fronts.items()}
    plot_fronts(names, list(rows.items()), references=[("paper-C2fs", reference)],
                path=FIGURE, title="Pareto fronts of the two formulations (3 rules)")
    SUMMARY.parent.mkdir(parents=True, exist_ok=True)
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    print(f"-> {FIGURE}, {SUMMARY}")


if __name__ == "__main__":
    main()
