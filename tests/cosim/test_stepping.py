"""The master's step control (fuzzyride/cosim/stepping.py) and the FMUs' step hints."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzyride.cosim.master import ClosedLoop
from fuzzyride.cosim.monolithic import simulate_monolithic
from fuzzyride.cosim.scenarios import BUMP_START, BumpRunner
from fuzzyride.cosim.stepping import StepControl, describe_step, fixed_step, step_control
from fuzzyride.fmus.control_law import ControllerConfig, ControllerCore, inner_loop_input
from fuzzyride.fmus.parameters import InnerLoopParameters, PlantParameters
from fuzzyride.synthesis.design import Design

#: A candidate of a GA run (rules of up to -1.96e6 N/m): at 11 cm its force command reaches
#: 40 F1 and the valve is held at its supply limit |F| = Ps A_p for tens of milliseconds.
VALVE_AT_LIMIT = Design(
    name="valve-at-limit", c=(0.004376443413869886, 0.035790740103423146),
    d=(0.030538999102719643, 0.05173680787793635),
    gains=((16319.207844427345, 471.3486427056476, -426.0347348653206, -498.1712620280102),
           (-10491.478878290804, -1594.2132814064173, -4261.089491042537,
            -1561.4418727606303),
           (-1960185.9390216216, -18041.13911934252, -128464.63231885653,
            -6647.364204421817)))


def test_tuned_m2_at_11_cm_is_step_converged_by_default(fmus):
    """The issue's case: at the old fixed 5e-5 s step tuned-m2's 11 cm peaks were +33 %
    off; under step control every peak is within 1 % of a 1e-5 s fixed-step run (measured
    0.08 %), in a quarter of the reference's steps (25 481 of 100 000: this run needs
    small steps where the fixed 5e-5 s step took 20 000 too large ones)."""
    with BumpRunner("tuned-m2", fmus=fmus) as auto, \
            BumpRunner("tuned-m2", fmus=fmus, step=1e-5) as fine:
        a, ref = auto.run(0.11), fine.run(0.11)
        steps = len(auto.trace(0.11, start_time=BUMP_START).data) - 1
    for k in ("peak_body_acc", "peak_travel", "peak_force"):
        assert getattr(a, k) == pytest.approx(getattr(ref, k), rel=0.01), k
    assert steps < 40000


@pytest.mark.parametrize("design, amplitude", [
    ("paper-C3fs", 0.05),  # rule transition: +0.62 % on the acceleration without u watched
    ("paper-C4fs", 0.09),  # rule transition: +0.57 % so
    ("tuned-m3", 0.11),  # saturated, stop contact
    ("paper-C2fs", 0.005),  # the smallest bump of the table
    (None, 0.12),  # passive, the largest
])
def test_default_peaks_are_within_half_a_percent_of_a_fine_fixed_step(fmus, design,
                                                                      amplitude):
    """A representative subset of docs/cosim.md's table (benchmarks/step_control.py): the
    default run's peaks against a 1e-5 s fixed-step run of the same FMUs."""
    with BumpRunner(design, fmus=fmus) as auto, \
            BumpRunner(design, fmus=fmus, step=1e-5) as fine:
        got, ref = auto.run(amplitude), fine.run(amplitude)
    for k in ("peak_body_acc", "peak_travel", "peak_force"):
        if getattr(ref, k) > 0:
            assert getattr(got, k) == pytest.approx(getattr(ref, k), rel=0.005), k


def test_a_valve_held_at_its_supply_limit_matches_the_monolithic_reference(fmus):
    """Where the valve's force rate is stiff (|F| -> Ps A_p, its slope ~1e8 1/s) the plant
    steps F implicitly: the default run's peaks are within 0.5 % of the monolithic scipy
    solution (LSODA; measured +0.10 / +0.007 / +0.03 %), and step control is not pinned
    at its smallest step by a chatter of the force (26 716 points, of them the pumped
    hint's; with RK4 alone 55 318, and peaks 4.9 % off)."""
    with BumpRunner(VALVE_AT_LIMIT, fmus=fmus) as r:
        tr = r.trace(0.11, start_time=BUMP_START)
    ref = simulate_monolithic(VALVE_AT_LIMIT, 0.11, rtol=1e-6, atol_scale=1e-6,
                              sample_step=1e-5, f_cmd=False)
    assert np.abs(ref.F).max() > 4 * PlantParameters().max_force  # the stop pumps it
    for got, want in ((tr["body_acc"], ref.body_acc), (tr["z1"], ref.z[:, 0]),
                      (tr["F"], ref.F)):
        assert np.abs(got).max() == pytest.approx(np.abs(want).max(), rel=0.005)
    assert len(tr.data) < 40000


def test_steps_vary_and_never_exceed_the_hints(fmus):
    """paper-C2fs at 11 cm (saturated, stop contact): every step taken is within the
    settings' bounds and no longer than the controller's step_limit and the plant's
    stop_step_limit read at its start (the floor min_step / 8 for the plant's hint)."""
    control = StepControl()
    with BumpRunner("paper-C2fs", fmus=fmus) as r:
        tr = r.trace(0.11, start_time=BUMP_START)
    h = np.diff(tr["time"])
    assert h.min() >= control.min_step / 8 * (1 - 1e-9)
    assert h.max() <= control.max_step * (1 + 1e-9)
    assert np.all(h <= tr["step_limit"][:-1] * (1 + 1e-9))
    assert np.all(h <= np.maximum(tr["stop_step_limit"][:-1], control.min_step / 8)
                  * (1 + 1e-9))
    assert h.min() < 2e-5 < 1e-4 < h.max()  # small at the events, large in the tail
    assert tr.step_control == control and tr["time"][-1] == pytest.approx(1.5, abs=1e-12)


def test_the_controller_hint_follows_its_loops():
    """step_limit: TRACKING_STEP/lambda_t below 0.9 F1 (down to no force at all),
    1/(k_c lambda_c) from 0.9 F1 on, PUMPED_STEP/(k_c lambda_c) while the piston pumps the
    force past the supply limit faster than the valve's flow can hold it (closed forms of
    the regimes)."""
    from fuzzyride.fmus.control_law import PUMPED_STEP, TRACKING_STEP

    il = InnerLoopParameters()
    core = ControllerCore(ControllerConfig(gains=[(-1e4, 0.0, 0.0, 0.0)], c=[], d=[],
                                           inner=il, plant=PlantParameters()))
    core.evaluate(0.0, 0.0, 0.0, 0.0, 0.0)
    assert core.step_limit == pytest.approx(1.0 / il.lam_t)
    core.evaluate(0.0, 0.0, 0.0, 0.0, 0.01 * il.F1)
    assert core.step_limit == pytest.approx(TRACKING_STEP / il.lam_t)
    core.evaluate(0.0, 0.0, 0.0, 0.0, 0.95 * il.F1)
    assert core.step_limit == pytest.approx(1.0 / (il.k_c * il.lam_c))
    core.evaluate(-0.3, 0.0, 0.0, 0.0, 0.0)  # |F_cmd| = 3000 N >= 0.9 F1
    assert core.step_limit == pytest.approx(1.0 / (il.k_c * il.lam_c))
    # the threshold 0.9 F1 itself belongs to the regime above it
    from fuzzyride.fmus.control_law import SATURATION_MARGIN

    assert SATURATION_MARGIN == 0.9
    core.evaluate(0.0, 0.0, 0.0, 0.0, SATURATION_MARGIN * il.F1)
    assert core.step_limit == pytest.approx(1.0 / (il.k_c * il.lam_c))
    core.evaluate(0.0, 0.0, 0.0, 0.0, -0.001 * il.F1)
    assert core.step_limit == pytest.approx(TRACKING_STEP / il.lam_t)
    core.evaluate(0.0, 0.0, 0.0, 0.0, 0.0005 * il.F1)  # 1.6 N
    assert core.step_limit == pytest.approx(1.0 / il.lam_t)
    # pumped: F 10 % past -Ps A_p with the travel rate at -1.6 m/s: the valve's flow term
    # (u = 2.8e-3: 6.6e6 N/s) is weaker than the piston's (8.1e6 N/s). The same force
    # with the piston at rest: the saturation hint.
    supply = PlantParameters().max_force
    core.evaluate(0.0, -1.6, 0.0, 0.0, -1.1 * supply)
    assert core.step_limit == pytest.approx(PUMPED_STEP / (il.k_c * il.lam_c))
    core.evaluate(0.0, 0.0, 0.0, 0.0, -1.1 * supply)
    assert core.step_limit == pytest.approx(1.0 / (il.k_c * il.lam_c))
    assert (TRACKING_STEP, PUMPED_STEP) == (1.0, 0.2)


def test_hold_compensation_predicts_z2_at_the_step_midpoint():
    """With hold_compensation 1 the valve input is the law's closed form with z2 replaced
    by z2 + (z2 - z2_prev) / 2; with 0 (and before any advance) by z2 itself."""
    p, il = PlantParameters(), InnerLoopParameters()
    cfg = dict(gains=[(-2e4, 1e3, 0.0, -500.0)], c=[], d=[], inner=il, plant=p,
               fcmd_derivative=1)
    on, off = (ControllerCore(ControllerConfig(**cfg, hold_compensation=k)) for k in (1, 0))
    plain = ControllerCore(ControllerConfig(**cfg))  # the plain law unless asked for
    x0, x1 = (0.01, 0.2, 0.003, 0.1, 150.0), (0.011, 0.26, 0.004, 0.12, 190.0)

    def closed_form(z2):
        F_cmd = -2e4 * x1[0] + 1e3 * z2_true + -500.0 * x1[3]
        return inner_loop_input(z2, x1[4], F_cmd, 0.0, 0.0, 0.0, il.lam_t, il.F1,
                                p.alpha * p.A_p ** 2, p.beta, p.gamma * p.A_p, p.Ps,
                                1.0 / p.A_p)

    z2_true = x1[1]
    for core in (on, off, plain):
        assert core.evaluate(*x0) == pytest.approx(off.evaluate(*x0) if core is on else
                                                   core.u)
        core.advance(5e-5)
        core.evaluate(*x1)
    assert on.u == pytest.approx(closed_form(x1[1] + 0.5 * (x1[1] - x0[1])), rel=1e-12)
    assert off.u == pytest.approx(closed_form(x1[1]), rel=1e-12) and plain.u == off.u
    assert on.u != pytest.approx(off.u, rel=1e-6)


def test_hold_compensation_2_also_takes_the_valve_at_the_predicted_force():
    """Mode 2 (the FMU's default), written out from SPEC §5 below saturation (z_c = 0,
    dF_cmd taken as zero): nu = alpha A_p^2 z2m + (beta - lambda_t) F + lambda_t F_cmd,
    u = nu / (gamma A_p sqrt(Ps - sgn(nu) Fm / A_p)), z2m and Fm the midpoint predictions
    z + (z - z_prev) / 2."""
    import math

    from fuzzyride.fmus.parameters import DEFAULT_HOLD_COMPENSATION

    assert DEFAULT_HOLD_COMPENSATION == 2
    p, il = PlantParameters(), InnerLoopParameters()
    K = (-2e4, 1e3, 0.0, -500.0)
    core = ControllerCore(ControllerConfig(gains=[K], c=[], d=[], inner=il, plant=p,
                                           fcmd_derivative=1, hold_compensation=2))
    x0, x1 = (0.01, 0.2, 0.003, 0.1, 150.0), (0.011, 0.26, 0.004, 0.12, 1900.0)
    core.evaluate(*x0)
    core.advance(5e-5)
    core.evaluate(*x1)
    z2m, Fm = x1[1] + 0.5 * (x1[1] - x0[1]), x1[4] + 0.5 * (x1[4] - x0[4])
    F_cmd = sum(k * z for k, z in zip(K, x1[:4], strict=True))
    nu = p.alpha * p.A_p ** 2 * z2m + (p.beta - il.lam_t) * x1[4] + il.lam_t * F_cmd
    u = nu / (p.gamma * p.A_p * math.sqrt(p.Ps - math.copysign(1.0, nu) * Fm / p.A_p))
    assert core.u == pytest.approx(u, rel=1e-12)


def test_step_settings_and_bad_ones():
    assert step_control("auto") == StepControl() and step_control(5e-5) is None
    assert fixed_step("auto", 5e-5) == 5e-5 and fixed_step(1e-4, 5e-5) == 1e-4
    assert describe_step(5e-5) == "5e-05 s" and "tolerance" in describe_step("auto")
    with pytest.raises(ValueError, match="number of seconds or 'auto'"):
        step_control("fast")
    for bad in (dict(tolerance=0.0), dict(min_step=1e-3, max_step=1e-4),
                dict(growth=1.0), dict(watch=(("F", 0.0),))):
        with pytest.raises(ValueError):
            StepControl(**bad)


def test_a_road_run_under_auto_keeps_the_fixed_grid(fmus):
    """A road needs a uniform grid: "auto" with a road runs at the fixed step."""
    from fuzzyride.cosim.roads import road_from_spec

    road = road_from_spec("sine:0.005@2", step="auto", duration=0.2)
    with ClosedLoop(fmus.plant) as loop:
        tr = loop.run({"passive": True}, stop_time=0.2, step="auto", road=road)
    assert tr.step_control is None
    np.testing.assert_allclose(np.diff(tr["time"]), 5e-5, rtol=1e-9)
