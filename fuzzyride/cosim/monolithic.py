"""Monolithic reference: the same closed loop as one ODE, integrated by scipy.

This is what a Python user would write without FMUs, and the independent reference the
tests compare the co-simulation against. It is written from SPEC.md directly, in matrix
form (A, B1, B2 of the linear model) with the controller in continuous time: u(t) is
evaluated from the state at every instant and dF_cmd/dt is the exact time derivative
of F_cmd along the trajectory (the co-simulated controller samples at the communication
points and forms dF_cmd/dt by a backward difference). It shares only the parameter
values and the membership functions with the FMUs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from fuzzyride.fmus.membership import normalized_memberships
from fuzzyride.fmus.parameters import PlantParameters, RoadBump
from fuzzyride.synthesis.design import Design
from fuzzyride.synthesis.linear_model import linear_model


def _dsmooth(h: float, q: float, s: float) -> float:
    """d/dh of the 7th-order smoothstep: 140 x^3 (1 - x)^3 / (s - q) on (q, s)."""
    if h <= q or h >= s:
        return 0.0
    x = (h - q) / (s - q)
    return 140.0 * x**3 * (1.0 - x) ** 3 / (s - q)


def _smooth(h: float, q: float, s: float) -> float:
    if h <= q:
        return 0.0
    if h >= s:
        return 1.0
    x = (h - q) / (s - q)
    return x**4 * (35.0 - 84.0 * x + 70.0 * x**2 - 20.0 * x**3)


def _eta_and_slope(h: float, c, d) -> tuple[list[float], list[float]]:
    """Memberships and their derivatives with respect to h (independent of the FMU code
    for the slope; the values are cross-checked against fuzzyride.fmus.membership)."""
    m = len(c) + 1
    if m == 1:
        return [1.0], [0.0]
    p = [_smooth(h, c[i], d[i]) for i in range(m - 1)]
    dp = [_dsmooth(h, c[i], d[i]) for i in range(m - 1)]
    mu = [1.0 - p[0]]
    dmu = [-dp[0]]
    for i in range(1, m - 1):
        mu.append(p[i - 1] * (1.0 - p[i]))
        dmu.append(dp[i - 1] * (1.0 - p[i]) - p[i - 1] * dp[i])
    mu.append(p[-1])
    dmu.append(dp[-1])
    # with d_i <= c_(i+1) the memberships already sum to one, so eta = mu
    return mu, dmu


@dataclass(frozen=True)
class MonolithicResult:
    """Samples of the reference solution at ``time`` [s]: states, body acceleration."""

    time: np.ndarray
    z: np.ndarray  # (n, 4) z1..z4
    F: np.ndarray
    body_acc: np.ndarray
    F_cmd: np.ndarray

    @property
    def peak_body_acc(self) -> float:
        return float(np.max(np.abs(self.body_acc)))

    @property
    def peak_travel(self) -> float:
        return float(np.max(np.abs(self.z[:, 0])))

    @property
    def peak_force(self) -> float:
        return float(np.max(np.abs(self.F)))


def simulate_monolithic(
    design: Design | None,
    amplitude: float,
    *,
    plant: PlantParameters | None = None,
    stop_time: float = 1.5,
    sample_step: float = 1e-4,
    rtol: float = 1e-9,
    atol_scale: float = 1e-9,
    method: str = "LSODA",
) -> MonolithicResult:
    """Integrate the closed loop (``design`` None: passive, F = 0) for a bump of
    ``amplitude`` [m]; sample every ``sample_step`` [s]. Tolerances: ``rtol`` and an
    absolute tolerance of ``atol_scale`` times each state's natural scale."""
    p = plant or PlantParameters()
    lm = linear_model(p)
    A, B1, B2 = lm.A, lm.B1[:, 0], lm.B2[:, 0]
    C_acc, D_acc = lm.C_acc[0], lm.D_acc[0, 0]
    bump = RoadBump(amplitude=amplitude)
    w = 2.0 * math.pi / bump.duration
    Ap = p.A_p
    aAp2, gAp = p.alpha * Ap * Ap, p.gamma * Ap

    def road(t):
        x = t - bump.start
        if x < 0.0 or x > bump.duration:
            return 0.0, 0.0
        return 0.5 * amplitude * (1.0 - math.cos(w * x)), 0.5 * amplitude * w * math.sin(w * x)

    def stop(z1, z2):
        zm, ks, cs = p.z1_max, p.stop_stiffness, p.stop_damping
        if z1 > zm:
            return max(0.0, ks * (z1 - zm) + cs * z2)
        if z1 < -zm:
            return min(0.0, ks * (z1 + zm) + cs * z2)
        return 0.0

    if design is not None:
        K = np.array(design.gains, dtype=float)
        il = design.inner
        F1, lt, lc, kc = il.F1, il.lam_t, il.lam_c, il.k_c
        if design.envelope_tau != 0.0:
            raise ValueError("the monolithic reference schedules on h = |z1| only")
        use_dfcmd = design.fcmd_derivative == "difference"

    def controller(t, z, F, zc):
        eta, deta = _eta_and_slope(abs(z[0]), design.c, design.d)
        Kz = K @ z
        F_cmd = float(np.dot(eta, Kz))
        r, _ = road(t)
        fs = stop(z[0], z[1])
        zdot = A @ z + B1 * r + B2 * (F - fs)
        dh = math.copysign(1.0, z[0]) * z[1] if z[0] != 0.0 else 0.0
        dF_cmd = float(np.dot(eta, K @ zdot) + np.dot(deta, Kz) * dh) if use_dfcmd else 0.0
        sF = min(max(F, -F1), F1)
        dzc = -lc * zc - kc * lc * (F - sF)
        nu = aAp2 * z[1] + (p.beta - lt) * sF + lt * (F_cmd + zc) + dF_cmd + dzc
        if nu == 0.0:
            return 0.0, dzc, F_cmd
        return nu / (gAp * math.sqrt(p.Ps - math.copysign(1.0, nu) * sF / Ap)), dzc, F_cmd

    def rhs(t, x):
        z, F = x[:4], x[4]
        r, _ = road(t)
        fs = stop(z[0], z[1])
        dz = A @ z + B1 * r + B2 * (F - fs)
        if design is None:
            return np.concatenate([dz, [0.0, 0.0]])
        u, dzc, _ = controller(t, z, F, x[5])
        dp = p.Ps - math.copysign(1.0, u) * F / Ap if u != 0.0 else p.Ps
        N = math.copysign(math.sqrt(abs(dp)), dp)
        dF = -p.beta * F - aAp2 * z[1] + gAp * N * u
        return np.concatenate([dz, [dF, dzc]])

    n = int(round(stop_time / sample_step))
    t_eval = sample_step * np.arange(n + 1)
    scale = np.array([0.01, 0.1, 0.01, 0.1, 1000.0, 1000.0]) * max(amplitude / 0.05, 1e-3)
    # integrate piecewise so the solver never steps across the bump's corners
    edges = sorted({0.0, bump.start, bump.start + bump.duration, stop_time})
    edges = [e for e in edges if 0.0 <= e <= stop_time]
    x0 = np.zeros(6)
    ts, xs = [], []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        last = b >= stop_time
        te = t_eval[(t_eval >= a) & (t_eval < b)]
        te = np.append(te, b)  # b itself closes the segment and starts the next one
        sol = solve_ivp(rhs, (a, b), x0, method=method, t_eval=te, rtol=rtol,
                        atol=atol_scale * scale)
        if not sol.success:
            raise ArithmeticError(f"monolithic reference failed at t={sol.t[-1]}: {sol.message}")
        keep = slice(None) if last else slice(None, -1)
        ts.append(sol.t[keep])
        xs.append(sol.y.T[keep])
        x0 = sol.y[:, -1]
    t = np.concatenate(ts)
    x = np.concatenate(xs)
    z, F = x[:, :4], x[:, 4]
    fs = np.array([stop(a, b) for a, b in zip(z[:, 0], z[:, 1], strict=True)])
    acc = z @ C_acc + D_acc * (F - fs)
    if design is None:
        F_cmd = np.zeros_like(F)
    else:
        F_cmd = np.array([
            float(np.dot(normalized_memberships(abs(zi[0]), design.c, design.d), K @ zi))
            for zi in z
        ])
    return MonolithicResult(time=t, z=z, F=F, body_acc=acc, F_cmd=F_cmd)
