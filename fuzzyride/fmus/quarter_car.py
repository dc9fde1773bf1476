"""Quarter-car dynamics with hydraulic actuator and bump stop, as plain functions.

States x = (z1, z2, z3, z4, F): suspension travel [m], travel rate [m/s], wheel
displacement [m], wheel velocity [m/s], actuator force [N]. Inputs: servo-valve input
u (held over a communication step) and road displacement r [m].

Bump stop (docs/model.md): beyond |z1| = z1_max a one-sided spring-damper of stiffness
``stop_stiffness`` and damping ``stop_damping`` pushes body and wheel apart again. It
only pushes (never pulls), and it is inactive while |z1| < z1_max, so every response
that does not reach the limit is the one of SPEC §1 exactly.

Standard library only: this module runs inside the plant FMU.
"""

from __future__ import annotations

import math

from .parameters import PlantParameters, bump_road


class PlantConstants:
    """Precomputed constants of the right-hand side, built once per initialisation."""

    __slots__ = (
        "Ka", "Ca", "Kt", "inv_Mb", "inv_Mw", "zmax", "ks", "cs",
        "alpha_Ap2", "beta", "gamma_Ap", "Ps", "inv_Ap", "passive", "static_load", "ft_min",
    )

    def __init__(self, p: PlantParameters, passive: bool, lift_off: bool = False):
        self.Ka = p.Ka
        self.Ca = p.Ca
        self.Kt = p.Kt
        self.inv_Mb = 1.0 / p.Mb
        self.inv_Mw = 1.0 / p.Mw
        self.zmax = p.z1_max
        self.ks = p.stop_stiffness
        self.cs = p.stop_damping
        self.alpha_Ap2 = p.alpha * p.A_p * p.A_p
        self.beta = p.beta
        self.gamma_Ap = p.gamma * p.A_p
        self.Ps = p.Ps
        self.inv_Ap = 1.0 / p.A_p
        self.passive = passive
        self.static_load = p.static_tire_load  # (Mb + Mw) g [N]
        # the least dynamic tire load: minus the static load when the tire can leave the
        # ground (it cannot pull), unbounded for the paper's linear tire
        self.ft_min = -self.static_load if lift_off else -math.inf


def stop_force(z1: float, z2: float, zmax: float, ks: float, cs: float) -> float:
    """Force of the bump stop [N], positive when it pushes the travel back towards 0 from
    above (z1 > zmax), negative from below. Zero inside the rattle space."""
    if z1 > zmax:
        f = ks * (z1 - zmax) + cs * z2
        return f if f > 0.0 else 0.0
    if z1 < -zmax:
        f = ks * (z1 + zmax) + cs * z2
        return f if f < 0.0 else 0.0
    return 0.0


def valve_flow(F: float, u: float, Ps: float, inv_Ap: float) -> float:
    """N(F, u) = sgn(Ps - sgn(u) F/A_p) sqrt(|Ps - sgn(u) F/A_p|) [Pa^(1/2)]."""
    if u > 0.0:
        dp = Ps - F * inv_Ap
    elif u < 0.0:
        dp = Ps + F * inv_Ap
    else:
        dp = Ps
    return math.sqrt(dp) if dp >= 0.0 else -math.sqrt(-dp)


def tire_force(z3: float, r: float, c: PlantConstants) -> float:
    """Dynamic tire load Kt (r - z3) [N]: positive when the tire is compressed beyond its
    static deflection (more load on the ground), never below ``c.ft_min`` (minus the
    static load with the lift-off tire: the wheel is then off the ground)."""
    ft = c.Kt * (r - z3)
    return ft if ft > c.ft_min else c.ft_min


def body_acceleration(z1: float, z2: float, F: float, c: PlantConstants,
                      fs: float | None = None) -> float:
    """Body acceleration x_b'' [m/s^2] = (-Ka z1 - Ca z2 + F - F_stop) / Mb (``fs``: the
    stop force F_stop if already known)."""
    if fs is None:
        fs = stop_force(z1, z2, c.zmax, c.ks, c.cs)
    return (-c.Ka * z1 - c.Ca * z2 + F - fs) * c.inv_Mb


def derivatives(
    z1: float, z2: float, z3: float, z4: float, F: float, u: float, r: float, c: PlantConstants
) -> tuple[float, float, float, float, float]:
    """Time derivatives of the five states for valve input u and road r."""
    zmax = c.zmax  # (range tested here too: it spares the call in the usual case)
    fs = stop_force(z1, z2, zmax, c.ks, c.cs) if z1 > zmax or z1 < -zmax else 0.0
    f_susp = -c.Ka * z1 - c.Ca * z2 + F - fs  # force on the body, reaction on the wheel
    acc_b = f_susp * c.inv_Mb
    ft = c.Kt * (r - z3)  # the dynamic tire load (tire_force, inlined)
    if ft < c.ft_min:
        ft = c.ft_min
    acc_w = (-f_susp + ft) * c.inv_Mw
    if c.passive:
        dF = 0.0
    else:
        dF = -c.beta * F - c.alpha_Ap2 * z2 + c.gamma_Ap * valve_flow(F, u, c.Ps, c.inv_Ap) * u
    return z2, acc_b - acc_w, z4, acc_w, dF


def rk4_step(
    x: tuple[float, float, float, float, float],
    t: float,
    h: float,
    u: float,
    road_extra: float,
    bump: tuple[float, float, float],
    c: PlantConstants,
) -> tuple[float, float, float, float, float]:
    """One classical Runge-Kutta step of length h [s] from time t.

    u and road_extra are held over the step; the built-in bump (amplitude, start,
    duration) is evaluated at the stage times.
    """
    a, t0, T = bump
    z1, z2, z3, z4, F = x
    if t - t0 > T or (t + h) - t0 < 0.0:  # the whole step off the bump: bump_road is 0
        r0 = rm = r1 = road_extra + 0.0
    else:
        r0 = road_extra + bump_road(t, a, t0, T)
        rm = road_extra + bump_road(t + 0.5 * h, a, t0, T)
        r1 = road_extra + bump_road(t + h, a, t0, T)
    h2 = 0.5 * h
    k1 = derivatives(z1, z2, z3, z4, F, u, r0, c)
    k2 = derivatives(
        z1 + h2 * k1[0], z2 + h2 * k1[1], z3 + h2 * k1[2], z4 + h2 * k1[3], F + h2 * k1[4],
        u, rm, c,
    )
    k3 = derivatives(
        z1 + h2 * k2[0], z2 + h2 * k2[1], z3 + h2 * k2[2], z4 + h2 * k2[3], F + h2 * k2[4],
        u, rm, c,
    )
    k4 = derivatives(
        z1 + h * k3[0], z2 + h * k3[1], z3 + h * k3[2], z4 + h * k3[3], F + h * k3[4], u, r1, c
    )
    h6 = h / 6.0
    return (
        z1 + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        z2 + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        z3 + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        z4 + h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
        F + h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
    )


def substeps(h: float, max_substep: float) -> int:
    """Number of equal RK4 substeps no longer than ``max_substep`` in a step h [s]."""
    return max(1, math.ceil(h / max_substep - 1e-9))


def integrate(
    x: tuple[float, float, float, float, float],
    t: float,
    h: float,
    u: float,
    road_extra: float,
    bump: tuple[float, float, float],
    c: PlantConstants,
    max_substep: float,
) -> tuple[float, float, float, float, float]:
    """Advance the state over a communication step h [s] with RK4 substeps no longer
    than ``max_substep`` [s]."""
    n = substeps(h, max_substep)
    dt = h / n
    for i in range(n):
        x = rk4_step(x, t + i * dt, dt, u, road_extra, bump, c)
    return x


def check_state(x: tuple[float, ...]) -> bool:
    """True if all states are finite."""
    return all(math.isfinite(v) for v in x)
