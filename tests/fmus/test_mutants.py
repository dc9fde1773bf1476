"""Tests written for the survivors of the mutation campaign (benchmarks/mutation.py,
docs/mutation.md) over membership.py, quarter_car.py and control_law.py.

Each checks a pure function against an independent value: a closed form, or the same
quantity computed another way. Pure Python, no FMU.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fuzzyride.fmus import control_law as law
from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus.membership import (
    check_abscissas,
    memberships,
    normalized_memberships,
    smoothstep7,
)
from fuzzyride.fmus.parameters import InnerLoopParameters, PlantParameters, bump_road
from fuzzyride.synthesis.linear_model import linear_model

P = PlantParameters()
IL = InnerLoopParameters()


def _poly7(x):
    """35x^4 - 84x^5 + 70x^6 - 20x^7, written out term by term."""
    return 35.0 * x**4 - 84.0 * x**5 + 70.0 * x**6 - 20.0 * x**7


# ----------------------------------------------------------------------------- membership


@pytest.mark.parametrize("x", [0.1, 0.25, 0.4, 0.7, 0.9, 0.999])
def test_mutant_smoothstep_is_the_7th_order_polynomial_on_a_shifted_interval(x):
    q, s = 0.013, 0.041
    assert smoothstep7(q + x * (s - q), q, s) == pytest.approx(_poly7(x), rel=1e-12)


def test_mutant_smoothstep_at_the_ends_of_the_interval():
    q, s = 0.02, 0.05
    assert smoothstep7(q, q, s) == 0.0
    assert smoothstep7(s, q, s) == 1.0
    assert smoothstep7(math.nextafter(s, 0.0), q, s) <= 1.0


def test_mutant_four_rule_memberships_are_products_of_the_rises():
    c, d = [0.01, 0.03, 0.05], [0.02, 0.04, 0.07]
    for h in (0.005, 0.012, 0.018, 0.025, 0.033, 0.038, 0.045, 0.055, 0.065, 0.075):
        r = [smoothstep7(h, ci, di) for ci, di in zip(c, d, strict=True)]
        expected = [1 - r[0], r[0] * (1 - r[1]), r[1] * (1 - r[2]), r[2]]
        assert memberships(h, c, d) == pytest.approx(expected, abs=1e-15)
        assert normalized_memberships(h, c, d) == pytest.approx(
            [v / sum(expected) for v in expected], abs=1e-15)


def test_mutant_normalization_divides_by_the_sum_when_it_is_not_one():
    """With overlapping transitions (d1 > c2) the memberships do not sum to 1."""
    c, d = [0.01, 0.02], [0.04, 0.05]
    h = 0.03
    mu = memberships(h, c, d)
    assert abs(sum(mu) - 1.0) > 1e-3
    assert normalized_memberships(h, c, d) == pytest.approx([v / sum(mu) for v in mu],
                                                            rel=1e-14)


def test_mutant_abscissa_lists_of_different_lengths_either_way():
    assert "1 c abscissas but 2 d" in check_abscissas([0.01], [0.02, 0.05], 0.08)
    assert "2 c abscissas but 1 d" in check_abscissas([0.01, 0.03], [0.02], 0.08)


def test_mutant_a_transition_of_zero_width_is_refused():
    assert "c1 = 0.02 m must be < d1 = 0.02 m" in check_abscissas([0.02], [0.02], 0.08)
    assert "c2 = 0.05 m must be < d2" in check_abscissas([0.01, 0.05], [0.03, 0.05], 0.08)


# ---------------------------------------------------------------------------- quarter car


def test_mutant_valve_flow_for_zero_input_is_the_supply_pressure():
    assert qc.valve_flow(1000.0, 0.0, P.Ps, 1.0 / P.A_p) == math.sqrt(P.Ps)
    # reversed flow for u < 0 beyond -Ps A_p
    inv = 1.0 / P.A_p
    assert qc.valve_flow(-5000.0, -1.0, P.Ps, inv) == pytest.approx(
        -math.sqrt(5000.0 * inv - P.Ps), rel=1e-12)


def test_mutant_actuator_rate_with_an_open_valve():
    """dF/dt = -beta F - alpha A_p^2 z2 + gamma A_p N(F, u) u (SPEC §1)."""
    c = qc.PlantConstants(P, passive=False)
    for F, u, z2 in ((800.0, 2e-4, 0.3), (-600.0, -3e-4, -0.2), (1500.0, -1e-4, 0.1)):
        dp = P.Ps - math.copysign(1.0, u) * F / P.A_p
        n = math.copysign(math.sqrt(abs(dp)), dp)
        expected = -P.beta * F - P.alpha * P.A_p**2 * z2 + P.gamma * P.A_p * n * u
        dF = qc.derivatives(0.01, z2, 0.002, 0.1, F, u, 0.0, c)[4]
        assert dF == pytest.approx(expected, rel=1e-12)
    passive = qc.PlantConstants(P, passive=True)
    assert qc.derivatives(0.01, 0.3, 0.0, 0.0, 800.0, 2e-4, 0.0, passive)[4] == 0.0


@pytest.mark.parametrize("z1, z2", [(0.085, 0.4), (0.085, -0.9), (-0.083, -0.2),
                                    (-0.083, 0.7), (0.079, 0.3)])
def test_mutant_derivatives_with_the_bump_stop(z1, z2):
    """Newton's law written out: the stop acts on body and wheel in opposite directions."""
    c = qc.PlantConstants(P, passive=False)
    z3, z4, F, r = 0.004, -0.3, 250.0, 0.01
    if abs(z1) > P.z1_max:
        s = math.copysign(1.0, z1)
        fs = P.stop_stiffness * (z1 - s * P.z1_max) + P.stop_damping * z2
        fs = fs if fs * s > 0 else 0.0
    else:
        fs = 0.0
    f = -P.Ka * z1 - P.Ca * z2 + F - fs
    acc_b, acc_w = f / P.Mb, (-f + P.Kt * (r - z3)) / P.Mw
    d = qc.derivatives(z1, z2, z3, z4, F, 0.0, r, c)
    assert d[:4] == pytest.approx((z2, acc_b - acc_w, z4, acc_w), rel=1e-12)
    assert qc.body_acceleration(z1, z2, F, c) == pytest.approx(acc_b, rel=1e-12)
    assert qc.body_acceleration(z1, z2, F, c, fs) == pytest.approx(acc_b, rel=1e-12)


def test_mutant_lift_off_tire_cannot_pull():
    lin = qc.PlantConstants(P, passive=True)
    lift = qc.PlantConstants(P, passive=True, lift_off=True)
    assert lin.ft_min == -math.inf and lift.ft_min == -P.static_tire_load
    z3 = 0.05  # the wheel 5 cm above the road: Kt z3 = 9500 N > the static load
    assert qc.tire_force(z3, 0.0, lin) == pytest.approx(-P.Kt * z3)
    assert qc.tire_force(z3, 0.0, lift) == -P.static_tire_load
    assert qc.tire_force(0.001, 0.003, lift) == pytest.approx(P.Kt * 0.002)
    acc_w = qc.derivatives(0.0, 0.0, z3, 0.0, 0.0, 0.0, 0.0, lift)[3]
    assert acc_w == pytest.approx(-P.static_tire_load / P.Mw, rel=1e-12)
    # compressed: the same as the linear tire
    a = qc.derivatives(0.0, 0.0, -0.01, 0.0, 0.0, 0.0, 0.0, lift)
    b = qc.derivatives(0.0, 0.0, -0.01, 0.0, 0.0, 0.0, 0.0, lin)
    assert a == b


def _passive_bump_reference(x0, t0, t1, bump):
    lm = linear_model(P)
    a, start, T = bump

    def f(t, x):
        return lm.A @ x + lm.B1[:, 0] * bump_road(t, a, start, T)

    # the road is smooth only piecewise: integrate up to and beyond its ends separately
    knots = sorted({t0, t1, *[k for k in (start, start + T) if t0 < k < t1]})
    x = np.asarray(x0, float)
    for lo, hi in zip(knots[:-1], knots[1:], strict=True):
        x = solve_ivp(f, (lo, hi), x, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    return x


def _close(x, ref, atol):
    err = np.abs(np.asarray(x) - ref)
    assert np.all(err <= atol), f"errors {err} beyond {atol}"


def test_mutant_rk4_over_the_bump_is_fourth_order_accurate():
    """RK4 with the road at t, t + h/2, t + h: error ~ h^4, far below 1e-9 m at 1e-4 s."""
    c = qc.PlantConstants(P, passive=True)
    bump = (0.05, 0.05, 0.05)
    h, n = 1e-4, 1200  # 0 .. 0.12 s: before the bump, across its start, over it, after it
    x = (0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(n):
        x = qc.rk4_step(x, k * h, h, 0.0, 0.0, bump, c)
    ref = _passive_bump_reference([0.0] * 4, 0.0, n * h, bump)
    _close(x[:4], ref, [1e-10, 1e-8, 1e-10, 1e-8])


def test_mutant_rk4_after_the_bump_and_with_an_extra_road():
    c = qc.PlantConstants(P, passive=True)
    bump = (0.05, 0.0, 0.02)
    h = 1e-4
    x0 = (0.01, 0.1, 0.002, -0.2)
    x = (*x0, 0.0)
    t = 0.0195  # the steps straddle the bump's end at 0.02 s
    for k in range(100):
        x = qc.rk4_step(x, t + k * h, h, 0.0, 0.0, bump, c)
    ref = _passive_bump_reference(x0, t, t + 100 * h, bump)
    _close(x[:4], ref, [1e-10, 1e-8, 1e-10, 1e-8])
    # road_extra is a constant road offset: the same as the state shifted by it
    lm = linear_model(P)
    e = 0.003
    y = (*x0, 0.0)
    for k in range(50):
        y = qc.rk4_step(y, 1.0 + k * h, h, 0.0, e, bump, c)
    ref = expm_step(lm.A, 50 * h, np.array(x0) - [0.0, 0.0, e, 0.0]) + [0.0, 0.0, e, 0.0]
    np.testing.assert_allclose(y[:4], ref, rtol=0, atol=1e-9)


def test_mutant_rk4_with_an_extra_road_on_the_bump_is_the_shifted_response():
    """The car on road r + e from x is the car on road r from x - e (wheel) shifted back by
    e: the dynamics see only r - z3 and the travel. Exact for RK4 up to rounding."""
    c = qc.PlantConstants(P, passive=True)
    bump, h, e = (0.04, 0.01, 0.1), 2e-4, 0.007
    x = (0.002, 0.05, 0.001, -0.1, 0.0)
    y = (x[0], x[1], x[2] - e, x[3], 0.0)
    for k in range(300):
        x = qc.rk4_step(x, k * h, h, 0.0, e, bump, c)
        y = qc.rk4_step(y, k * h, h, 0.0, 0.0, bump, c)
    shifted = (y[0], y[1], y[2] + e, y[3])
    assert x[:4] == pytest.approx(shifted, rel=1e-9, abs=1e-12)
    assert max(abs(v) for v in x[:4]) > 1e-3  # the bump moved the car


def test_mutant_stop_never_pulls_even_by_a_fraction_of_a_newton():
    zm, ks, cs = 0.08, 1e6, 2e3
    d = 1e-4  # 0.1 mm beyond the lower limit; z2 sets ks (z1 + zm) + cs z2 = +0.5 N
    z2 = (0.5 + ks * d) / cs
    assert qc.stop_force(-zm - d, z2, zm, ks, cs) == 0.0
    z2 = (-0.5 + ks * d) / cs  # -0.5 N: pushes
    assert qc.stop_force(-zm - d, z2, zm, ks, cs) == pytest.approx(-0.5, rel=1e-6)


@pytest.mark.parametrize("z2", [0.3, -0.3, 2.0, -2.0])
def test_mutant_stop_force_is_zero_up_to_the_limits_included(z2):
    """The stop acts only beyond |z1| = z1_max (docs/model.md): at the limits and inside,
    whatever the travel rate (its damper would give cs z2), the force is 0."""
    zm, ks, cs = P.z1_max, P.stop_stiffness, P.stop_damping
    for z1 in (zm, -zm, zm - 1e-4, -zm + 1e-4, 0.0, 0.5 * zm, -0.5 * zm):
        assert qc.stop_force(z1, z2, zm, ks, cs) == 0.0, z1


def test_mutant_stop_from_above_pushes_by_a_fraction_of_a_newton_and_never_pulls():
    zm, ks, cs = 0.08, 1e6, 2e3
    d = 1e-4  # 0.1 mm beyond the upper limit; z2 sets ks d + cs z2 = +-0.5 N
    z2 = (0.5 - ks * d) / cs
    assert qc.stop_force(zm + d, z2, zm, ks, cs) == pytest.approx(0.5, rel=1e-6)
    z2 = (-0.5 - ks * d) / cs
    assert qc.stop_force(zm + d, z2, zm, ks, cs) == 0.0


def _textbook_rk4(x, t, h, road):
    """Classical RK4 on the linear passive model z' = A z + B1 r(t) (SPEC §1), the road
    sampled at t, t + h/2 (twice) and t + h."""
    lm = linear_model(P)

    def f(tt, z):
        return lm.A @ z + lm.B1[:, 0] * road(tt)

    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = f(t + h, x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@pytest.mark.parametrize("bump, t_start, h, n", [
    ((0.05, 0.3, 0.05), 0.29, 1e-3, 80),     # a late bump: before it, over it, after it
    ((0.05, -0.02, 0.05), 0.0, 1e-3, 50),    # started before t = 0: on it from the start
    ((0.05, 4e-4, 0.01), 0.0, 1e-3, 3),      # its start inside the first step
])
def test_mutant_rk4_step_is_the_classical_scheme_with_the_road_at_the_stage_times(
        bump, t_start, h, n):
    """Step by step against RK4 written out on the linear model: every step whose stage
    times reach the bump samples it (no step skipped as off the bump)."""
    c = qc.PlantConstants(P, passive=True)
    a, t0, T = bump
    e = 0.002  # with a road offset too

    def road(tt):
        return e + bump_road(tt, a, t0, T)

    x = (0.001, 0.02, 0.001, -0.01, 0.0)
    for k in range(n):
        t = t_start + k * h
        ref = _textbook_rk4(np.asarray(x[:4]), t, h, road)
        x = qc.rk4_step(x, t, h, 0.0, e, bump, c)
        np.testing.assert_allclose(x[:4], ref, rtol=1e-10, atol=1e-15, err_msg=f"t = {t}")
        assert x[4] == 0.0


def test_mutant_valve_flow_near_the_pressure_balance():
    """Pressure drop 0.5 Pa and -0.5 Pa: the flow is +-sqrt(0.5) (no step at dp = 1)."""
    inv = 1.0 / P.A_p
    F = (P.Ps - 0.5) * P.A_p
    assert qc.valve_flow(F, 1.0, P.Ps, inv) == pytest.approx(math.sqrt(0.5), rel=1e-6)
    F = (P.Ps + 0.5) * P.A_p
    assert qc.valve_flow(F, 1.0, P.Ps, inv) == pytest.approx(-math.sqrt(0.5), rel=1e-6)


def expm_step(A, t, x):
    from scipy.linalg import expm

    return expm(A * t) @ x


def test_mutant_rk4_stage_weights_in_the_force_state():
    """dF/dt = -beta F alone (passive=False, u = 0, z2 = 0 throughout): one RK4 step
    multiplies F by 1 + z + z^2/2 + z^3/6 + z^4/24, z = -beta h (the fifth component of
    the weighted sum)."""
    p = P.replace(alpha=0.0, beta=50.0)
    c = qc.PlantConstants(p, passive=False)
    x = (0.0, 0.0, 0.0, 0.0, 1000.0)
    h = 1e-3
    for k in range(100):
        x = qc.rk4_step(x, 1.0 + k * h, h, 0.0, 0.0, (0.0, 0.0, 0.1), c)
    z = -50.0 * h
    amp = 1.0 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    assert x[4] == pytest.approx(1000.0 * amp**100, rel=1e-12)


@pytest.mark.parametrize("h, m, n", [(1e-3, 1e-4, 10), (1e-3, 3e-4, 4), (1e-4, 1e-3, 1),
                                     (5e-4, 5e-4, 1), (1e-3, 0.999e-4, 11),
                                     (1e-14, 1e-4, 1), (0.0, 1e-4, 1)])
def test_mutant_substeps_is_the_least_count_of_short_enough_steps(h, m, n):
    assert qc.substeps(h, m) == n


def test_mutant_integrate_uses_the_substep_start_times_on_the_bump():
    c = qc.PlantConstants(P, passive=True)
    bump = (0.05, 0.0, 0.25)
    x0 = (0.0, 0.0, 0.0, 0.0, 0.0)
    x = qc.integrate(x0, 0.05, 1e-3, 0.0, 0.0, bump, c, max_substep=1e-4)
    ref = _passive_bump_reference([0.0] * 4, 0.05, 0.051, bump)
    # from rest at 0.05 s is not the bump's state then, but the same for both
    np.testing.assert_allclose(x[:4], ref, rtol=0, atol=1e-11)


def test_mutant_check_state():
    assert qc.check_state((0.0, 1.0, -2.0, 3.0, 4.0))
    assert not qc.check_state((0.0, math.nan, 0.0, 0.0, 0.0))
    assert not qc.check_state((0.0, 0.0, 0.0, 0.0, math.inf))


# ---------------------------------------------------------------------------- control law


def test_mutant_saturation():
    assert law.sat(5.0, 2.0) == 2.0
    assert law.sat(-5.0, 2.0) == -2.0
    assert law.sat(1.5, 2.0) == 1.5
    assert law.sat(-1.5, 2.0) == -1.5
    assert law.sat(2.0, 2.0) == 2.0 and law.sat(-2.0, 2.0) == -2.0


def test_mutant_zc_rate_closed_form():
    lam_c, k_c, F1 = 30.0, 0.7, 1000.0
    assert law.zc_rate(2.0, 500.0, F1, lam_c, k_c) == pytest.approx(-lam_c * 2.0)
    assert law.zc_rate(2.0, -1300.0, F1, lam_c, k_c) == pytest.approx(
        -lam_c * 2.0 - k_c * lam_c * (-300.0))


def _u_closed_form(z2, F, F_cmd, dF_cmd, zc, dzc):
    sF = max(-IL.F1, min(IL.F1, F))
    nu = (P.alpha * P.A_p**2 * z2 + (P.beta - IL.lam_t) * sF + IL.lam_t * (F_cmd + zc)
          + dF_cmd + dzc)
    if nu == 0.0:
        return 0.0
    dp = P.Ps - math.copysign(1.0, nu) * sF / P.A_p
    return nu / (P.gamma * P.A_p * math.sqrt(dp))


@pytest.mark.parametrize("z2, F, F_cmd, dF_cmd, zc, dzc", [
    (0.1, 500.0, 800.0, 1e4, 0.0, 0.0),
    (-0.2, -700.0, -900.0, -2e4, 0.0, 0.0),
    (0.05, 3000.0, -500.0, 0.0, 12.0, -40.0),     # beyond F1: saturated force
    (-0.05, -3000.0, 400.0, 5e3, -8.0, 25.0),
])
def test_mutant_inner_loop_input_closed_form(z2, F, F_cmd, dF_cmd, zc, dzc):
    u = law.inner_loop_input(z2, F, F_cmd, dF_cmd, zc, dzc, IL.lam_t, IL.F1,
                             P.alpha * P.A_p**2, P.beta, P.gamma * P.A_p, P.Ps, 1.0 / P.A_p)
    assert u == pytest.approx(_u_closed_form(z2, F, F_cmd, dF_cmd, zc, dzc), rel=1e-12)


@pytest.mark.parametrize("nu", [0.5, -0.5, 2e-3, -2e-3])
def test_mutant_inner_loop_input_for_a_small_demand(nu):
    """|nu| below 1 N/s still opens the valve, on the side given by the sign of nu (with a
    force of 200 N the two sides' pressure drops differ by 6 %)."""
    F = 200.0
    dF_cmd = nu - (P.beta - IL.lam_t) * F  # z2 = F_cmd = zc = dzc = 0
    u = law.inner_loop_input(0.0, F, 0.0, dF_cmd, 0.0, 0.0, IL.lam_t, IL.F1,
                             P.alpha * P.A_p**2, P.beta, P.gamma * P.A_p, P.Ps, 1.0 / P.A_p)
    dp = P.Ps - math.copysign(1.0, nu) * F / P.A_p
    assert u == pytest.approx(nu / (P.gamma * P.A_p * math.sqrt(dp)), rel=1e-6)


def test_mutant_inner_loop_input_is_zero_when_nothing_is_asked():
    # nu = 0 with F = 0: z2 = 0, F_cmd = -zc, dF_cmd = -dzc
    u = law.inner_loop_input(0.0, 0.0, -3.0, -7.0, 3.0, 7.0, IL.lam_t, IL.F1,
                             P.alpha * P.A_p**2, P.beta, P.gamma * P.A_p, P.Ps, 1.0 / P.A_p)
    assert u == 0.0


GAINS = [[1000.0, 20.0, -300.0, 4.0], [-2000.0, 50.0, 100.0, -8.0], [500.0, -10.0, 0.0, 2.0]]
C, D = [0.01, 0.04], [0.03, 0.06]


def _core(**kw):
    return law.ControllerCore(law.ControllerConfig(gains=GAINS, c=C, d=D, inner=IL,
                                                   plant=P, **kw))


@pytest.mark.parametrize("z1", [0.0, 0.005, 0.01, 0.02, -0.035, 0.03, 0.05, 0.06, -0.07, 0.09])
def test_mutant_force_command_is_the_blend_of_the_rules(z1):
    z = (z1, 0.3, -0.002, -0.4)
    core = _core()
    core.evaluate(*z, 100.0)
    eta = normalized_memberships(abs(z1), C, D)
    expected = sum(w * sum(k * zi for k, zi in zip(g, z, strict=True))
                   for w, g in zip(eta, GAINS, strict=True))
    assert core.h == abs(z1)
    assert core.eta == pytest.approx(eta, abs=1e-15)
    assert core.F_cmd == pytest.approx(expected, rel=1e-12)
    dzc = law.zc_rate(0.0, 100.0, IL.F1, IL.lam_c, IL.k_c)
    assert core.u == pytest.approx(_u_closed_form(z[1], 100.0, expected, 0.0, 0.0, dzc),
                                   rel=1e-12)


def test_mutant_one_rule_controller():
    core = law.ControllerCore(law.ControllerConfig(gains=[GAINS[1]], c=[], d=[], inner=IL,
                                                   plant=P))
    core.evaluate(0.02, 0.1, 0.0, 0.0, 0.0)
    assert core.eta == [1.0]
    assert core.F_cmd == pytest.approx(-2000.0 * 0.02 + 50.0 * 0.1)


def test_mutant_backward_difference_and_its_switch():
    core = _core()
    core.evaluate(0.005, 0.0, 0.0, 0.0, 0.0)
    f0 = core.F_cmd
    core.advance(2e-4)
    core.evaluate(0.007, 0.0, 0.0, 0.0, 0.0)
    assert core.dF_cmd == pytest.approx((core.F_cmd - f0) / 2e-4, rel=1e-12)
    off = _core(fcmd_derivative=1)
    off.evaluate(0.005, 0.0, 0.0, 0.0, 0.0)
    off.advance(2e-4)
    off.evaluate(0.007, 0.0, 0.0, 0.0, 0.0)
    assert off.dF_cmd == 0.0 and off.F_cmd == core.F_cmd


def test_mutant_zc_advances_by_the_exact_exponential():
    core = _core()
    F = IL.F1 + 400.0
    core.evaluate(0.0, 0.0, 0.0, 0.0, F)
    core.advance(0.01)
    target = -IL.k_c * 400.0
    assert core.zc == pytest.approx(target * (1.0 - math.exp(-IL.lam_c * 0.01)), rel=1e-12)
    zc1 = core.zc
    core.evaluate(0.0, 0.0, 0.0, 0.0, 0.5 * IL.F1)  # back inside: decays to 0
    core.advance(0.02)
    assert core.zc == pytest.approx(zc1 * math.exp(-IL.lam_c * 0.02), rel=1e-12)
    assert core.prev_F_cmd == core.F_cmd and core.last_step == 0.02


def test_mutant_envelope_decays_then_follows_a_larger_travel():
    core = _core(envelope_tau=0.05)
    core.evaluate(-0.03, 0.0, 0.0, 0.0, 0.0)
    assert core.h == 0.03  # no step yet: |z1|
    core.advance(0.01)
    core.evaluate(0.01, 0.0, 0.0, 0.0, 0.0)
    held = 0.03 * math.exp(-0.01 / 0.05)
    assert core.h == pytest.approx(held, rel=1e-12)
    assert core.eta == pytest.approx(normalized_memberships(held, C, D), abs=1e-15)
    core.advance(0.01)
    core.evaluate(0.05, 0.0, 0.0, 0.0, 0.0)
    assert core.h == 0.05
    plain = _core()
    plain.evaluate(0.03, 0.0, 0.0, 0.0, 0.0)
    plain.advance(0.01)
    plain.evaluate(0.01, 0.0, 0.0, 0.0, 0.0)
    assert plain.h == 0.01
