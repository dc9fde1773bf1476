"""Do the generated ISO 8608 roads have their class's spectrum? The displacement PSD Gd(n)
of classes A-E (1000 m at 20 m/s, step 1e-3 s, seed 1; Welch over distance) against the
ISO 8608 class lines and bounds, and each road's Gd(n0) fitted with slope -2.

    python benchmarks/road_psd.py [--out docs/ride]

Draws road_psd.png, writes road_psd.json and prints the fitted Gd(n0) per class, inside
the class when within [Gd0 / 2, 2 Gd0].
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import signal  # noqa: E402

from fuzzyride.cosim.roads import BAND, ISO8608_CLASSES, N0, iso8608_psd, road_from_spec  # noqa: E402

CLASSES = "ABCDE"
SPEED, LENGTH, STEP, SEED = 20.0, 1000.0, 1e-3, 1
NPERSEG = 2**13
PLOT = (0.01, 3.0)  # cycles/m
FIT = (0.05, 2.0)  # cycles/m


def road_psd(cls: str) -> tuple[np.ndarray, np.ndarray]:
    """Spatial frequencies [cycles/m] and Welch Gd(n) [m^3] of the class's road."""
    road = road_from_spec(f"iso8608:{cls}", speed=SPEED, length=LENGTH, step=STEP,
                          seed=SEED, lead_in=0.0)
    return signal.welch(road.displacement, fs=1.0 / (SPEED * STEP), nperseg=NPERSEG)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/ride"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    fig, ax = plt.subplots(figsize=(8, 6))
    n_line = np.geomspace(*PLOT, 200)
    gd0s = list(ISO8608_CLASSES.values())
    # class bounds: geometric means of neighbouring classes (and half / double at the ends)
    bounds = ([gd0s[0] / 2] + [np.sqrt(a * b) for a, b in zip(gd0s[:-1], gd0s[1:], strict=True)]
              + [2 * gd0s[-1]])
    for i, b in enumerate(bounds):
        ax.plot(n_line, b * (n_line / N0) ** -2, color="0.6", ls="--", lw=0.7,
                label="class bounds" if i == 0 else None)
    for c, g in ISO8608_CLASSES.items():
        ax.plot(n_line, iso8608_psd(n_line, c), color="0.3", lw=0.9)
        ax.annotate(c, (PLOT[1], g * (PLOT[1] / N0) ** -2), xytext=(3, 0),
                    textcoords="offset points", va="center", fontsize=8, color="0.3")
    ax.plot([], [], color="0.3", lw=0.9, label="ISO 8608 class lines A-H")
    ax.axvspan(*BAND, color="tab:green", alpha=0.07,
               label=f"default band {BAND[0]}-{BAND[1]} cycles/m")
    for edge in BAND:
        ax.axvline(edge, color="tab:green", lw=0.8, ls=":")

    results = {}
    for cls in CLASSES:
        n, psd = road_psd(cls)
        shown = (n >= PLOT[0]) & (n <= PLOT[1])
        ax.plot(n[shown], psd[shown], lw=1.0, label=f"generated class {cls}")
        fit = (n >= FIT[0]) & (n <= FIT[1])
        gd0_fit = float(np.exp(np.mean(np.log(psd[fit] * (n[fit] / N0) ** 2))))
        gd0 = ISO8608_CLASSES[cls]
        inside = gd0 / 2 <= gd0_fit <= 2 * gd0
        results[cls] = {"gd0": gd0, "gd0_fitted": gd0_fit, "ratio": gd0_fit / gd0,
                        "inside": inside}
        print(f"class {cls}: fitted Gd(n0) {gd0_fit:.3e} m3, nominal {gd0:.3e} m3, "
              f"ratio {gd0_fit / gd0:.3f}, {'inside' if inside else 'OUTSIDE'} "
              f"[{gd0 / 2:.1e}, {2 * gd0:.1e}]")

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(*PLOT)
    ax.set_ylim(1e-9, 1e2)
    ax.set_xlabel("spatial frequency n [cycles/m]")
    ax.set_ylabel("Gd(n) [m³]")
    ax.set_title(f"Generated ISO 8608 roads: {LENGTH:g} m at {SPEED:g} m/s, step {STEP:g} s, "
                 f"seed {SEED}; Welch, nperseg {NPERSEG}", fontsize=9)
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    png = args.out / "road_psd.png"
    fig.savefig(png, dpi=130)
    settings = {"speed": SPEED, "length": LENGTH, "step": STEP, "seed": SEED,
                "lead_in": 0.0, "nperseg": NPERSEG, "sampling_distance": SPEED * STEP,
                "n0": N0, "fit_band": FIT, "fit": "geometric mean of psd * (n / n0)^2"}
    (args.out / "road_psd.json").write_text(
        json.dumps({"settings": settings, "classes": results}, indent=1))
    print(f"wrote {png}, {args.out / 'road_psd.json'}")


if __name__ == "__main__":
    main()
