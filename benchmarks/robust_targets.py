"""The robust designs' target (the robustness issue): against paper-C2fs, measured as
``fuzzyride sweep`` and ``fuzzyride ride`` measure them.

    python benchmarks/robust_targets.py [DESIGN ...] [--vehicle full] [--out FILE]

For each design (default paper-C2fs, robust-m2, robust-m3): X(0,5), X_max_mid and a* of
the default sweep (0.25 cm grid, default step) at Mb = 250, 290 and 350 kg, and a_w, the
RMS dynamic tire load ratio and the lift-off fraction on class C at 20 m/s, 200 m, seed 1.
Then, per design, each count of the target: X(0,5) <= 0.426 (the paper's C2fs figure),
X_max_mid below paper-C2fs's, a* >= 11 cm at all three masses, a_w below paper-C2fs's
with RMS tire load ratio and lift-off fraction no higher than paper-C2fs's.

``--vehicle full``: the same counts on the full car, every corner with the design. The
bumps are the axle bump at 20 m/s (``fuzzyride sweep --vehicle full``'s default pattern);
X(0,5) and X_max_mid are the worst corner's, a* is the largest amplitude at which no corner
hits its stop, and the body mass (with Ixx and Iyy, the same radii of gyration) is scaled
by 250/290 and 350/290 for the two payloads. The ride is on two ISO tracks (class C,
20 m/s, 200 m, seed 1): a_w at the seat, and the worst corner's RMS tire load ratio and
lift-off fraction. The 0.426 of X(0,5) stays the quarter car's figure of the paper.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from fuzzyride.cosim.master import FIXED_STEP
from fuzzyride.cosim.plants import plant_variant
from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.cosim.scenarios import DEFAULT_AMPLITUDES, MID_BAND, parse_amplitudes, sweep
from fuzzyride.cosim.tracks import car_road_from_spec
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.fmus.vehicle import CORNERS, VehicleParameters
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


def payload(mb: float) -> VehicleParameters:
    """The default car with its body mass and inertias scaled by mb / 290 kg."""
    vp, k = VehicleParameters(), mb / 290.0
    return dataclasses.replace(vp, mass=vp.mass * k, Ixx=vp.Ixx * k, Iyy=vp.Iyy * k)


def measure_car(name: str, fmus) -> dict:
    design = resolve_design(name)
    row = {"design": name, "vehicle": "full"}
    grid = parse_amplitudes(DEFAULT_AMPLITUDES)
    lo, hi = MID_BAND
    for mb in MASSES:
        sw = sweep(design, grid, vehicle=Vehicle.car(payload(mb)), pattern="axle", fmus=fmus)
        a = sw.amplitudes
        mid = [x for k in CORNERS for x in sw.X_corners[k][(a > lo + 1e-12) & (a <= hi + 1e-12)]
               if np.isfinite(x)]
        row[f"Mb={mb:g}"] = {"X_0_5": float(sw.X_0_5),
                             "X_max_mid": float(max(mid, default=np.nan)),
                             "a_star": float(sw.a_star),
                             "X_0_5_corner": {k: float(sw.X_0_5_of(k)) for k in CORNERS}}
    road = car_road_from_spec("iso8608:C", speed=20.0, length=200.0, step=FIXED_STEP, seed=1)
    m = ride(design, road, vehicle=Vehicle.car(), fmus=fmus)
    tire = max(CORNERS, key=lambda k: m.corners[k]["rms_tire_load_ratio"])
    lift = max(CORNERS, key=lambda k: m.corners[k]["lift_off_fraction"])
    row["ride"] = {"aw": m.aw_seat, "tire_load": m.corners[tire]["rms_tire_load_ratio"],
                   "tire_load_corner": tire, "lift_off": m.corners[lift]["lift_off_fraction"],
                   "lift_off_corner": lift, "av_total": m.av_total,
                   "stop_contacts": m.stop_contacts}
    return row


def verdict(row: dict, ref: dict) -> dict:
    nominal, ref_nominal = row["Mb=290"], ref["Mb=290"]
    return {k: bool(v) for k, v in {
        "X_0_5<=0.426": nominal["X_0_5"] <= PAPER_X05,
        "X_max_mid<paper-C2fs": nominal["X_max_mid"] < ref_nominal["X_max_mid"],
        "a*>=11cm@250,290,350": all(row[f"Mb={mb:g}"]["a_star"] >= 0.11 for mb in MASSES),
        "aw<paper-C2fs": row["ride"]["aw"] < ref["ride"]["aw"],
        "tire_load<=paper-C2fs": row["ride"]["tire_load"] <= ref["ride"]["tire_load"],
        "lift_off<=paper-C2fs": row["ride"]["lift_off"] <= ref["ride"]["lift_off"],
    }.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("designs", nargs="*", default=list(DESIGNS))
    ap.add_argument("--vehicle", choices=("quarter", "full"), default="quarter")
    ap.add_argument("--out", type=Path, default=None,
                    help="default benchmarks/results/robust_targets[_car].json")
    args = ap.parse_args(argv)
    car = args.vehicle == "full"
    out = args.out or (Path(__file__).parent / "results"
                       / f"robust_targets{'_car' if car else ''}.json")
    fmus = ensure_fmus()
    names = list(dict.fromkeys(["paper-C2fs", *args.designs]))
    rows = []
    for n in names:  # written after each design: a stopped run keeps what it measured
        rows.append((measure_car if car else measure)(n, fmus))
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(rows, indent=1) + "\n")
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
    out.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
