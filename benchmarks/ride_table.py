"""Ride metrics of the passive car and six controllers on ISO 8608 random roads: comfort
(a_w, VDV, crest factor), road holding (tire load ratio, lift-off) and travel, for
classes A-D at 10, 20 and 30 m/s, 200 m each, seed 1 (the same road for every design).

    python benchmarks/ride_table.py [--out benchmarks/results] [--quick]

Writes ride_table.json (one row per run, rewritten after each) and ride_table.md.
``--quick``: class C at 20 m/s over 50 m only (a smoke run).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from fuzzyride.cosim.master import ClosedLoop
from fuzzyride.cosim.ride import METRICS, ride
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.fmus.build import ensure_fmus

DESIGNS = (None, "paper-C2fs", "paper-C3fs", "paper-C4fs", "tuned-m2", "tuned-m3",
           "tuned-m4")
CLASSES = ("A", "B", "C", "D")
SPEEDS = (10.0, 20.0, 30.0)
LENGTH = 200.0
SEED = 1


def write_json(path: Path, rows: list[dict]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(rows, indent=1))
    os.replace(tmp, path)


def markdown(rows: list[dict]) -> str:
    lines = ["| design | class | speed [m/s] | a_w [m/s²] | RMS tire load ratio | "
             "lift-off [%] | max travel [cm] | stop contacts |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['design']} | {r['class']} | {r['speed']:g} | "
                     f"{r['aw_body_acc']:.3f} | {r['rms_tire_load_ratio']:.3f} | "
                     f"{100 * r['lift_off_fraction']:.2f} | {100 * r['max_travel']:.2f} | "
                     f"{r['stop_contacts']} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    ap.add_argument("--quick", action="store_true",
                    help="class C at 20 m/s over 50 m only (a smoke run)")
    args = ap.parse_args()
    classes, speeds, length = (("C",), (20.0,), 50.0) if args.quick else (
        CLASSES, SPEEDS, LENGTH)
    args.out.mkdir(parents=True, exist_ok=True)
    json_path, md_path = args.out / "ride_table.json", args.out / "ride_table.md"
    fmus = ensure_fmus()
    loops = {d: ClosedLoop(fmus.plant, fmus.controller if d else None) for d in DESIGNS}
    total = len(classes) * len(speeds) * len(DESIGNS)
    rows: list[dict] = []
    start = time.perf_counter()
    try:
        for cls in classes:
            for speed in speeds:
                road = road_from_spec(f"iso8608:{cls}", speed=speed, length=length,
                                      seed=SEED)
                for design in DESIGNS:
                    m = ride(design, road, loop=loops[design]).as_dict()
                    row = {"design": m["design"], "class": cls, "speed": speed,
                           "length": length, "seed": SEED}
                    row.update({k: m[k] for k in METRICS})
                    row["cosim_seconds"] = m["cosim_seconds"]
                    rows.append(row)
                    write_json(json_path, rows)
                    print(f"[{len(rows)}/{total}] {row['design']:<10} {cls} {speed:4g} m/s  "
                          f"a_w {row['aw_body_acc']:.3f} m/s2  "
                          f"tire {row['rms_tire_load_ratio']:.3f}  "
                          f"travel {100 * row['max_travel']:.2f} cm  "
                          f"stops {row['stop_contacts']}  cosim {row['cosim_seconds']:.1f} s",
                          flush=True)
    finally:
        for loop in loops.values():
            loop.close()
        if rows:
            md_path.write_text(markdown(rows))
    print(f"{len(rows)} runs in {time.perf_counter() - start:.0f} s -> {json_path}, {md_path}")


if __name__ == "__main__":
    main()
