"""Closed loop over a road profile read from a CSV file.

The plant FMU's input ``road_in`` [m] is added to its built-in bump (left at 0 here); this
script reads ``time,road_in`` rows, interpolates them at each communication point and
steps both FMUs itself, in the library master's order (plant outputs -> controller inputs
-> u -> plant; no delay). Usage:

    python examples/road_from_csv.py [--road examples/data/road.csv] [--design paper-C2fs]
                                     [--step 5e-5] [--quick]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fuzzyride.cosim.fmu import FMUInstance
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.synthesis.design import resolve_design

HERE = Path(__file__).parent
INPUTS = ("z1", "z2", "z3", "z4", "F")


def read_road(path: Path) -> tuple[np.ndarray, np.ndarray]:
    data = np.genfromtxt(path, delimiter=",", names=True)
    if data.dtype.names != ("time", "road_in") or data.size < 2:
        raise SystemExit(f"{path}: need a header 'time,road_in' and at least two rows")
    if np.any(np.diff(data["time"]) <= 0):
        raise SystemExit(f"{path}: time must increase from row to row")
    return data["time"], data["road_in"]


def run(road: Path, design_ref: str, step: float, stop: float | None) -> dict[str, float]:
    t_road, r_road = read_road(road)
    stop = float(t_road[-1]) if stop is None else min(stop, float(t_road[-1]))
    fmus = ensure_fmus()
    design = resolve_design(design_ref)
    peaks = {"body_acc": 0.0, "z1": 0.0, "F": 0.0}
    with FMUInstance(fmus.plant) as plant, FMUInstance(fmus.controller) as ctrl:
        plant.initialize({"road_in": float(r_road[0])}, 0.0, stop)
        ctrl.initialize(design.controller_start_values(), 0.0, stop)
        for k in range(int(round(stop / step)) + 1):
            t = k * step
            y = plant.get_real([*INPUTS, "body_acc"])
            for name, value in zip(("z1", "F", "body_acc"), (y[0], y[4], y[5]), strict=True):
                peaks[name] = max(peaks[name], abs(value))
            ctrl.set_values(dict(zip(INPUTS, y[:5], strict=True)))
            (u,) = ctrl.get_real(["u"])
            if k * step >= stop - 0.5 * step:
                break
            plant.set_values({"u": u, "road_in": float(np.interp(t, t_road, r_road))})
            ctrl.call("doStep", t, step)
            plant.call("doStep", t, step)
    return peaks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--road", type=Path, default=HERE / "data" / "road.csv")
    parser.add_argument("--design", default="paper-C2fs")
    parser.add_argument("--step", type=float, default=5e-5, help="communication step [s]")
    parser.add_argument("--quick", action="store_true", help="first 0.5 s at a 1e-4 s step")
    args = parser.parse_args()
    step, stop = (1e-4, 0.5) if args.quick else (args.step, None)
    peaks = run(args.road, args.design, step, stop)
    print(f"road {args.road.name}, design {args.design}: peak |body_acc| "
          f"{peaks['body_acc']:.4f} m/s^2, |z1| {peaks['z1']:.5f} m, |F| {peaks['F']:.1f} N")


if __name__ == "__main__":
    main()
