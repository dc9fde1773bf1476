"""Unit tests of the control law: the inner loop linearises the actuator exactly."""

import numpy as np
import pytest

from fuzzyride.fmus import control_law as law
from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus.parameters import InnerLoopParameters, PlantParameters

P = PlantParameters()
IL = InnerLoopParameters()


def _u(z2, F, F_cmd, dF_cmd, zc):
    dzc = law.zc_rate(zc, F, IL.F1, IL.lam_c, IL.k_c)
    u = law.inner_loop_input(z2, F, F_cmd, dF_cmd, zc, dzc, IL.lam_t, IL.F1,
                             P.alpha * P.A_p**2, P.beta, P.gamma * P.A_p, P.Ps, 1.0 / P.A_p)
    return u, dzc


def test_inner_loop_gives_first_order_force_tracking_below_F1():
    c = qc.PlantConstants(P, passive=False)
    rng = np.random.default_rng(7)
    for _ in range(50):
        z2 = rng.normal(scale=0.5)
        F = rng.uniform(-0.9, 0.9) * IL.F1
        F_cmd, dF_cmd = rng.normal(scale=1000.0), rng.normal(scale=1e4)
        u, _ = _u(z2, F, F_cmd, dF_cmd, 0.0)
        dF = qc.derivatives(0.0, z2, 0.0, 0.0, F, u, 0.0, c)[4]
        assert dF == pytest.approx(-IL.lam_t * (F - F_cmd) + dF_cmd, rel=1e-9, abs=1e-6)


def test_zc_pulls_the_force_back_beyond_F1():
    assert law.zc_rate(0.0, 0.5 * IL.F1, IL.F1, IL.lam_c, IL.k_c) == 0.0
    over = IL.F1 + 100.0
    assert law.zc_rate(0.0, over, IL.F1, IL.lam_c, IL.k_c) == pytest.approx(
        -IL.k_c * IL.lam_c * 100.0)


def test_inner_loop_is_finite_for_any_force():
    for F in (-1e6, -P.max_force, 0.0, P.max_force, 1e6):
        u, _ = _u(1.0, F, 1e4, 1e6, 10.0)
        assert np.isfinite(u)


def test_controller_core_blends_gains_and_differences_F_cmd():
    cfg = law.ControllerConfig(gains=[[1000.0, 0, 0, 0], [-2000.0, 0, 0, 0]], c=[0.02],
                               d=[0.04], inner=IL, plant=P)
    core = law.ControllerCore(cfg)
    core.evaluate(0.01, 0.0, 0.0, 0.0, 0.0)
    assert core.eta == [1.0, 0.0] and core.F_cmd == pytest.approx(10.0)
    assert core.dF_cmd == 0.0  # no previous sample yet
    core.advance(1e-4)
    core.evaluate(0.03, 0.0, 0.0, 0.0, 0.0)  # half way: eta = (0.5, 0.5)
    assert core.eta == pytest.approx([0.5, 0.5])
    assert core.F_cmd == pytest.approx(0.5 * 30.0 - 0.5 * 60.0)
    assert core.dF_cmd == pytest.approx((core.F_cmd - 10.0) / 1e-4)


def test_envelope_holds_the_travel_amplitude():
    cfg = law.ControllerConfig(gains=[[0.0] * 4], c=[], d=[], inner=IL, plant=P,
                               envelope_tau=0.1)
    core = law.ControllerCore(cfg)
    core.evaluate(0.05, 0, 0, 0, 0)
    core.advance(0.01)
    core.evaluate(0.0, 0, 0, 0, 0)
    assert core.h == pytest.approx(0.05 * np.exp(-0.1))
