"""Parameter values of the quarter car, the actuator, the road and the inner loop.

This module is the one source of truth for every numerical constant of the
method (SPEC.md §1-5): the plant FMU, the controller FMU, the linear model of
the synthesis and the monolithic reference all read their defaults from here.
It depends on the standard library only, because it is shipped inside the FMUs.

All values are SI: kg, N/m, N s/m, m, s, Pa, m^2.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

#: Gravity [m/s^2] for the static loads (the states are deviations from them); 9.81 as in
#: SPEC §11's static tire load of 3424 N.
GRAVITY = 9.81


@dataclass(frozen=True)
class PlantParameters:
    """Quarter car with hydraulic actuator and rattle-space stop.

    Attributes (units in brackets):
        Mb: body (sprung) mass [kg]
        Mw: wheel (unsprung) mass [kg]
        Ka: suspension spring stiffness [N/m]
        Ca: suspension damper coefficient [N s/m]
        Kt: tyre stiffness [N/m]
        z1_max: rattle-space limit on the suspension travel |z1| [m]
        alpha: actuator coefficient alpha [N/m^5]
        beta: actuator leakage coefficient beta [1/s]
        gamma: servo-valve coefficient gamma [N/(m^(5/2) kg^(1/2))]
        Ps: supply pressure [Pa]
        A_p: piston area (the paper's L) [m^2]
        stop_stiffness: stiffness of the bump stop beyond |z1| = z1_max [N/m]
        stop_damping: damping of the bump stop while it is compressed [N s/m]
    """

    Mb: float = 290.0
    Mw: float = 59.0
    Ka: float = 16812.0
    Ca: float = 1000.0
    Kt: float = 190000.0
    z1_max: float = 0.08
    alpha: float = 4.515e13
    beta: float = 1.0
    gamma: float = 1.545e9
    Ps: float = 10342500.0
    A_p: float = 3.35e-4
    # Bump stop (design choice, docs/model.md): a stiff one-sided spring-damper
    # as stiff as the locked actuator (alpha*A_p^2 = 5.07e6 N/m), damping ratio
    # about 0.16 against the reduced mass.
    stop_stiffness: float = 5.0e6
    stop_damping: float = 5.0e3

    @property
    def M(self) -> float:
        """Reduced mass 1/(1/Mb + 1/Mw) [kg] (the paper's M = 49 kg)."""
        return 1.0 / (1.0 / self.Mb + 1.0 / self.Mw)

    @property
    def static_tire_load(self) -> float:
        """Static load of the tire on the ground, (Mb + Mw) g [N] (SPEC §11: 3424 N)."""
        return (self.Mb + self.Mw) * GRAVITY

    @property
    def max_force(self) -> float:
        """Largest force the actuator can hold, Ps*A_p [N]."""
        return self.Ps * self.A_p

    def replace(self, **changes: float) -> PlantParameters:
        return replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


#: Names of the plant parameters that must be strictly positive.
POSITIVE_PLANT_PARAMETERS = ("Mb", "Mw", "Ka", "Kt", "z1_max", "alpha", "gamma", "Ps", "A_p")
#: Names of the plant parameters that must be non-negative.
NONNEGATIVE_PLANT_PARAMETERS = ("Ca", "beta", "stop_stiffness", "stop_damping")

def plant_parameter_refusal(name: str, value: float) -> str | None:
    """Why the plant refuses ``value`` for its parameter ``name`` (not finite; <= 0 for a
    POSITIVE one, < 0 for a NONNEGATIVE one), or None: the check of the plant FMU and of
    every plant variant."""
    unit = PLANT_UNITS[name]
    if name in POSITIVE_PLANT_PARAMETERS and not (math.isfinite(value) and value > 0.0):
        return f"{name} = {value!r} {unit} must be a finite number > 0"
    if name in NONNEGATIVE_PLANT_PARAMETERS and not (math.isfinite(value) and value >= 0.0):
        return f"{name} = {value!r} {unit} must be a finite number >= 0"
    if not math.isfinite(value):
        return f"{name} = {value!r} {unit} is not finite"
    return None


PLANT_UNITS = {
    "Mb": "kg", "Mw": "kg", "Ka": "N/m", "Ca": "N.s/m", "Kt": "N/m", "z1_max": "m",
    "alpha": "N/m5", "beta": "1/s", "gamma": "N/(m5/2.kg1/2)", "Ps": "Pa", "A_p": "m2",
    "stop_stiffness": "N/m", "stop_damping": "N.s/m",
}


@dataclass(frozen=True)
class RoadBump:
    """The bump of SPEC §3: r(t) = a (1 - cos(2 pi (t - t0)/T)) / 2 on [t0, t0 + T].

    With the paper's values t0 = 0.5 s and T = 0.25 s this is a (1 - cos 8 pi t)/2.

    Attributes:
        amplitude: bump height a [m]
        start: bump start time t0 [s]
        duration: bump length T [s]
    """

    amplitude: float = 0.0
    start: float = 0.5
    duration: float = 0.25

    def __call__(self, t: float) -> float:
        return bump_road(t, self.amplitude, self.start, self.duration)


def bump_road(t: float, amplitude: float, start: float, duration: float) -> float:
    """Road displacement [m] of the (1 - cos) bump at time t [s]."""
    x = t - start
    if x < 0.0 or x > duration:
        return 0.0
    return 0.5 * amplitude * (1.0 - math.cos(2.0 * math.pi * x / duration))


#: Default F1 as a fraction of Ps*A_p ("a force slightly less than Ps L"); docs/options.md.
F1_FRACTION = 0.95


@dataclass(frozen=True)
class InnerLoopParameters:
    """Force-tracking inner loop of SPEC §5.

    Attributes:
        lam_t: force tracking pole lambda_t [1/s]
        lam_c: pole of the anti-saturation state z_c [1/s]
        k_c: gain of the anti-saturation state [-]
        F1: saturation level of sat_F1 [N]; default 0.95 Ps A_p
    """

    lam_t: float = 1260.0
    lam_c: float = 2000.0
    k_c: float = 10.0
    F1: float = F1_FRACTION * PlantParameters().max_force


#: How the controller forms dF_cmd/dt (SPEC §10); the road is not measured.
FCMD_DERIVATIVE_OPTIONS = {
    0: "difference",  # backward difference of F_cmd over the last communication step
    1: "zero",  # dF_cmd/dt taken as 0 (plain tracking of F_cmd)
}
DEFAULT_FCMD_DERIVATIVE = 0
#: How the sampled inner loop compensates the held step (docs/options.md): 0 the law at
#: the sampling instant (a first-order lag of the hold), 1 the actuator's velocity term
#: alpha A_p^2 z2 with z2 predicted at the step's midpoint from its last change, 2 also the
#: valve's pressure drop at the force predicted so.
HOLD_COMPENSATION_OPTIONS = {0: "sample", 1: "midpoint z2", 2: "midpoint z2 and F"}
#: Default 2: the peaks' error against a 1e-5 s run drops 5-20 fold below saturation
#: (paper-C2fs at 5 cm and 1e-4 s: force +0.46 % -> +0.011 % with 1) and, with 2, also
#: in stop contact with the actuator saturated (paper-C3fs 11 cm under step control:
#: -1.37 % with 1, -0.17 % with 2; docs/cosim.md).
DEFAULT_HOLD_COMPENSATION = 2

#: What the controller's outputs read when a host asks for them after a step and before
#: it has set new inputs (a Jacobi master: fmpy's SSP simulator, libcosim, ecos, the
#: container FMU; ours always sets the inputs first and is unaffected): 0 the states
#: z1..z4 extrapolated to the output time from their last two steps (the force F as
#: held), 1 the held inputs as they are (then dF_cmd/dt reads zero and the loop carries
#: one step of delay).
HELD_INPUTS_OPTIONS = {0: "extrapolate", 1: "hold"}
#: Default 0: close to the output a Gauss-Seidel master would give: the full car's corners
#: under fmpy's SSP simulator at 5e-5 s, peak body acceleration within 0.22 % of our
#: master with 0, up to -6.1 % with 1 (docs/elsewhere.md, "The full car's SSP").
DEFAULT_HELD_INPUTS = 0

#: Largest number of fuzzy rules the controller FMU accepts.
MAX_RULES = 8

#: Nondimensionalising scales of the performance outputs (SPEC §6).
ACC_SCALE = 10.0  # m/s^2
TRAVEL_SCALE = 0.08  # m
FORCE_SCALE = 13000.0  # N

#: ISO 8608:2016 road classes (SPEC §11): displacement PSD Gd(n) = Gd(n0) (n / n0)^-w.
#: Used by the road profiles (cosim/roads.py) and by the road-velocity synthesis
#: (synthesis/disturbance.py), which may not import cosim: the figures live here, once.
N0 = 0.1  # cycles/m: reference spatial frequency
WAVINESS = 2.0
#: Geometric-mean Gd(n0) of the ISO 8608 classes [m^3] (bounds at half and double).
ISO8608_CLASSES = {c: 16e-6 * 4**i for i, c in enumerate("ABCDEFGH")}
BAND = (0.011, 2.83)  # cycles/m: the classification band


def plant_field_names() -> tuple[str, ...]:
    return tuple(f.name for f in fields(PlantParameters))
