"""The actuator force where the valve is stiff (|F| near Ps A_p): the plant's step against
an implicit ODE solution, and the backward-Euler force against its own equation."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus.parameters import PlantParameters

P = PlantParameters()
C = qc.PlantConstants(P, passive=False)
NO_BUMP = (0.0, 0.5, 0.25)


def _rhs_F(F, z2, u):
    return -C.beta * F - C.alpha_Ap2 * z2 + C.gamma_Ap * qc.valve_flow(F, u, C.Ps, C.inv_Ap) * u


def test_implicit_force_solves_the_backward_euler_equation():
    rng = np.random.default_rng(3)
    for _ in range(5000):
        F0 = rng.uniform(-5000.0, 5000.0)
        z2 = rng.uniform(-2.0, 2.0)
        u = rng.choice([0.0, rng.uniform(-1.0, 1.0), rng.uniform(-1e-3, 1e-3)])
        h = 10.0 ** rng.uniform(-8.0, -2.0)
        F1 = qc.implicit_force(F0, z2, u, h, C)
        residual = F1 - F0 - h * _rhs_F(F1, z2, u)
        assert abs(residual) <= 1e-7 * (1.0 + abs(F0) + h * abs(C.alpha_Ap2 * z2))


def test_force_stiffness_is_the_slope_of_the_force_rate():
    for F, u in ((500.0, 0.1), (-3000.0, -0.4), (3300.0, 0.02), (4000.0, 0.3), (100.0, 0.0)):
        dF = 1e-4
        slope = (_rhs_F(F + dF, 0.0, u) - _rhs_F(F - dF, 0.0, u)) / (2 * dF)
        assert qc.force_stiffness(F, u, C) == pytest.approx(abs(slope), rel=1e-5)
    assert math.isinf(qc.force_stiffness(C.F_supply, 0.1, C))


def test_step_is_rk4_bit_for_bit_where_the_force_is_not_stiff():
    rng = np.random.default_rng(4)
    rk4 = stiff = 0
    for _ in range(2000):
        x = (*rng.normal(scale=[0.02, 0.3, 0.01, 0.3]), rng.uniform(-3400.0, 3400.0))
        u, h = rng.uniform(-0.05, 0.05), rng.choice([1e-5, 5e-5, 2e-4])
        y = qc.rk4_step(x, 0.6, h, u, 0.0, NO_BUMP, C)
        got = qc.step(x, 0.6, h, u, 0.0, NO_BUMP, C)
        if (max(qc.force_stiffness(x[4], u, C), qc.force_stiffness(y[4], u, C)) * h
                <= qc.STIFF_LIMIT and (C.F_supply - abs(x[4])) * (C.F_supply - abs(y[4])) > 0):
            assert got == y
            rk4 += 1
        else:
            assert got == qc.stiff_step(x, 0.6, h, u, 0.0, NO_BUMP, C)
            stiff += 1
    assert rk4 > 1000 and stiff > 100  # both cases sampled


def _reference(x0, u, t_end):
    def rhs(t, x):
        return qc.derivatives(*x, u, 0.0, C)

    sol = solve_ivp(rhs, (0.0, t_end), x0, method="BDF", rtol=1e-10,
                    atol=[1e-12, 1e-10, 1e-12, 1e-10, 1e-6], dense_output=True)
    assert sol.success
    return sol


@pytest.mark.parametrize("u", [0.45, -0.45])
def test_a_saturated_valve_is_stepped_stably_and_accurately(u):
    # the valve wide open towards the supply limit with the piston moving against it: the
    # force settles within ~1e-3 N of sigma Ps A_p, where its rate's slope is ~1e8 1/s
    sigma = math.copysign(1.0, u)
    x0 = (sigma * 0.05, -sigma * 0.1, 0.0, 0.0, sigma * 3000.0)
    h, n = 5e-5, 40
    ref = _reference(x0, u, n * h)
    x = rk = x0
    worst = [0.0] * 5
    worst_rk4 = 0.0
    for k in range(n):
        x = qc.step(x, k * h, h, u, 0.0, NO_BUMP, C)
        rk = qc.rk4_step(rk, k * h, h, u, 0.0, NO_BUMP, C)
        exact = ref.sol((k + 1) * h)
        worst = [max(w, abs(a - b)) for w, a, b in zip(worst, x, exact, strict=True)]
        worst_rk4 = max(worst_rk4, abs(rk[4] - exact[4]))
    # F within 1 N of the solution at every step (it moves 465 N within the first 3 us),
    # 1e-3 N at the end; the mechanics within 3e-9 m and 1e-6 m/s (5e-7 m/s measured; the
    # force's stages at RK4's midpoint instead of its path: 7e-5 m/s)
    assert abs(x[4] - ref.sol(n * h)[4]) < 1e-3
    assert worst[4] < 1.0
    assert worst[0] < 3e-9 and worst[2] < 3e-9
    assert worst[1] < 1e-6 and worst[3] < 1e-6
    # RK4 alone at this step is unstable here (why the stiff scheme exists)
    assert worst_rk4 > 1000.0 or not all(math.isfinite(v) for v in rk)


def test_step_takes_the_stiff_scheme_when_rk4_would_cross_the_supply_limit():
    # a large step from below the limit: RK4 would overshoot it
    x0 = (0.05, -0.1, 0.0, 0.0, 3000.0)
    y = qc.step(x0, 0.0, 2e-4, 0.45, 0.0, NO_BUMP, C)
    assert y == qc.stiff_step(x0, 0.0, 2e-4, 0.45, 0.0, NO_BUMP, C)
    assert abs(y[4] - C.F_supply) < 1.0
