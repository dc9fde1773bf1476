"""Unit tests of the common-Lyapunov (quadratic stability) certificate.

Independent reference: for two Hurwitz matrices whose difference has rank one (two gains on the
single-input plant: A1 - A2 = B2 (K1 - K2)), a common quadratic Lyapunov function exists if
and only if the product A1 A2 has no real negative eigenvalue (Shorten & Narendra, 2003).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as ss

from fuzzyride.errors import SynthesisError
from fuzzyride.synthesis.common import synthesize_common
from fuzzyride.synthesis.gh2 import synthesize_rules
from fuzzyride.synthesis.linear_model import linear_model
from fuzzyride.synthesis.stability import (
    StabilityCertificate,
    common_lyapunov,
    require_quadratic_stability,
)

MODEL = linear_model()
C4FS = ((1.0, 0.4108, 0.9264, 0.0), (43.5843, 43.5843, 61.5425, 40.6836))
C2FS = ((1.0, 0.0), (34.7462, 37.3661))


def closed_loop(K) -> np.ndarray:
    return MODEL.A + MODEL.B2 @ np.reshape(K, (1, -1))


def max_real(K) -> float:
    return float(np.max(np.linalg.eigvals(closed_loop(K)).real))


def gain_for_polynomial(cubic, w: float = 10.0) -> np.ndarray:
    """Gain placing the closed-loop poles at the roots of (s + w) * cubic(s / w) * w^3."""
    poly = np.polymul([1.0, w], np.asarray(cubic) * w ** np.arange(len(cubic)))
    return -ss.place_poles(MODEL.A, MODEL.B2, np.roots(poly)).gain_matrix.reshape(-1)


def shorten_narendra_cqlf(K1, K2) -> bool:
    ev = np.linalg.eigvals(closed_loop(K1) @ closed_loop(K2))
    real_negative = [e for e in ev if abs(e.imag) <= 1e-9 * abs(e) and e.real < 0.0]
    return not real_negative


@pytest.fixture(scope="module")
def nonconvex_pair():
    """Two stabilising gains whose average is unstable: the cubics s^3 + .1 s^2 + .1 s + .009
    and s^3 + 10 s^2 + 10 s + 99 are Hurwitz (a b > c), their average is not (25.5 < 49.5);
    the characteristic polynomial is affine in K for a single input."""
    K1 = gain_for_polynomial([1.0, 0.1, 0.1, 0.009])
    K2 = gain_for_polynomial([1.0, 10.0, 10.0, 99.0])
    assert max_real(K1) < 0.0 and max_real(K2) < 0.0
    assert max_real(0.5 * (K1 + K2)) > 1.0
    return K1, K2


def test_common_q_gains_are_certified():
    common = synthesize_common(*C4FS, road_scale=0.05, rho_bounds="squared")
    cert = common_lyapunov(common.gains)
    assert isinstance(cert, StabilityCertificate)
    assert cert.quadratically_stable and bool(cert) and cert.status == "certified"
    assert cert.lmi_margin > 0.0 and cert.max_lyapunov_eigenvalue < 0.0
    assert all(v < 0.0 for v in cert.vertex_max_real) and len(cert.vertex_max_real) == 4
    P = cert.P
    assert P is not None and np.min(np.linalg.eigvalsh(P)) > 0.0
    for K in common.gains:
        M = closed_loop(K).T @ P + P @ closed_loop(K)
        ev = np.linalg.eigvalsh(0.5 * (M + M.T))
        assert ev[-1] < 1e-12 * abs(ev[0])  # relative: P spans many decades in z_l units


def test_accepts_gh2_results_and_single_stable_gain():
    rules = synthesize_rules(*C2FS, rho_bounds="squared")
    assert common_lyapunov(rules).quadratically_stable  # r in metres, squared: certified
    assert common_lyapunov([np.zeros(4)]).quadratically_stable  # passive car


def test_unstable_vertex_is_false_not_an_error():
    stiff_positive = np.array([5.0e4, 0.0, 0.0, 0.0])  # net spring Ka - 5e4 < 0
    assert max_real(stiff_positive) > 0.0
    cert = common_lyapunov([np.zeros(4), stiff_positive])
    assert not cert.quadratically_stable
    assert cert.status == "vertex_unstable" and cert.P is None
    assert cert.vertex_max_real[0] < 0.0 < cert.vertex_max_real[1]
    assert math.isnan(cert.lmi_margin)
    with pytest.raises(SynthesisError):
        require_quadratic_stability([stiff_positive])


def test_stable_vertices_with_unstable_average_are_not_quadratically_stable(nonconvex_pair):
    cert = common_lyapunov(list(nonconvex_pair))
    assert not cert.quadratically_stable
    assert cert.status == "no_certificate" and cert.lmi_margin < 0.0
    assert all(v < 0.0 for v in cert.vertex_max_real)


def test_agrees_with_shorten_narendra(nonconvex_pair):
    pairs = [nonconvex_pair, tuple(synthesize_common(*C2FS, road_scale=0.05).gains)]
    for road_scale, rho_bounds in [(1.0, "squared"), (1.0, "norm"), (0.05, "squared")]:
        rules = synthesize_rules(*C2FS, road_scale=road_scale, rho_bounds=rho_bounds)
        pairs.append((rules[0].K, rules[1].K))
    answers = []
    for K1, K2 in pairs:
        expected = shorten_narendra_cqlf(K1, K2)
        assert common_lyapunov([K1, K2]).quadratically_stable is expected
        answers.append(expected)
    assert True in answers and False in answers  # both outcomes exercised


@pytest.mark.parametrize(
    "gains",
    [[], [np.zeros(3)], [np.array([1.0, 2.0, math.nan, 0.0])], [np.zeros((2, 4))]],
)
def test_bad_gains_raise_value_error(gains):
    with pytest.raises(ValueError):
        common_lyapunov(gains)


@pytest.mark.parametrize("kwargs", [{"kappa": 1.0}, {"kappa": math.inf}, {"margin": 0.0}])
def test_bad_options_raise_value_error(kwargs):
    with pytest.raises(ValueError):
        common_lyapunov([np.zeros(4)], **kwargs)
