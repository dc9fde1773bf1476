"""Tests written for the survivors of the mutation campaign (benchmarks/mutation.py,
docs/mutation.md) over the verification of synthesis/gh2.py (_verify, verified_candidate)
and the LMI assembly (frames.py: the scaled coordinates and the four LMIs of a rule).

The gain is a Riccati (LQR) gain and the reference norms come from scipy's Lyapunov
solver, written out here; the LMIs are evaluated at given points, not solved: each test
takes milliseconds.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from fuzzyride.errors import SynthesisError
from fuzzyride.synthesis import gh2
from fuzzyride.synthesis.frames import Frame
from fuzzyride.synthesis.linear_model import linear_model, performance_outputs

MODEL = linear_model()
LAM = 0.4


def _lqr_gain(lam: float = LAM, mu: float = 1e-2) -> np.ndarray:
    po = performance_outputs(lam, MODEL)
    C = np.vstack([po.C1, po.C2])
    D = np.vstack([po.D1, po.D2])
    R = D.T @ D + mu * po.DF.T @ po.DF
    X = sla.solve_continuous_are(MODEL.A, MODEL.B2, C.T @ C, R, s=C.T @ D)
    return -np.linalg.solve(R, MODEL.B2.T @ X + D.T @ C).reshape(-1)


def _norms(K: np.ndarray, lam: float, road_scale: float) -> tuple[float, float, float]:
    """trace(C P C^T) with A P + P A^T + B B^T = 0, for the three performance outputs."""
    Kr = K.reshape(1, -1)
    A = MODEL.A + MODEL.B2 @ Kr
    B = MODEL.B1 * road_scale
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    po = performance_outputs(lam, MODEL)
    outs = (po.C1 + po.D1 @ Kr, po.C2 + po.D2 @ Kr, po.DF @ Kr)
    return tuple(float(np.trace(c @ P @ c.T)) for c in outs)


K = _lqr_gain()
J = _norms(K, LAM, 1.0)


def test_mutant_verify_returns_the_gramian_norms_and_the_closed_loop_eigenvalues():
    assert J[0] != J[1] and min(J) > 0.0
    h2, eig = gh2._verify(MODEL, K, LAM, J[2], max(J[:2]), 1.0, 1e-9, "t")
    np.testing.assert_allclose(h2, J, rtol=1e-9)
    ref = np.linalg.eigvals(MODEL.A + np.outer(MODEL.B2[:, 0], K))
    np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex(ref), rtol=1e-9)


def test_mutant_verify_scales_the_norms_with_the_road_squared():
    j4 = _norms(K, LAM, 2.0)
    np.testing.assert_allclose(j4, 4.0 * np.asarray(J), rtol=1e-9)
    h2, _ = gh2._verify(MODEL, K, LAM, j4[2], max(j4[:2]), 2.0, 1e-9, "t")
    np.testing.assert_allclose(h2, j4, rtol=1e-9)


@pytest.mark.parametrize("which", ["delta", "rho"])
def test_mutant_verify_accepts_within_rtol_and_refuses_beyond(which):
    rtol = 1e-3
    top = max(J[:2]) if which == "delta" else J[2]
    other = max(J[:2]) if which == "rho" else J[2]

    def verify(bound):
        delta, rho = (bound, other) if which == "delta" else (other, bound)
        return gh2._verify(MODEL, K, LAM, rho, delta, 1.0, rtol, "t")

    verify(top)                      # the bound met exactly
    verify(top * (1.0 - 0.5 * rtol))  # below it, within the tolerance
    verify(top * 2.0)                # well above
    with pytest.raises(SynthesisError, match="exceeds"):
        verify(top * (1.0 - 2.0 * rtol))


def test_mutant_verify_accepts_bounds_met_with_equality_and_no_tolerance():
    """A bound equal to the recomputed norm is met (the LMI bounds are <=), also with
    rtol = 0: the norms recomputed once are fed back as the bounds."""
    h2, _ = gh2._verify(MODEL, K, LAM, 1e12, 1e12, 1.0, 0.0, "t")
    again, _ = gh2._verify(MODEL, K, LAM, h2[2], max(h2[:2]), 1.0, 0.0, "t")
    assert again == h2


def test_mutant_verify_refuses_non_finite_gains_and_bounds():
    bad = K.copy()
    bad[2] = np.nan
    with pytest.raises(SynthesisError, match="not finite"):
        gh2._verify(MODEL, bad, LAM, J[2], max(J[:2]), 1.0, 1e-9, "t")
    with pytest.raises(SynthesisError, match="not finite"):
        gh2._verify(MODEL, K, LAM, J[2], float("nan"), 1.0, 1e-9, "t")
    with pytest.raises(SynthesisError, match="not finite"):
        gh2._verify(MODEL, K, LAM, J[2], float("inf"), 1.0, 1e-9, "t")


def test_mutant_verify_refuses_an_unstable_closed_loop():
    # positive feedback of the travel rate: one eigenvalue in the right half plane
    K_bad = np.array([0.0, 5e4, 0.0, 0.0])
    assert np.max(np.linalg.eigvals(MODEL.A + np.outer(MODEL.B2[:, 0], K_bad)).real) > 0
    with pytest.raises(SynthesisError, match="does not stabilise"):
        gh2._verify(MODEL, K_bad, LAM, 1e12, 1e12, 1.0, 1e-9, "t")


T = np.diag([0.02, 0.5, 0.005, 0.8])
FRAME = Frame(T=T, Tinv=np.linalg.inv(T), f=1500.0, sigma=2.5)
QS = np.array([[2.0, 0.3, 0.1, 0.0], [0.3, 1.5, 0.0, 0.2], [0.1, 0.0, 1.0, 0.1],
               [0.0, 0.2, 0.1, 0.7]])


def _scaled(K_orig):
    """Ws with frame.gain(Ws Qs^-1) = K_orig: Ks = K T / f, Ws = Ks Qs."""
    Ks = K_orig.reshape(1, -1) @ T / FRAME.f
    return Ks @ QS


def test_mutant_verified_candidate_recovers_the_gain_and_the_bound():
    Ws = _scaled(K)
    delta_s = max(J[:2]) / FRAME.sigma
    c = gh2.verified_candidate(MODEL, FRAME, QS, Ws, delta_s, LAM, J[2], 1.0, 1e-9, "solved",
                               "t")
    np.testing.assert_allclose(c.K, K, rtol=1e-10)
    assert c.delta == pytest.approx(max(J[:2]), rel=1e-12)
    np.testing.assert_allclose(c.h2, J, rtol=1e-9)
    assert c.status == "solved" and len(c.eig) == 4


def test_mutant_verified_candidate_refuses_bad_solutions():
    Ws = _scaled(K)
    delta_s = max(J[:2]) / FRAME.sigma
    args = (LAM, J[2], 1.0, 1e-9, "solved", "t")
    # refused before any gain is formed: a plain SynthesisError, not the verification's
    # (which would carry a NaN gain into a rescaled pass)
    for Q, W in ((QS * np.nan, Ws), (QS, Ws * np.inf)):
        with pytest.raises(SynthesisError, match="not finite") as bad:
            gh2.verified_candidate(MODEL, FRAME, Q, W, delta_s, *args)
        assert type(bad.value) is SynthesisError
    with pytest.raises(SynthesisError, match="singular"):
        gh2.verified_candidate(MODEL, FRAME, np.zeros((4, 4)), Ws, delta_s, *args)
    with pytest.raises(gh2._VerificationError, match="exceeds delta") as err:
        gh2.verified_candidate(MODEL, FRAME, QS, Ws, 0.5 * delta_s, *args)
    np.testing.assert_allclose(err.value.K, K, rtol=1e-10)  # carried for a rescaled pass


# --------------------------------------------------------------------- the LMI assembly
# (frames.Frame.data, Frame.gain, fixed_frame, principal_frame, rule_constraints): the
# matrices checked entry by entry against the inequalities of SPEC §7 written out in
# numpy, the frames against the properties that define them.

ROT = np.array([[1.0, 0.2, 0.0, -0.1], [0.0, 1.0, 0.3, 0.0], [0.1, 0.0, 1.0, 0.2],
                [0.0, -0.2, 0.0, 1.0]])
T2 = np.diag([0.03, 0.4, 0.007, 0.9]) @ ROT  # a full (not diagonal) change of coordinates
FRAME2 = Frame(T=T2, Tinv=np.linalg.inv(T2), f=900.0, sigma=3.5)


def test_mutant_frame_data_is_the_model_in_the_scaled_coordinates():
    """z = T zs, F = f Fs, r = road_scale rs / sqrt(sigma): zs' = T^-1 A T zs + ..., so
    T A_s = A T, T B2_s = f B2, T G_s T^T = road_scale^2 B1 B1^T / sigma, the output rows
    C T and D f (no inverse used in the checks)."""
    lam, road = 0.3, 0.05
    d = FRAME2.data(MODEL, road, lam)
    po = performance_outputs(lam, MODEL)
    np.testing.assert_allclose(T2 @ d["A"], MODEL.A @ T2, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(T2 @ d["B2"], 900.0 * MODEL.B2, rtol=1e-12, atol=1e-16)
    G_ref = road**2 * MODEL.B1 @ MODEL.B1.T / 3.5
    np.testing.assert_allclose(T2 @ d["G"] @ T2.T, G_ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(d["G"], d["G"].T)
    for key, ref in (("c1", po.C1 @ T2), ("c2", po.C2 @ T2), ("d1", 900.0 * po.D1),
                     ("d2", 900.0 * po.D2), ("dF", 900.0 * po.DF)):
        np.testing.assert_allclose(d[key], ref, rtol=1e-12, atol=0.0, err_msg=key)
    assert d["c1"].shape == (1, 4) and d["dF"].shape == (1, 1)


def test_mutant_frame_gain_is_the_scaled_gain_in_original_units():
    """F = f Fs = f Ks zs = f Ks T^-1 z: K T = f Ks."""
    Ks = np.array([0.3, -1.2, 2.0, 0.05])
    K_orig = FRAME2.gain(Ks.reshape(1, -1))
    assert K_orig.shape == (4,)
    np.testing.assert_allclose(K_orig @ T2, 900.0 * Ks, rtol=1e-12)


def _loop(model, K0):
    return model.A + model.B2 @ K0


@pytest.mark.parametrize("scaling", ["diagonal", "absolute"])
@pytest.mark.parametrize("Ka", [None, -5000.0])
def test_mutant_fixed_frame_gives_unit_variances_in_the_reference_loop(scaling, Ka):
    """The first frame is taken from the reference loop: the passive car (K0 = 0) when it is
    stable, else the loop closed by frames.reference_gain (a negative spring). sigma is
    that loop's ||T_e1r||^2 at lam = 1 (here from the observability Gramian, B^T Lo B); its
    scaled states (z_l, or the absolute displacements and velocities) have unit variance
    relative to sigma; the force unit is FORCE_SCALE."""
    from fuzzyride.fmus.parameters import FORCE_SCALE, PlantParameters
    from fuzzyride.synthesis.frames import ABSOLUTE_TO_Z, fixed_frame, reference_gain

    model = MODEL if Ka is None else linear_model(PlantParameters(Ka=Ka))
    road = 0.05
    fr = fixed_frame(model, road, scaling)
    K0 = reference_gain(model)
    assert bool(np.any(K0 != 0.0)) is (Ka is not None)
    Acl = _loop(model, K0)
    assert np.max(np.linalg.eigvals(Acl).real) < 0.0
    po = performance_outputs(1.0, model)
    C = po.C1 + po.D1 @ K0
    Lo = sla.solve_continuous_lyapunov(Acl.T, -C.T @ C)
    B = model.B1 * road
    assert fr.sigma == pytest.approx(float((B.T @ Lo @ B)[0, 0]), rel=1e-9)
    assert fr.f == FORCE_SCALE
    np.testing.assert_allclose(fr.Tinv @ fr.T, np.eye(4), atol=1e-12)
    P0 = sla.solve_continuous_lyapunov(Acl, -B @ B.T)
    Ps = fr.Tinv @ P0 @ fr.Tinv.T / fr.sigma
    np.testing.assert_allclose(np.diag(Ps), np.ones(4), rtol=1e-9)
    S = ABSOLUTE_TO_Z if scaling == "absolute" else np.eye(4)
    D = np.linalg.solve(S, fr.T)  # T = S diag(std): the rest is diagonal, positive
    np.testing.assert_allclose(D, np.diag(np.diag(D)), atol=1e-15 * np.max(D))
    assert np.all(np.diag(D) > 0.0)


def test_mutant_fixed_frame_none_is_the_identity():
    from fuzzyride.synthesis.frames import fixed_frame

    fr = fixed_frame(MODEL, 0.05, "none")
    np.testing.assert_array_equal(fr.T, np.eye(4))
    np.testing.assert_array_equal(fr.Tinv, np.eye(4))
    assert (fr.f, fr.sigma) == (1.0, 1.0)
    with pytest.raises(ValueError, match="scaling must be one of"):
        fixed_frame(MODEL, 0.05, "other")


def test_mutant_principal_frame_factors_the_gramian():
    """T T^T = P / sigma along P's principal axes (eigenvalues below 1e-9 of the largest
    raised to it), T^-1 its inverse, f and sigma kept; P is symmetrised first."""
    from fuzzyride.synthesis.frames import principal_frame

    P = ROT @ np.diag([4.0, 0.5, 2e-3, 1e-5]) @ ROT.T
    skew = np.zeros((4, 4))
    skew[0, 1], skew[1, 0] = 1e-3, -1e-3
    fr = principal_frame(P + skew, FRAME2)
    assert (fr.f, fr.sigma) == (FRAME2.f, FRAME2.sigma)
    np.testing.assert_allclose(fr.T @ fr.T.T, P / 3.5, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(fr.Tinv @ fr.T, np.eye(4), atol=1e-9)
    # an ill-conditioned P: the small eigenvalues floored at 1e-9 of the largest
    U, _ = np.linalg.qr(ROT)
    ev = np.array([1e-16, 1e-12, 0.3, 2.0])
    fr = principal_frame(3.5 * U @ np.diag(ev) @ U.T, FRAME2)
    got = np.sort(np.linalg.eigvalsh(fr.T @ fr.T.T))
    np.testing.assert_allclose(got, [2e-9, 2e-9, 0.3, 2.0], rtol=1e-6)
    np.testing.assert_allclose(fr.Tinv @ fr.T, np.eye(4), atol=1e-6)


def _lmi_values():
    """The four LMIs' matrices at a given point (Q, W, delta), built by rule_constraints
    from numeric data, and the same matrices written out in numpy."""
    import cvxpy as cp

    from fuzzyride.synthesis.frames import rule_constraints

    d = FRAME2.data(MODEL, 0.05, 0.3)
    Qv = QS * 0.01
    Wv = np.array([[0.4, -0.2, 0.1, 0.3]])
    delta_v, rho_v, margin = 1.7, 2.9, 1e-3
    Q = cp.Variable((4, 4), symmetric=True)
    W = cp.Variable((1, 4))
    delta = cp.Variable()
    Q.value, W.value, delta.value = Qv, Wv, delta_v
    cons = rule_constraints(d, Q, W, delta, rho_v, margin)
    # each constraint is "M is positive semidefinite"; M as the SPEC writes it
    L = d["A"] @ Qv + Qv @ d["A"].T + d["B2"] @ Wv + Wv.T @ d["B2"].T + d["G"]
    ref = [-margin * np.eye(4) - L]
    for corner, row in ((delta_v, d["c1"] @ Qv + d["d1"] @ Wv),
                        (delta_v, d["c2"] @ Qv + d["d2"] @ Wv),
                        (rho_v - margin, d["dF"] @ Wv)):
        ref.append(np.block([[np.array([[corner]]), row], [row.T, Qv]]))
    return cons, ref


def test_mutant_rule_constraints_are_the_specs_four_lmis():
    cons, ref = _lmi_values()
    assert len(cons) == 4
    for i, (c, m) in enumerate(zip(cons, ref, strict=True)):
        got = np.asarray(c.expr.value)
        assert got.shape == m.shape, i
        np.testing.assert_allclose(got, m, rtol=1e-12, atol=1e-15, err_msg=f"LMI {i}")
        np.testing.assert_allclose(got, got.T, rtol=0, atol=1e-15)


def test_mutant_rule_constraints_hold_at_a_known_feasible_point():
    """A stabilising gain K, Q its closed-loop Gramian plus margin, W = K Q, delta and rho
    above the norms: every LMI holds (the Lyapunov one with the margin); delta or rho
    below the norms, or Q of a destabilising gain, violate one."""
    import cvxpy as cp

    from fuzzyride.synthesis.frames import rule_constraints

    fr, road, lam, margin = FRAME2, 0.05, LAM, 1e-6
    d = fr.data(MODEL, road, lam)
    Ks = (K.reshape(1, -1) @ T2 / fr.f)  # the scaled gain of the Riccati gain K
    As = d["A"] + d["B2"] @ Ks
    Qv = sla.solve_continuous_lyapunov(As, -(d["G"] + 2 * margin * np.eye(4)))
    Wv = Ks @ Qv
    # the norms in the scaled frame: J / sigma (squared norms are divided by sigma)
    j = _norms(K, lam, road)
    Q = cp.Variable((4, 4), symmetric=True)
    W = cp.Variable((1, 4))
    delta = cp.Variable()

    def least_eigs(delta_v, rho_v, Qv=Qv, Wv=Wv):
        Q.value, W.value, delta.value = 0.5 * (Qv + Qv.T), Wv, delta_v
        cons = rule_constraints(d, Q, W, delta, rho_v, margin)
        return [float(np.min(np.linalg.eigvalsh(np.asarray(c.expr.value)))) for c in cons]

    ok = least_eigs(1.01 * max(j[:2]) / fr.sigma, 1.01 * j[2] / fr.sigma + margin)
    assert min(ok) > -1e-12
    worst = 1 + int(j[1] > j[0])  # the block of the larger of e1, e2
    assert least_eigs(0.98 * max(j[:2]) / fr.sigma, 1.01 * j[2] / fr.sigma + margin)[worst] < 0
    assert least_eigs(1.01 * max(j[:2]) / fr.sigma, 0.98 * j[2] / fr.sigma)[3] < 0
    Wbad = -3.0 * Ks @ Qv  # the gain -3 K (max Re eig = +39 /s): no Q > 0 satisfies it
    assert least_eigs(10 * max(j[:2]), 10 * j[2], Wv=Wbad)[0] < 0


# ------------------------------------------------------- the synthesizer's passes (gh2_lmi)
# GH2Synthesizer.solve with its LMI solve replaced by scripted passes (the gain K above,
# chosen deltas), and a few real solves counted through solve_quietly.


@pytest.fixture(scope="module")
def synth005():
    return gh2.GH2Synthesizer(road_scale=0.05, rho_bounds="squared", rescale_passes=1)


class Passes:
    """Stands in for GH2Synthesizer._solve_in: pass k returns ``script[k]`` (a delta, or an
    exception to raise) and records the frame it was given."""

    def __init__(self, script):
        self.script, self.frames = list(script), []

    def __call__(self, frame, lam, rho_eff, where):
        self.frames.append(frame)
        step = self.script[len(self.frames) - 1]
        if isinstance(step, Exception):
            raise step
        return gh2.Candidate(K=K * (1.0 + 0.01 * len(self.frames)), delta=step,
                             h2=(1.0, 2.0, 3.0), eig=np.array([-1.0 + 0j]), status="optimal")


def _scripted(synth, monkeypatch, script, passes=1):
    run = Passes(script)
    monkeypatch.setattr(synth, "_solve_in", run)
    monkeypatch.setattr(synth, "rescale_passes", passes)
    return run


@pytest.mark.parametrize("deltas, kept", [([1.0, 2.0], 0), ([2.0, 1.0], 1), ([1.0, 1.0], 0),
                                          ([3.0, 2.0, 2.5], 1), ([3.0, 2.0, 1.0], 2)])
def test_mutant_solve_keeps_the_first_pass_with_the_least_delta(synth005, monkeypatch,
                                                                deltas, kept):
    run = _scripted(synth005, monkeypatch, deltas, passes=len(deltas) - 1)
    res = synth005.solve(LAM, 1.0)
    assert len(run.frames) == len(deltas) and res.passes == len(deltas)
    assert type(res.kept_pass) is int and res.kept_pass == kept
    assert res.delta == deltas[kept]
    np.testing.assert_allclose(res.K, K * (1.0 + 0.01 * (kept + 1)), rtol=1e-15)


def test_mutant_solve_rescales_along_the_closed_loop_gramian(synth005, monkeypatch):
    """Pass 1 runs in the principal axes of the closed-loop Gramian of pass 0's gain, with
    the road in road_scale units: T T^T = P / sigma."""
    run = _scripted(synth005, monkeypatch, [1.0, 2.0])
    synth005.solve(LAM, 1.0)
    assert run.frames[0] is synth005._frame
    K1 = (K * 1.01).reshape(1, -1)
    B = MODEL.B1 * 0.05
    P = sla.solve_continuous_lyapunov(MODEL.A + MODEL.B2 @ K1, -B @ B.T)
    fr = run.frames[1]
    assert fr.sigma == synth005._frame.sigma and fr.f == synth005._frame.f
    np.testing.assert_allclose(fr.T @ fr.T.T, P / fr.sigma, rtol=1e-7,
                               atol=1e-7 * np.max(np.abs(P)) / fr.sigma)


def test_mutant_solve_does_not_rescale_from_a_gain_that_does_not_stabilise(synth005,
                                                                         monkeypatch):
    """A verification failure with an unstable gain (closed-loop eigenvalue +0.5 /s) ends
    the passes: there are no principal axes to take from it."""
    from scipy.signal import place_poles

    K_bad = -place_poles(MODEL.A, MODEL.B2, [0.5, -10.0, -20.0, -30.0]).gain_matrix[0]
    assert max(np.linalg.eigvals(MODEL.A + np.outer(MODEL.B2[:, 0], K_bad)).real) == \
        pytest.approx(0.5)
    err = gh2._VerificationError("does not stabilise", K_bad)
    run = _scripted(synth005, monkeypatch, [err, 1.0])
    with pytest.raises(SynthesisError, match="does not stabilise"):
        synth005.solve(LAM, 1.0)
    assert len(run.frames) == 1


def test_mutant_solve_stops_at_a_pass_that_is_not_solved(synth005, monkeypatch):
    run = _scripted(synth005, monkeypatch, [SynthesisError("infeasible"), 1.0])
    with pytest.raises(SynthesisError, match="^infeasible$"):
        synth005.solve(LAM, 1.0)
    assert len(run.frames) == 1
    run = _scripted(synth005, monkeypatch, [1.0, SynthesisError("x"), 0.5], passes=2)
    res = synth005.solve(LAM, 1.0)
    assert len(run.frames) == 2 and res.passes == 2 and res.kept_pass == 0


@pytest.mark.parametrize("passes", [0, 2])
def test_mutant_solve_counts_its_solves_and_times_them(monkeypatch, passes):
    import time

    from fuzzyride.synthesis import frames

    calls = []
    real = frames.solve_quietly

    def counted(problem, options):
        calls.append(1)
        real(problem, options)

    monkeypatch.setattr(gh2, "solve_quietly", counted)
    s = gh2.GH2Synthesizer(rho_bounds="squared", rescale_passes=passes)
    t0 = time.perf_counter()
    res = s.solve(LAM, 50.0)
    wall = time.perf_counter() - t0
    assert res.passes == len(calls) == 1 + passes
    assert 0.0 < res.solve_seconds <= wall


def test_mutant_synthesizer_arguments():
    from fuzzyride.fmus.parameters import PlantParameters

    s = gh2.GH2Synthesizer(plant=PlantParameters(Mb=300.0), rescale_passes=0)
    assert s.plant.Mb == 300.0
    with pytest.raises(TypeError):
        gh2.GH2Synthesizer(None, 0.1)  # the options are keyword-only
    with pytest.raises(ValueError, match="rescale_passes"):
        gh2.GH2Synthesizer(rescale_passes=1.5)
