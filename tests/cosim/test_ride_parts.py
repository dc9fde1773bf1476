"""Roads (ISO 8608) and comfort (ISO 2631-1 Wk, a_w, VDV) against the standards' figures
and closed forms (unit tests, no FMU)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from fuzzyride.cosim import comfort
from fuzzyride.cosim.roads import (
    ISO8608_CLASSES,
    iso8608_road,
    iso8608_variance,
    road_from_spec,
)


@pytest.mark.parametrize("fs", [20_000.0, 2_000.0])
def test_the_digital_wk_filter_matches_the_standards_table(fs):
    """|Wk| of the digital filter at the tabulated one-third-octave centres within 2 %
    (measured: within 0.1 % at 20 kHz)."""
    sos = comfort.wk_sos(fs)
    freqs = np.array(list(comfort.WK_TABLE))
    _, h = signal.sosfreqz(sos, worN=freqs, fs=fs)
    np.testing.assert_allclose(np.abs(h), list(comfort.WK_TABLE.values()), rtol=0.02)


@pytest.mark.parametrize("f", [1.0, 5.0, 16.0])
def test_a_pure_sine_gives_a_w_equal_to_wk_times_its_rms(f):
    fs, amp = 4_000.0, 2.0
    t = np.arange(0.0, 30.0, 1.0 / fs)
    acc = amp * np.sin(2 * np.pi * f * t)
    expected = comfort.wk_gain(f)[0] * amp / math.sqrt(2.0)
    assert comfort.a_w(acc, fs) == pytest.approx(expected, rel=0.01)
    # VDV of a sine of amplitude A over T: A (3 T / 8)^(1/4)
    vdv = comfort.wk_gain(f)[0] * amp * (3 * 30.0 / 8) ** 0.25
    assert comfort.vdv(acc, fs) == pytest.approx(vdv, rel=0.01)
    # sqrt(2) for the steady sine; the filter's start transient lifts the peak (measured
    # up to +14 % at 16 Hz for a sine switched on at t = 0)
    assert math.sqrt(2.0) * 0.99 < comfort.crest_factor(acc, fs) < math.sqrt(2.0) * 1.2


def test_wk_needs_a_sampling_rate_above_twice_its_band():
    with pytest.raises(ValueError, match="above 200 Hz"):
        comfort.wk_sos(150.0)


def test_iso8608_classes_are_the_standards_figures():
    assert ISO8608_CLASSES["A"] == pytest.approx(16e-6)
    assert ISO8608_CLASSES["C"] == pytest.approx(256e-6)
    assert ISO8608_CLASSES["H"] == pytest.approx(262144e-6)


def test_an_iso8608_road_has_the_class_spectrum_and_variance():
    """Class C, 2 km at 20 m/s: the variance within 3 % of the closed form
    Gd(n0) n0^2 (1/n_lo - 1/n_hi) and the Welch estimate of Gd(n0) (over distance, fitted
    with slope -2 over 0.05-2 cycles/m) inside the class bounds [Gd/2, 2 Gd] - in fact
    within 15 % of the class's geometric mean."""
    road = iso8608_road("C", speed=20.0, length=2000.0, step=1e-3, seed=1, harmonics=500,
                        lead_in=0.0)
    assert np.var(road.displacement) == pytest.approx(iso8608_variance("C"), rel=0.03)
    dx = 20.0 * 1e-3
    n, psd = signal.welch(road.displacement, fs=1.0 / dx, nperseg=2**14)
    band = (n > 0.05) & (n < 2.0)
    gd0 = math.exp(np.mean(np.log(psd[band] * (n[band] / 0.1) ** 2)))
    assert 256e-6 / 2 < gd0 < 256e-6 * 2
    assert gd0 == pytest.approx(256e-6, rel=0.15)


def test_the_same_seed_gives_the_same_road_and_another_seed_another():
    a = iso8608_road("B", speed=10.0, length=50.0, step=1e-3, seed=3, harmonics=200)
    b = iso8608_road("B", speed=10.0, length=50.0, step=1e-3, seed=3, harmonics=200)
    c = iso8608_road("B", speed=10.0, length=50.0, step=1e-3, seed=4, harmonics=200)
    assert np.array_equal(a.displacement, b.displacement)
    assert not np.array_equal(a.displacement, c.displacement)


def test_road_specs_and_their_refusals():
    bump = road_from_spec("bump:0.05", step=1e-3)
    assert bump.displacement.max() == pytest.approx(0.05, rel=1e-6)
    assert road_from_spec("pothole:0.03", step=1e-3).displacement.min() == pytest.approx(-0.03)
    sine = road_from_spec("sine:0.01@2", step=1e-3, duration=2.0)
    assert sine.displacement.max() == pytest.approx(0.01, rel=1e-4)
    for bad, why in (("iso8608:Z", "not one of A-H"), ("sine:x@2", "road 'sine:x@2'"),
                     ("gravel:1", "must be one of iso8608:CLASS")):
        with pytest.raises(ValueError, match=why):
            road_from_spec(bad, step=1e-3)
    with pytest.raises(ValueError, match="speed"):
        iso8608_road("C", speed=-1.0, length=10.0, step=1e-3, seed=1)
