"""GH2 gains of m rules sharing one Lyapunov matrix (beyond the paper): the blended PDC is
then quadratically stable for frozen memberships (``Design.common_q``)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from fuzzyride.errors import SynthesisError
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis.disturbance import Formulation, check_mus
from fuzzyride.synthesis.frames import (
    DEFAULT_SCALING,
    DEFAULT_SOLVER_OPTIONS,
    STATE_DIM,
    fixed_frame,
    principal_frame,
    raise_status,
    readonly,
    rule_constraints,
    solve_quietly,
)
from fuzzyride.synthesis.gh2 import (
    DEFAULT_MARGIN,
    DEFAULT_RESCALE_PASSES,
    DEFAULT_RTOL,
    Candidate,
    GH2Result,
    check_options,
    check_rules,
    effective_rho,
    make_result,
    verified_candidate,
)
from fuzzyride.synthesis.options import DEFAULT_RHO_BOUNDS, DEFAULT_ROAD_SCALE


@dataclass(frozen=True, eq=False)
class CommonGH2Result:
    """Gains of m rules sharing one Lyapunov matrix (see :func:`synthesize_common`).

    Attributes:
        rules: per-rule results (delta_i bounds that rule's norms; h2_sq_* are recomputed)
        Q: the shared matrix in the original state coordinates; it bounds the controllability
           Gramian (input B1 times road_scale, or sigma_w) of every closed loop, and
           P = Q^-1 is a common quadratic Lyapunov matrix of {A + B2 K_i}
        objective: "sum" or "max" of the deltas that was minimised
        status: cvxpy status of the kept solve
        solve_seconds: wall time including problem construction [s]
    """

    rules: tuple[GH2Result, ...]
    Q: np.ndarray
    objective: str
    status: str
    solve_seconds: float

    @property
    def gains(self) -> list[np.ndarray]:
        return [r.K for r in self.rules]

    @property
    def deltas(self) -> np.ndarray:
        return np.array([r.delta for r in self.rules])


def synthesize_common(
    lams: Sequence[float],
    rhos: Sequence[float],
    plant: PlantParameters | None = None,
    *,
    road_scale: float = DEFAULT_ROAD_SCALE,
    rho_bounds: str = DEFAULT_RHO_BOUNDS,
    objective: str = "sum",
    rescale_passes: int = DEFAULT_RESCALE_PASSES,
    margin: float = DEFAULT_MARGIN,
    rtol: float = DEFAULT_RTOL,
    solver_options: dict | None = None,
    formulation: Formulation | None = None,
    mus: Sequence[float] | None = None,
) -> CommonGH2Result:
    """GH2 gains of m rules with one shared Q (W_i, delta_i per rule), beyond the paper.

    Minimises the sum (``objective="sum"``) or the max (``"max"``) of the deltas subject to
    every rule's LMIs with the same Q; P = Q^-1 is then a common Lyapunov matrix of
    {A + B2 K_i}, so the blended PDC is quadratically stable for frozen memberships. Each
    delta_i is only an upper bound of that rule's norms (the shared Q is not each rule's
    Gramian), so the gains are more conservative than :func:`synthesize_rules`. The rescaled
    passes use the principal axes of the previous shared Q. ``formulation`` and ``mus``: the
    disturbance model and the rules' road-holding weights, as for :func:`synthesize_rules`.
    """
    lams, rhos = check_rules(lams, rhos)
    formulation = formulation or Formulation()
    mus = check_mus(mus, len(lams), formulation)
    road_scale = check_options(road_scale, rho_bounds, margin, rtol)
    scale = formulation.disturbance_scale(road_scale)
    if objective not in ("sum", "max"):
        raise ValueError(f"objective must be 'sum' or 'max', got {objective!r}")
    if int(rescale_passes) != rescale_passes or rescale_passes < 0:
        raise ValueError(f"rescale_passes must be a non-negative integer, got {rescale_passes!r}")
    rho_effs = [effective_rho(r, rho_bounds) for r in rhos]
    model = formulation.model(plant or PlantParameters())
    options = {**DEFAULT_SOLVER_OPTIONS, **(solver_options or {})}
    t0 = time.perf_counter()
    frame = fixed_frame(model, scale, DEFAULT_SCALING)
    n, m = STATE_DIM, len(lams)
    base = f"common Q, lams={lams}, rhos={rhos} ({rho_bounds}), road_scale={road_scale:g} m"
    if formulation.road_velocity:
        base = f"{base}, mus={mus}, {formulation.describe()}"
    best: tuple[float, tuple[Candidate, ...], np.ndarray, str, int] | None = None
    errors: list[str] = []
    passes = 0
    for k in range(1 + int(rescale_passes)):
        passes += 1
        where = f"{base}, pass {k}"
        Q = cp.Variable((n, n), symmetric=True, name="Q")
        Ws = [cp.Variable((1, n), name=f"W{i}") for i in range(m)]
        deltas = cp.Variable(m, name="delta")
        cons: list[cp.Constraint] = []
        for i in range(m):
            data = frame.data(model, scale, lams[i], mus[i])
            cons += rule_constraints(data, Q, Ws[i], deltas[i], rho_effs[i] / frame.sigma, margin)
        goal = cp.sum(deltas) if objective == "sum" else cp.max(deltas)
        problem = cp.Problem(cp.Minimize(goal), cons)
        try:
            solve_quietly(problem, options)
            status = raise_status(problem.status, where)
            Qs = np.array(Q.value)
            cands = tuple(
                verified_candidate(
                    model,
                    frame,
                    Qs,
                    np.array(Ws[i].value),
                    float(deltas.value[i]),
                    lams[i],
                    rho_effs[i],
                    scale,
                    rtol,
                    status,
                    f"{where}, rule {i + 1}",
                    mus[i],
                )
                for i in range(m)
            )
        except cp.error.SolverError as exc:
            errors.append(f"Clarabel failed on the GH2 problem ({where}): {exc}")
            break
        except SynthesisError as exc:
            errors.append(str(exc))
            break
        d = np.array([c.delta for c in cands])
        value = float(d.sum() if objective == "sum" else d.max())
        Q_orig = frame.lyapunov_matrix(Qs)
        if best is None or value < best[0]:
            best = (value, cands, Q_orig, status, k)
        frame = principal_frame(Q_orig, frame)
    elapsed = time.perf_counter() - t0
    if best is None:
        raise SynthesisError("; ".join(errors))
    _, cands, Q_orig, status, kept = best
    rules = tuple(
        make_result(c, lams[i], rhos[i], rho_effs[i], road_scale, rho_bounds, passes, kept, elapsed,
                    mus[i], formulation.disturbance)
        for i, c in enumerate(cands)
    )
    return CommonGH2Result(
        rules=rules, Q=readonly(Q_orig), objective=objective, status=status, solve_seconds=elapsed
    )
