"""Quadratic-stability certificate for a set of state-feedback gains (the PDC's vertices).

The blended PDC F_cmd = sum_i eta_i K_i z_l gives z_l' = (sum_i eta_i (A + B2 K_i)) z_l + B1 r,
a convex combination of the vertices A_i = A + B2 K_i. It is quadratically stable (for any,
even fast-varying, memberships) if one P = P^T > 0 gives A_i^T P + P A_i < 0 for every i.

:func:`common_lyapunov` decides this by the LMI problem

    min t  over P = P^T, t
    As_i^T P + P As_i <= t I     (As_i = T^-1 A_i T / ||T^-1 A_i T||, every i)
    I <= P <= kappa I

in the scaled coordinates of :mod:`fuzzyride.synthesis.gh2` (body and wheel displacements
and velocities), each vertex normalised so the margin is relative. The problem is always
feasible and bounded; the set is quadratically stable when -t* / lambda_max(P) > margin and
the P found passes an independent eigenvalue check. kappa bounds the condition number of P in
scaled coordinates, so "False" means "no certificate with cond(P) <= kappa", not a proof of
instability; a set with an unstable vertex, or whose convex hull holds an unstable matrix, is
never certified. For two gains (a rank-one difference of the vertices) the answer agrees with
the Shorten-Narendra test: a common P exists iff (A + B2 K1)(A + B2 K2) has no real negative
eigenvalue (tests/synthesis/test_stability.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from fuzzyride.errors import SynthesisError
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis.frames import DEFAULT_SOLVER_OPTIONS, fixed_frame, solve_quietly
from fuzzyride.synthesis.linear_model import LinearModel, linear_model

DEFAULT_KAPPA = 1e6
"""Bound on the condition number of P in scaled coordinates (normalisation of the LMI)."""

LYAPUNOV_SCALINGS = ("absolute", "diagonal")
"""Coordinates tried in turn (see frames.SCALINGS); a P found in either is verified the same way.
"absolute" first: there Clarabel solves the common-Q sets that fail in "diagonal"."""

DEFAULT_MARGIN = 1e-7
"""Required decrease rate -t* (relative to the vertex norm) to call the set quadratically stable."""


@dataclass(frozen=True, eq=False)
class StabilityCertificate:
    """Outcome of :func:`common_lyapunov`.

    Attributes:
        quadratically_stable: a common P was found and verified
        P: the common Lyapunov matrix in z_l coordinates (None unless quadratically stable);
           its scale is arbitrary
        vertex_max_real: largest real part of the eigenvalues of each A + B2 K_i [1/s]
        status: "certified", "vertex_unstable", "no_certificate", "verification_failed" or
            the solver's status when it did not solve
        lmi_margin: -t* / lambda_max(P), a relative decrease rate of V = z^T P z per unit of
            the (normalised) vertex norm (> 0 when certified; nan when no LMI was solved)
        max_lyapunov_eigenvalue: largest eigenvalue of the scaled A_i^T P + P A_i over i,
            recomputed with numpy (< 0 when certified; nan when no LMI was solved)
    """

    quadratically_stable: bool
    P: np.ndarray | None
    vertex_max_real: tuple[float, ...]
    status: str
    lmi_margin: float
    max_lyapunov_eigenvalue: float

    def __bool__(self) -> bool:
        return self.quadratically_stable


def _gain_rows(gains: Sequence[np.ndarray]) -> list[np.ndarray]:
    rows = []
    for i, g in enumerate(gains):
        k = np.asarray(getattr(g, "K", g), dtype=float).reshape(-1)
        if k.shape != (4,) or not np.all(np.isfinite(k)):
            raise ValueError(
                f"gain {i} must be 4 finite numbers [N/m, N s/m, N/m, N s/m], got {g!r}"
            )
        rows.append(k.reshape(1, 4))
    if not rows:
        raise ValueError("at least one gain is needed")
    return rows


def common_lyapunov(
    gains: Sequence[np.ndarray],
    plant: PlantParameters | None = None,
    *,
    kappa: float = DEFAULT_KAPPA,
    margin: float = DEFAULT_MARGIN,
    solver_options: dict | None = None,
) -> StabilityCertificate:
    """Search a common quadratic Lyapunov matrix of {A + B2 K_i}.

    Args:
        gains: the rules' gains K_i (arrays of 4, [N/m, N s/m, N/m, N s/m]) or GH2Results
        plant: plant parameters (default: the paper's)
        kappa: bound on cond(P) in scaled coordinates (> 1)
        margin: relative decrease rate required of the certificate (> 0)
        solver_options: Clarabel settings, merged over the GH2 defaults

    Returns a certificate; never raises for an unstable or uncertifiable set (the answer is
    then ``quadratically_stable=False``). Raises ValueError on malformed input.
    """
    rows = _gain_rows(gains)
    if not (math.isfinite(kappa) and kappa > 1.0):
        raise ValueError(f"kappa must be a finite number > 1, got {kappa!r}")
    if not (math.isfinite(margin) and margin > 0.0):
        raise ValueError(f"margin must be positive, got {margin!r}")
    model = linear_model(plant or PlantParameters())
    vertices = [model.A + model.B2 @ k for k in rows]
    vmax = tuple(float(np.max(np.linalg.eigvals(a).real)) for a in vertices)
    if max(vmax) >= 0.0:
        nan = float("nan")
        return StabilityCertificate(False, None, vmax, "vertex_unstable", nan, nan)

    options = {**DEFAULT_SOLVER_OPTIONS, **(solver_options or {})}
    failures: list[StabilityCertificate] = []
    for scaling in LYAPUNOV_SCALINGS:
        cert = _search(model, vertices, vmax, scaling, kappa, margin, options)
        if cert.quadratically_stable:
            return cert
        failures.append(cert)
    return failures[0]


def _search(
    model: LinearModel,
    vertices: list[np.ndarray],
    vmax: tuple[float, ...],
    scaling: str,
    kappa: float,
    margin: float,
    options: dict,
) -> StabilityCertificate:
    """The LMI search in one set of scaled coordinates (see the module docstring)."""
    nan = float("nan")
    frame = fixed_frame(model, 1.0, scaling)
    scaled = []
    for a in vertices:
        s = frame.Tinv @ a @ frame.T
        scaled.append(s / np.linalg.norm(s, 2))
    n = model.A.shape[0]
    P = cp.Variable((n, n), symmetric=True, name="P")
    t = cp.Variable(name="t")
    eye = np.eye(n)
    cons = [P >> eye, P << kappa * eye]
    for s in scaled:
        L = s.T @ P + P @ s
        cons.append(0.5 * (L + L.T) << t * eye)
    problem = cp.Problem(cp.Minimize(t), cons)
    try:
        solve_quietly(problem, options)
    except cp.error.SolverError as exc:
        return StabilityCertificate(False, None, vmax, f"solver_error: {exc}", nan, nan)
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or P.value is None:
        return StabilityCertificate(False, None, vmax, str(problem.status), nan, nan)

    Ps = 0.5 * (P.value + P.value.T)
    lmi_margin = -float(t.value) / float(np.max(np.linalg.eigvalsh(Ps)))
    # Independent check: P > 0 and every scaled vertex decreases V = zs^T P zs.
    lyap_max = max(float(np.max(np.linalg.eigvalsh(s.T @ Ps + Ps @ s))) for s in scaled)
    p_min = float(np.min(np.linalg.eigvalsh(Ps)))
    if lmi_margin <= margin:
        return StabilityCertificate(False, None, vmax, "no_certificate", lmi_margin, lyap_max)
    if p_min <= 0.0 or lyap_max >= 0.0:
        return StabilityCertificate(False, None, vmax, "verification_failed", lmi_margin, lyap_max)
    P_z = frame.Tinv.T @ Ps @ frame.Tinv
    P_z = 0.5 * (P_z + P_z.T)
    P_z.setflags(write=False)
    return StabilityCertificate(True, P_z, vmax, "certified", lmi_margin, lyap_max)


def require_quadratic_stability(
    gains: Sequence[np.ndarray], plant: PlantParameters | None = None, **kwargs
) -> StabilityCertificate:
    """:func:`common_lyapunov`, raising SynthesisError when the set is not certified."""
    cert = common_lyapunov(gains, plant, **kwargs)
    if not cert.quadratically_stable:
        raise SynthesisError(
            f"no common quadratic Lyapunov matrix for the gains (status={cert.status}, "
            f"vertex max Re eig={', '.join(f'{v:.3g}' for v in cert.vertex_max_real)})"
        )
    return cert
