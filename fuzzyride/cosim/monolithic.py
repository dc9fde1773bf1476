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

from fuzzyride.fmus.interface import DEFAULT_STOP_TIME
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
    stop_time: float = DEFAULT_STOP_TIME,
    sample_step: float = 1e-4,
    rtol: float = 1e-9,
    atol_scale: float = 1e-9,
    method: str = "LSODA",
    f_cmd: bool = True,
) -> MonolithicResult:
    """Integrate the closed loop (``design`` None: passive, F = 0) for a bump of
    ``amplitude`` [m]; sample every ``sample_step`` [s]. Tolerances: ``rtol`` and an
    absolute tolerance of ``atol_scale`` times each state's natural scale. ``f_cmd``
    False skips recomputing F_cmd at the samples (NaN then; the peaks do not need it)."""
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
        tau = design.envelope_tau
        use_dfcmd = design.fcmd_derivative == "difference"

    # envelope: holding and decaying (True; so at rest) or tracking |z1| (False)
    mode = {"hold": True}

    def schedule(z, env):
        """h and dh/dt: |z1|, or its peak-hold envelope decaying with tau. The envelope
        tracks |z1| until |z1| falls faster than the decay (event), then holds env,
        env' = -env/tau, until |z1| reaches it again (event)."""
        a = abs(z[0])
        da = math.copysign(1.0, z[0]) * z[1] if z[0] != 0.0 else 0.0
        if tau <= 0.0:
            return a, da, 0.0
        if mode["hold"]:
            return env, -env / tau, -env / tau
        return a, da, da

    def controller(t, z, F, zc, env):
        h, dh, denv = schedule(z, env)
        eta, deta = _eta_and_slope(h, design.c, design.d)
        Kz = K @ z
        F_cmd = float(np.dot(eta, Kz))
        r, _ = road(t)
        fs = stop(z[0], z[1])
        zdot = A @ z + B1 * r + B2 * (F - fs)
        dF_cmd = float(np.dot(eta, K @ zdot) + np.dot(deta, Kz) * dh) if use_dfcmd else 0.0
        sF = min(max(F, -F1), F1)
        dzc = -lc * zc - kc * lc * (F - sF)
        nu = aAp2 * z[1] + (p.beta - lt) * sF + lt * (F_cmd + zc) + dF_cmd + dzc
        if nu == 0.0:
            return 0.0, dzc, denv
        return nu / (gAp * math.sqrt(p.Ps - math.copysign(1.0, nu) * sF / Ap)), dzc, denv

    def rhs(t, x):
        z, F = x[:4], x[4]
        r, _ = road(t)
        fs = stop(z[0], z[1])
        dz = A @ z + B1 * r + B2 * (F - fs)
        if design is None:
            return np.concatenate([dz, [0.0, 0.0, 0.0]])
        u, dzc, denv = controller(t, z, F, x[5], x[6])
        dp = p.Ps - math.copysign(1.0, u) * F / Ap if u != 0.0 else p.Ps
        N = math.copysign(math.sqrt(abs(dp)), dp)
        dF = -p.beta * F - aAp2 * z[1] + gAp * N * u
        return np.concatenate([dz, [dF, dzc, denv]])

    n = int(round(stop_time / sample_step))
    t_eval = sample_step * np.arange(n + 1)
    scale = np.array([0.01, 0.1, 0.01, 0.1, 1000.0, 1000.0, 0.01]) * max(amplitude / 0.05, 1e-3)
    # integrate piecewise so the solver never steps across the bump's corners
    edges = sorted({0.0, bump.start, bump.start + bump.duration, stop_time})
    edges = [e for e in edges if 0.0 <= e <= stop_time]
    x0 = np.zeros(7)
    ts, xs = [], []
    enveloped = design is not None and tau > 0.0

    # the offsets keep a state at rest (both functions exactly 0) from counting as a switch
    def to_hold(t, x):  # |z1| starts falling faster than the envelope decays
        a = abs(x[0])
        da = math.copysign(1.0, x[0]) * x[1] if x[0] != 0.0 else 0.0
        return da + a / tau + 1e-12

    def to_track(t, x):  # |z1| reaches the decaying envelope again
        return abs(x[0]) - x[6] - 1e-12

    switches = 0

    to_hold.terminal, to_hold.direction = True, -1
    to_track.terminal, to_track.direction = True, 1
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        last = b >= stop_time
        t0 = a
        while True:
            te = t_eval[(t_eval >= t0) & (t_eval < b)]
            te = np.append(te, b)  # b itself closes the segment and starts the next one
            events = ([to_track] if mode["hold"] else [to_hold]) if enveloped else None
            sol = solve_ivp(rhs, (t0, b), x0, method=method, t_eval=te, rtol=rtol,
                            atol=atol_scale * scale, events=events)
            if not sol.success:
                raise ArithmeticError(
                    f"monolithic reference failed at t={sol.t[-1]}: {sol.message}")
            hit = sol.status == 1  # an envelope event ended the solve before b
            keep = slice(None) if (last and not hit) else slice(None, -1)
            if hit:
                keep = slice(None)  # t_eval points before the event are all valid
            ts.append(sol.t[keep])
            xs.append(sol.y.T[keep])
            if not hit:
                x0 = sol.y[:, -1]
                break
            t0 = float(sol.t_events[0][0])
            x0 = sol.y_events[0][0].copy()
            x0[6] = abs(x0[0])  # the envelope equals |z1| at either switch
            mode["hold"] = not mode["hold"]
            switches += 1
            if switches > 100_000:
                raise ArithmeticError("monolithic reference: the envelope keeps switching")
            if t0 >= b:
                break
    t = np.concatenate(ts)
    x = np.concatenate(xs)
    z, F, env = x[:, :4], x[:, 4], x[:, 6]
    fs = np.array([stop(a, b) for a, b in zip(z[:, 0], z[:, 1], strict=True)])
    acc = z @ C_acc + D_acc * (F - fs)
    if design is None:
        F_cmd = np.zeros_like(F)
    elif not f_cmd:
        F_cmd = np.full_like(F, np.nan)
    else:
        h = np.maximum(np.abs(z[:, 0]), env) if tau > 0.0 else np.abs(z[:, 0])
        F_cmd = np.array([
            float(np.dot(normalized_memberships(hi, design.c, design.d), K @ zi))
            for hi, zi in zip(h, z, strict=True)
        ])
    return MonolithicResult(time=t, z=z, F=F, body_acc=acc, F_cmd=F_cmd)
