"""Horizon savings: the early stop keeps the peaks of the full horizon and stops early;
its options are checked."""

import math

import pytest

from fuzzyride.cosim.master import EarlyStop
from fuzzyride.cosim.scenarios import BumpRunner, sweep
from fuzzyride.synthesis.design import load_design, synthesize_design

FULL = 1.5  # s, the default horizon


def _design(name):
    return synthesize_design(load_design(name)) if name else None


def _compare(fmus, design, amplitudes, must_stop=True):
    with BumpRunner(design, fmus=fmus) as full, \
            BumpRunner(design, fmus=fmus, early_stop=True) as early:
        for a in amplitudes:
            r_full = full.run(a)
            tr = early.trace(a, start_time=0.5)
            r_early = early.run(a)
            # the run stopped early (where it is asked to), and its peaks are those of the
            # full horizon
            if must_stop:
                assert tr.stopped_early and tr["time"][-1] < FULL - 0.1, (a, tr["time"][-1])
            for key in ("peak_body_acc", "peak_travel", "peak_force"):
                assert getattr(r_early, key) == getattr(r_full, key), (a, key)
            assert r_early.limit_hit == r_full.limit_hit


@pytest.mark.parametrize("name", ["paper-C2fs", None])
def test_early_stop_keeps_the_peaks_of_the_full_horizon(fmus, name):
    _compare(fmus, _design(name), [0.05, 0.11])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-C2fs", "paper-C3fs", "paper-C4fs", None])
def test_early_stop_keeps_the_peaks_over_the_amplitude_range(fmus, name):
    # some of these ring on to the end of the horizon (paper-C3fs at 9 cm): no stop then
    _compare(fmus, _design(name), [0.01, 0.03, 0.07, 0.09, 0.12], must_stop=False)


def test_early_stop_sweep_gives_the_same_metrics(fmus):
    d = _design("paper-C2fs")
    grid = [0.02, 0.05, 0.1, 0.115]
    a = sweep(d, grid, fmus=fmus, a_star_tol=1e-3)
    b = sweep(d, grid, fmus=fmus, a_star_tol=1e-3, early_stop=True)
    assert b.X_0_5 == a.X_0_5
    assert b.a_star == a.a_star
    assert list(b.X) == list(a.X)


@pytest.mark.parametrize("kw", [dict(after=math.nan), dict(after=0.75, window=0.0),
                                dict(after=0.75, fraction=1.0), dict(after=0.75, fraction=0)])
def test_early_stop_refuses_bad_options(kw):
    with pytest.raises(ValueError, match="early stop"):
        EarlyStop(**kw)
