"""Monolithic reference of the full car: body, four corners and four controllers as one
ODE, integrated by scipy (the independent check of the vehicle plant, as
cosim/monolithic.py is for the quarter car).

Written from SPEC §12 directly in matrix form, not with fuzzyride.fmus.vehicle: the body's
generalized coordinates q = (z, theta, phi) with the mass matrix M = diag(m, Iyy, Ixx),
the corner geometry G (row i = (1, x_i, y_i): the body's height at corner i is G q),
corner forces f = -Ka z1 - Ca z2 + F - s + B z1 (B: the anti-roll bars), M q'' = G^T f,
Mw xw'' = -f + Kt (r - xw). Signs as in fuzzyride.fmus.vehicle: theta nose up, phi left
side up. Each corner's controller is the continuous-time law of cosim/monolithic.py (u
from the state at every instant, dF_cmd/dt the exact derivative along the trajectory,
the peak-hold envelope by events), one design on the front axle and one on the rear.
Shared with the plant: the parameter values and the bumps' timing
(:func:`fuzzyride.fmus.vehicle.corner_bumps`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from fuzzyride.cosim.monolithic import _eta_and_slope
from fuzzyride.fmus.interface import DEFAULT_STOP_TIME
from fuzzyride.fmus.membership import normalized_memberships
from fuzzyride.fmus.parameters import GRAVITY
from fuzzyride.fmus.vehicle import CORNERS, VehicleParameters
from fuzzyride.synthesis.design import Design

Bumps = tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class MonolithicVehicleResult:
    """Samples at ``time`` [s]: ``body`` (n, 3) heave [m], pitch, roll [rad];
    ``body_acc`` (n, 3) their accelerations; per corner (CORNERS order) ``z`` (n, 4, 4)
    z1..z4, ``F`` (n, 4) [N], ``corner_acc`` (n, 4) the body's vertical acceleration at
    the corner [m/s^2], ``tire_force`` (n, 4) the dynamic tire load [N], ``F_cmd`` (n,
    4); ``seat_acc`` (n,) [m/s^2]."""

    time: np.ndarray
    body: np.ndarray
    body_acc: np.ndarray
    z: np.ndarray
    F: np.ndarray
    corner_acc: np.ndarray
    tire_force: np.ndarray
    F_cmd: np.ndarray
    seat_acc: np.ndarray

    def peaks(self) -> dict[str, float]:
        """Peak magnitudes by the vehicle plant's output names (``body_acc_fl``,
        ``z1_fl``, ``F_fl``, ..., ``heave_acc``, ``pitch_acc``, ``roll_acc``,
        ``seat_acc``)."""
        out = {}
        for i, k in enumerate(CORNERS):
            out[f"body_acc_{k}"] = float(np.max(np.abs(self.corner_acc[:, i])))
            out[f"z1_{k}"] = float(np.max(np.abs(self.z[:, i, 0])))
            out[f"F_{k}"] = float(np.max(np.abs(self.F[:, i])))
            out[f"tire_force_{k}"] = float(np.max(np.abs(self.tire_force[:, i])))
        for j, name in enumerate(("heave_acc", "pitch_acc", "roll_acc")):
            out[name] = float(np.max(np.abs(self.body_acc[:, j])))
        out["seat_acc"] = float(np.max(np.abs(self.seat_acc)))
        return out


class _Car:
    """The car's matrices and its mechanics, for one state or for arrays of samples."""

    def __init__(self, vp: VehicleParameters, lift_off: bool):
        p = vp.corner
        hf, hr = vp.track_front / 2.0, vp.track_rear / 2.0
        self.G = np.array([[1.0, vp.a, hf], [1.0, vp.a, -hf], [1.0, -vp.b, hr],
                           [1.0, -vp.b, -hr]])
        self.M_inv = np.diag([1.0 / vp.mass, 1.0 / vp.Iyy, 1.0 / vp.Ixx])
        kf, kr = vp.anti_roll_front / vp.track_front**2, vp.anti_roll_rear / vp.track_rear**2
        self.B = -np.array([[kf, -kf, 0, 0], [-kf, kf, 0, 0], [0, 0, kr, -kr],
                            [0, 0, -kr, kr]])
        self.p = p
        L = vp.a + vp.b
        sprung = np.array([vp.b, vp.b, vp.a, vp.a]) * vp.mass / (2.0 * L)
        self.static = (sprung + p.Mw) * GRAVITY
        self.ft_min = -self.static if lift_off else np.full(4, -np.inf)
        self.seat = np.array([1.0, vp.seat_x, vp.seat_y])

    def stop(self, z1, z2):
        p = self.p
        up = np.maximum(0.0, p.stop_stiffness * (z1 - p.z1_max) + p.stop_damping * z2)
        down = np.minimum(0.0, p.stop_stiffness * (z1 + p.z1_max) + p.stop_damping * z2)
        return np.where(z1 > p.z1_max, up, np.where(z1 < -p.z1_max, down, 0.0))

    def mechanics(self, qb, vb, xw, vw, F, r):
        """Travels z1, z2, body accelerations (z'', theta'', phi''), wheel accelerations,
        tire loads; arrays of shape (..., 3) and (..., 4)."""
        p = self.p
        z1 = qb @ self.G.T - xw
        z2 = vb @ self.G.T - vw
        f = -p.Ka * z1 - p.Ca * z2 + F - self.stop(z1, z2) + z1 @ self.B.T
        acc_b = (f @ self.G) @ self.M_inv.T
        ft = np.maximum(p.Kt * (r - xw), self.ft_min)
        acc_w = (-f + ft) / p.Mw
        return z1, z2, acc_b, acc_w, ft


def _road(bumps: Bumps, road_in=None):
    """Per corner road displacement [m] at t of the (1 - cos) bumps, plus ``road_in``'s
    (an object whose ``at(t)`` gives the four corners' roads, fuzzyride.cosim.tracks.CarRoad)."""
    def road(t: float) -> np.ndarray:
        r = np.zeros(4) if road_in is None else road_in.at(t)[0]
        for i, (a, t0, T) in enumerate(bumps):
            x = t - t0
            if a != 0.0 and 0.0 <= x <= T:
                r[i] = 0.5 * a * (1.0 - math.cos(2.0 * math.pi * x / T))
        return r
    return road


class _Controller:
    """One corner's continuous-time controller (the law of cosim/monolithic.py)."""

    def __init__(self, design: Design, car: _Car):
        if design.gains is None:
            raise ValueError(f"design {design.name!r} has no gains: synthesize it first")
        p = car.p
        self.K = np.array(design.gains, dtype=float)
        self.c, self.d = design.c, design.d
        il = design.inner
        self.F1, self.lt, self.lc, self.kc = il.F1, il.lam_t, il.lam_c, il.k_c
        self.tau = design.envelope_tau
        self.use_dfcmd = design.fcmd_derivative == "difference"
        self.aAp2, self.gAp = p.alpha * p.A_p**2, p.gamma * p.A_p
        self.beta, self.Ps, self.Ap = p.beta, p.Ps, p.A_p

    def schedule(self, z1, z2, env, hold):
        """h, dh/dt and the envelope's rate (as cosim/monolithic.py)."""
        a = abs(z1)
        da = math.copysign(1.0, z1) * z2 if z1 != 0.0 else 0.0
        if self.tau <= 0.0:
            return a, da, 0.0
        if hold:
            return env, -env / self.tau, -env / self.tau
        return a, da, da

    def rates(self, zl, zl_dot, F, zc, env, hold):
        """(dF/dt, dzc/dt, denv/dt) for the corner state zl = (z1, z2, z3, z4), its rate
        and the actuator force F [N]."""
        h, dh, denv = self.schedule(zl[0], zl[1], env, hold)
        eta, deta = _eta_and_slope(h, self.c, self.d)
        Kz = self.K @ zl
        F_cmd = float(np.dot(eta, Kz))
        dF_cmd = (float(np.dot(eta, self.K @ zl_dot) + np.dot(deta, Kz) * dh)
                  if self.use_dfcmd else 0.0)
        sF = min(max(F, -self.F1), self.F1)
        dzc = -self.lc * zc - self.kc * self.lc * (F - sF)
        nu = self.aAp2 * zl[1] + (self.beta - self.lt) * sF + self.lt * (F_cmd + zc) \
            + dF_cmd + dzc
        u = 0.0 if nu == 0.0 else nu / (
            self.gAp * math.sqrt(self.Ps - math.copysign(1.0, nu) * sF / self.Ap))
        dp = self.Ps - math.copysign(1.0, u) * F / self.Ap if u != 0.0 else self.Ps
        N = math.copysign(math.sqrt(abs(dp)), dp)
        dF = -self.beta * F - self.aAp2 * zl[1] + self.gAp * N * u
        return dF, dzc, denv

    def f_cmd(self, zl, h) -> float:
        return float(np.dot(normalized_memberships(h, self.c, self.d), self.K @ zl))


def simulate_vehicle_monolithic(
    design: Design | None,
    bumps: Bumps,
    *,
    rear_design: Design | None = None,
    vehicle: VehicleParameters | None = None,
    lift_off: bool = False,
    stop_time: float = DEFAULT_STOP_TIME,
    sample_step: float = 1e-4,
    rtol: float = 1e-9,
    atol_scale: float = 1e-9,
    method: str = "LSODA",
    road=None,
) -> MonolithicVehicleResult:
    """Integrate the car (``design`` None: passive, F = 0 at every corner; otherwise
    ``design`` on the front corners and ``rear_design``, default the same, on the rear)
    over the corners' bumps ``bumps`` (per corner (amplitude [m], start [s], duration
    [s]), e.g. fuzzyride.fmus.vehicle.corner_bumps); sample every ``sample_step`` [s].
    Tolerances: ``rtol`` and ``atol_scale`` times each state's natural scale. ``road``: a
    road of the car (fuzzyride.cosim.tracks.CarRoad: ``at(t)``, linear between its
    samples) added to the bumps at every corner, the co-simulation's road input."""
    vp = vehicle or VehicleParameters()
    car = _Car(vp, lift_off)
    road_of = _road(bumps, road)
    ctrl = None
    if design is not None:
        front = _Controller(design, car)
        rear = _Controller(rear_design or design, car)
        ctrl = (front, front, rear, rear)
    enveloped = [ctrl is not None and c.tau > 0.0 for c in (ctrl or (None,) * 4)]
    hold = [True] * 4  # envelope holding and decaying (at rest) or tracking |z1|
    # state: qb 0:3, vb 3:6, xw 6:10, vw 10:14, F 14:18, zc 18:22, env 22:26

    def rhs(t, x):
        qb, vb, xw, vw, F = x[0:3], x[3:6], x[6:10], x[10:14], x[14:18]
        z1, z2, acc_b, acc_w, _ = car.mechanics(qb, vb, xw, vw, F, road_of(t))
        out = np.zeros(26)
        out[0:3], out[3:6], out[6:10], out[10:14] = vb, acc_b, vw, acc_w
        if ctrl is None:
            return out
        travel_acc = car.G @ acc_b - acc_w
        for i, c in enumerate(ctrl):
            zl = np.array([z1[i], z2[i], xw[i], vw[i]])
            zl_dot = np.array([z2[i], travel_acc[i], vw[i], acc_w[i]])
            out[14 + i], out[18 + i], out[22 + i] = c.rates(
                zl, zl_dot, F[i], x[18 + i], x[22 + i], hold[i])
        return out

    def z1_of(x, i):
        return float(car.G[i] @ x[0:3] - x[6 + i])

    def z2_of(x, i):
        return float(car.G[i] @ x[3:6] - x[10 + i])

    def event(i):
        tau = ctrl[i].tau

        def to_hold(t, x):  # |z1| starts falling faster than the envelope decays
            z1, z2 = z1_of(x, i), z2_of(x, i)
            da = math.copysign(1.0, z1) * z2 if z1 != 0.0 else 0.0
            return da + abs(z1) / tau + 1e-12

        def to_track(t, x):  # |z1| reaches the decaying envelope again
            return abs(z1_of(x, i)) - x[22 + i] - 1e-12

        to_hold.terminal, to_hold.direction = True, -1
        to_track.terminal, to_track.direction = True, 1
        return to_hold, to_track

    events_of = {i: event(i) for i in range(4) if enveloped[i]}
    n = int(round(stop_time / sample_step))
    t_eval = sample_step * np.arange(n + 1)
    amp = max(max(abs(b[0]) for b in bumps) / 0.05, 1e-3)
    if road is not None:  # the states' scales follow the road's largest displacement
        amp = max(amp, float(np.max(np.abs(road.displacement))) / 0.05)
    scale = np.concatenate([[0.01, 0.01, 0.01], [0.1, 0.1, 0.1], np.full(4, 0.01),
                            np.full(4, 0.1), np.full(8, 1000.0), np.full(4, 0.01)]) * amp
    edges = {0.0, stop_time}
    for a, t0, T in bumps:
        if a != 0.0:
            edges.update((t0, t0 + T))
    edges = sorted(e for e in edges if 0.0 <= e <= stop_time)
    x0 = np.zeros(26)
    ts, xs = [], []
    switches = 0
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        last = b >= stop_time
        t0 = a
        while True:
            te = np.append(t_eval[(t_eval >= t0) & (t_eval < b)], b)
            active = [(i, events_of[i][1 if hold[i] else 0]) for i in events_of]
            sol = solve_ivp(rhs, (t0, b), x0, method=method, t_eval=te, rtol=rtol,
                            atol=atol_scale * scale, events=[e for _, e in active] or None)
            if not sol.success:
                raise ArithmeticError(
                    f"monolithic vehicle reference failed at t={sol.t[-1]}: {sol.message}")
            hit = sol.status == 1  # an envelope event ended the solve before b
            keep = slice(None) if (last or hit) else slice(None, -1)
            ys = np.asarray(sol.y, dtype=float).reshape(26, -1)  # [] if no sample reached
            ts.append(np.asarray(sol.t, dtype=float)[keep])
            xs.append(ys.T[keep])
            if not hit:
                x0 = sol.y[:, -1]
                break
            first = next(k for k, tk in enumerate(sol.t_events) if len(tk))
            t0 = float(sol.t_events[first][0])
            x0 = sol.y_events[first][0].copy()
            # every corner whose envelope switches at this instant (left = right: both;
            # solve_ivp reports a terminal event only, so the others are tested here)
            for k, (_, g) in enumerate(active):
                if k == first or abs(g(t0, x0)) <= 1e-9:
                    i = active[k][0]
                    x0[22 + i] = abs(z1_of(x0, i))  # the envelope is |z1| at a switch
                    hold[i] = not hold[i]
                    switches += 1
            if switches > 100_000:
                raise ArithmeticError("monolithic vehicle reference: an envelope keeps "
                                      "switching")
            if t0 >= b:
                break
    t = np.concatenate(ts)
    x = np.concatenate(xs)
    r = np.array([road_of(ti) for ti in t])
    qb, vb, xw, vw, F = x[:, 0:3], x[:, 3:6], x[:, 6:10], x[:, 10:14], x[:, 14:18]
    z1, z2, acc_b, acc_w, ft = car.mechanics(qb, vb, xw, vw, F, r)
    z = np.stack([z1, z2, xw, vw], axis=2)
    F_cmd = np.zeros_like(F)
    if ctrl is not None:
        for i, c in enumerate(ctrl):
            h = np.maximum(np.abs(z1[:, i]), x[:, 22 + i]) if c.tau > 0.0 else np.abs(z1[:, i])
            F_cmd[:, i] = [c.f_cmd(zl, hi) for zl, hi in zip(z[:, i, :], h, strict=True)]
    return MonolithicVehicleResult(
        time=t, body=qb, body_acc=acc_b, z=z, F=F, corner_acc=acc_b @ car.G.T,
        tire_force=ft, F_cmd=F_cmd, seat_acc=acc_b @ car.seat)
