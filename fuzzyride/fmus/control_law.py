"""Control law of the SuspensionController FMU as plain Python (SPEC §5-6).

Outer loop: parallel distributed compensator F_cmd = sum_i eta_i(h) K_i z_l with the
scheduling variable h = |z1| (or its peak-hold envelope). Inner loop: feedback
linearisation of the hydraulic actuator so that F tracks F_cmd with pole lambda_t, and
the anti-saturation state z_c beyond |F| = F1.

The controller is sampled at the communication points: ``outputs`` is a function of the
present inputs and the controller state (direct feedthrough, so a Gauss-Seidel master
introduces no delay); ``advance`` moves the state over the step just taken.
Standard library only (runs inside the FMU).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .membership import normalized_memberships
from .parameters import InnerLoopParameters, PlantParameters
from .quarter_car import valve_flow

#: Step hint (``ControllerCore.step_limit``), for a master with step control: while the
#: actuator tracks a force command, h * lambda_t <= TRACKING_STEP (with the hold
#: compensation the tracking error of the held input is second order in h; the master's
#: own estimate then refines the step, fuzzyride/cosim/stepping.py; docs/cosim.md). 1: half
#: the sampled tracking loop's stability limit, so that a sudden excitation finds it
#: stable; at 0.5 a quarter of a GA evaluation's steps sat at this bound in the response's
#: tail, for peaks that do not move (docs/cosim.md, "Step control").
TRACKING_STEP = 1.0
#: From |F| or |F_cmd| >= SATURATION_MARGIN * F1 on, the anti-saturation loop acts (or is
#: about to) with the rate k_c lambda_c; its sampled loop is accurate for h * k_c * lambda_c
#: <= 1 (the default 5e-5 s of the fixed step) and unstable from 2.
SATURATION_MARGIN = 0.9
#: While the piston pumps the force beyond the valve's supply limit |F| = Ps A_p (the car
#: running onto the bump stop at 1.6 m/s: alpha A_p^2 z2 = 8e6 N/s) and the valve's flow
#: term is the weaker of the two, the force runs at the piston's rate and its peak is
#: decided by how the sampled anti-saturation loop reopens the valve: the hint is then
#: PUMPED_STEP / (k_c lambda_c) (robust-m3 at 12 cm: force peak -5.9 % off at 1 / (k_c
#: lambda_c), -0.32 % at 0.2 / (k_c lambda_c); docs/cosim.md).
PUMPED_STEP = 0.2


def sat(x: float, limit: float) -> float:
    """Standard saturation at +-limit."""
    if x > limit:
        return limit
    if x < -limit:
        return -limit
    return x


def zc_rate(zc: float, F: float, F1: float, lam_c: float, k_c: float) -> float:
    """z_c' = -lambda_c z_c - k_c lambda_c (F - sat_F1(F))."""
    return -lam_c * zc - k_c * lam_c * (F - sat(F, F1))


def inner_loop_input(
    z2: float,
    F: float,
    F_cmd: float,
    dF_cmd: float,
    zc: float,
    dzc: float,
    lam_t: float,
    F1: float,
    alpha_Ap2: float,
    beta: float,
    gamma_Ap: float,
    Ps: float,
    inv_Ap: float,
    F_valve: float | None = None,
) -> float:
    """Servo-valve input u of SPEC §5 (finite for any finite arguments since |sat F| <= F1 <
    Ps A_p). ``F_valve``: the force the valve's pressure drop is taken at (default F)."""
    sF = sat(F, F1)
    nu = alpha_Ap2 * z2 + (beta - lam_t) * sF + lam_t * (F_cmd + zc) + dF_cmd + dzc
    sV = sF if F_valve is None else sat(F_valve, F1)
    if nu > 0.0:
        dp = Ps - sV * inv_Ap
    elif nu < 0.0:
        dp = Ps + sV * inv_Ap
    else:
        return 0.0
    return nu / (gamma_Ap * math.sqrt(dp))


@dataclass
class ControllerConfig:
    """Everything the controller needs, in SI units.

    gains: m rows of (K1, K2, K3, K4) [N/m, N s/m, N/m, N s/m]; c, d: m-1 abscissas [m];
    envelope_tau: 0 for h = |z1|, else the decay time [s] of a peak-hold envelope of |z1|;
    fcmd_derivative: 0 backward difference of F_cmd, 1 zero; hold_compensation: 0 the
    valve's velocity term compensated with z2 at the sample, 1 with z2 predicted at the
    midpoint of the step the input is held over (the last step's change of z2, halved), 2
    also the valve's pressure drop at the force predicted so (the FMU's default).
    """

    gains: Sequence[Sequence[float]]
    c: Sequence[float]
    d: Sequence[float]
    inner: InnerLoopParameters
    plant: PlantParameters
    envelope_tau: float = 0.0
    fcmd_derivative: int = 0
    hold_compensation: int = 0


class ControllerCore:
    """State and evaluation of the controller between communication points."""

    def __init__(self, cfg: ControllerConfig):
        p, il = cfg.plant, cfg.inner
        self.gains = [tuple(float(k) for k in row) for row in cfg.gains]
        self.c = list(cfg.c)
        self.d = list(cfg.d)
        # Below the first transition and above the last the memberships are exactly one-hot
        # (every smoothstep is 0, or every one is 1, for ordered abscissas), so there
        # normalized_memberships need not run.
        m = len(self.gains)
        self._first_rule = (self.c[0] if self.c else math.inf, [1.0] + [0.0] * (m - 1))
        self._last_rule = (self.d[-1] if self.d else math.inf, [0.0] * (m - 1) + [1.0])
        self.lam_t, self.lam_c, self.k_c, self.F1 = il.lam_t, il.lam_c, il.k_c, il.F1
        self.alpha_Ap2 = p.alpha * p.A_p * p.A_p
        self.beta = p.beta
        self.gamma_Ap = p.gamma * p.A_p
        self.Ps = p.Ps
        self.inv_Ap = 1.0 / p.A_p
        self.envelope_tau = cfg.envelope_tau
        self.fcmd_derivative = cfg.fcmd_derivative
        self.hold_compensation = cfg.hold_compensation
        # state
        self.zc = 0.0
        self.prev_F_cmd: float | None = None
        self.prev_z2: float | None = None  # z2 at the last advance (hold_compensation)
        self.prev_F = 0.0  # F at the last advance (hold_compensation 2)
        self.last_step = 0.0
        self.envelope = 0.0
        # last evaluation
        self.h = 0.0
        self.eta = [0.0] * len(self.gains)
        self.F_cmd = 0.0
        self.dF_cmd = 0.0
        self.u = 0.0
        self._F = 0.0
        self._z2 = 0.0
        # the step hint (evaluate): its saturation threshold [N], the valve's supply limit
        # [N], and its values [s] while tracking, saturating and pumped
        self._saturating = SATURATION_MARGIN * self.F1
        self._supply = p.max_force
        self._tracking_hint = TRACKING_STEP / self.lam_t
        self._saturation_hint = 1.0 / (self.k_c * self.lam_c)
        self._pumped_hint = PUMPED_STEP / (self.k_c * self.lam_c)
        self.step_limit = self._tracking_hint

    def schedule(self, z1: float) -> float:
        a = abs(z1)
        if self.envelope_tau > 0.0 and self.last_step > 0.0:
            held = self.envelope * math.exp(-self.last_step / self.envelope_tau)
            return a if a > held else held
        return a

    def evaluate(self, z1: float, z2: float, z3: float, z4: float, F: float) -> float:
        """Compute h, eta, F_cmd, dF_cmd/dt and u from the present inputs; return u."""
        h = self.schedule(z1)
        if h <= self._first_rule[0]:
            eta = self._first_rule[1].copy()
        elif h >= self._last_rule[0]:
            eta = self._last_rule[1].copy()
        else:
            eta = normalized_memberships(h, self.c, self.d)
        F_cmd = 0.0
        for w, (k1, k2, k3, k4) in zip(eta, self.gains):
            if w != 0.0:
                F_cmd += w * (k1 * z1 + k2 * z2 + k3 * z3 + k4 * z4)
        if self.fcmd_derivative == 0 and self.prev_F_cmd is not None and self.last_step > 0.0:
            dF_cmd = (F_cmd - self.prev_F_cmd) / self.last_step
        else:
            dF_cmd = 0.0
        dzc = zc_rate(self.zc, F, self.F1, self.lam_c, self.k_c)
        # The held u meets the velocity term alpha A_p^2 z2 over the whole step: with
        # hold_compensation it is compensated at the step's midpoint, z2 extrapolated by
        # half its change over the last step (the next step is taken to be as long).
        # With 2 the valve's pressure drop is taken at the force predicted the same way.
        z2_held, F_valve = z2, None
        if self.hold_compensation and self.prev_z2 is not None:
            z2_held = z2 + 0.5 * (z2 - self.prev_z2)
            if self.hold_compensation == 2:
                F_valve = F + 0.5 * (F - self.prev_F)
        self._z2 = z2
        u = inner_loop_input(
            z2_held, F, F_cmd, dF_cmd, self.zc, dzc, self.lam_t, self.F1,
            self.alpha_Ap2, self.beta, self.gamma_Ap, self.Ps, self.inv_Ap, F_valve,
        )
        self.h, self.eta, self.F_cmd, self.dF_cmd, self.u = h, eta, F_cmd, dF_cmd, u
        self._F = F
        active = abs(F)
        if abs(F_cmd) > active:
            active = abs(F_cmd)
        self.step_limit = (self._saturation_hint if active >= self._saturating
                           else self._tracking_hint)
        if (F > self._supply or F < -self._supply) and abs(  # pumped past the limit
                self.gamma_Ap * valve_flow(F, u, self.Ps, self.inv_Ap) * u) < abs(
                    self.alpha_Ap2 * z2):
            self.step_limit = self._pumped_hint
        return u

    def advance(self, step: float) -> None:
        """Move the state over a step [s] taken with the last evaluated inputs held."""
        F = self._F
        target = -self.k_c * (F - sat(F, self.F1))  # z_c equilibrium for F held
        decay = math.exp(-self.lam_c * step)
        self.zc = target + (self.zc - target) * decay
        self.prev_F_cmd = self.F_cmd
        self.prev_z2 = self._z2
        self.prev_F = F
        self.envelope = self.h
        self.last_step = step
