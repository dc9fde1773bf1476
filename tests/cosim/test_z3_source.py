"""What the controller's z3 reads (interface.Z3_SOURCES): the wheel's displacement z3, as
the paper's designs, or the tire deflection z3 - r, as the road-velocity designs (SPEC
§13). A controller's start value ``z3_source`` says which; the master wires that plant
output to its z3 (Wiring.reading), the SSP connects it, and the law is the same: the
recorded F_cmd of a one-rule controller is K times the signals it was wired to."""

import zipfile

import numpy as np
import pytest
from lxml import etree

from fuzzyride.cosim.fmu import FMUInstance
from fuzzyride.cosim.master import ClosedLoop
from fuzzyride.cosim.wiring import QUARTER_CAR, VEHICLE
from fuzzyride.errors import FMUError
from fuzzyride.fmus import interface
from fuzzyride.fmus.vehicle import CORNERS
from fuzzyride.interop.ssp import NS, write_car_ssp, write_ssp

K = (2.0e4, -1.5e3, -6.0e4, -800.0)  # N/m, N s/m, N/m, N s/m: one rule, K3 large


def _controller(z3_source: int) -> dict:
    values = {"n_rules": 1, "z3_source": z3_source}
    values.update({interface.gain_name(1, j + 1): k for j, k in enumerate(K)})
    return values


def test_reading_rewires_z3_and_keeps_each_corner_state_leading():
    assert QUARTER_CAR.reading([0]) is QUARTER_CAR
    w = QUARTER_CAR.reading([1])
    assert w.state == (("z1", "z2", "tire_deflection", "z4", "F"),)
    assert w.outputs[:5] == w.state[0] and sorted(w.outputs) == sorted(QUARTER_CAR.outputs)
    car = VEHICLE.reading([1, 0, 0, 1])
    assert [s[2] for s in car.state] == ["tire_deflection_fl", "z3_fr", "z3_rl",
                                         "tire_deflection_rr"]
    flat = [n for corner in car.state for n in corner]
    assert list(car.outputs[:20]) == flat and sorted(car.outputs) == sorted(VEHICLE.outputs)
    for bad in ([2], [0.5], [0, 1]):
        with pytest.raises(ValueError):
            QUARTER_CAR.reading(bad)


@pytest.mark.parametrize("source", [0, 1])
def test_the_quarter_cars_controller_reads_what_its_z3_source_says(fmus, source):
    with ClosedLoop(fmus.plant, fmus.controller) as loop:
        tr = loop.run({"bump_amplitude": 0.05}, _controller(source), stop_time=1.0,
                      step=5e-5, start_time=0.45)
    z3 = tr["tire_deflection"] if source else tr["z3"]
    expected = K[0] * tr["z1"] + K[1] * tr["z2"] + K[2] * z3 + K[3] * tr["z4"]
    np.testing.assert_allclose(tr["F_cmd"], expected, rtol=1e-12, atol=1e-9)
    other = tr["z3"] if source else tr["tire_deflection"]  # the bump tells them apart
    wrong = K[0] * tr["z1"] + K[1] * tr["z2"] + K[2] * other + K[3] * tr["z4"]
    assert np.max(np.abs(tr["F_cmd"] - wrong)) > 100.0
    np.testing.assert_allclose(tr["tire_deflection"], tr["z3"] - tr["road"], atol=1e-15)


def test_the_cars_controllers_read_their_corners_sources(fmus):
    sources = dict(zip(CORNERS, (1, 0, 0, 1), strict=True))
    with ClosedLoop(fmus.vehicle, fmus.controller, wiring=VEHICLE) as loop:
        tr = loop.run({"bump_amplitude": 0.05, "bump_pattern": 3, "speed": 20.0},
                      [_controller(sources[k]) for k in CORNERS], stop_time=1.0,
                      step=5e-5, start_time=0.45)
    for k in CORNERS:
        z3 = tr[f"tire_deflection_{k}"] if sources[k] else tr[f"z3_{k}"]
        expected = (K[0] * tr[f"z1_{k}"] + K[1] * tr[f"z2_{k}"] + K[2] * z3
                    + K[3] * tr[f"z4_{k}"])
        np.testing.assert_allclose(tr[f"F_cmd_{k}"], expected, rtol=1e-12, atol=1e-9)


def test_the_controller_refuses_a_z3_source_that_is_not_one(fmus):
    with FMUInstance(fmus.controller) as ctrl, pytest.raises(FMUError, match="z3_source"):
        ctrl.initialize({"z3_source": 2}, 0.0, 1.0)


def _connections(ssp) -> set[tuple[str, str, str, str]]:
    with zipfile.ZipFile(ssp) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    return {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
             c.get("endConnector")) for c in root.iterfind(".//ssd:Connection", NS)}


def test_the_ssp_connects_z3_as_the_design_reads_it(fmus, tmp_path):
    quarter = _connections(write_ssp(tmp_path / "q.ssp", fmus.controller, fmus.plant,
                                     _controller(1), {}))
    assert ("plant", "tire_deflection", "controller", "z3") in quarter
    assert not any(c[1] == "z3" for c in quarter)
    car = _connections(write_car_ssp(tmp_path / "car.ssp", fmus.controller, fmus.vehicle,
                                     _controller(1), _controller(0), {}))
    assert ("plant", "tire_deflection_fl", "controller_fl", "z3") in car
    assert ("plant", "z3_rl", "controller_rl", "z3") in car
    assert len(car) == 24


ONE_RULE_RV = {"name": "rv1", "rules": 1, "c": [], "d": [], "lam": [1.0], "rho": [0.05],
               "synthesis": {"disturbance": "road-velocity", "road_class": "C",
                             "speed": 20.0, "mu": [0.0]}}


def test_a_road_velocity_design_runs_with_its_z3_on_the_tire_deflection(fmus):
    """Design -> start values (z3_source 1) -> our master's wiring: the one rule's F_cmd is
    K (z1, z2, z3 - r, z4), the gains the synthesis made for the tire deflection."""
    from fuzzyride.cosim.scenarios import BumpRunner
    from fuzzyride.synthesis.design import design_from_dict, synthesize_design

    design = synthesize_design(design_from_dict(ONE_RULE_RV))
    assert design.controller_start_values()["z3_source"] == 1
    assert "z3_source" not in synthesize_design(design_from_dict(
        {k: v for k, v in ONE_RULE_RV.items() if k != "synthesis"})).controller_start_values()
    k1, k2, k3, k4 = design.gains[0]
    with BumpRunner(design, fmus=fmus, step=5e-5) as runner:
        tr = runner.trace(0.05, start_time=0.45)
    expected = k1 * tr["z1"] + k2 * tr["z2"] + k3 * tr["tire_deflection"] + k4 * tr["z4"]
    np.testing.assert_allclose(tr["F_cmd"], expected, rtol=1e-12, atol=1e-9)


@pytest.mark.slow
def test_the_predicted_ride_of_one_rule_is_the_cosimulated_ride(fmus):
    """SPEC §13's claim, co-simulated: a one-rule road-velocity design's linear RMS body
    acceleration and tire load ratio from its Gramian (synthesis/predicted.py) against the
    nonlinear loop (inner loop, valve, stop) on ISO 8608 class C at 20 m/s, the mean of
    three 200 m roads (seeds 1-3; one road scatters by +-5 %). Measured: acceleration
    -0.3 %, tire load -0.4 % (mu = 0); travel and force are not compared: the Gramian's
    white road velocity reaches below the generated road's ISO band (0.011 cycles/m,
    0.22 Hz here), where the travel has its slow part (measured -9 %)."""
    from fuzzyride.cosim.ride import ride
    from fuzzyride.cosim.roads import road_from_spec
    from fuzzyride.synthesis.design import design_from_dict, synthesize_design
    from fuzzyride.synthesis.predicted import predicted_ride

    design = synthesize_design(design_from_dict(ONE_RULE_RV))
    rule = predicted_ride(design).rules[0]
    runs = [ride(design, road_from_spec("iso8608:C", speed=20.0, length=200.0, seed=s),
                 fmus=fmus) for s in (1, 2, 3)]
    acc = np.mean([m.rms_body_acc for m in runs])
    tire = np.mean([m.rms_tire_load_ratio for m in runs])
    assert acc == pytest.approx(rule.acc, rel=0.03)
    assert tire == pytest.approx(rule.tire_load_ratio, rel=0.03)
