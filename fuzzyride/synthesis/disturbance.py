"""The disturbance models of the GH2 synthesis, as data (SPEC §7, §13; docs/road_velocity.md).

Two formulations share one solver (:class:`~fuzzyride.synthesis.gh2.GH2Synthesizer`):

* ``"road"`` (the paper's, the default): states [z1, z2, x_w, x_w'], the disturbance the
  road displacement r in units of ``road_scale`` [m]; the squared H2 norms are those of the
  transfer functions from r (SPEC §7, §10).
* ``"road-velocity"`` (SPEC §13): states [z1, z2, x_w - r, x_w'], the disturbance the road
  velocity w = r' of a named ISO 8608 road (class, speed). With waviness 2 the road
  velocity is white with one-sided PSD S = (2 pi)^2 Gd(n0) n0^2 V [(m/s)^2/Hz]; B1 is
  [0, 0, -1, 0]^T sigma_w with sigma_w^2 = S / 2 [m^2/s] (the two-sided PSD, the intensity
  of the white noise E[w(t) w(t + tau)] = sigma_w^2 delta(tau)), so that each squared H2
  norm is the variance of its channel on that road: var y = integral over f > 0 of
  |H(j 2 pi f)|^2 S df = (S / 2) ||H||_2^2 (checked against simulations,
  tests/synthesis/test_road_velocity.py). The performance output gains the road-holding
  channel e3 = mu Kt (x_w - r) / ((Mb + Mw) g), weighted per rule by mu >= 0.

The road's scale: every squared norm is proportional to S = Gd(n0) V (times constants), so
the gains depend on the road only through rho_eff / S: class D (Gd x 4) at the same speed
gives the gains of class C with rho x 2 (rho bounding the norm) or x 4 (the squared norm),
and the norms x 2; class C at 80 m/s is class D at 20 m/s. mu needs no scaling (e1, e2
and e3 scale alike).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from fuzzyride.checks import check_positive
from fuzzyride.fmus.parameters import ISO8608_CLASSES, N0, WAVINESS, PlantParameters
from fuzzyride.synthesis.linear_model import LinearModel, linear_model, road_velocity_model
from fuzzyride.synthesis.options import DEFAULT_ROAD_SCALE

DISTURBANCES = ("road", "road-velocity")
"""Accepted values of ``disturbance``: the paper's road displacement, or the road velocity."""

DEFAULT_DISTURBANCE = "road"
"""Default: the paper's formulation (every shipped design of the paper family)."""

DEFAULT_ROAD_CLASS = "C"
"""ISO 8608 class of the road-velocity disturbance by default (the ride scenarios' road)."""

DEFAULT_SPEED = 20.0
"""Vehicle speed of the road-velocity disturbance by default [m/s] (72 km/h)."""

#: What the controller's z3 input must be connected to, per formulation: the wheel's
#: displacement x_w (the paper's states) or the tire deflection x_w - r.
CONTROLLER_Z3 = {"road": "x_w", "road-velocity": "tire_deflection"}


def check_road(road_class: str, speed: float) -> tuple[str, float]:
    """The class upper-cased and the speed as a float; ValueError for a class not in A-H
    or a speed [m/s] that is not a positive finite number."""
    key = str(road_class).upper()
    if key not in ISO8608_CLASSES:
        raise ValueError(f"road_class must be an ISO 8608 class A-H, got {road_class!r}")
    return key, check_positive("speed", speed, "m/s")


def road_velocity_psd(road_class: str, speed: float) -> float:
    """One-sided PSD S [(m/s)^2/Hz] of the road velocity on an ISO 8608 road of ``road_class``
    at ``speed`` [m/s]: (2 pi f)^2 Gd(f / V) / V = (2 pi)^2 Gd(n0) n0^2 V (w = 2: white)."""
    key, v = check_road(road_class, speed)
    if WAVINESS != 2.0:  # pragma: no cover - the standard's figure, not an option
        raise ValueError("the road velocity is white only for waviness 2")
    return (2.0 * math.pi) ** 2 * ISO8608_CLASSES[key] * N0**2 * v


def road_velocity_intensity(road_class: str, speed: float) -> float:
    """sigma_w^2 = S / 2 [m^2/s]: the intensity (two-sided PSD) of the white road velocity,
    the factor that makes a squared H2 norm the variance on that road."""
    return 0.5 * road_velocity_psd(road_class, speed)


@dataclass(frozen=True)
class Formulation:
    """Which disturbance model the GH2 problem sees (module docstring).

    Attributes:
        disturbance: "road" (the paper's) or "road-velocity" (SPEC §13)
        road_class: ISO 8608 class A-H of the road-velocity disturbance (unused for "road")
        speed: vehicle speed [m/s] of the road-velocity disturbance (unused for "road")
    """

    disturbance: str = DEFAULT_DISTURBANCE
    road_class: str = DEFAULT_ROAD_CLASS
    speed: float = DEFAULT_SPEED

    def __post_init__(self) -> None:
        if self.disturbance not in DISTURBANCES:
            raise ValueError(
                f"disturbance must be one of {DISTURBANCES}, got {self.disturbance!r}")
        key, v = check_road(self.road_class, self.speed)
        object.__setattr__(self, "road_class", key)
        object.__setattr__(self, "speed", v)

    @property
    def road_velocity(self) -> bool:
        """True for the road-velocity formulation (the tire channel exists)."""
        return self.disturbance == "road-velocity"

    @property
    def controller_z3(self) -> str:
        """The plant signal the controller's z3 input must carry: "x_w" or "tire_deflection"."""
        return CONTROLLER_Z3[self.disturbance]

    def model(self, plant: PlantParameters | None = None) -> LinearModel:
        """The linear model in this formulation's states (B1 unscaled)."""
        return road_velocity_model(plant) if self.road_velocity else linear_model(plant)

    def disturbance_scale(self, road_scale: float = DEFAULT_ROAD_SCALE) -> float:
        """The factor B1 is multiplied by in the LMIs and Gramians: ``road_scale`` [m] for
        "road" (returned as given), sigma_w [m/s^0.5] for "road-velocity", where the road's
        scale is the named road's and road_scale must be left at its default
        (ValueError otherwise)."""
        if not self.road_velocity:
            return road_scale
        if road_scale != DEFAULT_ROAD_SCALE:
            raise ValueError(
                f"road_scale = {road_scale!r} m is the paper's length unit of r; the "
                "road-velocity disturbance is scaled by its named road (road_class, speed)")
        return math.sqrt(road_velocity_intensity(self.road_class, self.speed))

    def describe(self) -> str:
        """One line for messages: "road" or e.g. "road-velocity, class C at 20 m/s"."""
        if not self.road_velocity:
            return "road"
        return f"road-velocity, class {self.road_class} at {self.speed:g} m/s"


def check_mu(mu: float, formulation: Formulation) -> float:
    """mu as a float >= 0; ValueError if not, or if mu != 0 where there is no tire channel."""
    try:
        value = float(mu)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"mu must be a number >= 0, got {mu!r}") from exc
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"mu must be a finite number >= 0, got {mu!r}")
    if value != 0.0 and not formulation.road_velocity:
        raise ValueError(f"mu = {mu!r}: the road-holding channel needs disturbance = "
                         "'road-velocity' (the paper's states have no tire-load output)")
    return value


def check_mus(mus: Sequence[float] | None, m: int, formulation: Formulation) -> list[float]:
    """The rules' mu (zeros when None), checked: m values, each as :func:`check_mu`."""
    if mus is None:
        return [0.0] * m
    mus = list(mus)
    if len(mus) != m:
        raise ValueError(f"mus must have one value per rule ({m}), got {len(mus)}")
    return [check_mu(v, formulation) for v in mus]
