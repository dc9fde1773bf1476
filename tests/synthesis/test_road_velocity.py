"""The road-velocity formulation (SPEC §13, docs/road_velocity.md), checked independently.

The reference for "a squared H2 norm is the variance on the road" is a simulation, not a
Lyapunov solver: the linear loop z' = (A + B2 K) z + B1 w, discretised exactly for a held
input (scipy.signal.cont2discrete, "zoh", dt = 2 ms), driven by a sampled white road
velocity w_k of variance sigma_w^2 / dt (seed 1), whose one-sided PSD is checked to be
S = (2 pi)^2 Gd(n0) n0^2 V by scipy.signal.welch. The run is 8000 s (4e6 samples), long
enough for the statistical error to be well under the 2 % the issue asks for: the 1-sigma
error of each RMS, computed exactly from the discrete loop's autocovariances (2/N times the
sum of gamma_j^2 over all lags), is at most 0.44 % (the travel of the passive car and the
tire load of the comfort rule); the hold's bias at 2 ms is below 0.06 % (the discrete
Lyapunov solution against the continuous one). Measured: within 0.2 % (the figures are in
docs/road_velocity.md). The whole file runs in about 15 s.
"""

from __future__ import annotations

import dataclasses
import math

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as sig

from fuzzyride.errors import DesignError, SynthesisError
from fuzzyride.fmus.parameters import (
    BAND,
    FORCE_SCALE,
    GRAVITY,
    ISO8608_CLASSES,
    N0,
    PlantParameters,
)
from fuzzyride.synthesis import gh2
from fuzzyride.synthesis.common import synthesize_common
from fuzzyride.synthesis.design import Design, design_from_dict, load_design, synthesize_design
from fuzzyride.synthesis.disturbance import (
    Formulation,
    road_velocity_intensity,
    road_velocity_psd,
)
from fuzzyride.synthesis.frames import rule_constraints, solve_quietly
from fuzzyride.synthesis.gh2 import GH2Synthesizer, synthesize_rules
from fuzzyride.synthesis.linear_model import linear_model, performance_outputs
from fuzzyride.synthesis.predicted import band_rms, linear_ride, predicted_ride

PLANT = PlantParameters()
ROAD_C = Formulation("road-velocity", "C", 20.0)
MODEL = ROAD_C.model(PLANT)
SIGMA2 = road_velocity_intensity("C", 20.0)  # m^2/s
STATIC = (PLANT.Mb + PLANT.Mw) * GRAVITY  # N
#: The comfort rule the checks use: lam = 1, rho = 0.05 (RMS force <= 650 N on class C).
LAM, RHO = 1.0, 0.05
DT, SECONDS, SEED = 2e-3, 8000.0, 1


@pytest.fixture(scope="module")
def synth() -> GH2Synthesizer:
    return GH2Synthesizer(formulation=ROAD_C)


@pytest.fixture(scope="module")
def comfort(synth) -> gh2.GH2Result:
    return synth.solve(LAM, RHO)


def _rows(K: np.ndarray) -> np.ndarray:
    """Output rows of the loop F = K z: body acceleration [m/s^2], travel [m], dynamic tire
    load Kt (x_w - r) [N], force [N]."""
    K = K.reshape(1, 4)
    return np.vstack([MODEL.C_acc + MODEL.D_acc @ K, [[1.0, 0.0, 0.0, 0.0]],
                      [[0.0, 0.0, PLANT.Kt, 0.0]], K])


def _gramian_rms(K: np.ndarray, sigma2: float = SIGMA2) -> np.ndarray:
    """sqrt(c P c^T) per output row, P the closed-loop controllability Gramian."""
    A = MODEL.A + MODEL.B2 @ K.reshape(1, 4)
    B = MODEL.B1 * math.sqrt(sigma2)
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    C = _rows(K)
    return np.sqrt(np.diag(C @ P @ C.T))


def _road_velocity(seconds: float = SECONDS, dt: float = DT, seed: int = SEED) -> np.ndarray:
    """A sampled white road velocity [m/s] of intensity sigma_w^2: variance sigma_w^2 / dt."""
    rng = np.random.default_rng(seed)
    return rng.standard_normal(int(round(seconds / dt))) * math.sqrt(SIGMA2 / dt)


def _simulate_rms(K: np.ndarray, w: np.ndarray, dt: float = DT) -> np.ndarray:
    """RMS of the outputs of :func:`_rows` on the exactly discretised loop driven by w (held
    over each step), from rest; run mode by mode (scipy.signal.lfilter), in chunks."""
    A = MODEL.A + MODEL.B2 @ K.reshape(1, 4)
    Ad, Bd, *_ = sig.cont2discrete((A, MODEL.B1, np.eye(4), np.zeros((4, 1))), dt, "zoh")
    ev, V = np.linalg.eig(Ad)
    b = np.linalg.solve(V, Bd[:, 0])
    CV = _rows(K) @ V
    zi = np.zeros((4, 1), dtype=complex)
    sq = np.zeros(CV.shape[0])
    for start in range(0, w.size, 500_000):
        u = w[start:start + 500_000]
        Y = np.empty((4, u.size), dtype=complex)
        for i in range(4):
            Y[i], zi[i] = sig.lfilter([b[i]], [1.0, -ev[i]], u, zi=zi[i])
        sq += np.sum((CV @ Y).real ** 2, axis=1)
    return np.sqrt(sq / w.size)


def _relative_se(K: np.ndarray, n: int, dt: float = DT) -> np.ndarray:
    """1-sigma relative error of each RMS estimate from n samples: 0.5 sqrt(2 sum_j gamma_j^2
    / n) / gamma_0, gamma_j = c Ad^j Pd c^T (the sum over all lags by a Kronecker solve)."""
    A = MODEL.A + MODEL.B2 @ K.reshape(1, 4)
    Ad, Bd, *_ = sig.cont2discrete((A, MODEL.B1, np.eye(4), np.zeros((4, 1))), dt, "zoh")
    Pd = sla.solve_discrete_lyapunov(Ad, Bd @ Bd.T * SIGMA2 / dt)
    M = np.eye(16) - np.kron(Ad, Ad)
    out = []
    for c in _rows(K):
        p = Pd @ c
        g0 = float(c @ p)
        if g0 == 0.0:
            out.append(0.0)
            continue
        s = float(np.kron(c, c) @ np.linalg.solve(M, np.kron(p, p)))
        out.append(0.5 * math.sqrt(2.0 * (2.0 * s - g0 * g0) / n) / g0)
    return np.array(out)


@pytest.fixture(scope="module")
def road() -> np.ndarray:
    return _road_velocity()


# --------------------------------------------------------------- (a) H2 norm = RMS on the road


def test_the_sampled_road_velocity_has_the_iso_psd(road):
    """The sequence's one-sided PSD (scipy.signal.welch, its default for a real signal) is
    S = (2 pi)^2 Gd(n0) n0^2 V = 2 sigma_w^2 over 0.5-100 Hz: the convention sigma_w^2 = S/2."""
    S = road_velocity_psd("C", 20.0)
    assert S == pytest.approx((2 * math.pi) ** 2 * 256e-6 * 0.01 * 20.0, rel=1e-15)
    assert SIGMA2 == 0.5 * S
    f, pxx = sig.welch(road[:1_000_000], fs=1.0 / DT, nperseg=4096)
    band = (f > 0.5) & (f < 100.0)
    assert np.mean(pxx[band]) == pytest.approx(S, rel=0.01)


@pytest.mark.parametrize("which", ["passive", "comfort rule", "travel rule"])
def test_h2_norms_from_the_gramian_are_the_rms_of_a_long_simulation(which, synth, comfort,
                                                                     road):
    """Body acceleration, travel, tire load and force: Gramian against simulation within
    2 % (module docstring: the statistical error is at most 0.44 % at 1 sigma)."""
    K = {"passive": np.zeros(4), "comfort rule": np.asarray(comfort.K),
         "travel rule": np.asarray(synth.solve(0.0, RHO).K)}[which]
    ref = _gramian_rms(K)
    got = _simulate_rms(K, road)
    se = _relative_se(K, road.size)
    assert np.all(se < 0.005)  # the length is enough: 4 sigma is under 2 %
    mask = ref > 0.0  # the passive car's force is zero
    np.testing.assert_allclose(got[mask], ref[mask], rtol=0.02)
    # the Gramian of the synthesizer's own model and scale gives the same figures
    ride = linear_ride(K, ROAD_C, PLANT)
    np.testing.assert_allclose([ride.acc, ride.travel, ride.tire_load_ratio * STATIC,
                                ride.force], ref, rtol=1e-12, atol=1e-12)


def test_the_other_convention_would_be_off_by_sqrt_2(comfort, road):
    """With sigma_w^2 = S (the one-sided PSD taken as the intensity) the Gramian's RMS would
    be sqrt(2) times the simulated one: the factor 1/2 is not a matter of taste."""
    K = np.asarray(comfort.K)
    wrong = _gramian_rms(K, sigma2=road_velocity_psd("C", 20.0))
    got = _simulate_rms(K, road[:1_000_000])
    np.testing.assert_allclose(wrong / got, math.sqrt(2.0), rtol=0.05)


# ------------------------------------------------------------ (b) the road-holding channel


def test_the_road_holding_channel_is_the_rms_tire_load_over_the_static_load(synth, road):
    """||T_e3w||_2 / mu of the synthesized rule = RMS dynamic tire load / ((Mb + Mw) g) of
    the simulation of its loop (within 2 %), and its h2_sq_e3 is the Gramian's."""
    mu = 0.15
    r = synth.solve(LAM, RHO, mu)
    assert r.h2_sq_e3 > 0.0 and r.mu == mu and r.disturbance == "road-velocity"
    K = np.asarray(r.K)
    tire_rms = _simulate_rms(K, road)[2]
    assert math.sqrt(r.h2_sq_e3) / mu == pytest.approx(tire_rms / STATIC, rel=0.02)
    assert math.sqrt(r.h2_sq_e3) / mu == pytest.approx(_gramian_rms(K)[2] / STATIC, rel=1e-9)
    assert STATIC == pytest.approx(3424.0, abs=0.5)  # SPEC §11
    assert r.bounds()["mu"] == mu and r.bounds()["h2_sq_e3"] == r.h2_sq_e3


# ---------------------------------------------------------------------- (c) mu and its trade-off


def _solve_in_fixed_frame(synth: GH2Synthesizer, lam: float, rho: float, with_e3: bool):
    """One solve of the rule's LMIs in the synthesizer's first frame, built here from
    frames.rule_constraints: with the e3 block at mu = 0, or without it (four LMIs)."""
    frame = synth._frame
    model = MODEL if with_e3 else dataclasses.replace(MODEL, C_tire=None)
    data = frame.data(model, synth.scale, lam, 0.0)
    assert ("c3" in data) is with_e3
    Q = cp.Variable((4, 4), symmetric=True)
    W = cp.Variable((1, 4))
    delta = cp.Variable()
    cons = rule_constraints(data, Q, W, delta, synth.effective_rho(rho) / frame.sigma,
                            synth.margin)
    assert len(cons) == (5 if with_e3 else 4)
    problem = cp.Problem(cp.Minimize(delta), cons)
    solve_quietly(problem, synth.solver_options)
    assert problem.status == cp.OPTIMAL
    return frame.gain(np.linalg.solve(Q.value.T, W.value.reshape(-1)))


def test_mu_zero_is_the_formulation_without_the_channel(synth, comfort):
    """mu = 0 (a zero e3 row) gives the gains of the four LMIs without it, and so does a mu
    too small for e3 to be the largest channel."""
    without = _solve_in_fixed_frame(synth, LAM, RHO, with_e3=False)
    with_zero = _solve_in_fixed_frame(synth, LAM, RHO, with_e3=True)
    scale = np.max(np.abs(without))
    np.testing.assert_allclose(with_zero, without, rtol=0, atol=1e-5 * scale)  # solver: 2e-6
    np.testing.assert_allclose(comfort.K, without, rtol=0, atol=1e-4 * scale)
    assert comfort.h2_sq_e3 == 0.0 and comfort.mu == 0.0
    small = synth.solve(LAM, RHO, 0.01)  # e3 = 0.01 x 0.69 < e1 = 0.048: not active
    np.testing.assert_allclose(small.K, comfort.K, rtol=0, atol=1e-4 * scale)
    assert small.delta == pytest.approx(comfort.delta, rel=1e-5)


def test_a_larger_mu_trades_comfort_for_road_holding(synth, comfort):
    """Along mu the rule's tire-load norm falls (non-increasing, strictly at the end) and its
    acceleration norm never falls below the mu = 0 optimum's."""
    mus = [0.0, 0.05, 0.1, 0.15, 0.2, 0.3]
    rides = [linear_ride(synth.solve(LAM, RHO, mu).K, ROAD_C, PLANT) for mu in mus]
    tire = np.array([r.tire_load_ratio for r in rides])
    acc = np.array([r.acc for r in rides])
    assert np.all(np.diff(tire) <= 1e-6 * tire[0])
    assert tire[-1] < 0.5 * tire[0]
    assert np.all(acc >= acc[0] * (1.0 - 1e-6))
    assert acc[-1] > 1.5 * acc[0]
    # each rule meets its effort bound: the force is traded, not added
    assert all(r.force <= RHO * FORCE_SCALE * (1.0 + 1e-5) for r in rides)


# ----------------------------------------------------------------------- (d) the road's scale


def test_the_norms_scale_with_the_root_of_the_psd_and_the_gains_with_rho(synth, comfort):
    """For a fixed gain, class D (Gd x 4) doubles every norm; the gains of (lam, 2 rho, mu)
    on class D are those of (lam, rho, mu) on class C (rho bounding the norm), and class C
    at 80 m/s is class D at 20 m/s: the gains depend on the road through rho_eff / S only."""
    d20 = Formulation("road-velocity", "D", 20.0)
    assert ISO8608_CLASSES["D"] / ISO8608_CLASSES["C"] == 4.0
    assert road_velocity_psd("D", 20.0) == pytest.approx(4.0 * road_velocity_psd("C", 20.0))
    K = np.asarray(comfort.K)
    np.testing.assert_allclose(_gramian_rms(K, road_velocity_intensity("D", 20.0)),
                               2.0 * _gramian_rms(K), rtol=1e-12)
    on_d = GH2Synthesizer(formulation=d20)
    for mu in (0.0, 0.15):
        c = synth.solve(LAM, RHO, mu)
        d = on_d.solve(LAM, 2.0 * RHO, mu)
        np.testing.assert_allclose(d.K, c.K, rtol=1e-6, atol=1e-6 * np.max(np.abs(c.K)))
        assert d.h2_sq_e1 == pytest.approx(4.0 * c.h2_sq_e1, rel=1e-6)
        assert d.h2_sq_e3 == pytest.approx(4.0 * c.h2_sq_e3, rel=1e-6)
    c80 = GH2Synthesizer(formulation=Formulation("road-velocity", "C", 80.0))
    np.testing.assert_allclose(c80.solve(LAM, 2.0 * RHO).K, on_d.solve(LAM, 2.0 * RHO).K,
                               rtol=1e-9, atol=1e-9 * np.max(np.abs(comfort.K)))


# ------------------------------------------------------------- (e) verification and refusals


def test_the_solution_passes_the_verification_and_a_forced_bound_fails(synth):
    """The Gramian checks of gh2._verify hold for the returned gain, with e3 in the max; a
    delta below e3, or rho below the force norm, is refused."""
    r = synth.solve(LAM, RHO, 0.15)
    h2, eig = gh2._verify(MODEL, np.asarray(r.K), LAM, r.rho_eff, r.delta, synth.scale,
                          1e-5, "t", 0.15)
    assert len(h2) == 4 and np.max(eig.real) < 0.0
    np.testing.assert_allclose(h2, [r.h2_sq_e1, r.h2_sq_e2, r.h2_sq_eF, r.h2_sq_e3],
                               rtol=1e-12)
    assert r.performance == max(h2[0], h2[1], h2[3]) <= r.delta * (1 + 1e-5)
    assert r.h2_sq_e3 >= r.h2_sq_e1 * (1 - 1e-4)  # e3 is the active channel here
    with pytest.raises(SynthesisError, match=r"T_e3r"):
        gh2._verify(MODEL, np.asarray(r.K), LAM, r.rho_eff, 0.9 * r.h2_sq_e3, synth.scale,
                    1e-5, "forced", 0.15)
    with pytest.raises(SynthesisError, match="exceeds rho_eff"):
        gh2._verify(MODEL, np.asarray(r.K), LAM, 0.9 * r.h2_sq_eF, r.delta, synth.scale,
                    1e-5, "forced", 0.15)


def test_an_unsolvable_problem_raises_and_bad_input_is_refused(synth):
    with pytest.raises(SynthesisError, match="not solved"):
        synth.solve(LAM, 1e-9, 0.15)  # rho below the effort margin
    with pytest.raises(ValueError, match="mu must be"):
        synth.solve(LAM, RHO, -0.1)
    with pytest.raises(ValueError, match="road-holding channel needs"):
        GH2Synthesizer().solve(LAM, 30.0, 0.1)  # the paper's states have no tire output
    with pytest.raises(ValueError, match="road_scale"):
        GH2Synthesizer(formulation=ROAD_C, road_scale=0.05)
    with pytest.raises(ValueError, match="ISO 8608 class"):
        Formulation("road-velocity", "Z", 20.0)
    with pytest.raises(ValueError, match="speed"):
        Formulation("road-velocity", "C", 0.0)
    with pytest.raises(ValueError, match="disturbance must be"):
        Formulation("road-acceleration")
    with pytest.raises(ValueError, match="one value per rule"):
        synthesize_rules([1.0, 0.0], [RHO, RHO], formulation=ROAD_C, mus=[0.1])
    with pytest.raises(ValueError, match="road-velocity states"):
        performance_outputs(1.0, linear_model(), 0.1)


def test_the_model_is_the_papers_in_the_tire_deflection():
    """Same A, B2, C_acc, D_acc; B1 = [0, 0, -1, 0]^T; the paper's A z + B1 r written with
    z3 - r is A z~ (the road displacement enters only through the tire deflection)."""
    paper = linear_model(PLANT)
    np.testing.assert_array_equal(MODEL.A, paper.A)
    np.testing.assert_array_equal(MODEL.B2, paper.B2)
    np.testing.assert_array_equal(MODEL.B1[:, 0], [0.0, 0.0, -1.0, 0.0])
    z = np.array([0.01, -0.2, 0.004, 0.3])
    r = 0.003
    zt = z - np.array([0.0, 0.0, r, 0.0])
    np.testing.assert_allclose(paper.A @ z + paper.B1[:, 0] * r, MODEL.A @ zt, rtol=1e-12)
    assert MODEL.C_tire[0, 2] == pytest.approx(PLANT.Kt / STATIC, rel=1e-15)
    assert paper.C_tire is None


def test_the_common_q_synthesis_takes_the_formulation():
    res = synthesize_common([1.0, 0.0], [RHO, RHO], formulation=ROAD_C, mus=[0.15, 0.0])
    assert [r.mu for r in res.rules] == [0.15, 0.0]
    assert res.rules[0].h2_sq_e3 > 0.0 and res.rules[1].h2_sq_e3 == 0.0
    for r in res.rules:
        assert r.disturbance == "road-velocity" and r.performance <= r.delta * (1 + 1e-5)


# ------------------------------------------------------------------ design files, predicted ride

RV = {"name": "rv", "rules": 2, "c": [0.04], "d": [0.07], "lam": [1.0, 0.0],
      "rho": [RHO, RHO],
      "synthesis": {"disturbance": "road-velocity", "road_class": "c", "speed": 25.0,
                    "mu": [0.15, 0.0]}}


def test_a_road_velocity_design_records_its_formulation_and_round_trips(tmp_path):
    d = design_from_dict(RV)
    assert (d.disturbance, d.road_class, d.speed, d.mu) == ("road-velocity", "C", 25.0,
                                                              (0.15, 0.0))
    assert d.controller_z3 == "tire_deflection"
    assert d.formulation == Formulation("road-velocity", "C", 25.0)
    syn = synthesize_design(d)
    for suffix in (".toml", ".json"):
        p = syn.save(tmp_path / f"rv{suffix}")
        back = load_design(p)  # checks the gains against lam, rho and mu
        assert back == syn
        assert back.save(tmp_path / f"again{suffix}").read_text() == p.read_text()
    table = syn.to_dict()["synthesis"]
    assert table["disturbance"] == "road-velocity" and table["mu"] == [0.15, 0.0]
    default_mu = design_from_dict({**RV, "synthesis": {"disturbance": "road-velocity"}})
    assert default_mu.mu == (0.0, 0.0) and default_mu.road_class == "C"
    assert default_mu.speed == 20.0


def test_a_paper_design_writes_no_formulation_keys():
    d = load_design("paper-C2fs")
    assert d.controller_z3 == "x_w" and d.disturbance == "road" and d.mu is None
    assert list(d.to_dict()["synthesis"]) == ["road_scale", "rho_bounds", "common_q"]
    assert Design(name="x", c=(0.04,), d=(0.07,)).mu_values == (0.0, 0.0)


@pytest.mark.parametrize("synthesis, field", [
    ({"mu": [0.1, 0.0]}, "synthesis.mu"),
    ({"road_class": "C"}, "synthesis.road_class"),
    ({"disturbance": "road-velocity", "road_scale": 0.05}, "synthesis.road_scale"),
    ({"disturbance": "road-velocity", "road_class": "Q"}, "synthesis.road_class"),
    ({"disturbance": "road-velocity", "road_class": 3}, "synthesis.road_class"),
    ({"disturbance": "road-velocity", "speed": -1.0}, "synthesis.speed"),
    ({"disturbance": "road-velocity", "mu": [0.1]}, "synthesis.mu"),
    ({"disturbance": "road-velocity", "mu": [0.1, -1.0]}, "synthesis.mu[2]"),
    ({"disturbance": "velocity"}, "synthesis.disturbance"),
])
def test_bad_formulation_keys_are_refused(synthesis, field):
    with pytest.raises(DesignError) as err:
        design_from_dict({**RV, "synthesis": synthesis})
    assert err.value.field == field


def test_the_predicted_ride_is_each_rules_h2_norms_on_the_named_road():
    d = design_from_dict(RV)
    rules = synthesize_rules(d.lam, d.rho, formulation=d.formulation, mus=d.mu_values)
    ride = predicted_ride(d)
    assert (ride.road_class, ride.speed, len(ride.rules)) == ("C", 25.0, 2)
    one, two = ride.rules
    assert one.acc == pytest.approx(10.0 * math.sqrt(rules[0].h2_sq_e1), rel=1e-9)
    assert one.tire_load_ratio == pytest.approx(math.sqrt(rules[0].h2_sq_e3) / 0.15, rel=1e-9)
    assert two.travel == pytest.approx(0.08 * math.sqrt(rules[1].h2_sq_e2), rel=1e-9)
    for r, res in zip(ride.rules, rules, strict=True):
        assert r.force == pytest.approx(FORCE_SCALE * math.sqrt(res.h2_sq_eF), rel=1e-9)
    assert ride.passive.force == 0.0 and ride.to_dict()["rules"][0]["label"] == "rule 1"
    with pytest.raises(DesignError, match="road-velocity family"):
        predicted_ride("paper-C2fs")


def test_band_rms_of_x_w_and_of_the_road():
    """Over the ISO band the road's RMS is the closed form Gd(n0) n0^2 (1/n_lo - 1/n_hi),
    the passive wheel's x_w is about that (1.6 cm on class C at 20 m/s), and the states the
    white road velocity keeps bounded are close to their Gramian figures (acceleration
    within 0.1 %, the tire load a few % lower: the band leaves out what is above 57 Hz)."""
    b = band_rms()
    closed = math.sqrt(ISO8608_CLASSES["C"] * N0**2 * (1 / BAND[0] - 1 / BAND[1]))
    assert b["road"] == pytest.approx(closed, rel=1e-5)
    assert 0.015 < b["x_w"] < 0.017
    white = linear_ride(None, ROAD_C, PLANT)
    assert b["acc"] == pytest.approx(white.acc, rel=1e-3)
    assert 0.95 * white.tire_load_ratio < b["tire_load_ratio"] < white.tire_load_ratio
    assert b["travel"] == pytest.approx(white.travel, rel=1e-3)
    assert band_rms(None, "tire_deflection") == b  # passive: nothing fed back
    with pytest.raises(ValueError, match="z3 must be"):
        band_rms(None, "x_b")


def test_the_transmissibility_of_a_road_velocity_rule_is_that_of_its_own_states(comfort):
    """frequency.transmissibility with z3 = the tire deflection (F = K z - K3 r in the
    paper's states) equals the response of the road-velocity states to w = j 2 pi f r."""
    from fuzzyride.synthesis.frequency import transmissibility

    f = np.array([0.5, 1.2, 4.0, 10.0, 30.0])
    K = np.asarray(comfort.K).reshape(1, 4)
    tr = transmissibility(K[0], f, PLANT, z3="tire_deflection")
    A = MODEL.A + MODEL.B2 @ K
    s = 2j * np.pi * f
    x = np.array([np.linalg.solve(si * np.eye(4) - A, MODEL.B1[:, 0] * si) for si in s])
    np.testing.assert_allclose(tr.body_acc, np.abs(x @ (MODEL.C_acc + MODEL.D_acc @ K)[0]),
                               rtol=1e-9)
    np.testing.assert_allclose(tr.tire_load, np.abs(PLANT.Kt * x[:, 2]), rtol=1e-9)
    assert not np.allclose(transmissibility(K[0], f, PLANT).body_acc, tr.body_acc)


def _lqr(alpha: float, nu: float, mu: float) -> tuple[np.ndarray, float, float, float]:
    """Riccati gain of min alpha ||e1||^2 + (1 - alpha) ||e3||^2 + nu ||eF||^2 (lam = 1) in
    the road-velocity states, and its squared norms (e1, e3, eF) on class C from Gramians."""
    po = performance_outputs(1.0, MODEL, mu)
    Q = alpha * po.C1.T @ po.C1 + (1.0 - alpha) * po.C3.T @ po.C3
    R = alpha * po.D1.T @ po.D1 + nu * po.DF.T @ po.DF
    N = alpha * po.C1.T @ po.D1
    X = sla.solve_continuous_are(MODEL.A, MODEL.B2, Q, R, s=N)
    K = -np.linalg.solve(R, MODEL.B2.T @ X + N.T)
    A = MODEL.A + MODEL.B2 @ K
    B = MODEL.B1 * math.sqrt(SIGMA2)
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    norms = [float((c @ P @ c.T)[0, 0]) for c in (po.C1 + po.D1 @ K, po.C3, po.DF @ K)]
    return K.reshape(-1), *norms


@pytest.mark.parametrize("mu", [0.0, 0.15])
def test_the_gains_are_the_riccati_optimum_of_the_minimised_max(synth, mu):
    """Independent of the LMIs: the GH2 optimum of min max(||e1||^2, ||e3||^2) s.t. ||eF||^2
    = rho_eff is the Riccati gain of alpha e1 + (1 - alpha) e3 + nu eF with nu setting the
    effort and, when e3 is active, alpha making ||e1|| = ||e3|| (mu = 0: alpha = 1). Gains
    within 1e-4 of the largest (measured 4e-7 and 4.5e-6), delta within 1e-6 (6e-8, 2e-9):
    e3 joins the max, not a sum."""
    import scipy.optimize as so

    rho_eff = RHO**2
    log_nu = so.brentq(lambda x: math.log(_lqr(1.0, 10.0**x, mu)[3] / rho_eff), -12.0, 6.0,
                       xtol=1e-12)
    K, j1, j3, _ = _lqr(1.0, 10.0**log_nu, mu)
    if mu > 0.0:  # e3 active: alpha and nu together, e1 = e3 and the effort at its bound
        def gaps(v: np.ndarray) -> list[float]:
            _, g1, g3, gF = _lqr(1.0 / (1.0 + math.exp(-v[0])), 10.0 ** v[1], mu)
            return [math.log(g1 / g3), math.log(gF / rho_eff)]

        sol = so.root(gaps, [0.0, log_nu], tol=1e-12)
        assert sol.success
        K, j1, j3, _ = _lqr(1.0 / (1.0 + math.exp(-sol.x[0])), 10.0 ** sol.x[1], mu)
        assert j1 == pytest.approx(j3, rel=1e-8)
    r = synth.solve(LAM, RHO, mu)
    np.testing.assert_allclose(r.K, K, rtol=0, atol=1e-4 * np.max(np.abs(K)))
    assert r.delta == pytest.approx(max(j1, j3), rel=1e-6)


@pytest.mark.parametrize("scaling", ["diagonal", "absolute"])
def test_the_frames_take_the_new_states(scaling, synth):
    """The fixed frame divides the new states (or the displacements from the road and the
    velocities) by their passive standard deviations under the white road velocity; sigma
    is the passive ||T_e1w||^2 (the variance of acc / 10 m/s^2 on the road); both scalings
    give the same gains."""
    from fuzzyride.synthesis.frames import ABSOLUTE_TO_Z, fixed_frame

    scale = math.sqrt(SIGMA2)
    fr = fixed_frame(MODEL, scale, scaling)
    B = MODEL.B1 * scale
    P0 = sla.solve_continuous_lyapunov(MODEL.A, -B @ B.T)
    assert fr.sigma == pytest.approx(linear_ride(None, ROAD_C, PLANT).acc ** 2 / 100.0,
                                     rel=1e-9)
    np.testing.assert_allclose(np.diag(fr.Tinv @ P0 @ fr.Tinv.T) / fr.sigma, np.ones(4),
                               rtol=1e-9)
    S = ABSOLUTE_TO_Z if scaling == "absolute" else np.eye(4)
    D = np.linalg.solve(S, fr.T)
    np.testing.assert_allclose(D, np.diag(np.diag(D)), atol=1e-15 * np.max(D))
    other = GH2Synthesizer(formulation=ROAD_C, scaling=scaling).solve(LAM, RHO, 0.15)
    ref = synth.solve(LAM, RHO, 0.15)
    np.testing.assert_allclose(other.K, ref.K, rtol=0, atol=1e-4 * np.max(np.abs(ref.K)))


def _linear_loop_on_an_iso_road(gain, z3: str, seed: int, length: float = 2000.0,
                                speed: float = 20.0, dt: float = 1e-3, skip: float = 10.0):
    """The mean squares of a_w (cosim.comfort's digital Wk), of the acceleration and of
    the tire load ratio of one rule's linear loop driven by a generated class C road (the
    co-simulation's road: random phases of the PSD's harmonics), in the paper's states;
    the first ``skip`` seconds are the start transient."""
    from fuzzyride.cosim.comfort import weighted
    from fuzzyride.cosim.roads import iso8608_profile
    t = np.arange(0.0, length / speed, dt)
    r = iso8608_profile("C", speed * t, seed=seed)
    K = np.zeros(4) if gain is None else np.asarray(gain, dtype=float)
    k_r = -K[2] if z3 == "tire_deflection" else 0.0  # F = K z - K3 r
    m = linear_model(PLANT)
    A = m.A + m.B2 @ K.reshape(1, 4)
    B = (m.B1[:, 0] + m.B2[:, 0] * k_r).reshape(4, 1)
    loop = sig.cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), dt, method="foh")
    _, x, _ = sig.dlsim(loop, r)
    force = x @ K + k_r * r
    acc = x @ m.C_acc[0] + m.D_acc[0, 0] * force
    tire = PLANT.Kt * (r - x[:, 2]) / STATIC
    keep = t >= skip
    return np.array([np.mean(weighted(acc, 1.0 / dt)[keep] ** 2), np.mean(acc[keep] ** 2),
                     np.mean(tire[keep] ** 2)])


@pytest.mark.parametrize("loop", ["passive", "paper-C2fs rule 1", "road-velocity rule"])
def test_band_rms_a_w_is_the_weighted_rms_of_a_simulated_iso_road(loop, synth):
    """band_rms(acc_weight=wk_gain)'s a_w, acceleration and tire load against the same
    linear loop simulated on three generated 2000 m class C roads at 20 m/s and weighted
    by the time-domain Wk filter the rides use: within 3 % (mean squares of the three
    roads; one road scatters by up to 3 %, the three together by about 1.5 %). Wk's
    weight is not small here: a_w is 15 % below the unweighted RMS for the passive car."""
    from fuzzyride.cosim.comfort import wk_gain
    gain, z3 = {
        "passive": (None, "x_w"),
        "paper-C2fs rule 1": (synthesize_design(load_design("paper-C2fs")).gains[0], "x_w"),
        "road-velocity rule": (synth.solve(0.8, 0.025, 0.15).K, "tire_deflection"),
    }[loop]
    b = band_rms(gain, z3=z3, acc_weight=wk_gain)
    sim = np.sqrt(np.mean([_linear_loop_on_an_iso_road(gain, z3, seed) for seed in (1, 2, 3)],
                          axis=0))
    for value, key in zip(sim, ("aw", "acc", "tire_load_ratio"), strict=True):
        assert value == pytest.approx(b[key], rel=0.03), key
    assert "aw" not in band_rms(gain, z3=z3)
    if gain is None:
        assert b["aw"] < 0.9 * b["acc"]
