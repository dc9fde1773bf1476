"""Property tests (hypothesis) of the pure functions that run inside the FMUs."""

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzyride.errors import DesignError
from fuzzyride.fmus import control_law as law
from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus.membership import check_abscissas, memberships, smoothstep7
from fuzzyride.fmus.parameters import InnerLoopParameters, PlantParameters
from fuzzyride.synthesis.design import design_from_dict

P = PlantParameters()
IL = InnerLoopParameters()
finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e9, max_value=1e9)


@st.composite
def abscissas(draw, max_rules=8):
    """Valid transitions 0 <= c1 < d1 <= c2 < ... <= z1_max (metres)."""
    m = draw(st.integers(min_value=2, max_value=max_rules))
    cuts = sorted(draw(st.lists(st.floats(0.0, 0.08), min_size=2 * (m - 1),
                                max_size=2 * (m - 1), unique=True)))
    c, d = cuts[0::2], cuts[1::2]
    return c, d


@given(abscissas(), st.floats(0.0, 0.2))
def test_memberships_nonnegative_and_sum_to_one(cd, h):
    c, d = cd
    if check_abscissas(c, d, 0.08) is not None:
        return  # a draw with c_i == d_i (equal floats) is not a valid design
    mu = memberships(h, c, d)
    assert len(mu) == len(c) + 1
    assert all(v >= 0.0 for v in mu)
    assert math.isclose(math.fsum(mu), 1.0, abs_tol=1e-12)


@given(abscissas(), st.integers(0, 13), st.sampled_from([-1.0, 1.0]))
def test_memberships_continuous_at_the_abscissas(cd, k, side):
    c, d = cd
    points = [*c, *d]
    if check_abscissas(c, d, 0.08) is not None:
        return
    x = points[k % len(points)]
    width = min(di - ci for ci, di in zip(c, d, strict=True))
    eps = 1e-3 * width
    a, b = memberships(x, c, d), memberships(x + side * eps, c, d)
    # smoothstep7 is flat (zero 1st-3rd derivatives) at the ends: a step of 1e-3 of the
    # narrowest transition changes a membership by at most 35 (1e-3)^4 = 3.5e-11
    assert all(abs(u - v) < 1e-10 for u, v in zip(a, b, strict=True))


@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_smoothstep_monotone(x, y):
    lo, hi = sorted((x, y))
    assert smoothstep7(lo, 0.0, 1.0) <= smoothstep7(hi, 0.0, 1.0) + 1e-15


@given(finite, finite, finite, finite, finite, st.floats(-1e7, 1e7))
def test_inner_loop_input_finite_for_any_finite_state(z2, F, F_cmd, dF_cmd, zc, _):
    dzc = law.zc_rate(zc, F, IL.F1, IL.lam_c, IL.k_c)
    u = law.inner_loop_input(z2, F, F_cmd, dF_cmd, zc, dzc, IL.lam_t, IL.F1,
                             P.alpha * P.A_p**2, P.beta, P.gamma * P.A_p, P.Ps, 1.0 / P.A_p)
    assert math.isfinite(u)


@settings(max_examples=200)
@given(st.floats(-0.2, 0.2), st.floats(-5, 5), st.floats(-0.2, 0.2), st.floats(-5, 5),
       st.floats(-5000, 5000), st.floats(-0.05, 0.05), st.floats(-0.2, 0.2), st.booleans())
def test_one_plant_step_is_finite_for_bounded_inputs(z1, z2, z3, z4, F, u, r, passive):
    c = qc.PlantConstants(P, passive)
    x = qc.integrate((z1, z2, z3, z4, F), 0.0, 1e-4, u, r, (0.05, 0.5, 0.25), c, 1e-4)
    assert qc.check_state(x)


GOOD = {"name": "t", "rules": 3, "c": [0.01, 0.04], "d": [0.02, 0.06],
        "lam": [1.0, 0.5, 0.0], "rho": [30.0, 40.0, 50.0]}


@settings(suppress_health_check=[HealthCheck.too_slow], deadline=None, max_examples=300)
@given(st.dictionaries(st.sampled_from(["rules", "c", "d", "lam", "rho", "gains", "name"]),
                       st.one_of(st.integers(-3, 10), st.floats(allow_nan=True),
                                 st.lists(st.floats(allow_nan=True, allow_infinity=True),
                                          max_size=4),
                                 st.text(max_size=3), st.none()),
                       max_size=3))
def test_design_validation_never_accepts_an_invalid_design(changes):
    data = {**GOOD, **changes}
    try:
        d = design_from_dict(data)
    except DesignError:
        return
    # accepted: then it must really be valid
    assert 1 <= d.rules <= 8
    assert check_abscissas(d.c, d.d, 0.08) is None
    assert d.lam is not None and len(d.lam) == d.rules and d.lam[0] == 1.0
    assert d.lam[-1] == 0.0 or d.rules == 1
    assert all(0.0 <= v <= 1.0 for v in d.lam)
    assert d.rho is not None and all(v > 0 and math.isfinite(v) for v in d.rho)
    if d.gains is not None:
        assert all(len(r) == 4 and all(math.isfinite(k) for k in r) for r in d.gains)
