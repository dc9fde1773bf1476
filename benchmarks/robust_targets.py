"""The robust designs' target (the robustness issue): against paper-C2fs, measured as
``fuzzyride sweep`` and ``fuzzyride ride`` measure them.

    python benchmarks/robust_targets.py [DESIGN ...] [--out benchmarks/results/robust_targets.json]

For each design (default paper-C2fs, robust-m2, robust-m3): X(0,5), X_max_mid and a* of
the default sweep (0.25 cm grid, default step) at Mb = 250, 290 and 350 kg, and a_w, the
RMS dynamic tire load ratio and the lift-off fraction on class C at 20 m/s, 200 m, seed 1.
Then, per design, each count of the target: X(0,5) <= 0.426 (the paper's C2fs figure),
X_max_mid below paper-C2fs's, a* >= 11 cm at all three masses, a_w below paper-C2fs's
with RMS tire load ratio and lift-off fraction no higher than paper-C2fs's.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from fuzzyride.cosim.master import FIXED_STEP
from fuzzyride.cosim.plants import plant_variant
from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.cosim.scenarios import sweep
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.synthesis.design import resolve_design

DESIGNS = ("paper-C2fs", "robust-m2", "robust-m3")
MASSES = (250.0, 290.0, 350.0)
PAPER_X05 = 0.426


def measure(name: str, fmus) -> dict:
    design = resolve_design(name)
    row = {"design": name}
    for mb in MASSES:
        plant = None if mb == 290.0 else plant_variant({"Mb": mb})
        sw = sweep(design, fmus=fmus, plant=plant)
        row[f"Mb={mb:g}"] = {"X_0_5": sw.X_0_5, "X_max_mid": sw.X_max_mid,
                             "a_star": sw.a_star}
    road = road_from_spec("iso8608:C", speed=20.0, length=200.0, step=FIXED_STEP, seed=1)
    m = ride(design, road, fmus=fmus, spectra=False)
    row["ride"] = {"aw": m.aw_body_acc, "tire_load": m.rms_tire_load_ratio,
                   "lift_off": m.lift_off_fraction, "stop_contacts": m.stop_contacts}
    return row


def verdict(row: dict, ref: dict) -> dict:
    nominal, ref_nominal = row["Mb=290"], ref["Mb=290"]
    return {
        "X_0_5<=0.426": nominal["X_0_5"] <= PAPER_X05,
        "X_max_mid<paper-C2fs": nominal["X_max_mid"] < ref_nominal["X_max_mid"],
        "a*>=11cm@250,290,350": all(row[f"Mb={mb:g}"]["a_star"] >= 0.11 for mb in MASSES),
        "aw<paper-C2fs": row["ride"]["aw"] < ref["ride"]["aw"],
        "tire_load<=paper-C2fs": row["ride"]["tire_load"] <= ref["ride"]["tire_load"],
        "lift_off<=paper-C2fs": row["ride"]["lift_off"] <= ref["ride"]["lift_off"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("designs", nargs="*", default=list(DESIGNS))
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).parent / "results" / "robust_targets.json")
    args = ap.parse_args(argv)
    fmus = ensure_fmus()
    names = list(dict.fromkeys(["paper-C2fs", *args.designs]))
    rows = [measure(n, fmus) for n in names]
    ref = rows[0]
    print("| design | X(0,5) | X_max_mid | a* at 250 / 290 / 350 kg [cm] | a_w [m/s²] | "
          "RMS tire load ratio | lift-off [%] | target counts met |")
    print("|---|---|---|---|---|---|---|---|")
    for row in rows:
        row["verdict"] = verdict(row, ref)
        n = row["Mb=290"]
        a = " / ".join(f"{100 * row[f'Mb={mb:g}']['a_star']:.2f}" for mb in MASSES)
        r = row["ride"]
        met = sum(row["verdict"].values())
        print(f"| {row['design']} | {n['X_0_5']:.4f} | {n['X_max_mid']:.3f} | {a} | "
              f"{r['aw']:.4f} | {r['tire_load']:.4f} | {100 * r['lift_off']:.3f} | "
              f"{met} of 6 |")
    for row in rows[1:]:
        print(f"{row['design']}: " + ", ".join(f"{k} {'yes' if v else 'NO'}"
                                               for k, v in row["verdict"].items()))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
