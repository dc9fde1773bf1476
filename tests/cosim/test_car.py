"""The full car co-simulated: the vehicle plant FMU and four controller instances in our
master (BumpRunner on Vehicle.car, fuzzyride/cosim/runner.py), against the quarter car
(the exact decoupling of SPEC §12), against the monolithic reference of the same
equations, and for the coupling the decoupled case cannot show (pitch and roll)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzyride.cosim.monolithic_vehicle import simulate_vehicle_monolithic
from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.cosim.wiring import VEHICLE
from fuzzyride.fmus.vehicle import CORNERS, VehicleParameters, corner_bumps
from fuzzyride.synthesis.design import resolve_design

SPEED = 20.0  # m/s
#: SPEC §12's decoupled car: mass 4 x 290 kg, a = b, Iyy = mass a b (each axle's points
#: move as two quarter cars of 290 kg); a + b = 2.8 m: the rear wheels meet the bump
#: 0.14 s = 2800 steps of 5e-5 s after the front ones
A = 1.4
DECOUPLED = VehicleParameters(mass=4 * 290.0, a=A, b=A, Iyy=4 * 290.0 * A * A)


@pytest.fixture(scope="module")
def designs():
    return {name: resolve_design(name) for name in ("paper-C2fs", "tuned-m2")}


@pytest.mark.parametrize("name", ["paper-C2fs", "tuned-m2"])
def test_the_decoupled_car_is_four_quarter_cars(fmus, designs, name):
    """Every corner's peak body acceleration, travel and force equal the quarter car's of
    the same design and bump within 0.5 % (both under step control, whose steps on the
    car follow all four corners: the difference is the step control's, measured below
    0.1 %)."""
    design = designs[name]
    with BumpRunner(design, vehicle=Vehicle.car(DECOUPLED, speed=SPEED), fmus=fmus) as car, \
            BumpRunner(design, fmus=fmus) as quarter:
        for amplitude in (0.05, 0.11):
            got = car.run(amplitude, "axle")
            ref = quarter.run(amplitude)
            for k in CORNERS:
                r = got.corners[k]
                assert r.peak_body_acc == pytest.approx(ref.peak_body_acc, rel=5e-3), k
                assert r.peak_travel == pytest.approx(ref.peak_travel, rel=5e-3), k
                assert r.peak_force == pytest.approx(ref.peak_force, rel=5e-3), k
                assert r.limit_hit == ref.limit_hit
            assert got.body["roll_acc"] < 1e-9


def test_the_rear_corners_follow_the_front_ones_a_wheelbase_later(fmus, designs):
    """At a fixed step whose multiple is the delay (a + b)/V, the rear corners' traces are
    the front ones' shifted by 2800 steps, to 1e-6 of their peaks."""
    h = 5e-5
    shift = int(round((2 * A / SPEED) / h))
    with BumpRunner(designs["paper-C2fs"], vehicle=Vehicle.car(DECOUPLED, speed=SPEED),
                    fmus=fmus, step=h) as car:
        trace = car.trace(0.11, "axle")
    for front, rear in (("fl", "rl"), ("fr", "rr")):
        for signal in ("z1", "body_acc", "F", "u"):
            f, r = trace[f"{signal}_{front}"], trace[f"{signal}_{rear}"]
            scale = np.max(np.abs(f))
            assert scale > 0
            np.testing.assert_allclose(r[shift:], f[: len(f) - shift], rtol=0,
                                       atol=1e-6 * scale, err_msg=f"{signal}_{rear}")


@pytest.mark.parametrize("name", [None, "paper-C2fs"])
def test_the_car_on_a_diagonal_bump_matches_the_monolithic_reference(fmus, designs, name):
    """Passive and paper-C2fs on a 5 cm diagonal bump (default car): every corner's and the
    body's peaks within 0.5 % of the monolithic solution of the same equations (LSODA,
    rtol 1e-9)."""
    design = designs[name] if name else None
    vp = VehicleParameters()
    with BumpRunner(design, vehicle=Vehicle.car(speed=SPEED), fmus=fmus) as car:
        got = car.run(0.05, "diagonal")
    ref = simulate_vehicle_monolithic(
        design, corner_bumps(0.05, "diagonal", SPEED, vp), vehicle=vp).peaks()
    for k in CORNERS:
        r = got.corners[k]
        for value, key in ((r.peak_body_acc, f"body_acc_{k}"), (r.peak_travel, f"z1_{k}"),
                           (r.peak_force, f"F_{k}")):
            if ref[key] < 1e-6:  # the passive car's force
                assert value < 1e-6
            else:
                assert value == pytest.approx(ref[key], rel=5e-3), key
    for value, key in ((got.body["heave_acc"], "heave_acc"), (got.body["pitch_acc"], "pitch_acc"),
                       (got.body["roll_acc"], "roll_acc"), (got.body["seat_acc"], "seat_acc")):
        assert value == pytest.approx(ref[key], rel=5e-3), key


def test_pitch_and_roll_are_excited_where_they_should_be(fmus, designs):
    """Default car, paper-C2fs: an axle bump pitches the body and leaves its roll at zero
    to rounding; a diagonal bump rolls and pitches it; a left-track bump loads the left
    corners more than the right ones."""
    with BumpRunner(designs["paper-C2fs"], vehicle=Vehicle.car(speed=SPEED), fmus=fmus) as car:
        axle = car.run(0.05, "axle")
        diagonal = car.run(0.05, "diagonal")
        left = car.run(0.05, "left")
    assert axle.body["pitch_acc"] > 0.1 and axle.body["roll_acc"] < 1e-9
    assert diagonal.body["roll_acc"] > 0.1 and diagonal.body["pitch_acc"] > 0.1
    for front, right in (("fl", "fr"), ("rl", "rr")):
        assert left.corners[front].peak_travel > 2 * left.corners[right].peak_travel
    assert left.body["roll_acc"] > 0.1


def test_x_of_a_corner_is_against_the_passive_cars_same_corner(fmus, designs):
    vehicle = Vehicle.car()
    with BumpRunner(designs["paper-C2fs"], vehicle=vehicle, fmus=fmus) as car, \
            BumpRunner(None, vehicle=vehicle, fmus=fmus) as p:
        closed, passive = car.run(0.05, "diagonal"), p.run(0.05, "diagonal")
    x = closed.ratios(passive)
    assert set(x) == set(CORNERS)
    for k in ("fl", "rr"):  # the two corners the diagonal bump meets
        assert 0.2 < x[k] < 1.0
        assert x[k] == pytest.approx(closed.corners[k].peak_body_acc
                                     / passive.corners[k].peak_body_acc)
    assert all(math.isfinite(v) for v in x.values())


def test_the_wiring_connects_each_corner_to_its_own_controller():
    assert VEHICLE.controllers == 4
    for i, k in enumerate(CORNERS):
        assert VEHICLE.state[i] == tuple(f"{s}_{k}" for s in ("z1", "z2", "z3", "z4", "F"))
        assert VEHICLE.valve[i] == f"u_{k}"
    assert VEHICLE.controller_columns(["u", "F_cmd"])[:3] == ["u_fl", "F_cmd_fl", "u_fr"]


def test_the_car_sweep_brackets_a_star_and_gives_x_per_corner(fmus, designs):
    """paper-C2fs, diagonal bump: X of each corner is its peak over the passive car's; a*
    is bracketed to 1 mm with no corner on its stop below and one on it above."""
    from fuzzyride.cosim.scenarios import sweep

    result = sweep(designs["paper-C2fs"], [0.05, 0.12], vehicle=Vehicle.car(),
                   pattern="diagonal", fmus=fmus, a_star_tol=1e-3)
    below, above = result.a_star_bracket
    assert result.a_star_found and 0.05 < below < above <= 0.12 and above - below <= 1e-3
    with BumpRunner(designs["paper-C2fs"], vehicle=Vehicle.car(), fmus=fmus) as car:
        assert not car.run(below, "diagonal").limit_hit
        assert car.run(above, "diagonal").limit_hit
    for i, (closed, passive) in enumerate(zip(result.closed, result.open_loop, strict=True)):
        for k in CORNERS:
            assert result.X_corners[k][i] == pytest.approx(
                closed.corners[k].peak_body_acc / passive.corners[k].peak_body_acc)
    assert result.X_0_5 == max(result.X_corners[k][0] for k in CORNERS)
