"""The car on two-track roads (cosim/ride.py ride on the car, cosim/tracks.py): the decoupled
car of SPEC §12 is four quarter cars; the default car rolls on two tracks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzyride.cosim import comfort
from fuzzyride.cosim.ride import CORNER_METRICS, ride
from fuzzyride.cosim.roads import Road
from fuzzyride.cosim.tracks import car_road_from_spec
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.fmus.vehicle import CORNERS, VehicleParameters

DESIGN = "paper-C2fs"
SPEED, LENGTH = 20.0, 60.0


def _decoupled() -> VehicleParameters:
    half = 0.5 * VehicleParameters().wheelbase
    return VehicleParameters(mass=4 * 290.0, a=half, b=half, Iyy=4 * 290.0 * half * half)


@pytest.fixture(scope="module")
def decoupled(fmus):
    vp = _decoupled()
    road = car_road_from_spec("iso8608:C@axle", vehicle=vp, speed=SPEED, length=LENGTH,
                              seed=2)
    return vp, road, ride(DESIGN, road, vehicle=Vehicle.car(vp), fmus=fmus)


def test_decoupled_car_is_four_quarter_cars(decoupled, fmus):
    vp, road, car = decoupled
    assert car.aw_roll == 0.0 and car.body["peak_roll_acc"] == 0.0
    corners = road.at(road.time)
    for k, col in (("fl", 0), ("rl", 2)):
        quarter = ride(DESIGN, Road(time=road.time, displacement=corners[:, col],
                                    spec="track", speed=SPEED,
                                    measure_from=road.measure_from), fmus=fmus, spectra=False)
        for side in (k, k[0] + "r"):
            got = car.corners[side]
            assert got["aw_body_acc"] == pytest.approx(quarter.aw_body_acc, rel=0.01)
            assert got["rms_body_acc"] == pytest.approx(quarter.rms_body_acc, rel=0.01)
            assert got["rms_travel"] == pytest.approx(quarter.rms_travel, rel=0.01)
            assert got["rms_tire_load_ratio"] == pytest.approx(quarter.rms_tire_load_ratio,
                                                               rel=0.01)
        assert car.measured_seconds == quarter.measured_seconds


def test_default_car_on_two_tracks_is_consistent(fmus):
    road = car_road_from_spec("iso8608:C", speed=SPEED, length=LENGTH, seed=2)
    car = ride(DESIGN, road, vehicle=Vehicle.car(), fmus=fmus)
    assert set(car.corners) == set(CORNERS)
    for k, metrics in car.corners.items():
        assert set(metrics) == set(CORNER_METRICS)
        assert 0 < metrics["aw_body_acc"] < metrics["rms_body_acc"] * 2
        assert metrics["vdv"] > 0 and metrics["crest_factor"] > 1.0  # as the quarter car's
        acc, tire = car.spectra[k]  # each corner's PSDs, as the quarter car's ride has
        assert acc.freq.shape == acc.psd.shape and np.all(acc.psd >= 0) and tire.psd.max() > 0
    assert car.aw_roll > 0 and car.aw_pitch > 0 and car.aw_seat > 0
    assert car.av_total == pytest.approx(math.sqrt(
        car.aw_seat**2 + (comfort.K_ROLL * car.aw_roll) ** 2
        + (comfort.K_PITCH * car.aw_pitch) ** 2))
    assert car.av_total > car.aw_seat
    d = car.as_dict()
    assert d["road"]["rear_delay"] == pytest.approx(VehicleParameters().wheelbase / SPEED)
    assert np.isfinite([d["aw_seat"], d["rms_pitch_acc"], d["peak_heave_acc"]]).all()


def test_a_road_of_the_wrong_vehicle_is_refused(fmus):
    from fuzzyride.cosim.master import ClosedLoop
    from fuzzyride.cosim.roads import road_from_spec
    from fuzzyride.cosim.wiring import QUARTER_CAR, VEHICLE

    assert VEHICLE.road == tuple(f"road_in_{k}" for k in CORNERS)
    assert QUARTER_CAR.road == ("road_in",)
    one = road_from_spec("bump:0.05")
    four = car_road_from_spec("bump:0.05")
    with ClosedLoop(fmus.vehicle, wiring=VEHICLE) as loop, \
            pytest.raises(ValueError, match="one road for the VehiclePlant's 4 road inputs"):
        loop.run(stop_time=0.01, step=1e-3, road=one)
    with ClosedLoop(fmus.plant) as loop, \
            pytest.raises(ValueError, match="4 road columns for the QuarterCarPlant's 1"):
        loop.run(stop_time=0.01, step=1e-3, road=four)
