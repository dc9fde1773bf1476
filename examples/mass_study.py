"""Parameter study over the body mass Mb: one controller (designed for the nominal
290 kg) on plants of other masses, 5 cm bump, peaks against the passive suspension.

    python examples/mass_study.py [--design paper-C2fs] [--masses 230,290,350,410] [--quick]
"""

from __future__ import annotations

import argparse

from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis.design import resolve_design


def study(design_ref: str, masses: list[float], amplitude: float, step: float):
    design = resolve_design(design_ref)  # gains for the nominal plant
    rows = []
    for mb in masses:
        plant = PlantParameters(Mb=mb)
        with BumpRunner(design, plant=plant, step=step) as closed, \
                BumpRunner(None, plant=plant, step=step) as passive:
            c, o = closed.run(amplitude), passive.run(amplitude)
        rows.append((mb, c.peak_body_acc / o.peak_body_acc, c.peak_body_acc, c.peak_travel,
                     c.peak_force))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--design", default="paper-C2fs")
    parser.add_argument("--masses", default="230,290,350,410", help="Mb values [kg]")
    parser.add_argument("--amplitude", type=float, default=0.05, help="bump height [m]")
    parser.add_argument("--quick", action="store_true", help="two masses at a 1e-4 s step")
    args = parser.parse_args()
    try:
        masses = [float(m) for m in args.masses.split(",")]
    except ValueError:
        parser.error(f"--masses {args.masses!r}: a comma-separated list of kg")
    step = 5e-5
    if args.quick:
        masses, step = masses[:2], 1e-4
    print(" Mb [kg]      X  peak|acc| [m/s^2]  peak|z1| [m]  peak|F| [N]")
    for mb, x, acc, z1, f in study(args.design, masses, args.amplitude, step):
        print(f"{mb:8.1f}  {x:5.3f}  {acc:17.4f}  {z1:12.5f}  {f:11.1f}")


if __name__ == "__main__":
    main()
