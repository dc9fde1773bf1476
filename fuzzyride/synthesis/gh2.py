"""Local generalized-H2 state-feedback gains of one TS rule (SPEC §7), as an LMI problem.

For a rule with weight ``lam`` in [0, 1] and effort bound ``rho`` > 0 the gain K solves

    min  max(||T_e1r||_2^2, ||T_e2r||_2^2)   over stabilising K
    s.t. ||T_eFr||_2^2 < rho_eff

which, with W = K Q, is the convex problem (Q = Q^T > 0, W 1x4, delta scalar)

    min delta
    A Q + Q A^T + B2 W + W^T B2^T + B1s B1s^T < 0
    [[delta, C_k Q + D_k W], [(C_k Q + D_k W)^T, Q]] > 0      k = 1, 2
    [[rho_eff, D_F W], [(D_F W)^T, Q]] > 0,                    K = W Q^-1.

The disturbance model is data (:class:`~fuzzyride.synthesis.disturbance.Formulation`): the
paper's road displacement (default) or the road velocity of a named ISO 8608 road (SPEC §13),
whose states carry the tire deflection and whose performance output gains the road-holding
channel e3 = mu Kt (z3 - r) / static tire load. e3 joins the minimised max: one more delta
block [[delta, C3 Q], [(C3 Q)^T, Q]] > 0 of the same form as e1's and e2's (the objective stays
the largest of the channels' squared norms, a generalized H2 norm of [e1; e2; e3]), the other
LMIs unchanged. So a mu below the one at which e3 becomes the largest channel changes nothing;
above it, the rule trades comfort or travel for road holding (docs/road_velocity.md).

Two readings the paper leaves open (SPEC §10) are named options:

* ``road_scale`` [m]: the length unit of r, B1s = B1 * road_scale. Every squared norm scales
  with road_scale**2, so K depends on the readings only through rho_eff / road_scale**2.
* ``rho_bounds``: ``"squared"`` (rho bounds ||T_eF||_2^2, rho_eff = rho) or ``"norm"``
  (rho bounds ||T_eF||_2, rho_eff = rho**2).

Numerics. :class:`GH2Synthesizer` compiles the cvxpy problem once: all data (the scaled A, B2,
B1s B1s^T, the output rows at lam, rho_eff) are ``cp.Parameter``s multiplying variables, so the
problem is DPP and a re-solve only updates numbers before Clarabel runs. The LMIs are posed in
scaled coordinates z = T zs, F = FORCE_SCALE Fs, squared norms relative to the passive
acceleration norm. Strong gains nearly cancel body motion or lock the travel, which makes the
optimal Gramian extremely ill-conditioned (condition numbers of 1e15 in z_l); so the first
solve uses a fixed scaling (``frames.SCALINGS``; by default each state divided by its
passive standard deviation) and ``rescale_passes`` further solves use T from the principal
axes of the previous gain's closed-loop Gramian. The best verified pass is returned.
Unscaled (SI) LMIs are off by factors of 10-600 in delta for strong gains (benchmarks/bench_gh2.py).

Strictness: the Lyapunov LMI is posed as <= -margin I, which also makes Q positive definite
and A + B2 K Hurwitz; the effort block as rho_eff - margin * sigma >= ||D_F W Q^-1 W^T D_F||.
The delta blocks need no margin (delta is minimised). On a passively stable plant the
problem is feasible for every rho > 0 (K = 0 is strictly feasible), so "infeasible" there
means rho_eff below the effort margin, margin * sigma (4e-4 for r in metres). Every solution
is verified afterwards from Gramians in the original coordinates, independently of the
solver. Gains of a problem that is not solved, or whose solution fails the verification, are
never returned:
:class:`fuzzyride.errors.SynthesisError` is raised.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import cvxpy as cp
import numpy as np

from fuzzyride.checks import check_positive
from fuzzyride.errors import SynthesisError
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis.disturbance import Formulation, check_mu, check_mus
from fuzzyride.synthesis.frames import (
    DEFAULT_SCALING,
    DEFAULT_SOLVER_OPTIONS,
    STATE_DIM,
    Frame,
    fixed_frame,
    gramian,
    principal_frame,
    raise_status,
    readonly,
    rule_constraints,
    solve_quietly,
)
from fuzzyride.synthesis.linear_model import LinearModel, performance_outputs
from fuzzyride.synthesis.options import DEFAULT_RHO_BOUNDS, DEFAULT_ROAD_SCALE, RHO_BOUNDS

DEFAULT_RESCALE_PASSES = 1
"""Re-solves in the principal axes of the previous closed-loop Gramian: one brings delta to
within 1e-5 of the Riccati optimum down to rho_eff / road_scale^2 ~ 3e7 (0 is twice as fast
but off by 10 % from ~3e6 on) at ~8 ms per solve."""

DEFAULT_MARGIN = 1e-8
"""Margin of the strict LMIs in the scaled coordinates: 100 x the solver tolerance below."""

DEFAULT_RTOL = 1e-5
"""Relative tolerance of the a-posteriori check of the recomputed norms against delta and rho."""


@dataclass(frozen=True, eq=False)
class GH2Result:
    """Gain of one rule and its verified norms.

    Attributes:
        K: state-feedback gain, F_cmd = K @ z_l, shape (4,), units [N/m, N s/m, N/m, N s/m]
        delta: the LMI's certified bound on max(||T_e1r||^2, ||T_e2r||^2, ||T_e3r||^2) [1/s,
            r in road_scale units; 1 (a variance) for the road-velocity disturbance]
        h2_sq_e1, h2_sq_e2, h2_sq_eF: squared H2 norms from r (in road_scale units) to e1, e2
            and eF recomputed from the closed-loop Gramian [1/s]; for the road-velocity
            disturbance the variances of e1, e2, eF on the named road [1]
        eigenvalues: closed-loop eigenvalues of A + B2 K [1/s]
        lam: rule weight; rho: the effort bound as given; rho_eff: the bound on ||T_eF||^2
        road_scale: length unit of r [m]; rho_bounds: "squared" or "norm"
        status: cvxpy status of the kept solve ("optimal" or a verified "optimal_inaccurate")
        passes: number of LMI solves made; kept_pass: index of the one returned (0 = fixed
            scaling, 1.. = rescaled)
        solve_seconds: wall time of all passes, verification included [s]
        h2_sq_e3: squared norm of the road-holding channel e3 (0 without it) [1]
        mu: the rule's road-holding weight (0 in the paper's formulation) [1]
        disturbance: "road" or "road-velocity" (synthesis/disturbance.py)
    """

    K: np.ndarray
    delta: float
    h2_sq_e1: float
    h2_sq_e2: float
    h2_sq_eF: float
    eigenvalues: np.ndarray
    lam: float
    rho: float
    rho_eff: float
    road_scale: float
    rho_bounds: str
    status: str
    passes: int
    kept_pass: int
    solve_seconds: float
    h2_sq_e3: float = 0.0
    mu: float = 0.0
    disturbance: str = "road"

    @property
    def performance(self) -> float:
        """max(||T_e1r||^2, ||T_e2r||^2, ||T_e3r||^2) recomputed from the Gramian (<= delta)."""
        return max(self.h2_sq_e1, self.h2_sq_e2, self.h2_sq_e3)

    @property
    def certificate_gap(self) -> float:
        """delta / performance - 1: how loose the LMI certificate is (~0 at the optimum)."""
        return self.delta / self.performance - 1.0 if self.performance > 0 else math.inf

    @property
    def max_real_eigenvalue(self) -> float:
        """Largest real part of the closed-loop eigenvalues [1/s] (< 0)."""
        return float(np.max(self.eigenvalues.real))

    def bounds(self) -> dict[str, float]:
        """The rule's weight, effort bound and verified norms, JSON-able (what
        ``fuzzyride synthesize`` and the reproduction report per rule); mu and h2_sq_e3
        are added for the road-velocity formulation."""
        out = {"lam": self.lam, "rho": self.rho, "rho_eff": self.rho_eff,
               "delta": self.delta, "h2_sq_e1": self.h2_sq_e1, "h2_sq_e2": self.h2_sq_e2,
               "h2_sq_eF": self.h2_sq_eF, "max_real_eigenvalue": self.max_real_eigenvalue}
        if self.disturbance != "road":
            out.update(mu=self.mu, h2_sq_e3=self.h2_sq_e3, disturbance=self.disturbance)
        return out


# ---------------------------------------------------------------------------- input checks


def _check_lam(lam: float) -> float:
    try:
        value = float(lam)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"lam must be a number in [0, 1], got {lam!r}") from exc
    if not (0.0 <= value <= 1.0):  # also rejects NaN
        raise ValueError(f"lam must be in [0, 1], got {lam!r}")
    return value


def _check_rho(rho: float) -> float:
    return check_positive("rho", rho)


def check_options(road_scale: float, rho_bounds: str, margin: float, rtol: float) -> float:
    scale = check_positive("road_scale", road_scale, "m")
    if rho_bounds not in RHO_BOUNDS:
        raise ValueError(f"rho_bounds must be one of {RHO_BOUNDS}, got {rho_bounds!r}")
    if not (math.isfinite(margin) and margin > 0.0):
        raise ValueError(f"margin must be positive, got {margin!r}")
    if not (math.isfinite(rtol) and rtol > 0.0):
        raise ValueError(f"rtol must be positive, got {rtol!r}")
    return scale


def check_rules(lams: Sequence[float], rhos: Sequence[float]) -> tuple[list[float], list[float]]:
    lams = list(lams)
    rhos = list(rhos)
    if len(lams) == 0 or len(lams) != len(rhos):
        raise ValueError(
            f"lams and rhos must be non-empty and of equal length, got {len(lams)} and {len(rhos)}"
        )
    return [_check_lam(v) for v in lams], [_check_rho(v) for v in rhos]


def effective_rho(rho: float, rho_bounds: str = DEFAULT_RHO_BOUNDS) -> float:
    """The bound on ||T_eF||_2^2 that ``rho`` stands for under the reading ``rho_bounds``."""
    rho = _check_rho(rho)
    if rho_bounds not in RHO_BOUNDS:
        raise ValueError(f"rho_bounds must be one of {RHO_BOUNDS}, got {rho_bounds!r}")
    return rho if rho_bounds == "squared" else rho * rho


@dataclass(frozen=True, eq=False)
class Candidate:
    """A verified pass; h2 = (e1, e2, eF) squared norms, with e3's appended when the model
    has the tire channel."""

    K: np.ndarray
    delta: float
    h2: tuple[float, ...]
    eig: np.ndarray
    status: str


def _verify(
    model: LinearModel,
    K: np.ndarray,
    lam: float,
    rho_eff: float,
    delta: float,
    road_scale: float,
    rtol: float,
    where: str,
    mu: float = 0.0,
) -> tuple[tuple[float, ...], np.ndarray]:
    """Recompute eigenvalues and squared norms in the original coordinates; raise if off.

    ``road_scale`` is the disturbance's scale (B1 * road_scale). The norms are (e1, e2, eF),
    with e3's appended for a model with the tire channel (which joins the max under delta).
    """
    if not np.all(np.isfinite(K)) or not math.isfinite(delta):
        raise SynthesisError(f"GH2 solution is not finite: {where}")
    Kr = K.reshape(1, -1)
    Acl = model.A + model.B2 @ Kr
    eig = np.linalg.eigvals(Acl)
    if np.max(eig.real) >= 0.0:
        raise SynthesisError(
            f"GH2 gain does not stabilise A + B2 K (max Re eig = {np.max(eig.real):.3g}): {where}"
        )
    P = gramian(Acl, model.B1 * road_scale)
    po = performance_outputs(lam, model, mu)
    rows = [po.C1 + po.D1 @ Kr, po.C2 + po.D2 @ Kr, po.DF @ Kr]
    if po.C3 is not None:
        rows.append(po.C3 + po.D3 @ Kr)
    h2 = tuple(float((c @ P @ c.T)[0, 0]) for c in rows)
    if not all(math.isfinite(x) and x >= 0.0 for x in h2):
        raise SynthesisError(f"recomputed H2 norms are not finite: {where}")
    j1, j2, jF = h2[:3]
    worst = max(j1, j2, *h2[3:])
    if worst > delta * (1.0 + rtol):
        names = "||T_e1r||^2, ||T_e2r||^2" + (", ||T_e3r||^2" if len(h2) > 3 else "")
        raise SynthesisError(
            f"recomputed max({names}) = {worst:.6g} exceeds delta = {delta:.6g}: {where}"
        )
    if jF > rho_eff * (1.0 + rtol):
        raise SynthesisError(
            f"recomputed ||T_eFr||^2 = {jF:.6g} exceeds rho_eff = {rho_eff:.6g}: {where}"
        )
    return h2, eig  # type: ignore[return-value]


class _VerificationError(SynthesisError):
    """A solved pass whose gain failed verification; carries the gain for a rescaled pass."""

    def __init__(self, message: str, K: np.ndarray):
        super().__init__(message)
        self.K = K


def verified_candidate(
    model: LinearModel,
    frame: Frame,
    Qs: np.ndarray,
    Ws: np.ndarray,
    delta_s: float,
    lam: float,
    rho_eff: float,
    road_scale: float,
    rtol: float,
    status: str,
    where: str,
    mu: float = 0.0,
) -> Candidate:
    where = f"{where}, status={status}"
    if not (np.all(np.isfinite(Qs)) and np.all(np.isfinite(Ws))):
        raise SynthesisError(f"GH2 solution is not finite: {where}")
    try:
        Ks = np.linalg.solve(Qs.T, np.asarray(Ws).reshape(-1))  # K Q = W <=> Q^T K^T = W^T
    except np.linalg.LinAlgError as exc:
        raise SynthesisError(f"GH2 solution Q is singular: {where}") from exc
    K = frame.gain(Ks)
    delta = float(delta_s) * frame.sigma
    try:
        h2, eig = _verify(model, K, lam, rho_eff, delta, road_scale, rtol, where, mu)
    except SynthesisError as exc:
        raise _VerificationError(str(exc), K) from None
    return Candidate(K=K, delta=delta, h2=h2, eig=eig, status=status)


def make_result(
    c: Candidate,
    lam: float,
    rho: float,
    rho_eff: float,
    road_scale: float,
    rho_bounds: str,
    passes: int,
    kept: int,
    seconds: float,
    mu: float = 0.0,
    disturbance: str = "road",
) -> GH2Result:
    return GH2Result(
        K=readonly(c.K),
        delta=c.delta,
        h2_sq_e1=c.h2[0],
        h2_sq_e2=c.h2[1],
        h2_sq_eF=c.h2[2],
        eigenvalues=readonly(c.eig),
        lam=lam,
        rho=rho,
        rho_eff=rho_eff,
        road_scale=road_scale,
        rho_bounds=rho_bounds,
        status=c.status,
        passes=passes,
        kept_pass=kept,
        solve_seconds=seconds,
        h2_sq_e3=c.h2[3] if len(c.h2) > 3 else 0.0,
        mu=mu,
        disturbance=disturbance,
    )


# ------------------------------------------------------------------------------ synthesizer


class GH2Synthesizer:
    """Compiled GH2 problem of one rule; :meth:`solve` re-solves it for new (lam, rho, mu).

    Args:
        plant: plant parameters (default: the paper's)
        road_scale: length unit of r [m] (SPEC §10), B1s = B1 * road_scale (the paper's
            formulation; the road-velocity one takes its scale from its named road)
        formulation: the disturbance model (default: the paper's road displacement)
        rho_bounds: "squared" (rho bounds ||T_eF||^2) or "norm" (rho bounds ||T_eF||)
        scaling: coordinates of the first solve, one of :data:`~fuzzyride.synthesis.frames.SCALINGS`
        rescale_passes: re-solves in the principal axes of the previous closed-loop Gramian
        margin: margin of the strict LMIs, in the scaled coordinates
        rtol: relative tolerance of the a-posteriori verification
        solver_options: Clarabel settings, merged over :data:`DEFAULT_SOLVER_OPTIONS`

    A lock serialises :meth:`solve`; for parallel work give each process its own instance
    (cvxpy problems do not pickle cheaply).
    """

    def __init__(
        self,
        plant: PlantParameters | None = None,
        *,
        road_scale: float = DEFAULT_ROAD_SCALE,
        rho_bounds: str = DEFAULT_RHO_BOUNDS,
        scaling: str = DEFAULT_SCALING,
        rescale_passes: int = DEFAULT_RESCALE_PASSES,
        margin: float = DEFAULT_MARGIN,
        rtol: float = DEFAULT_RTOL,
        solver_options: dict | None = None,
        formulation: Formulation | None = None,
    ):
        self.road_scale = check_options(road_scale, rho_bounds, margin, rtol)
        self.formulation = formulation or Formulation()
        #: B1's factor in the LMIs and Gramians: road_scale [m], or sigma_w [m/s^0.5].
        self.scale = self.formulation.disturbance_scale(self.road_scale)
        if int(rescale_passes) != rescale_passes or rescale_passes < 0:
            raise ValueError(
                f"rescale_passes must be a non-negative integer, got {rescale_passes!r}"
            )
        self.rho_bounds = rho_bounds
        self.plant = plant or PlantParameters()
        self.model = self.formulation.model(self.plant)
        self.scaling = scaling
        self.rescale_passes = int(rescale_passes)
        self.margin = float(margin)
        self.rtol = float(rtol)
        self.solver_options = {**DEFAULT_SOLVER_OPTIONS, **(solver_options or {})}
        self._frame = fixed_frame(self.model, self.scale, scaling)
        self._lock = threading.Lock()

        n = STATE_DIM
        probe = self._frame.data(self.model, self.scale, 1.0)
        self._params = {
            key: cp.Parameter(value.shape, name=key, value=value) for key, value in probe.items()
        }
        self._rho = cp.Parameter(name="rho", nonneg=True, value=1.0)
        self._Q = cp.Variable((n, n), symmetric=True, name="Q")
        self._W = cp.Variable((1, n), name="W")
        self._delta = cp.Variable(name="delta")
        cons = rule_constraints(self._params, self._Q, self._W, self._delta, self._rho, margin)
        self.problem = cp.Problem(cp.Minimize(self._delta), cons)
        if not self.problem.is_dcp(dpp=True):  # pragma: no cover - construction invariant
            raise SynthesisError("GH2 problem is not DPP; it would be recompiled on every solve")

    def effective_rho(self, rho: float) -> float:
        """Bound on ||T_eF||_2^2 for the effort parameter ``rho`` under this reading."""
        return effective_rho(rho, self.rho_bounds)

    def _solve_in(self, frame: Frame, lam: float, rho_eff: float, where: str,
                  mu: float = 0.0) -> Candidate:
        for key, value in frame.data(self.model, self.scale, lam, mu).items():
            self._params[key].value = value
        self._rho.value = rho_eff / frame.sigma
        try:
            solve_quietly(self.problem, self.solver_options)
        except cp.error.SolverError as exc:
            raise SynthesisError(f"Clarabel failed on the GH2 problem ({where}): {exc}") from exc
        status = raise_status(self.problem.status, where)
        return verified_candidate(
            self.model,
            frame,
            np.array(self._Q.value),
            np.array(self._W.value),
            float(self._delta.value),
            lam,
            rho_eff,
            self.scale,
            self.rtol,
            status,
            where,
            mu,
        )

    def solve(self, lam: float, rho: float, mu: float = 0.0) -> GH2Result:
        """Gain of the rule (lam, rho, mu); raises ValueError on bad input (mu != 0 needs the
        road-velocity formulation), SynthesisError if the problem is infeasible, not solved
        or no pass's solution passes verification."""
        lam = _check_lam(lam)
        rho = _check_rho(rho)
        mu = check_mu(mu, self.formulation)
        rho_eff = self.effective_rho(rho)
        where = (
            f"lam={lam:.6g}, rho={rho:.6g} (rho_eff={rho_eff:.6g}, {self.rho_bounds}), "
            f"road_scale={self.road_scale:g} m"
        )
        # mu is passed only where the tire channel exists (the paper's call is unchanged)
        extra = {"mu": mu} if self.formulation.road_velocity else {}
        if extra:
            where = f"mu={mu:.6g}, {self.formulation.describe()}, {where}"
        with self._lock:
            t0 = time.perf_counter()
            best: tuple[int, Candidate] | None = None
            errors: list[str] = []
            frame = self._frame
            passes = 0
            for k in range(1 + self.rescale_passes):
                passes += 1
                try:
                    cand = self._solve_in(frame, lam, rho_eff, f"{where}, pass {k}", **extra)
                    K = cand.K
                    if best is None or cand.delta < best[1].delta:
                        best = (k, cand)
                except _VerificationError as exc:  # solved, but not trusted: rescale from it
                    errors.append(str(exc))
                    K = exc.K
                except SynthesisError as exc:  # not solved: nothing to rescale from
                    errors.append(str(exc))
                    break
                if k == self.rescale_passes:
                    break
                Acl = self.model.A + self.model.B2 @ K.reshape(1, -1)
                if not np.all(np.isfinite(Acl)) or np.max(np.linalg.eigvals(Acl).real) >= 0.0:
                    break
                frame = principal_frame(gramian(Acl, self.model.B1 * self.scale), self._frame)
            elapsed = time.perf_counter() - t0
        if best is None:
            raise SynthesisError("; ".join(errors))
        return make_result(best[1], lam, rho, rho_eff, self.road_scale, self.rho_bounds, passes,
                           best[0], elapsed, mu, self.formulation.disturbance)


@lru_cache(maxsize=8)
def _cached_synthesizer(
    plant: PlantParameters, road_scale: float, rho_bounds: str,
    formulation: Formulation | None = None,
) -> GH2Synthesizer:
    return GH2Synthesizer(plant, road_scale=road_scale, rho_bounds=rho_bounds,
                          formulation=formulation)


def synthesize_gh2(
    lam: float,
    rho: float,
    plant: PlantParameters | None = None,
    *,
    road_scale: float = DEFAULT_ROAD_SCALE,
    rho_bounds: str = DEFAULT_RHO_BOUNDS,
    formulation: Formulation | None = None,
    mu: float = 0.0,
) -> GH2Result:
    """One-call GH2 gain of a rule (lam in [0, 1], rho > 0, mu >= 0 for the road-velocity
    formulation); reuses a cached compiled problem."""
    lam = _check_lam(lam)
    rho = _check_rho(rho)
    road_scale = check_options(road_scale, rho_bounds, DEFAULT_MARGIN, DEFAULT_RTOL)
    synth = _cached_synthesizer(plant or PlantParameters(), road_scale, rho_bounds, formulation)
    return synth.solve(lam, rho, mu)


def synthesize_rules(
    lams: Sequence[float],
    rhos: Sequence[float],
    plant: PlantParameters | None = None,
    *,
    road_scale: float = DEFAULT_ROAD_SCALE,
    rho_bounds: str = DEFAULT_RHO_BOUNDS,
    formulation: Formulation | None = None,
    mus: Sequence[float] | None = None,
) -> list[GH2Result]:
    """Independent GH2 gains of a design's m rules (all inputs checked before any solve);
    ``mus``: the rules' road-holding weights (road-velocity formulation; default zeros)."""
    lams, rhos = check_rules(lams, rhos)
    mus = check_mus(mus, len(lams), formulation or Formulation())
    road_scale = check_options(road_scale, rho_bounds, DEFAULT_MARGIN, DEFAULT_RTOL)
    synth = _cached_synthesizer(plant or PlantParameters(), road_scale, rho_bounds, formulation)
    out = []
    for i, (lam, rho, mu) in enumerate(zip(lams, rhos, mus, strict=True), start=1):
        try:
            out.append(synth.solve(lam, rho, mu))
        except SynthesisError as exc:
            least = smallest_feasible_rho(synth, lam, rho, mu=mu)
            if least is None:
                raise
            raise SynthesisError(
                f"rule {i}: rho = {rho:g} is below what lam = {lam:g} allows: the smallest "
                f"feasible rho is about {least:.4g} (solver: {exc})") from None
    return out


def smallest_feasible_rho(synth: GH2Synthesizer, lam: float, rho: float,
                          rtol: float = 0.01, mu: float = 0.0) -> float | None:
    """The smallest rho > ``rho`` (within ``rtol``) for which rule ``lam`` solves, found by
    doubling and then bisection on log rho (each solve ~10 ms); None if rho up to 1e8
    times larger does not solve either (the rule fails for another reason)."""
    def solves(r: float) -> bool:
        try:
            synth.solve(lam, r, mu)
            return True
        except SynthesisError:
            return False

    low, high = rho, rho * 2.0
    while not solves(high):
        low, high = high, high * 2.0
        if high > rho * 1e8:
            return None
    while high / low > 1.0 + rtol:
        mid = math.sqrt(low * high)
        low, high = (low, mid) if solves(mid) else (mid, high)
    return high


