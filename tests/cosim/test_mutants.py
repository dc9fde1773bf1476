"""Tests written for the survivors of the mutation campaign (benchmarks/mutation.py,
docs/mutation.md) over cosim/scenarios.py: the metrics, a* and X, on synthetic traces
and synthetic "runs" whose limit hit is a known threshold. No FMU."""

import math

import numpy as np
import pytest

from fuzzyride.cosim.master import Trace
from fuzzyride.cosim.scenarios import (
    HIT_TOLERANCE,
    BumpResult,
    SweepResult,
    bracket_a_star,
    bump_metrics,
    find_a_star,
)


def _trace(names, columns, contacts=3):
    data = np.zeros(len(columns[0]), dtype=[(n, float) for n in names])
    for n, col in zip(names, columns, strict=True):
        data[n] = col
    return Trace(data=data, units={}, stop_contacts=contacts, cosim_seconds=0.25, step=1e-3)


def test_mutant_bump_metrics_are_the_peaks_of_the_absolute_values():
    t = np.arange(6) * 1e-3
    z1 = [0.0, 0.01, -0.05, 0.03, 0.0, 0.02]
    acc = [0.0, 2.0, -1.0, -7.5, 3.0, 1.0]
    F = [0.0, -900.0, 400.0, 100.0, 0.0, -50.0]
    F_cmd = [0.0, 100.0, -300.0, -250.0, 0.0, 10.0]  # steps 100, 400, 50, 250, 10
    tr = _trace(["time", "z1", "body_acc", "F", "F_cmd"], [t, z1, acc, F, F_cmd])
    r = bump_metrics(tr, 0.04, 0.08)
    assert (r.amplitude, r.peak_travel, r.peak_body_acc, r.peak_force) == (0.04, 0.05, 7.5,
                                                                           900.0)
    assert r.max_fcmd_step == 400.0
    assert r.stop_contacts == 3 and r.cosim_seconds == 0.25
    assert not r.limit_hit and r.error == ""


def test_mutant_bump_metrics_without_a_force_command_or_with_one_point():
    tr = _trace(["time", "z1", "body_acc", "F"], [[0.0, 1e-3], [0.0, -0.01], [0.0, 1.0],
                                                  [0.0, 0.0]])
    assert math.isnan(bump_metrics(tr, 0.01, 0.08).max_fcmd_step)
    one = _trace(["time", "z1", "body_acc", "F", "F_cmd"], [[0.0], [0.01], [1.0], [2.0],
                                                             [5.0]])
    assert math.isnan(bump_metrics(one, 0.01, 0.08).max_fcmd_step)


def test_mutant_bump_metrics_of_a_two_point_trace_have_the_force_command_step():
    tr = _trace(["time", "z1", "body_acc", "F", "F_cmd"], [[0.0, 1e-3], [0.0, 0.01],
                                                           [0.0, 1.0], [0.0, 2.0],
                                                           [120.0, -30.0]])
    assert bump_metrics(tr, 0.01, 0.08).max_fcmd_step == 150.0


@pytest.mark.parametrize("peak, hit", [
    (0.08, True),                                  # at the limit
    (0.08 * (1 - HIT_TOLERANCE), True),            # within the tolerance below it
    (0.08 * (1 - 2 * HIT_TOLERANCE), False),       # beyond the tolerance
    (0.09, True),
])
def test_mutant_limit_hit_threshold(peak, hit):
    tr = _trace(["time", "z1", "body_acc", "F"], [[0.0, 1e-3], [0.0, -peak], [0.0, 1.0],
                                                  [0.0, 0.0]])
    assert bump_metrics(tr, 0.05, 0.08).limit_hit is hit


#: more runs than any search here needs (a bisection over 0.5 m to 0.1 mm takes 13, the
#: upward tries of bracket_a_star from 1 cm to 0.5 m 18): a search past it does not end
MAX_CALLS = 100


class Threshold:
    """A synthetic run: the limit is hit from ``a_star`` on; counts the calls and fails a
    search that keeps calling (so a search that never ends fails at once)."""

    def __init__(self, a_star):
        self.a_star, self.calls = a_star, []

    def __call__(self, a):
        self.calls.append(a)
        assert len(self.calls) <= MAX_CALLS, f"{len(self.calls)} runs: the search does not end"
        hit = a >= self.a_star
        return BumpResult(amplitude=a, peak_body_acc=1.0, peak_travel=0.0, peak_force=0.0,
                          limit_hit=hit, stop_contacts=0, cosim_seconds=0.0)


def test_mutant_find_a_star_bisects_to_the_tolerance():
    run = Threshold(0.0731)
    lo, hi = find_a_star(run, 0.05, 0.1, tol=1e-4)
    assert lo < 0.0731 <= hi and 0.5e-4 < hi - lo <= 1e-4
    # the number of halvings of 5 cm down to 0.1 mm: ceil(log2(500)) = 9
    assert len(run.calls) == 9
    assert run.calls[0] == pytest.approx(0.075)
    assert find_a_star(Threshold(0.07), 0.06, 0.06009, tol=1e-4) == (0.06, 0.06009)


def test_mutant_find_a_star_stops_at_a_bracket_exactly_tol_wide():
    run = Threshold(0.6)
    assert find_a_star(run, 0.5, 0.75, tol=0.25) == (0.5, 0.75)  # 0.75 - 0.5 == 0.25
    assert run.calls == []


def test_mutant_bracket_a_star_ignores_misses_above_the_first_hit():
    """A grid that is not monotone (a hit at 8 cm, none at 10 cm): the bracket is between
    the largest miss below the first hit and that hit."""
    run = Threshold(0.0731)
    (lo, hi), found = bracket_a_star(run, {0.05: False, 0.08: True, 0.10: False}, tol=1e-4)
    assert found and lo < 0.0731 <= hi and hi - lo <= 1e-4
    assert all(0.05 < a < 0.08 for a in run.calls)


def test_mutant_bracket_a_star_tries_up_to_half_a_metre_by_default():
    run = Threshold(10.0)
    (lo, hi), found = bracket_a_star(run, {0.4: False}, tol=1e-4)
    assert not found and (lo, hi) == (0.5, math.inf)
    assert run.calls == [0.5]  # 1.25 * 0.4 = 0.5 is tried, 0.625 is beyond the limit


def test_mutant_bracket_a_star_counts_the_rounding_slack_as_the_limit():
    """An amplitude above the limit by no more than the rounding slack 1e-12 is tried."""
    run = Threshold(10.0)
    at = 0.5 + 1e-12
    (lo, hi), found = bracket_a_star(run, {0.25: False}, tol=1e-4,
                                     next_above=lambda a: at if a < 0.5 else a + 1.0,
                                     limit=0.5)
    assert not found and lo == at and run.calls == [at]


def test_mutant_bracket_a_star_from_the_first_hit():
    run = Threshold(0.0731)
    hits = {0.02: False, 0.05: False, 0.08: True, 0.06: False, 0.10: True, 0.07: False}
    (lo, hi), found = bracket_a_star(run, hits, tol=1e-4)
    assert found and lo < 0.0731 <= hi and hi - lo <= 1e-4
    assert all(0.07 < a < 0.08 for a in run.calls)  # between the last miss and first hit


def test_mutant_bracket_a_star_below_the_first_grid_point():
    run = Threshold(0.0123)
    (lo, hi), found = bracket_a_star(run, {0.05: True, 0.03: True}, tol=1e-4)
    assert found and lo < 0.0123 <= hi and hi - lo <= 1e-4
    assert all(0.0 < a < 0.03 for a in run.calls)


def test_mutant_bracket_a_star_above_the_grid():
    run = Threshold(0.2)
    (lo, hi), found = bracket_a_star(run, {0.05: False, 0.1: False}, tol=1e-4)
    assert found and lo < 0.2 <= hi and hi - lo <= 1e-4
    # tried upwards by 25 %: 0.125, 0.15625, 0.1953125, 0.244140625 (hit), then bisection
    assert run.calls[:4] == pytest.approx([0.125, 0.15625, 0.1953125, 0.244140625])


def test_mutant_bracket_a_star_without_a_hit_up_to_the_limit():
    run = Threshold(10.0)
    (lo, hi), found = bracket_a_star(run, {0.1: False}, tol=1e-4,
                                     next_above=lambda a: a + 0.1, limit=0.5)
    assert not found and hi == math.inf
    assert lo == pytest.approx(0.5)  # 0.5 itself is tried (up to the limit, included)
    assert run.calls == pytest.approx([0.2, 0.3, 0.4, 0.5])
    with pytest.raises(ValueError, match="at least one"):
        bracket_a_star(run, {})


def _sweep_result(amplitudes, X):
    return SweepResult(design="d", amplitudes=np.asarray(amplitudes, float), closed=(),
                       open_loop=(), X=np.asarray(X, float), a_star=0.0,
                       a_star_bracket=(0.0, 0.0), X_0_5=0.0, a_star_found=True)


def test_mutant_x_max_mid_is_the_largest_x_over_5_to_9_cm():
    a = [0.03, 0.05, 0.06, 0.07, 0.09, 0.10]
    assert _sweep_result(a, [9.0, 8.0, 0.5, 0.7, 0.6, 9.0]).X_max_mid == 0.7
    assert _sweep_result(a, [9.0, 8.0, 0.5, math.nan, 0.6, 9.0]).X_max_mid == 0.6
    assert _sweep_result(a, [9.0, 8.0, 0.5, 0.4, 0.95, 9.0]).X_max_mid == 0.95  # 9 cm in
    assert math.isnan(_sweep_result([0.02, 0.1], [1.0, 2.0]).X_max_mid)
    assert math.isnan(_sweep_result([0.06, 0.07], [math.nan, math.nan]).X_max_mid)


def test_mutant_x_max_over_band_edges_up_to_the_rounding_slack():
    """lo < a <= hi with a slack of 1e-12 m for rounding: an amplitude at lo + 1e-12 is
    still lo (out), one at hi + 1e-12 still hi (in)."""
    a = [0.05 + 1e-12, 0.07, 0.09 + 1e-12]
    r = _sweep_result(a, [5.0, 0.5, 0.8])
    assert r.X_max_over(0.05, 0.09) == 0.8
    assert _sweep_result(a, [5.0, 0.5, math.nan]).X_max_over(0.05, 0.09) == 0.5
