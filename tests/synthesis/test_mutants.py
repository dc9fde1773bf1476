"""Tests written for the survivors of the mutation campaign (benchmarks/mutation.py,
docs/mutation.md) over the verification of synthesis/gh2.py (_verify, verified_candidate).

The gain is a Riccati (LQR) gain and the reference norms come from scipy's Lyapunov
solver, written out here: no LMI solve, so each test takes milliseconds.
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
