"""Our master against peer FMI masters on the same two FMUs and horizon; a benchmark, not a
test.

    python benchmarks/bench_peers.py [--rounds 3] [--out benchmarks/results/peers.json]

paper-C2fs, 5 cm bump, 0-1.5 s, the closed loop exported as an SSP (``fuzzyride export
--ssp``). In each round, one after the other: (c) our master at its default (step
control) and at the fixed 5e-5 s step, (d) libcosim (in process, libcosimpy, fixed step
5e-5 s) and fmpy's SSP simulator (5e-5 s) on that SSP. Wall times are medians over the
rounds, each ratio the median of the ratios within a round (a shared machine drifts);
the peaks of each run are printed beside them. ecos is measured by
tests/interop/test_hosts.py (it needs a bare environment and the linked FMUs), not here.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from fuzzyride.cosim.master import ClosedLoop
from fuzzyride.interop.export import export_design
from fuzzyride.interop.ssp_run import run_fmpy_ssp, run_libcosim_ssp
from fuzzyride.synthesis.design import resolve_design

STOP, STEP, AMPLITUDE = 1.5, 5e-5, 0.05


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).parent / "results" / "peers.json")
    args = ap.parse_args(argv)
    design = resolve_design("paper-C2fs")
    with tempfile.TemporaryDirectory() as tmp:
        ex = export_design(design, tmp, ssp=True, bump_amplitude=AMPLITUDE)
        ssp = Path(tmp) / "closed_loop.ssp"
        plant_fmu, ctrl_fmu = Path(tmp) / "QuarterCarPlant.fmu", Path(tmp) / \
            "SuspensionController.fmu"
        assert ssp.exists() and plant_fmu.exists() and ctrl_fmu.exists(), ex
        cv = design.controller_start_values()
        pv = {"bump_amplitude": AMPLITUDE, "passive": False}
        loop = ClosedLoop(plant_fmu, ctrl_fmu)

        def ours(step):
            tr = loop.run(pv, cv, stop_time=STOP, step=step)
            return {"body_acc": float(abs(tr["body_acc"]).max()),
                    "z1": float(abs(tr["z1"]).max()), "F": float(abs(tr["F"]).max())}

        cases = {
            "c_auto": lambda: ours("auto"),
            "c_5e-5": lambda: ours(STEP),
            "libcosim": lambda: run_libcosim_ssp(ssp, stop_time=STOP, step=STEP),
            "fmpy_ssp": lambda: run_fmpy_ssp(ssp, stop_time=STOP, step=STEP),
        }
        ours(STEP)  # instances made once, as in a sweep
        wall = {k: [] for k in cases}
        peaks = {}
        for r in range(args.rounds):
            for k, f in cases.items():
                t = time.perf_counter()
                peaks[k] = f()
                wall[k].append(time.perf_counter() - t)
            print(f"round {r + 1}: " + ", ".join(f"{k} {v[-1]:.3f} s"
                                                for k, v in wall.items()), flush=True)
        loop.close()

    def ratio(a, b):
        return statistics.median(x / y for x, y in zip(wall[a], wall[b], strict=True))

    out = {"design": "paper-C2fs", "amplitude_m": AMPLITUDE, "horizon_s": [0.0, STOP],
           "peer_step_s": STEP, "rounds": args.rounds,
           "wall_s": {k: statistics.median(v) for k, v in wall.items()},
           "times_s": wall, "peaks": peaks,
           "ratios": {f"{p}/{c}": ratio(p, c) for p in ("libcosim", "fmpy_ssp")
                      for c in ("c_auto", "c_5e-5")}}
    for k, v in out["wall_s"].items():
        print(f"{k:9s} {v:7.3f} s  peaks " + ", ".join(f"{s} {x:.5g}"
                                                       for s, x in peaks[k].items()))
    print("ratios: " + ", ".join(f"{k} = {v:.1f}" for k, v in out["ratios"].items()))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
