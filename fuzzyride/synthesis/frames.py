"""Shared pieces of the LMI problems: Gramians and H2 norms, the scaled coordinates the
LMIs are posed in (fixed and principal-axis frames), the four LMIs of one rule (five with
the road-holding channel), and the quiet Clarabel solve. Used by the per-rule GH2 synthesis
(gh2), the common-Q synthesis (common) and the stability certificates (stability).

The frames work in either formulation's states (synthesis/disturbance.py): the fixed frame
divides each state by its passive standard deviation under the formulation's disturbance
(B1 times its scale), and the "absolute" scaling's displacements are the body's and the
wheel's, measured from the ground in the paper's states and from the road under the
wheel in the road-velocity states ([x_b - r, x_b', x_w - r, x_w'] maps to [z1, z2, x_w -
r, z4] by the same ABSOLUTE_TO_Z).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from fuzzyride.errors import SynthesisError
from fuzzyride.fmus.parameters import FORCE_SCALE
from fuzzyride.synthesis.linear_model import LinearModel, performance_outputs

SCALINGS = ("absolute", "diagonal", "none")
"""State scalings of the first solve: "absolute" (body and wheel displacements and velocities,
each divided by its passive standard deviation), "diagonal" (z_l divided by its passive standard
deviation) or "none" (raw SI units; for comparison only)."""

DEFAULT_SCALING = "diagonal"
"""Default first-pass scaling: with one rescaled pass it is the most robust measured (worst
delta excess 2e-4 over lam in [0, 1], rho_eff / road_scale^2 in [1, 3e7]; "absolute" reaches
1.2 where the travel is locked, lam = 0)."""

DEFAULT_SOLVER_OPTIONS = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10}
"""Clarabel settings: tighter than its 1e-8 defaults, which leave K inaccurate to ~1e-2."""

#: Floor of the Gramian eigenvalues (relative to the largest) used for a rescaling.
_GRAMIAN_FLOOR = 1e-9

STATE_DIM = 4

#: z = ABSOLUTE_TO_Z @ [x_b, x_b', x_w, x_w']: travel z1 = x_b - x_w, z3 = x_w.
ABSOLUTE_TO_Z = np.array(
    [[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)

def h2_norm_sq(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray | None = None) -> float:
    """Squared H2 norm of (A, B, C, D) from the controllability Gramian: trace(C P C^T).

    P solves A P + P A^T + B B^T = 0. Returns ``math.inf`` when A is not Hurwitz or when the
    feedthrough D is nonzero (the H2 norm of a non strictly proper system is infinite).
    Units: those of C squared times those of B squared, per second.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    C = np.asarray(C, dtype=float).reshape(-1, A.shape[0])
    if D is not None and np.any(np.asarray(D, dtype=float) != 0.0):
        return math.inf
    if not np.all(np.isfinite(A)) or np.max(np.linalg.eigvals(A).real) >= 0.0:
        return math.inf
    P = gramian(A, B)
    return float(np.trace(C @ P @ C.T))

def gramian(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    return 0.5 * (P + P.T)

@dataclass(frozen=True, eq=False)
class Frame:
    """Scaled coordinates z = T zs, F = f Fs, squared norms divided by sigma."""

    T: np.ndarray
    Tinv: np.ndarray
    f: float
    sigma: float

    def data(self, model: LinearModel, road_scale: float, lam: float,
             mu: float = 0.0) -> dict[str, np.ndarray]:
        """The LMI data of rule ``lam`` (and ``mu``) in these coordinates; ``road_scale`` is
        the disturbance's scale (formulation.disturbance_scale). A model with the tire
        channel adds its row "c3" (mu Kt (z3 - r) / static load) and "d3"."""
        po = performance_outputs(lam, model, mu)
        b1 = self.Tinv @ model.B1 * (road_scale / math.sqrt(self.sigma))
        G = b1 @ b1.T
        return {
            "A": self.Tinv @ model.A @ self.T,
            "B2": self.Tinv @ model.B2 * self.f,
            "G": 0.5 * (G + G.T),
            "c1": po.C1 @ self.T,
            "d1": po.D1 * self.f,
            "c2": po.C2 @ self.T,
            "d2": po.D2 * self.f,
            "dF": po.DF * self.f,
        } | ({} if po.C3 is None else {"c3": po.C3 @ self.T, "d3": po.D3 * self.f})

    def gain(self, Ks: np.ndarray) -> np.ndarray:
        """Gain in original units [N/m, N s/m, N/m, N s/m] from the scaled gain."""
        return self.f * (np.asarray(Ks).reshape(1, -1) @ self.Tinv).reshape(-1)

    def lyapunov_matrix(self, Qs: np.ndarray) -> np.ndarray:
        """Scaled Q back to original coordinates (input B1 * road_scale)."""
        Q = self.sigma * (self.T @ Qs @ self.T.T)
        return 0.5 * (Q + Q.T)

def reference_gain(model: LinearModel) -> np.ndarray:
    """Zero if the passive plant is stable, else an LQR gain that stabilises it."""
    if np.max(np.linalg.eigvals(model.A).real) < 0.0:
        return np.zeros((1, STATE_DIM))
    po = performance_outputs(0.5, model)
    C = np.vstack([po.C1, po.C2])
    D = np.vstack([po.D1, po.D2])
    R = D.T @ D + po.DF.T @ po.DF
    try:
        X = sla.solve_continuous_are(model.A, model.B2, C.T @ C, R, s=C.T @ D)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SynthesisError(
            f"the plant cannot be stabilised by the actuator force: {exc}"
        ) from exc
    return -np.linalg.solve(R, model.B2.T @ X + D.T @ C)

def fixed_frame(model: LinearModel, road_scale: float, scaling: str) -> Frame:
    if scaling not in SCALINGS:
        raise ValueError(f"scaling must be one of {SCALINGS}, got {scaling!r}")
    if scaling == "none":
        return Frame(T=np.eye(STATE_DIM), Tinv=np.eye(STATE_DIM), f=1.0, sigma=1.0)
    # Squared norms relative to the passive ||T_e1r||^2 at lam = 1, scaled states of unit
    # passive variance, force in units of FORCE_SCALE.
    K0 = reference_gain(model)
    Acl = model.A + model.B2 @ K0
    P0 = gramian(Acl, model.B1 * road_scale)
    po = performance_outputs(1.0, model)
    c = po.C1 + po.D1 @ K0
    sigma = float((c @ P0 @ c.T)[0, 0])
    S = ABSOLUTE_TO_Z if scaling == "absolute" else np.eye(STATE_DIM)
    Sinv = np.linalg.inv(S)
    std = np.sqrt(np.diag(Sinv @ P0 @ Sinv.T) / sigma)
    T = S * std[None, :]
    return Frame(T=T, Tinv=np.linalg.inv(T), f=FORCE_SCALE, sigma=sigma)

def principal_frame(P: np.ndarray, like: Frame) -> Frame:
    """Coordinates along the principal axes of P [z_l units, r in road_scale units]."""
    ev, U = np.linalg.eigh(0.5 * (P + P.T) / like.sigma)
    ev = np.maximum(ev, _GRAMIAN_FLOOR * max(float(ev[-1]), np.finfo(float).tiny))
    T = U * np.sqrt(ev)[None, :]
    Tinv = (U / np.sqrt(ev)[None, :]).T
    return Frame(T=T, Tinv=Tinv, f=like.f, sigma=like.sigma)

def sym(M: cp.Expression) -> cp.Expression:
    return 0.5 * (M + M.T)

def rule_constraints(
    d: dict,
    Q: cp.Variable,
    W: cp.Variable,
    delta: cp.Expression,
    rho_s: cp.Expression | float,
    margin: float,
) -> list[cp.Constraint]:
    """The four LMIs of one rule; ``d`` holds arrays or cp.Parameters of :meth:`Frame.data`.

    rho_s is rho_eff / sigma; the effort block carries the margin in its corner. Data with
    the road-holding row "c3" add its delta block after the travel's (five LMIs): e3 joins
    the minimised max like e1 and e2.
    """
    n = STATE_DIM
    lyap = d["A"] @ Q + Q @ d["A"].T + d["B2"] @ W + W.T @ d["B2"].T + d["G"]
    cons = [sym(lyap) << -margin * np.eye(n)]
    zero_row = np.zeros((1, n))
    channels = [(d["c1"], d["d1"], delta), (d["c2"], d["d2"], delta)]
    if "c3" in d:
        channels.append((d["c3"], d["d3"], delta))
    for c, dd, corner in (
        *channels,
        (zero_row, d["dF"], rho_s - margin),
    ):
        row = c @ Q + dd @ W
        block = cp.bmat([[cp.reshape(corner, (1, 1), order="C"), row], [row.T, Q]])
        cons.append(sym(block) >> 0)
    return cons

def solve_quietly(problem: cp.Problem, options: dict) -> None:
    """Solve with Clarabel; cvxpy's "may be inaccurate" warning is dropped because every
    solution is verified (and optimal_inaccurate reported in the result's status).

    ``warm_start=False``: cvxpy would otherwise update the cached Clarabel solver in place,
    which changes K in the 9th digit depending on the previous solves (measured cost: none).
    """
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message="Solution may be inaccurate", category=UserWarning
        )
        problem.solve(solver=cp.CLARABEL, warm_start=False, **options)

def raise_status(status: str | None, where: str) -> str:
    if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise SynthesisError(f"GH2 problem not solved ({where}): status={status}")
    return status

def readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a
