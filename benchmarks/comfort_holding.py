"""Comfort against road holding along the comfort rule: paper-C2fs with its first rule's
rho scaled (the rule that works alone at small travel, where X(0,5) and the class C ride
live), the second rule kept.

    python benchmarks/comfort_holding.py [--scales 0.5,0.7,0.85,1,1.2,1.5,2,3]
                                         [--length 200]
                                         [--out benchmarks/results/comfort_holding.json]

Prints, per scale, rho_1, the largest X over 0.5-5 cm (0.5 cm grid), a_w, the RMS dynamic
tire load ratio and the lift-off fraction on class C at 20 m/s, seed 1; writes them as
JSON. A design that beats paper-C2fs on both a_w and tire load would sit below and left
of it here.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from fuzzyride.cosim.master import FIXED_STEP, ClosedLoop
from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.cosim.scenarios import PassiveResults, sweep
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.synthesis.design import load_design, synthesize_design


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scales", default="0.5,0.7,0.85,1,1.2,1.5,2,3")
    ap.add_argument("--length", type=float, default=200.0)
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).parent / "results" / "comfort_holding.json")
    args = ap.parse_args(argv)
    fmus = ensure_fmus()
    base = load_design("paper-C2fs")
    road = road_from_spec("iso8608:C", speed=20.0, length=args.length, step=FIXED_STEP,
                          seed=1)
    passive = PassiveResults(fmus=fmus)  # the open loop of X, shared by the scales
    rows = []
    with ClosedLoop(fmus.plant, fmus.controller) as loop:
        for scale in (float(s) for s in args.scales.split(",")):
            rho = (base.rho[0] * scale, *base.rho[1:])
            d = synthesize_design(dataclasses.replace(base, name=f"C2fs-rho1x{scale:g}",
                                                      rho=rho, gains=None))
            sw = sweep(d, amplitudes=[0.005 * k for k in range(1, 11)], fmus=fmus,
                       open_loop=passive)
            m = ride(d, road, fmus=fmus, loop=loop, spectra=False)
            row = {"scale": scale, "rho_1": rho[0], "X_0_5": sw.X_0_5,
                   "aw": m.aw_body_acc, "tire_load": m.rms_tire_load_ratio,
                   "lift_off": m.lift_off_fraction, "K_1": list(d.gains[0])}
            rows.append(row)
            print(f"rho_1 x{scale:<5g} {rho[0]:8.2f}  X(0,5) {row['X_0_5']:.3f}  a_w "
                  f"{row['aw']:.3f} m/s2  tire load {row['tire_load']:.3f}  lift-off "
                  f"{100 * row['lift_off']:.2f} %", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"road": f"iso8608:C 20 m/s {args.length:g} m seed 1",
                                    "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
