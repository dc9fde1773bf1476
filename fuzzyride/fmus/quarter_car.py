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
        "A_p", "F_supply", "stiff_rate",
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
        self.A_p = p.A_p
        self.F_supply = p.max_force  # the valve's limit |F| (its pressure drop is 0)
        # d(valve term)/dF = -gamma A_p |u| / (2 A_p sqrt|Ps -+ F/A_p|): its |u|-coefficient
        self.stiff_rate = 0.5 * self.gamma_Ap * self.inv_Ap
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
    stage_forces: tuple[float, float] | None = None,
) -> tuple[float, float, float, float, float]:
    """One classical Runge-Kutta step of length h [s] from time t.

    u and road_extra are held over the step; the built-in bump (amplitude, start,
    duration) is evaluated at the stage times. ``stage_forces`` (Fm, Fe): the actuator
    force at the two midpoint stages and at the end stage instead of RK4's own (the
    returned F is then RK4's, which :func:`stiff_step` replaces).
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
        z1 + h2 * k1[0], z2 + h2 * k1[1], z3 + h2 * k1[2], z4 + h2 * k1[3],
        F + h2 * k1[4] if stage_forces is None else stage_forces[0], u, rm, c,
    )
    k3 = derivatives(
        z1 + h2 * k2[0], z2 + h2 * k2[1], z3 + h2 * k2[2], z4 + h2 * k2[3],
        F + h2 * k2[4] if stage_forces is None else stage_forces[0], u, rm, c,
    )
    k4 = derivatives(
        z1 + h * k3[0], z2 + h * k3[1], z3 + h * k3[2], z4 + h * k3[3],
        F + h * k3[4] if stage_forces is None else stage_forces[1], u, r1, c,
    )
    h6 = h / 6.0
    return (
        z1 + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        z2 + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        z3 + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        z4 + h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
        F + h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
    )


#: Largest h * |dF'/dF| of the valve at which a step is taken by RK4; beyond it the actuator
#: force is stiff (its rate grows as 1/sqrt of the valve's pressure drop, without bound as
#: |F| approaches Ps A_p) and the step is taken by :func:`stiff_step`. RK4 is stable up to
#: 2.79 and as accurate as backward Euler at 2 (both damp the mode by 1/3; docs/model.md).
STIFF_LIMIT = 2.0


def force_stiffness(F: float, u: float, c: PlantConstants) -> float:
    """|dF'/dF| [1/s] of the actuator at force F and held valve input u: beta plus the
    valve term's gamma A_p |u| / (2 A_p sqrt|dp|), infinite where dp = 0."""
    if u == 0.0:
        return c.beta
    root = abs(valve_flow(F, u, c.Ps, c.inv_Ap))  # sqrt|dp|
    return c.beta + (c.stiff_rate * abs(u) / root if root > 0.0 else math.inf)


def implicit_force(F0: float, z2: float, u: float, h: float, c: PlantConstants) -> float:
    """The actuator force after a backward-Euler step of length h [s] of
    F' = -beta F - alpha A_p^2 z2 + gamma A_p N(F, u) u with z2 and u held: the root of a
    quadratic in w = sgn(dp) sqrt|dp| (unique: the residual is monotone in w), so stable
    and exact in its limit for any h * stiffness."""
    b = 1.0 + h * c.beta
    rest = F0 - h * c.alpha_Ap2 * z2
    if u == 0.0:
        return rest / b
    sigma = 1.0 if u > 0.0 else -1.0
    # sigma F1 = A_p (Ps - w|w|):  Aq w|w| + B w + C = 0
    Aq = c.A_p * b
    B = h * c.gamma_Ap * (u if u > 0.0 else -u)
    C = sigma * rest - Aq * c.Ps
    w = -2.0 * C / (B + math.sqrt(B * B + 4.0 * Aq * (C if C >= 0.0 else -C)))
    return sigma * c.A_p * (c.Ps - w * (w if w >= 0.0 else -w))


def _transient_moments(s0: float) -> tuple[float, float]:
    """Moments (integral of phi, of (1 - tau) phi over tau in [0, 1]) of the force's path
    phi = (g - g(1)) / (1 - g(1)), g = max(0, 1 - s0 tau)^2, from 1 at a step's start to
    0 at its end: the pressure drop of a valve opened towards (or beyond) its supply limit
    has sqrt|dp| falling linearly, at the rate that s0 = h * (valve stiffness at the
    start) sets, and reaches 0 at tau = 1 / s0."""
    if s0 < 1e-6:  # the limit: a straight line
        return 0.5, 1.0 / 3.0
    if s0 > 1e12:  # there at once
        return 0.0, 0.0
    a = 1.0 if s0 <= 1.0 else 1.0 / s0
    g1 = (1.0 - s0) ** 2 if s0 < 1.0 else 0.0
    G0 = (1.0 - (1.0 - s0 * a) ** 3) / (3.0 * s0)
    G1 = (a - (2.0 * s0 + 1.0) * a * a / 2.0 + (s0 * s0 + 2.0 * s0) * a ** 3 / 3.0
          - s0 * s0 * a ** 4 / 4.0)
    w = 1.0 - g1
    return (G0 - g1) / w, (G1 - 0.5 * g1) / w


def stiff_step(
    x: tuple[float, float, float, float, float],
    t: float,
    h: float,
    u: float,
    road_extra: float,
    bump: tuple[float, float, float],
    c: PlantConstants,
) -> tuple[float, float, float, float, float]:
    """One step of length h [s] with the actuator force stiff: F by backward Euler
    (:func:`implicit_force`, z2 at the step's midpoint predicted by Euler), the four
    mechanical states by RK4 with F at its stages chosen so that RK4's quadrature of the
    force - h/6 (f0 + 4 fm + f1) for the rates, h^2/6 (f0 + 2 fm) for the travels - is
    exact for the force's path from F0 to F1 (:func:`_transient_moments`): F moves most
    of the way within a fraction of the step, which a stage at the midpoint cannot see."""
    z2, F = x[1], x[4]
    z2_rate = derivatives(*x, u, road_extra + bump_road(t, *bump), c)[1]
    F1 = implicit_force(F, z2 + 0.5 * h * z2_rate, u, h, c)
    I0, I1 = _transient_moments(h * (force_stiffness(F, u, c) - c.beta))
    fm = 0.5 * (6.0 * I1 - 1.0)  # stage values of phi: 1 at the start, fm, fe
    fe = 6.0 * I0 - 1.0 - 4.0 * fm
    y = rk4_step(x, t, h, u, road_extra, bump, c, (F1 + (F - F1) * fm, F1 + (F - F1) * fe))
    return y[0], y[1], y[2], y[3], F1


def step(
    x: tuple[float, float, float, float, float],
    t: float,
    h: float,
    u: float,
    road_extra: float,
    bump: tuple[float, float, float],
    c: PlantConstants,
) -> tuple[float, float, float, float, float]:
    """One step of length h [s]: RK4 (:func:`rk4_step`) unless the actuator force is stiff
    over it - h times its stiffness (:func:`force_stiffness`) beyond STIFF_LIMIT at the
    start or at RK4's end, or RK4 carrying F across the valve's supply limit - then
    :func:`stiff_step`."""
    if u > 0.0:
        sigma, au = 1.0, u
    elif u < 0.0:
        sigma, au = -1.0, -u
    else:
        return rk4_step(x, t, h, u, road_extra, bump, c)
    if c.passive:
        return rk4_step(x, t, h, u, road_extra, bump, c)
    # h * stiffness <= STIFF_LIMIT  <=>  |sigma F - Ps A_p| >= band (no sqrt on the way)
    k = c.stiff_rate * au * h / (STIFF_LIMIT - c.beta * h)
    band = k * k * c.A_p
    lo, hi = c.F_supply - band, c.F_supply + band
    F0 = sigma * x[4]
    if F0 <= lo or F0 >= hi:
        y = rk4_step(x, t, h, u, road_extra, bump, c)
        F1 = sigma * y[4]
        if (F0 <= lo and F1 <= lo) or (F0 >= hi and F1 >= hi):
            return y
    return stiff_step(x, t, h, u, road_extra, bump, c)


#: Default longest RK4 substep [s] (the plant FMU's ``max_substep``). The plant's fastest
#: mode is the actuator held closed (a spring of alpha A_p^2 = 5.07e6 N/m on the reduced
#: mass: 320 rad/s; the bump stop's is 290 rad/s): h omega = 0.16 at 5e-4 s, an RK4 error
#: of (h omega)^5 / 120 = 9e-7 per step. Under step control the tail of a run takes
#: steps up to 7.9e-4 s (the controller's hints, 1 / lambda_t); 1e-4 s made those up to 8
#: substeps each, 12 % of a GA evaluation's time (30 candidates, side by side), for GA
#: costs that move by 4e-5 at most. The fixed 5e-5 s step is one substep with either.
MAX_SUBSTEP = 5e-4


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
    """Advance the state over a communication step h [s] in equal substeps no longer
    than ``max_substep`` [s], each taken by :func:`step`."""
    n = substeps(h, max_substep)
    dt = h / n
    for i in range(n):
        x = step(x, t + i * dt, dt, u, road_extra, bump, c)
    return x


def check_state(x: tuple[float, ...]) -> bool:
    """True if all states are finite."""
    return all(math.isfinite(v) for v in x)
