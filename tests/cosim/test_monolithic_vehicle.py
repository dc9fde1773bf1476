"""The monolithic full-car reference (fuzzyride/cosim/monolithic_vehicle.py) against the
vehicle plant's functions (fuzzyride/fmus/vehicle.py) and against the quarter car's
reference in the decoupled case (SPEC §12)."""

from pathlib import Path

import numpy as np
import pytest

from fuzzyride.cosim.monolithic import simulate_monolithic
from fuzzyride.cosim.monolithic_vehicle import simulate_vehicle_monolithic
from fuzzyride.fmus import vehicle as vh
from fuzzyride.fmus.control_law import ControllerConfig, ControllerCore
from fuzzyride.fmus.parameters import DEFAULT_HOLD_COMPENSATION, FCMD_DERIVATIVE_OPTIONS
from fuzzyride.synthesis.design import load_design

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "designs" / "lqr-two-rule.toml"
NO_ROAD = (0.0, 0.0, 0.0, 0.0)
SPEED = 20.0  # m/s: the rear wheels meet the bump 0.14 s after the front ones
PEAKS = ("body_acc", "z1", "F", "tire_force")
BODY_PEAKS = ("heave_acc", "pitch_acc", "roll_acc", "seat_acc")


def _core(design, vp):
    codes = {v: k for k, v in FCMD_DERIVATIVE_OPTIONS.items()}
    return ControllerCore(ControllerConfig(
        gains=design.gains, c=design.c, d=design.d, inner=design.inner, plant=vp.corner,
        envelope_tau=design.envelope_tau, fcmd_derivative=codes[design.fcmd_derivative],
        hold_compensation=DEFAULT_HOLD_COMPENSATION))


def _cosimulate(vp, bumps, design=None, h=1e-4, stop_time=1.5):
    """vehicle.integrate stepped with a controller instance per corner (None: passive),
    sampled the Gauss-Seidel way our master is: u from the corners' states at the step's
    start, held over it. Returns the peaks by output name."""
    vc = vh.VehicleConstants(vp, passive=design is None)
    cores = None if design is None else [_core(design, vp) for _ in range(4)]
    x, peaks = vh.rest_state(), {}
    for k in range(int(round(stop_time / h))):
        us = NO_ROAD if cores is None else tuple(
            c.evaluate(*s) for c, s in zip(cores, vh.corner_states(x, vc), strict=True))
        x = vh.integrate(x, k * h, h, us, NO_ROAD, bumps, vc)
        for c in cores or ():
            c.advance(h)
        for name, v in vh.measure(x, (k + 1) * h, NO_ROAD, bumps, vc).items():
            peaks[name] = max(peaks.get(name, 0.0), abs(v))
    return peaks


def _compare(got, ref, rel):
    names = [f"{p}_{k}" for p in PEAKS for k in vh.CORNERS] + list(BODY_PEAKS)
    worst = 0.0
    for name in names:
        if ref[name] < 1e-6:  # none (F of the passive car) or rounding (axle bump's roll)
            assert got[name] < 1e-6, name
            continue
        worst = max(worst, abs(got[name] / ref[name] - 1.0))
        assert got[name] == pytest.approx(ref[name], rel=rel), name
    return worst


def test_passive_car_on_a_diagonal_bump_matches_the_reference():
    """Every corner's and the body's peaks within 0.5 % (measured: 2e-9 at 1e-4 s)."""
    vp = vh.VehicleParameters()
    bumps = vh.corner_bumps(0.05, "diagonal", SPEED, vp)
    ref = simulate_vehicle_monolithic(None, bumps, vehicle=vp)
    got = _cosimulate(vp, bumps)
    assert _compare(got, ref.peaks(), rel=0.005) < 1e-7
    assert ref.peaks()["roll_acc"] > 3.0  # the twist rolls the body


def test_passive_trace_matches_the_reference_pointwise():
    vp = vh.VehicleParameters()
    bumps = vh.corner_bumps(0.05, "left", SPEED, vp)
    ref = simulate_vehicle_monolithic(None, bumps, vehicle=vp, stop_time=1.0)
    vc = vh.VehicleConstants(vp, passive=True)
    x, h = vh.rest_state(), 1e-4
    rows = [vh.measure(x, 0.0, NO_ROAD, bumps, vc)]
    for k in range(10000):
        x = vh.integrate(x, k * h, h, NO_ROAD, NO_ROAD, bumps, vc)
        rows.append(vh.measure(x, (k + 1) * h, NO_ROAD, bumps, vc))
    np.testing.assert_allclose(ref.time, h * np.arange(10001), atol=1e-12)
    for i, k in enumerate(vh.CORNERS):
        np.testing.assert_allclose([r[f"z1_{k}"] for r in rows], ref.z[:, i, 0], atol=1e-8)
    np.testing.assert_allclose([r["roll"] for r in rows], ref.body[:, 2], atol=1e-8)
    np.testing.assert_allclose([r["seat_acc"] for r in rows], ref.seat_acc, atol=1e-5)


def test_controlled_car_on_a_diagonal_bump_matches_the_reference():
    """A controller per corner, sampled at 1e-4 s, against the continuous-time reference:
    peaks within 1 % as for the quarter car (measured at 5e-5 s: 0.04 %)."""
    design = load_design(EXAMPLE)
    vp = vh.VehicleParameters()
    bumps = vh.corner_bumps(0.05, "diagonal", SPEED, vp)
    ref = simulate_vehicle_monolithic(design, bumps, vehicle=vp, stop_time=1.2)
    got = _cosimulate(vp, bumps, design, stop_time=1.2)
    _compare(got, ref.peaks(), rel=0.01)


def test_decoupled_reference_is_four_quarter_car_references():
    """SPEC §12's exact check on the references: with 4 x 290 kg, a = b, Iyy = m a b and
    an axle bump every corner of the car's reference is the quarter car's (its own
    reference, cosim/monolithic.py), closed loop with the envelope's events."""
    design = load_design(EXAMPLE)
    vp = vh.VehicleParameters(mass=1160.0, a=1.3, b=1.3, Iyy=1160.0 * 1.3 * 1.3)
    bumps = vh.corner_bumps(0.05, "axle", vp.wheelbase / 0.1, vp)  # the rear 0.1 s later
    car = simulate_vehicle_monolithic(design, bumps, vehicle=vp, stop_time=1.0)
    quarter = simulate_monolithic(design, 0.05, stop_time=1.0)
    for i in (0, 1):
        np.testing.assert_allclose(car.z[:, i, 0], quarter.z[:, 0], atol=1e-7)
        np.testing.assert_allclose(car.F[:, i], quarter.F, atol=0.05)
        assert np.max(np.abs(car.corner_acc[:, i])) == pytest.approx(
            quarter.peak_body_acc, rel=1e-5)
    # the rear is the front 0.1 s (1000 samples) later
    np.testing.assert_allclose(car.z[1000:, 2, 0], car.z[:-1000, 0, 0], atol=1e-7)
    assert np.max(np.abs(car.body_acc[:, 2])) < 1e-9  # left = right: no roll (rounding)


@pytest.mark.slow
@pytest.mark.parametrize("pattern", ["diagonal", "axle", "left"])
def test_controlled_car_at_11_cm_matches_the_reference(pattern):
    """11 cm with stop contact at the diagonal's corners (measured at 5e-5 s: 0.16 %)."""
    design = load_design(EXAMPLE)
    vp = vh.VehicleParameters()
    bumps = vh.corner_bumps(0.11, pattern, SPEED, vp)
    ref = simulate_vehicle_monolithic(design, bumps, vehicle=vp)
    got = _cosimulate(vp, bumps, design, h=5e-5)
    _compare(got, ref.peaks(), rel=0.005)


def _ride_against_reference(fmus, name, length, lead_in, peak_rel, rms_rel):
    """The car co-simulated over an ISO 8608 class C road (two tracks, the rear on the
    front's delayed; real FMUs, our master at 5e-5 s, each corner's road at the step
    midpoints) against the monolithic reference on the same road (linear between its
    samples): every corner's peak and RMS of body acceleration, travel, force and tire
    load, the seat's, over the measured part."""
    from fuzzyride.cosim.master import ClosedLoop
    from fuzzyride.cosim.tracks import car_road_from_spec
    from fuzzyride.cosim.vehicles import Vehicle
    from fuzzyride.synthesis.design import resolve_design

    vp = vh.VehicleParameters()
    road = car_road_from_spec("iso8608:C", vehicle=vp, speed=SPEED, length=length,
                              step=5e-5, seed=1, lead_in=lead_in)
    design = resolve_design(name) if name else None
    no_bump = ((0.0, 0.5, 0.25),) * 4
    ref = simulate_vehicle_monolithic(design, no_bump, vehicle=vp, road=road,
                                      stop_time=road.duration, sample_step=5e-5, rtol=1e-8)
    car = Vehicle.car(speed=SPEED)
    with ClosedLoop(car.plant_fmu(fmus), fmus.controller if design else None,
                    wiring=car.wiring) as loop:
        got = loop.run(car.plant_values(passive=design is None), car.controller_values(design),
                       stop_time=road.duration, step=5e-5, road=road, record_controller=False)
    np.testing.assert_allclose(got["time"], ref.time, atol=1e-9)
    m = ref.time >= road.measure_from

    def check(ours, theirs, what):
        if np.max(np.abs(theirs[m])) < 1e-9:  # the passive car's F
            assert np.max(np.abs(ours[m])) < 1e-9, what
            return
        assert np.max(np.abs(ours[m])) == pytest.approx(np.max(np.abs(theirs[m])),
                                                       rel=peak_rel), what
        assert np.sqrt(np.mean(ours[m] ** 2)) == pytest.approx(
            np.sqrt(np.mean(theirs[m] ** 2)), rel=rms_rel), what

    for i, k in enumerate(vh.CORNERS):
        check(got[f"body_acc_{k}"], ref.corner_acc[:, i], f"body_acc_{k}")
        check(got[f"z1_{k}"], ref.z[:, i, 0], f"z1_{k}")
        check(got[f"F_{k}"], ref.F[:, i], f"F_{k}")
        check(got[f"tire_force_{k}"], ref.tire_force[:, i], f"tire_force_{k}")
    check(got["seat_acc"], ref.seat_acc, "seat_acc")
    assert np.max(np.abs(got["roll_acc"][m])) > 0.1  # two tracks: the body rolls


@pytest.mark.parametrize("name", [None, "paper-C2fs"])
def test_car_on_a_class_c_road_matches_the_reference(fmus, name):
    """Acceptance of the monolithic check on a road: peaks within 0.5 %, RMS within 1 %
    (measured over 20 m at 20 m/s after a 1 s lead-in: every peak and RMS within 0.11 %,
    the passive car's body within 1e-5 %; here 6 m after 0.2 s to keep the run short)."""
    _ride_against_reference(fmus, name, length=6.0, lead_in=0.2, peak_rel=0.005,
                            rms_rel=0.01)
