"""The figures behind the ride checks (tests/cosim/test_ride.py asserts them with their
tolerances; this prints the measured values):

    python benchmarks/ride_checks.py

1. passive car, class C, 20 m/s, 200 m, seed 1: RMS body acceleration and RMS dynamic tire
   load of the co-simulation against scipy's lsim of the absolute-coordinate model driven
   by the same road record (relative RMS difference, largest pointwise difference / RMS);
2. the spectral prediction: RMS over 6 seeds (400 m, step 5e-4 s) against
   sqrt(integral |H|^2 G df);
3. the lift-off tire on a 1 cm sine at 10 Hz against an ODE of the equations.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "cosim"))
from test_ride import (  # noqa: E402 - the tests' references, reused
    ClosedLoop,
    absolute_model,
    lift_off_reference,
    linear_errors,
    passive_trace,
    ride,
    road_from_spec,
    spectral_mean_square,
)

from fuzzyride.fmus.build import ensure_fmus  # noqa: E402


def main() -> None:
    fmus = ensure_fmus()
    road = road_from_spec("iso8608:C", speed=20.0, length=200.0, seed=1)
    for name, rms_error, largest in linear_errors(passive_trace(road, 5e-5, fmus), road):
        print(f"1. {name:10s} RMS {rms_error:+.2e} relative, largest pointwise difference "
              f"{largest:.2e} of the RMS")
    model, sums, per = absolute_model(), np.zeros(2), []
    with ClosedLoop(fmus.plant) as loop:
        for seed in range(1, 7):
            r = road_from_spec("iso8608:C", speed=20.0, length=400.0, seed=seed, step=5e-4)
            m = ride(None, r, step=5e-4, loop=loop, spectra=False)
            v = [m.rms_body_acc**2, (m.rms_tire_load_ratio * m.static_tire_load) ** 2]
            per.append(v)
            sums += v
    expected = np.array([spectral_mean_square(model, k, 20.0) for k in range(2)])
    ratio = np.sqrt(sums / 6 / expected)
    seeds = np.sqrt(np.array(per) / expected)
    print(f"2. RMS / prediction over 6 seeds: body acc {ratio[0]:.4f}, tire load "
          f"{ratio[1]:.4f} (single seeds {seeds.min():.3f}-{seeds.max():.3f}; predicted "
          f"{math.sqrt(expected[0]):.4f} m/s2, {math.sqrt(expected[1]):.1f} N)")
    sine = road_from_spec("sine:0.01@10", step=5e-5)
    lift = passive_trace(sine, 5e-5, fmus, tire_lift_off=True)
    acc, load = lift_off_reference(sine, lift["time"])
    air, air_ref = (np.sum(lift["tire_load"] <= 0) * 5e-5, np.sum(load <= 1e-6) * 5e-5)
    print(f"3. in the air {air:.5f} s (ODE {air_ref:.5f} s), peak body acc "
          f"{np.max(np.abs(lift['body_acc'])) / np.max(np.abs(acc)) - 1:+.1e} relative")


if __name__ == "__main__":
    main()
