"""Unit tests of the membership functions (pure functions, no FMU)."""

import math

import pytest

from fuzzyride.fmus.membership import (
    check_abscissas,
    memberships,
    normalized_memberships,
    smoothstep7,
)

C3 = ([0.003983, 0.053997], [0.023165, 0.068183])  # paper C3fs, metres


def test_smoothstep_ends_and_midpoint():
    assert smoothstep7(0.0, 0.0, 1.0) == 0.0
    assert smoothstep7(1.0, 0.0, 1.0) == 1.0
    assert smoothstep7(-1.0, 0.0, 1.0) == 0.0
    assert smoothstep7(2.0, 0.0, 1.0) == 1.0
    # closed form at x = 1/2: 35/16 - 84/32 + 70/64 - 20/128 = 0.5
    assert smoothstep7(0.5, 0.0, 1.0) == pytest.approx(0.5, abs=1e-15)


def test_smoothstep_first_three_derivatives_vanish_at_ends():
    # p(x) = 35 x^4 + O(x^5) at the start and 1 - 35 (1 - x)^4 + O((1-x)^5) at the end:
    # the first three derivatives vanish exactly when the leading term is of 4th order.
    q, s = 0.01, 0.03
    L = s - q
    for x in (1e-2, 2e-3):
        assert smoothstep7(q + x * L, q, s) / x**4 == pytest.approx(35.0, rel=5 * x)
        assert (1.0 - smoothstep7(s - x * L, q, s)) / x**4 == pytest.approx(35.0, rel=5 * x)
    # interior derivative is 140 x^3 (1-x)^3 / L, largest at the middle: 140/64/L
    mid = 0.5 * (q + s)
    d_mid = (smoothstep7(mid + 1e-9, q, s) - smoothstep7(mid - 1e-9, q, s)) / 2e-9
    assert d_mid == pytest.approx(140.0 / 64.0 / L, rel=1e-5)


@pytest.mark.parametrize("h", [0.0, 0.002, 0.01, 0.023165, 0.04, 0.06, 0.068183, 0.079, 0.08])
def test_memberships_sum_to_one_and_are_nonnegative(h):
    mu = memberships(h, *C3)
    assert all(v >= 0.0 for v in mu)
    assert math.fsum(mu) == pytest.approx(1.0, abs=1e-14)
    assert normalized_memberships(h, *C3) == pytest.approx(mu, abs=1e-14)


def test_memberships_piecewise_values():
    c, d = C3
    assert memberships(0.0, c, d) == [1.0, 0.0, 0.0]
    assert memberships(0.03, c, d) == [0.0, 1.0, 0.0]
    assert memberships(0.075, c, d) == [0.0, 0.0, 1.0]
    mid = 0.5 * (c[0] + d[0])
    assert memberships(mid, c, d)[0] == pytest.approx(0.5)
    assert memberships(1.0, [], []) == [1.0]


@pytest.mark.parametrize(
    "c,d,needle",
    [
        ([0.05], [0.04], "c1 = 0.05 m must be < d1"),
        ([0.01, 0.02], [0.03, 0.05], "c2 = 0.02 m must be >= d1"),
        ([-0.01], [0.02], "c1 = -0.01 m must be >= 0"),
        ([0.01], [0.09], "d1 = 0.09 m must be <= z1_max"),
        ([0.01], [float("nan")], "must be finite"),
        ([0.01], [], "1 c abscissas but 0 d"),
    ],
)
def test_check_abscissas_names_the_offender(c, d, needle):
    reason = check_abscissas(c, d, 0.08)
    assert reason is not None and needle in reason


def test_check_abscissas_accepts_paper_designs():
    assert check_abscissas(*C3, 0.08) is None
    assert check_abscissas([0.014864, 0.050585, 0.073383], [0.030646, 0.065626, 0.076669],
                           0.08) is None


def test_abscissas_may_end_at_the_limit_and_not_beyond():
    """d_(m-1) = z1_max is allowed (the universe is [0, z1_max]); a hair beyond is not."""
    from fuzzyride.fmus.membership import check_abscissas

    assert check_abscissas((0.01,), (0.08,), 0.08) is None
    assert check_abscissas((0.01, 0.05), (0.03, 0.08), 0.08) is None
    assert "must be <= z1_max" in check_abscissas((0.01,), (0.0800001,), 0.08)
    assert check_abscissas((0.0,), (0.01,), 0.08) is None  # c1 = 0 allowed


def test_the_smoothstep_never_exceeds_one_near_the_end_of_a_transition():
    """Rounding lifted p(x) to 1 + 4.4e-15 for x just below 1 (found by hypothesis:
    c = [0, ...], d = [1.18e-38, ...], h just below d1), making mu_1 = -4.4e-15."""
    c, d = [0.0, 0.03125, 0.0546875], [1.175494351e-38, 0.046875, 0.0625]
    mu = memberships(1.1754943508222875e-38, c, d)
    assert min(mu) >= 0.0 and math.fsum(mu) == 1.0
    xs = [1.0 - k * 1e-8 for k in range(100_000)]
    assert max(smoothstep7(x, 0.0, 1.0) for x in xs) <= 1.0
