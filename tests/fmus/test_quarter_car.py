"""Unit tests of the plant's pure functions against the linear model and closed forms."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus.parameters import PlantParameters, bump_road
from fuzzyride.synthesis.linear_model import linear_model

P = PlantParameters()


def test_reduced_mass_is_the_papers_M():
    assert P.M == pytest.approx(49.03, abs=0.01)


def test_derivatives_match_the_linear_model_inside_the_rattle_space():
    c = qc.PlantConstants(P, passive=False)
    lm = linear_model(P)
    rng = np.random.default_rng(1)
    for _ in range(20):
        z = rng.normal(scale=[0.02, 0.3, 0.02, 0.3])
        F, r = rng.normal(scale=500.0), rng.normal(scale=0.02)
        dz = qc.derivatives(*z, F, 0.0, r, c)[:4]
        ref = lm.A @ z + lm.B1[:, 0] * r + lm.B2[:, 0] * F
        np.testing.assert_allclose(dz, ref, rtol=1e-12, atol=1e-9)
        acc = qc.body_acceleration(z[0], z[1], F, c)
        assert acc == pytest.approx(float(lm.C_acc[0] @ z + lm.D_acc[0, 0] * F), rel=1e-12)


def test_locked_actuator_is_a_stiff_spring():
    # u = 0: dF/dt = -beta F - alpha A_p^2 z2  (alpha A_p^2 = 5.07e6 N/m)
    c = qc.PlantConstants(P, passive=False)
    dF = qc.derivatives(0.0, 0.1, 0.0, 0.0, 100.0, 0.0, 0.0, c)[4]
    assert dF == pytest.approx(-P.beta * 100.0 - P.alpha * P.A_p**2 * 0.1)
    assert P.alpha * P.A_p**2 == pytest.approx(5.067e6, rel=1e-3)


def test_valve_flow_signs():
    Ps, inv = P.Ps, 1.0 / P.A_p
    assert qc.valve_flow(0.0, 1.0, Ps, inv) == pytest.approx(math.sqrt(Ps))
    assert qc.valve_flow(1000.0, 1.0, Ps, inv) == pytest.approx(math.sqrt(Ps - 1000.0 * inv))
    assert qc.valve_flow(1000.0, -1.0, Ps, inv) == pytest.approx(math.sqrt(Ps + 1000.0 * inv))
    # beyond Ps A_p the flow reverses
    assert qc.valve_flow(5000.0, 1.0, Ps, inv) == pytest.approx(-math.sqrt(5000.0 * inv - Ps))


def test_stop_force_only_pushes_and_only_beyond_the_limit():
    zm, ks, cs = 0.08, 5e6, 5e3
    assert qc.stop_force(0.079, 1.0, zm, ks, cs) == 0.0
    assert qc.stop_force(0.081, 0.0, zm, ks, cs) == pytest.approx(ks * 0.001)
    assert qc.stop_force(-0.081, 0.0, zm, ks, cs) == pytest.approx(-ks * 0.001)
    # rebounding fast: the damper would pull, the stop does not
    assert qc.stop_force(0.0801, -1.0, zm, ks, cs) == 0.0
    assert qc.stop_force(-0.0801, 1.0, zm, ks, cs) == 0.0


def test_rk4_matches_the_matrix_exponential_for_the_passive_free_response():
    c = qc.PlantConstants(P, passive=True)
    lm = linear_model(P)
    x0 = np.array([0.03, 0.0, 0.01, 0.0])
    h, n = 1e-4, 3000
    x = (*x0, 0.0)
    for k in range(n):
        x = qc.rk4_step(x, k * h, h, 0.0, 0.0, (0.0, 0.5, 0.25), c)
    exact = expm(lm.A * h * n) @ x0
    np.testing.assert_allclose(x[:4], exact, rtol=0, atol=1e-9)


def test_integrate_splits_into_substeps():
    c = qc.PlantConstants(P, passive=False)
    x0 = (0.0, 0.1, 0.0, 0.0, 0.0)
    one = qc.integrate(x0, 0.0, 1e-3, 0.0, 0.0, (0.0, 0.5, 0.25), c, max_substep=1e-3)
    many = qc.integrate(x0, 0.0, 1e-3, 0.0, 0.0, (0.0, 0.5, 0.25), c, max_substep=1e-4)
    ten = x0
    for k in range(10):
        ten = qc.rk4_step(ten, k * 1e-4, 1e-4, 0.0, 0.0, (0.0, 0.5, 0.25), c)
    assert many == pytest.approx(ten, rel=1e-12, abs=1e-15)
    assert one != pytest.approx(many, rel=1e-9)


def test_bump_road_shape():
    assert bump_road(0.49, 0.05, 0.5, 0.25) == 0.0
    assert bump_road(0.625, 0.05, 0.5, 0.25) == pytest.approx(0.05)
    assert bump_road(0.8, 0.05, 0.5, 0.25) == 0.0
    # SPEC's form a (1 - cos 8 pi t)/2
    t = 0.55
    expected = 0.05 * (1 - math.cos(8 * math.pi * t)) / 2
    assert bump_road(t, 0.05, 0.5, 0.25) == pytest.approx(expected)


@pytest.mark.parametrize("z1, z2, expected", [
    (0.081, 0.3, 1e6 * 0.001 + 2e3 * 0.3),     # compressing above: spring + damper
    (0.081, -0.3, 1e6 * 0.001 - 2e3 * 0.3),    # rebounding above: the damper pulls less
    (-0.081, -0.3, -(1e6 * 0.001 + 2e3 * 0.3)),  # compressing below
    (0.0805, -0.5, 0.0),                        # would pull: a stop only pushes
    (0.079, 0.3, 0.0),                          # inside the rattle space
])
def test_stop_force_while_compressing_and_rebounding(z1, z2, expected):
    """Closed form of the stop: ks (|z1| - zmax) + cs z2 beyond the limit, pushing only."""
    from fuzzyride.fmus.quarter_car import stop_force

    assert stop_force(z1, z2, 0.08, 1e6, 2e3) == pytest.approx(expected, rel=1e-12, abs=1e-9)
