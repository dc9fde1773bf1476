"""Peaks of one design under three masters: ours (fmpy, Gauss-Seidel), fmpy's SSP
simulator and libcosim (both Jacobi), run from the exported ``closed_loop.ssp``.

    python -m fuzzyride.interop.crosscheck [--design paper-C2fs] [--out docs/elsewhere.json]

prints the table of docs/elsewhere.md and writes its figures as JSON. Each foreign run is
a process of its own (``python -m fuzzyride.interop.ssp_run``). The bump starts at t = 0 in the
SSP runs (override plant.bump_start) and they stop at 1.0 s: the plant is at rest before
the bump, so this is our 0.5-1.5 s window shifted. The last column set, ours with
fcmd_derivative = "zero", shows where the Jacobi runs go as their step shrinks.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from fuzzyride.cosim.master import FIXED_STEP
from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.fmus.build import FMUPaths
from fuzzyride.interop.export import export_design
from fuzzyride.interop.ssp_run import PEAK_SIGNALS as PEAKS
from fuzzyride.synthesis.design import resolve_design

AMPLITUDES = (0.05, 0.11)
#: (label, tool, step [s])
RUNS = (("fmpy-SSP", "fmpy", FIXED_STEP), ("libcosim", "libcosim", FIXED_STEP),
        ("libcosim", "libcosim", 1e-5))


def foreign(tool: str, ssp: Path, amplitude: float, step: float) -> dict[str, float]:
    cmd = [sys.executable, "-m", "fuzzyride.interop.ssp_run", tool, str(ssp), "--stop-time", "1.0",
           "--step", repr(step), f"--set=plant.bump_amplitude={amplitude!r}",
           "--set=plant.bump_start=0.0"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def crosscheck(design_ref: str = "paper-C2fs") -> dict:
    design = resolve_design(design_ref)
    zero = dataclasses.replace(design, fcmd_derivative="zero")
    out = {"design": design.name, "our_step": FIXED_STEP, "rows": []}
    with tempfile.TemporaryDirectory(prefix="fuzzyride_crosscheck_") as tmp:
        ex = export_design(design, tmp, ssp=True)
        paths = FMUPaths(plant=ex.plant, controller=ex.controller)
        with BumpRunner(design, fmus=paths, step=FIXED_STEP) as a, \
                BumpRunner(zero, fmus=paths, step=FIXED_STEP) as b:
            ours = {x: a.run(x) for x in AMPLITUDES}
            ours_zero = {x: b.run(x) for x in AMPLITUDES}
        for x in AMPLITUDES:
            ref = {"body_acc": ours[x].peak_body_acc, "z1": ours[x].peak_travel,
                   "F": ours[x].peak_force}
            z = ours_zero[x]
            runs = [{"master": "ours (fmpy, Gauss-Seidel)", "step": FIXED_STEP, **ref}]
            for label, tool, h in RUNS:
                runs.append({"master": f"{label} (Jacobi)", "step": h,
                             **foreign(tool, ex.ssp, x, h)})
            runs.append({"master": "ours, fcmd_derivative = zero", "step": FIXED_STEP,
                         "body_acc": z.peak_body_acc, "z1": z.peak_travel, "F": z.peak_force})
            for r in runs:
                r["diff_percent"] = {s: 100.0 * (r[s] / ref[s] - 1.0) for s in PEAKS}
            out["rows"].append({"amplitude": x, "runs": runs})
    return out


def table(data: dict) -> str:
    lines = ["| bump | master | step [s] | peak abs(body_acc) [m/s²] | peak abs(z1) [m] "
             "| peak abs(F) [N] |", "|---|---|---|---|---|---|"]
    for row in data["rows"]:
        for r in row["runs"]:
            d = r["diff_percent"]
            cells = [f"{r[s]:.5g} ({d[s]:+.2f} %)" for s in PEAKS]
            lines.append(f"| {100 * row['amplitude']:.0f} cm | {r['master']} | {r['step']:g} | "
                         + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fuzzyride.interop.crosscheck")
    parser.add_argument("--design", default="paper-C2fs")
    parser.add_argument("--out", type=Path, default=None, help="write the figures as JSON")
    args = parser.parse_args(argv)
    data = crosscheck(args.design)
    if args.out:
        args.out.write_text(json.dumps(data, indent=2) + "\n")
    print(table(data))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
