"""The predicted ride of a road-velocity design: each rule's linear loop on its named road.

For a design of the road-velocity family (synthesis/disturbance.py, docs/road_velocity.md)
the squared H2 norms are variances on the named ISO 8608 road, so each rule's closed loop
z' = (A + B2 K_i) z + B1 sigma_w w (the inner loop ideal, the rule alone, no stop) has the
RMS responses (:func:`predicted_ride`)

    body acceleration  sqrt((C_acc + D_acc K) P (C_acc + D_acc K)^T)     [m/s^2]
    tire load ratio    sqrt(C_tire P C_tire^T) = RMS Kt (r - x_w) / ((Mb + Mw) g)   [1]
    travel             sqrt(P_11)                                          [m]
    force              sqrt(K P K^T)                                       [N]

with P the closed-loop Gramian (the same numbers as the rule's GH2 norms: e1 = lam acc /
10 m/s^2, e3 = mu x tire load ratio, eF = force / 13 000 N). They are the white road
velocity's: the whole frequency axis, not the ISO band.

:func:`band_rms` gives the same responses over a band of spatial frequencies by quadrature
of the road-displacement transfer functions, for either family's gains (z3 fed back as x_w
or as the tire deflection): the RMS of the paper's states, x_w among them, which the white
road velocity leaves unbounded (x_w is its integral).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from fuzzyride.errors import DesignError
from fuzzyride.fmus.parameters import BAND, ISO8608_CLASSES, N0, PlantParameters
from fuzzyride.synthesis.design import Design, resolve_design
from fuzzyride.synthesis.disturbance import CONTROLLER_Z3, Formulation, check_road
from fuzzyride.synthesis.frames import gramian
from fuzzyride.synthesis.frequency import road_response


@dataclass(frozen=True)
class LinearRide:
    """RMS responses of one linear loop on a road (units in brackets).

    Attributes:
        label: "passive" or "rule i"
        acc: body acceleration [m/s^2]
        tire_load_ratio: dynamic tire load / static tire load [1]
        travel: suspension travel z1 [m]
        force: actuator force F = K z [N]
        tire_deflection: x_w - r [m]
    """

    label: str
    acc: float
    tire_load_ratio: float
    travel: float
    force: float
    tire_deflection: float


@dataclass(frozen=True)
class PredictedRide:
    """The passive car's and each rule's :class:`LinearRide` on the design's named road."""

    design: str
    road_class: str
    speed: float
    passive: LinearRide
    rules: tuple[LinearRide, ...]

    def to_dict(self) -> dict:
        return {"design": self.design, "road_class": self.road_class, "speed": self.speed,
                "passive": asdict(self.passive), "rules": [asdict(r) for r in self.rules]}


def linear_ride(gain, formulation: Formulation, plant: PlantParameters | None = None,
                label: str = "passive") -> LinearRide:
    """RMS responses from the Gramian of the loop F = K z (``gain``: 4 values [N/m, N s/m,
    N/m, N s/m] on the road-velocity states; None: the passive car) under the white road
    velocity of ``formulation`` (which must be the road-velocity one)."""
    if not formulation.road_velocity:
        raise ValueError("the white road velocity needs the road-velocity formulation: "
                         "with z3 = x_w the states are not stationary (use band_rms)")
    plant = plant or PlantParameters()
    m = formulation.model(plant)
    K = np.zeros((1, 4)) if gain is None else np.asarray(gain, dtype=float).reshape(1, 4)
    Acl = m.A + m.B2 @ K
    if not np.all(np.isfinite(Acl)) or np.max(np.linalg.eigvals(Acl).real) >= 0.0:
        raise ValueError(f"{label}: the gain does not stabilise the loop")
    P = gramian(Acl, m.B1 * formulation.disturbance_scale())
    c_acc = m.C_acc + m.D_acc @ K

    def rms(c: np.ndarray) -> float:
        return math.sqrt(max(float((c @ P @ c.T)[0, 0]), 0.0))

    return LinearRide(label=label, acc=rms(c_acc), tire_load_ratio=rms(m.C_tire),
                      travel=math.sqrt(P[0, 0]), force=rms(K),
                      tire_deflection=math.sqrt(P[2, 2]))


def predicted_ride(design: Design | str, plant: PlantParameters | None = None) -> PredictedRide:
    """Each rule's linear RMS body acceleration [m/s^2], tire load ratio [1] and travel [m]
    (and force [N]) on the design's named road, beside the passive car's (module docstring).
    The design is synthesized if it has no gains; DesignError for the paper's family."""
    design = resolve_design(design, plant)
    if not design.formulation.road_velocity:
        raise DesignError("the predicted ride is for the road-velocity family (its gains feed "
                          "back the tire deflection); this design feeds back x_w",
                          field="synthesis.disturbance", source=design.name)
    f = design.formulation
    rules = tuple(linear_ride(k, f, plant, label=f"rule {i}")
                  for i, k in enumerate(design.gains, start=1))
    return PredictedRide(design=design.name, road_class=f.road_class, speed=f.speed,
                         passive=linear_ride(None, f, plant), rules=rules)


def band_rms(gain=None, z3: str = "x_w", road_class: str = "C", speed: float = 20.0,
             band: tuple[float, float] = BAND, plant: PlantParameters | None = None,
             points: int = 4000, acc_weight=None) -> dict[str, float]:
    """RMS responses over the spatial ``band`` [cycles/m] of an ISO 8608 road at ``speed``
    [m/s], by quadrature (trapezoid in log f, ``points`` frequencies) of |H(f)|^2 Gd(f/V)/V.

    ``gain`` (None: passive) feeds back z3 = ``z3``: "x_w" (the paper's family) or
    "tire_deflection" (the road-velocity family). Returns the RMS of "x_w" [m],
    "tire_deflection" [m], "travel" [m], "acc" [m/s^2], "tire_load_ratio" [1], "force" [N]
    and "road" [m] (the last against the closed form Gd(n0) n0^2 (1/n_lo - 1/n_hi)).
    ``acc_weight``: a gain |W(j 2 pi f)| of frequency f [Hz] (an array), for example
    cosim.comfort.wk_gain; with it, "aw" [m/s^2] is the RMS of the weighted acceleration
    (ISO 2631's a_w with Wk)."""
    if z3 not in CONTROLLER_Z3.values():
        raise ValueError(f"z3 must be one of {sorted(CONTROLLER_Z3.values())}, got {z3!r}")
    key, v = check_road(road_class, speed)
    plant = plant or PlantParameters()
    f = np.geomspace(band[0] * v, band[1] * v, int(points))
    res = road_response(gain, f, plant, z3)
    x = res.x
    out = {"x_w": x[:, 2], "tire_deflection": x[:, 2] - 1.0, "travel": x[:, 0],
           "acc": res.acc,
           "tire_load_ratio": plant.Kt * (1.0 - x[:, 2]) / plant.static_tire_load,
           "force": res.force, "road": np.ones_like(f)}
    if acc_weight is not None:
        out["aw"] = out["acc"] * np.asarray(acc_weight(f), dtype=float)
    G = ISO8608_CLASSES[key] * (f / (N0 * v)) ** -2.0 / v  # Gd(f / V) / V [m^2/Hz]
    logf = np.log(f)
    return {name: math.sqrt(float(np.trapezoid(np.abs(h) ** 2 * G * f, logf)))
            for name, h in out.items()}
