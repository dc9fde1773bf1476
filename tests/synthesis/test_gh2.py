"""Unit tests of the GH2 gain synthesis (SPEC §7), cross-checked against Riccati solutions.

Reference values come from scipy (solve_continuous_are, solve_continuous_lyapunov), never
from the LMI solver. Tolerances are stated where they are used.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.optimize as so

from fuzzyride.errors import SynthesisError
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis import gh2
from fuzzyride.synthesis.common import synthesize_common
from fuzzyride.synthesis.frames import h2_norm_sq
from fuzzyride.synthesis.gh2 import (
    GH2Result,
    GH2Synthesizer,
    effective_rho,
    synthesize_gh2,
    synthesize_rules,
)
from fuzzyride.synthesis.linear_model import linear_model, performance_outputs

MODEL = linear_model()


@pytest.fixture(scope="module")
def synth() -> GH2Synthesizer:
    return GH2Synthesizer(rho_bounds="squared")


def lqr_reference(lam: float, mu: float, road_scale: float = 1.0):
    """Riccati solution of min ||T_[e1;e2]r||^2 + mu ||T_eFr||^2 (the Lagrangian of GH2).

    Returns (K, max(J1, J2), JF) with the squared norms recomputed from Gramians.
    """
    po = performance_outputs(lam, MODEL)
    C = np.vstack([po.C1, po.C2])
    D = np.vstack([po.D1, po.D2])
    R = D.T @ D + mu * po.DF.T @ po.DF
    X = sla.solve_continuous_are(MODEL.A, MODEL.B2, C.T @ C, R, s=C.T @ D)
    K = -np.linalg.solve(R, MODEL.B2.T @ X + D.T @ C)
    Acl = MODEL.A + MODEL.B2 @ K
    B = MODEL.B1 * road_scale
    j1 = h2_norm_sq(Acl, B, po.C1 + po.D1 @ K)
    j2 = h2_norm_sq(Acl, B, po.C2 + po.D2 @ K)
    jF = h2_norm_sq(Acl, B, po.DF @ K)
    return K.reshape(-1), max(j1, j2), jF


def lqr_at_rho(lam: float, rho_eff: float):
    """The Lagrangian LQR whose effort norm equals rho_eff (multiplier found by brentq)."""

    def gap(log_mu: float) -> float:
        return math.log(lqr_reference(lam, 10.0**log_mu)[2]) - math.log(rho_eff)

    log_mu = so.brentq(gap, -11.0, 8.0, xtol=1e-13)
    return lqr_reference(lam, 10.0**log_mu)


def rel(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


# ----------------------------------------------------------------------------- h2_norm_sq


def test_h2_norm_first_order_closed_form():
    # 1/(s + a) has ||T||_2^2 = 1/(2a)
    assert math.isclose(h2_norm_sq([[-3.0]], [[1.0]], [[1.0]]), 1.0 / 6.0, rel_tol=1e-12)
    assert math.isclose(h2_norm_sq([[-3.0]], [[2.0]], [[5.0]]), 100.0 / 6.0, rel_tol=1e-12)


def test_h2_norm_infinite_cases():
    assert h2_norm_sq([[1.0]], [[1.0]], [[1.0]]) == math.inf  # unstable
    assert h2_norm_sq([[-1.0]], [[1.0]], [[1.0]], [[0.5]]) == math.inf  # feedthrough
    assert h2_norm_sq([[-1.0]], [[1.0]], [[1.0]], [[0.0]]) == pytest.approx(0.5)


# --------------------------------------------------------------- cross-check against Riccati


def test_unconstrained_comfort_lqr_does_not_exist():
    """Why the cross-check needs the effort multiplier: with lam = 1 and rho -> inf the
    H2-optimal problem is singular. The invariant zeros of (A, B2, C1, D1) lie on the
    imaginary axis (the body floats: double zero at 0, undamped wheel hop at sqrt(Kt/Mw)), so
    the Riccati equation with R = D1^T D1 has no stabilising solution and the infimum 0 of
    ||T_e1r||^2 is not attained; the effort bound is always active for lam in {0, 1}."""
    po = performance_outputs(1.0, MODEL)
    zeros = np.linalg.eigvals(MODEL.A - MODEL.B2 @ np.linalg.solve(po.D1, po.C1))
    assert np.max(np.abs(zeros.real)) < 1e-9
    assert np.max(np.abs(zeros.imag)) == pytest.approx(math.sqrt(190000.0 / 59.0), rel=1e-9)
    with pytest.raises((np.linalg.LinAlgError, ValueError)):
        sla.solve_continuous_are(
            MODEL.A, MODEL.B2, po.C1.T @ po.C1, po.D1.T @ po.D1, s=po.C1.T @ po.D1
        )


@pytest.mark.parametrize(
    ("lam", "mu", "k_rtol"),
    [
        (1.0, 10.0, 1e-3),
        (1.0, 1e-1, 2e-3),
        (1.0, 1e-3, 2e-2),  # strong gains: K is flat along a direction the norms hardly see
        (0.0, 10.0, 1e-3),
        (0.0, 1e-1, 1e-3),
        (0.0, 1e-3, 1e-3),
    ],
)
def test_matches_lagrangian_lqr(synth, lam, mu, k_rtol):
    """GH2 at rho = JF(mu) of the Riccati gain K_mu must return delta = J(K_mu) (rel. 1e-5)
    and K close to K_mu (relative 2-norm error k_rtol): by Lagrange duality K_mu solves the
    constrained problem with that rho."""
    K_ref, j_ref, jF_ref = lqr_reference(lam, mu)
    res = synth.solve(lam, jF_ref)
    assert res.delta == pytest.approx(j_ref, rel=1e-5)
    assert res.performance == pytest.approx(j_ref, rel=1e-5)
    assert res.h2_sq_eF == pytest.approx(jF_ref, rel=1e-5)
    assert rel(res.K, K_ref) < k_rtol


@pytest.mark.parametrize("lam", [1.0, 0.0])
def test_large_rho_matches_riccati(synth, lam):
    """rho ~ 1e6 (r in metres, squared reading): delta equals the Riccati optimum at the
    multiplier with JF(mu) = rho to relative 1e-4 (gains to 1e-2); this is the stiff regime
    where the rescaled second pass is needed. (The Riccati solution itself is only good to
    ~1e-5 here, so rho is taken as the reference's own JF.)"""
    K_ref, j_ref, jF_ref = lqr_at_rho(lam, 1e6)
    assert jF_ref == pytest.approx(1e6, rel=1e-4)
    res = synth.solve(lam, jF_ref)
    assert res.delta == pytest.approx(j_ref, rel=1e-4)
    assert rel(res.K, K_ref) < 1e-2
    assert res.h2_sq_eF == pytest.approx(jF_ref, rel=1e-4)


def test_rescaling_matters_in_the_stiff_regime():
    """Measured, not assumed: with r in metres and rho = 1e6 the fixed scaling alone is off."""
    _, j_ref, jF_ref = lqr_at_rho(1.0, 1e6)
    once = GH2Synthesizer(rho_bounds="squared", rescale_passes=0).solve(1.0, jF_ref)
    twice = GH2Synthesizer(rho_bounds="squared", rescale_passes=1).solve(1.0, jF_ref)
    assert twice.delta <= once.delta
    assert twice.delta == pytest.approx(j_ref, rel=1e-4)
    assert once.delta > j_ref * (1.0 + 1e-3)  # the single pass is ~1e-2 suboptimal here


# -------------------------------------------------------------------------- Gramian checks


@pytest.mark.parametrize(("lam", "rho"), [(0.5, 50.0), (0.9236, 95.7383), (0.4108, 43.5843)])
def test_norms_recomputed_from_gramians(synth, lam, rho):
    res = synth.solve(lam, rho)
    po = performance_outputs(lam, MODEL)
    K = res.K.reshape(1, -1)
    Acl = MODEL.A + MODEL.B2 @ K
    j1 = h2_norm_sq(Acl, MODEL.B1, po.C1 + po.D1 @ K)
    j2 = h2_norm_sq(Acl, MODEL.B1, po.C2 + po.D2 @ K)
    jF = h2_norm_sq(Acl, MODEL.B1, po.DF @ K)
    assert (j1, j2, jF) == pytest.approx((res.h2_sq_e1, res.h2_sq_e2, res.h2_sq_eF), rel=1e-9)
    assert max(j1, j2) == pytest.approx(res.delta, rel=1e-5)  # the active one equals delta
    assert jF <= rho * (1.0 + 1e-6)
    assert np.max(np.linalg.eigvals(Acl).real) < 0.0
    assert np.allclose(np.sort_complex(np.linalg.eigvals(Acl)), np.sort_complex(res.eigenvalues))
    assert 0.0 <= res.certificate_gap < 1e-5


@pytest.mark.parametrize("lam", [1.0, 0.5, 0.0])
def test_delta_monotone_in_rho_and_effort_tight_when_active(synth, lam):
    rhos = [5.0, 20.0, 80.0, 320.0, 1280.0, 5120.0]
    results = [synth.solve(lam, r) for r in rhos]
    deltas = [r.delta for r in results]
    for a, b in zip(deltas, deltas[1:], strict=False):
        assert b <= a * (1.0 + 1e-6)
    for i, r in enumerate(results):
        active = i + 1 < len(results) and deltas[i + 1] < deltas[i] * (1.0 - 1e-4)
        if active or lam in (0.0, 1.0):  # for lam in {0, 1} the bound is always active
            assert r.h2_sq_eF == pytest.approx(r.rho_eff, rel=1e-4)
        else:
            assert r.h2_sq_eF <= r.rho_eff * (1.0 + 1e-6)


def test_interior_lambda_optimum_saturates_without_effort():
    """For 0 < lam < 1 the min-max of two norms is attained with finite effort: beyond some
    rho the bound is slack and the gain no longer changes."""
    s = GH2Synthesizer(rho_bounds="squared", road_scale=0.01)
    a, b = s.solve(0.4108, 1e3), s.solve(0.4108, 1e5)
    assert a.h2_sq_eF < 0.1 * a.rho_eff
    assert b.delta == pytest.approx(a.delta, rel=1e-5)
    assert rel(b.K, a.K) < 1e-3
    assert a.h2_sq_e1 == pytest.approx(a.h2_sq_e2, rel=1e-4)  # the two norms balance


# ------------------------------------------------------------------------ readings (§10)


def test_rho_norm_reading_is_squared_reading_of_rho_squared(synth):
    s_norm = GH2Synthesizer(rho_bounds="norm")
    a = s_norm.solve(1.0, 34.7462)
    b = synth.solve(1.0, 34.7462**2)
    assert a.rho_eff == pytest.approx(34.7462**2)
    assert a.delta == b.delta
    assert np.array_equal(a.K, b.K)
    assert effective_rho(3.0, "norm") == 9.0 and effective_rho(3.0, "squared") == 3.0


def test_road_scale_only_rescales_norms(synth):
    """All squared norms scale with road_scale^2, so K(s, rho) = K(1 m, rho / s^2)."""
    s = 0.05
    a = GH2Synthesizer(rho_bounds="squared", road_scale=s).solve(0.0, 37.3661)
    b = synth.solve(0.0, 37.3661 / s**2)
    assert a.delta == pytest.approx(b.delta * s**2, rel=1e-5)
    assert rel(a.K, b.K) < 1e-3


# ------------------------------------------------------------------------------- failures


def test_tiny_rho_raises_with_context(synth):
    with pytest.raises(SynthesisError) as info:
        synth.solve(1.0, 1e-6)
    msg = str(info.value)
    assert "lam=1" in msg and "rho=1e-06" in msg and "status=infeasible" in msg


def test_genuinely_infeasible_effort_on_unstable_plant_raises():
    """A negative spring makes the passive car unstable: stabilising it needs a minimum
    effort, so a small rho is infeasible while a larger one is not."""
    s = GH2Synthesizer(PlantParameters(Ka=-5000.0), rho_bounds="squared")
    with pytest.raises(SynthesisError):
        s.solve(1.0, 1e-3)
    res = s.solve(1.0, 10.0)
    assert res.max_real_eigenvalue < 0.0 and res.h2_sq_eF <= 10.0


@pytest.mark.parametrize(
    ("lam", "rho"),
    [
        (-0.1, 10.0),
        (1.1, 10.0),
        (math.nan, 10.0),
        ("x", 10.0),
        (0.5, 0.0),
        (0.5, -1.0),
        (0.5, math.nan),
        (0.5, math.inf),
        (0.5, None),
    ],
)
def test_bad_input_raises_value_error_before_solving(synth, monkeypatch, lam, rho):
    def boom(*args, **kwargs):
        raise AssertionError("solver reached")

    monkeypatch.setattr(synth, "_solve_in", boom)
    monkeypatch.setattr(gh2, "_cached_synthesizer", boom)
    with pytest.raises(ValueError):
        synth.solve(lam, rho)
    with pytest.raises(ValueError):
        synthesize_gh2(lam, rho, rho_bounds="squared")
    with pytest.raises(ValueError):
        synthesize_rules([1.0, lam], [10.0, rho], rho_bounds="squared")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"road_scale": 0.0},
        {"road_scale": -1.0},
        {"road_scale": math.nan},
        {"rho_bounds": "sqrt"},
        {"scaling": "fancy"},
        {"margin": 0.0},
        {"rescale_passes": -1},
    ],
)
def test_bad_options_raise_value_error(kwargs):
    with pytest.raises(ValueError):
        GH2Synthesizer(**kwargs)


def test_rule_lists_must_match():
    with pytest.raises(ValueError):
        synthesize_rules([1.0, 0.0], [10.0], rho_bounds="squared")
    with pytest.raises(ValueError):
        synthesize_rules([], [], rho_bounds="squared")


# ------------------------------------------------------------------------ compiled problem


def test_repeated_solves_equal_fresh_problem(synth):
    pairs = [(1.0, 34.7462), (0.0, 37.3661), (0.9236, 95.7383), (0.4108, 43.5843), (1.0, 34.7462)]
    first = synth.solve(*pairs[0])
    program = synth.problem._cache.param_prog  # the DPP program compiled at the first solve
    again = [synth.solve(lam, rho) for lam, rho in pairs]
    assert synth.problem._cache.param_prog is program  # reused, never recompiled
    assert np.array_equal(again[-1].K, first.K)
    for (lam, rho), r in zip(pairs, again, strict=True):
        fresh = GH2Synthesizer(rho_bounds="squared").solve(lam, rho)
        # bitwise: the solver is not warm-started, so the history of solves does not matter
        assert np.array_equal(r.K, fresh.K)
        assert r.delta == fresh.delta


def test_one_call_functions_and_result_types():
    res = synthesize_gh2(1.0, 34.7462, rho_bounds="squared")
    assert isinstance(res, GH2Result) and res.K.shape == (4,) and res.status.startswith("optimal")
    rules = synthesize_rules([1.0, 0.0], [34.7462, 37.3661], rho_bounds="squared")
    assert len(rules) == 2 and np.allclose(rules[0].K, res.K, rtol=1e-9)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.delta = 0.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        res.K[0] = 0.0  # read-only array


# ---------------------------------------------------------------------------- common Q


def test_common_q_gives_common_lyapunov_matrix():
    lams, rhos = (1.0, 0.4108, 0.9264, 0.0), (43.5843, 43.5843, 61.5425, 40.6836)
    common = synthesize_common(lams, rhos, road_scale=0.05, rho_bounds="squared")
    alone = synthesize_rules(lams, rhos, road_scale=0.05, rho_bounds="squared")
    P = np.linalg.inv(common.Q)
    assert np.min(np.linalg.eigvalsh(common.Q)) > 0.0
    for r, a in zip(common.rules, alone, strict=True):
        assert r.max_real_eigenvalue < 0.0
        Acl = MODEL.A + MODEL.B2 @ r.K.reshape(1, -1)
        # Q bounds every rule's Gramian: Acl Q + Q Acl^T + B1s B1s^T <= 0
        B = MODEL.B1 * 0.05
        L = Acl @ common.Q + common.Q @ Acl.T + B @ B.T
        assert np.max(np.linalg.eigvalsh(0.5 * (L + L.T))) <= 1e-9 * np.linalg.norm(B @ B.T)
        # P = Q^-1 decreases along every vertex (congruence of the above); P spans 9 decades
        # in z_l units, so the check is relative to its largest eigenvalue.
        M = Acl.T @ P + P @ Acl
        ev = np.linalg.eigvalsh(0.5 * (M + M.T))
        assert ev[-1] < 1e-12 * abs(ev[0])
        assert r.performance <= r.delta * (1.0 + 1e-5)
        assert r.delta >= a.delta * (1.0 - 1e-5)  # sharing Q can only cost performance
        assert r.h2_sq_eF <= r.rho_eff * (1.0 + 1e-5)


def test_common_q_objectives():
    lams, rhos = (1.0, 0.0), (34.7462, 37.3661)
    s = synthesize_common(lams, rhos, objective="sum", rho_bounds="squared")
    m = synthesize_common(lams, rhos, objective="max", rho_bounds="squared")
    assert s.deltas.sum() <= m.deltas.sum() * (1.0 + 1e-6)
    assert m.deltas.max() <= s.deltas.max() * (1.0 + 1e-6)
    with pytest.raises(ValueError):
        synthesize_common(lams, rhos, objective="mean", rho_bounds="squared")


def test_an_infeasible_rho_names_the_smallest_feasible_one():
    """rho = 0.01 (norm reading) is below the effort margin: the error gives the smallest
    feasible rho, and the LMI indeed solves just above it and not just below."""
    from fuzzyride.errors import SynthesisError

    with pytest.raises(SynthesisError, match=r"rule 1: rho = 0.01 is below .* about ") as info:
        synthesize_rules([1.0, 0.0], [0.01, 37.0], rho_bounds="norm")
    least = float(str(info.value).split("about ")[1].split(" ")[0])
    synthesize_rules([1.0], [least * 1.01], rho_bounds="norm")
    with pytest.raises(SynthesisError):
        synthesize_rules([1.0], [least / 1.02], rho_bounds="norm")


def _norms(K, lam, road_scale=1.0):
    """(J1, J2, JF) of gain K from Gramians, and whether A + B2 K is stable."""
    po = performance_outputs(lam, MODEL)
    Kr = np.asarray(K).reshape(1, -1)
    Acl = MODEL.A + MODEL.B2 @ Kr
    B = MODEL.B1 * road_scale
    return (h2_norm_sq(Acl, B, po.C1 + po.D1 @ Kr), h2_norm_sq(Acl, B, po.C2 + po.D2 @ Kr),
            h2_norm_sq(Acl, B, po.DF @ Kr))


def test_an_intermediate_lambda_gain_is_locally_optimal():
    """lam = 0.5 (no Riccati equivalent): no gain near the LMI's K, in 400 random
    directions at 0.1-3 % of |K| per component, meets the effort bound with a smaller
    max(J1, J2) than 1e-4 below the LMI's (the independent oracle: the definition of the
    problem, evaluated from Gramians)."""
    lam, rho = 0.5, 40.0
    r = synthesize_gh2(lam, rho, rho_bounds="squared")
    best = max(r.h2_sq_e1, r.h2_sq_e2)
    rng = np.random.default_rng(7)
    K = np.asarray(r.K)
    better = []
    for _ in range(400):
        step = rng.choice([1e-3, 1e-2, 3e-2]) * rng.standard_normal(4) * np.abs(K)
        j1, j2, jF = _norms(K + step, lam)
        if jF <= rho and max(j1, j2) < best * (1 - 1e-4):
            better.append((max(j1, j2) / best - 1, step))
    assert not better, better[:3]
    assert r.h2_sq_eF == pytest.approx(rho, rel=1e-3)  # the effort bound is active


def test_the_verification_refuses_a_solution_whose_norms_exceed_its_bounds():
    """The check behind every returned gain, fed a real gain with bounds set below what it
    achieves: delta between J1 and J2 (the larger counts), rho below its effort."""
    lam, rho = 0.5, 40.0
    r = synthesize_gh2(lam, rho, rho_bounds="squared")
    j1, j2, jF = r.h2_sq_e1, r.h2_sq_e2, r.h2_sq_eF
    assert abs(j1 - j2) > 1e-3 * max(j1, j2)  # the two norms differ, so min/max matters
    ok, _ = gh2._verify(MODEL, np.asarray(r.K), lam, rho, r.delta, 1.0, 1e-5, "ok")
    np.testing.assert_allclose(ok, (j1, j2, jF), rtol=1e-9)
    between = 0.5 * (j1 + j2)
    with pytest.raises(SynthesisError, match="exceeds delta"):
        gh2._verify(MODEL, np.asarray(r.K), lam, rho, between, 1.0, 1e-5, "forced")
    with pytest.raises(SynthesisError, match="exceeds rho_eff"):
        gh2._verify(MODEL, np.asarray(r.K), lam, 0.99 * jF, r.delta, 1.0, 1e-5, "forced")
    with pytest.raises(SynthesisError, match="does not stabilise"):
        gh2._verify(MODEL, np.array([0.0, 0.0, 0.0, 1e9]), lam, rho, r.delta, 1.0, 1e-5, "x")
