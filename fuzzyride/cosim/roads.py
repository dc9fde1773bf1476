"""Road profiles for the plant's ``road_in`` input: ISO 8608 random roads and simple
shapes, as displacement [m] against time [s] at a vehicle speed.

ISO 8608:2016 (SPEC §11): displacement PSD Gd(n) = Gd(n0) (n / n0)^-w, n0 = 0.1 cycles/m,
waviness w = 2, the classes' geometric-mean Gd(n0) below (class bounds at half and double),
spatial band 0.011-2.83 cycles/m by default. A profile is generated as a sum of harmonics
with random phases (the harmonic superposition method): N spatial frequencies n_i evenly
spaced over the band, amplitudes A_i = sqrt(2 Gd(n_i) dn), phases uniform from a
``numpy.random.Generator`` seeded by the caller, so the same seed gives the same road on
every machine. Its variance is sum A_i^2 / 2 = sum Gd(n_i) dn, the midpoint rule of the
integral of Gd over the band.

Spec strings (``road_from_spec``): ``iso8608:C`` (a class A-H), ``sine:0.01@2`` (amplitude
[m] @ frequency [Hz]), ``bump:0.05`` / ``pothole:0.03`` (the paper's (1 - cos) bump up or
down at 0.5-0.75 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fuzzyride.fmus.parameters import RoadBump

N0 = 0.1  # cycles/m: reference spatial frequency
WAVINESS = 2.0
#: Geometric-mean Gd(n0) of the ISO 8608 classes [m^3] (bounds at half and double).
ISO8608_CLASSES = {c: 16e-6 * 4**i for i, c in enumerate("ABCDEFGH")}
BAND = (0.011, 2.83)  # cycles/m
DEFAULT_HARMONICS = 2000


@dataclass(frozen=True)
class Road:
    """A road displacement record [m] at times [s] (a uniform grid), with its spec."""

    time: np.ndarray
    displacement: np.ndarray
    spec: str
    speed: float | None = None
    seed: int | None = None

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """Displacement [m] at ``t`` [s] (linear between samples, 0 outside)."""
        return np.interp(t, self.time, self.displacement, left=0.0, right=0.0)


def iso8608_psd(n: np.ndarray, road_class: str) -> np.ndarray:
    """Gd(n) [m^3] of an ISO 8608 class at spatial frequencies n [cycles/m]."""
    gd0 = _class_gd0(road_class)
    return gd0 * (np.asarray(n, dtype=float) / N0) ** -WAVINESS


def _class_gd0(road_class: str) -> float:
    key = str(road_class).upper()
    if key not in ISO8608_CLASSES:
        raise ValueError(f"ISO 8608 class {road_class!r} is not one of A-H")
    return ISO8608_CLASSES[key]


def iso8608_variance(road_class: str, band: tuple[float, float] = BAND) -> float:
    """The displacement variance [m^2] of a class over a band: Gd(n0) n0^2 (1/n_lo - 1/n_hi)
    for w = 2 (the closed form of the integral)."""
    lo, hi = band
    return _class_gd0(road_class) * N0**2 * (1.0 / lo - 1.0 / hi)


def iso8608_road(road_class: str, *, speed: float, length: float, step: float,
                 seed: int, band: tuple[float, float] = BAND,
                 harmonics: int = DEFAULT_HARMONICS) -> Road:
    """A random ISO 8608 road of ``length`` [m] driven at ``speed`` [m/s], sampled every
    ``step`` [s] (see the module docstring for the method)."""
    for name, v in (("speed", speed), ("length", length), ("step", step)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} must be a finite number > 0")
    lo, hi = band
    if not 0 < lo < hi:
        raise ValueError(f"band {band!r} must be 0 < low < high cycles/m")
    rng = np.random.default_rng(seed)
    dn = (hi - lo) / harmonics
    n = lo + dn * (np.arange(harmonics) + 0.5)
    amp = np.sqrt(2.0 * iso8608_psd(n, road_class) * dn)
    phase = rng.uniform(0.0, 2.0 * np.pi, harmonics)
    t = step * np.arange(int(round(length / speed / step)) + 1)
    x = speed * t
    z = np.zeros_like(x)
    for chunk in range(0, harmonics, 200):  # bounded memory: 200 harmonics at a time
        k = slice(chunk, chunk + 200)
        z += np.cos(2.0 * np.pi * np.outer(x, n[k]) + phase[k]) @ amp[k]
    return Road(time=t, displacement=z, spec=f"iso8608:{road_class.upper()}", speed=speed,
                seed=seed)


def road_from_spec(spec: str, *, speed: float = 20.0, length: float = 200.0,
                   step: float = 5e-5, seed: int = 1, duration: float = 1.5) -> Road:
    """The road of a spec string (module docstring); ``duration`` [s] for the shapes."""
    kind, _, arg = spec.partition(":")
    try:
        if kind == "iso8608":
            return iso8608_road(arg, speed=speed, length=length, step=step, seed=seed)
        t = step * np.arange(int(round(duration / step)) + 1)
        if kind == "sine":
            amp, _, freq = arg.partition("@")
            a, f = float(amp), float(freq)
            return Road(time=t, displacement=a * np.sin(2 * np.pi * f * t), spec=spec)
        if kind in ("bump", "pothole"):
            a = float(arg) * (1.0 if kind == "bump" else -1.0)
            bump = RoadBump()
            x = np.clip(t - bump.start, 0.0, bump.duration)
            z = np.where((t >= bump.start) & (t <= bump.start + bump.duration),
                         0.5 * a * (1 - np.cos(2 * np.pi * x / bump.duration)), 0.0)
            return Road(time=t, displacement=z, spec=spec)
    except ValueError as exc:
        raise ValueError(f"road {spec!r}: {exc}") from None
    raise ValueError(f"road {spec!r} must be iso8608:CLASS, sine:AMPLITUDE@HZ, bump:A or "
                     "pothole:A (metres)")
