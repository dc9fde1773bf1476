"""Your own controller driving the plant FMU: a skyhook law in Python.

The body velocity is z2 + z4 (travel rate plus wheel velocity); the skyhook force is
F_sky = -c_sky (z2 + z4). A force-tracking law of the hydraulic actuator,
dF/dt = -beta F - alpha A_p^2 z2 + gamma A_p N(F, u) u, turns it into a valve input:
u = (alpha A_p^2 z2 + lam (F_sky - F)) / (gamma A_p sqrt(Ps)). Compared with the
passive suspension on the plant's built-in bump.

    python examples/skyhook.py [--c-sky 3000] [--amplitude 0.05] [--quick]
"""

from __future__ import annotations

import argparse
import math

from fuzzyride.cosim.fmu import FMUInstance
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.fmus.parameters import PlantParameters


def run(amplitude: float, c_sky: float | None, step: float, stop: float) -> float:
    """Peak |body_acc| [m/s^2] with the skyhook law (``c_sky`` [N s/m]) or, with None,
    the passive suspension."""
    p = PlantParameters()
    lam = 500.0  # 1/s, force-tracking rate
    k_u = 1.0 / (p.gamma * p.A_p * math.sqrt(p.Ps))
    peak = 0.0
    with FMUInstance(ensure_fmus().plant) as plant:
        plant.initialize({"bump_amplitude": amplitude, "passive": c_sky is None}, 0.0, stop)
        for k in range(int(round(stop / step))):
            t = k * step
            z1, z2, z3, z4, F, acc = plant.get_real(["z1", "z2", "z3", "z4", "F", "body_acc"])
            peak = max(peak, abs(acc))
            if c_sky is not None:
                f_sky = -c_sky * (z2 + z4)
                u = k_u * (p.alpha * p.A_p**2 * z2 + lam * (f_sky - F))
                plant.set_values({"u": max(-1.0, min(1.0, u))})
            plant.call("doStep", t, step)
    return peak


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--c-sky", type=float, default=3000.0, help="skyhook damping [N s/m]")
    parser.add_argument("--amplitude", type=float, default=0.05, help="bump height [m]")
    parser.add_argument("--quick", action="store_true", help="to 1.0 s at a 1e-4 s step")
    args = parser.parse_args()
    step, stop = (1e-4, 1.0) if args.quick else (5e-5, 1.5)
    sky = run(args.amplitude, args.c_sky, step, stop)
    passive = run(args.amplitude, None, step, stop)
    print(f"bump {args.amplitude} m: peak |body_acc| skyhook (c_sky {args.c_sky:g} N s/m) "
          f"{sky:.4f} m/s^2, passive {passive:.4f} m/s^2, ratio {sky / passive:.3f}")


if __name__ == "__main__":
    main()
