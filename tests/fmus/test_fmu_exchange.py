"""getReal/setReal of the FMUs: the slaves build one reader or writer per list of value
references and keep their outputs in lists; every list, in any order and mixed with
parameters, must read what each variable holds, and the controller's outputs must follow
its inputs (checked against the control law called directly)."""

import math

import pytest

from fuzzyride.cosim.fmu import FMUInstance
from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus.control_law import ControllerConfig, ControllerCore
from fuzzyride.fmus.parameters import (
    DEFAULT_HOLD_COMPENSATION,
    InnerLoopParameters,
    PlantParameters,
)

GAINS = [[2.0e4, -900.0, -3.0e3, -1.0e3], [-5.0e4, -2.0e3, -2.0e4, -3.0e3]]
C, D = [0.02], [0.05]


def _controller_values():
    values = {"n_rules": 2, "c[1]": C[0], "d[1]": D[0]}
    for i, row in enumerate(GAINS):
        for j, k in enumerate(row):
            values[f"K[{i + 1},{j + 1}]"] = k
    return values


def _core():
    return ControllerCore(ControllerConfig(gains=GAINS, c=C, d=D, inner=InnerLoopParameters(),
                                           plant=PlantParameters()))


@pytest.mark.parametrize("inputs", [(0.01, 0.3, 0.002, -0.1, 150.0),
                                    (0.035, -0.4, 0.01, 0.2, -900.0),
                                    (-0.06, 0.1, -0.02, 0.05, 3400.0)])
def test_controller_outputs_follow_its_inputs_in_any_list(fmus, inputs):
    names = ["z1", "z2", "z3", "z4", "F"]
    with FMUInstance(fmus.controller) as ctrl:
        ctrl.initialize(_controller_values(), 0.0, 1.0)
        ctrl.set_values(dict.fromkeys(names, 0.0))
        assert ctrl.get_real(["u"]) == [0.0]
        ctrl.set_values(dict(zip(names, inputs, strict=True)))
        core = _core()
        u = core.evaluate(*inputs)
        outs = ["u", "F_cmd", "dF_cmd", "h", "zc", "eta[1]", "eta[2]", "eta[3]"]
        expected = [u, core.F_cmd, core.dF_cmd, core.h, core.zc, *core.eta, 0.0]
        assert ctrl.get_real(outs) == expected
        mixed = ["lam_t", "eta[2]", "z4", "u", "K[2,3]", "h"]
        assert ctrl.get_real(mixed) == [1260.0, core.eta[1], inputs[3], u, GAINS[1][2], core.h]
        assert [ctrl.get_real([n])[0] for n in reversed(mixed)] == ctrl.get_real(mixed)[::-1]
        # a step moves the state: the same inputs now give what the law gives after advance
        ctrl.call("doStep", 0.0, 5e-5)
        core.advance(5e-5)
        assert ctrl.get_real(["zc"]) == [core.zc]
        assert ctrl.get_real(["u"]) == [core.evaluate(*inputs)]


@pytest.mark.parametrize("held", [0, 1])
def test_controller_outputs_between_a_step_and_new_inputs(fmus, held):
    """A Jacobi master reads u after doStep and before it sets the plant's new outputs:
    with held_inputs 0 the controller answers as the law does for z1..z4 extrapolated
    linearly from their last two steps and F as held; with 1 for the inputs as held (then
    dF_cmd reads zero). Either way the next step takes the inputs it was given."""
    names = ["z1", "z2", "z3", "z4", "F"]
    seq = [(0.010, 0.30, 0.0020, -0.10, 150.0), (0.012, 0.34, 0.0025, -0.08, 180.0),
           (0.0145, 0.38, 0.0031, -0.05, 220.0)]
    after = (0.0171, 0.41, 0.0036, -0.02, 260.0)
    h = 5e-5
    with FMUInstance(fmus.controller) as ctrl:
        ctrl.initialize({**_controller_values(), "held_inputs": held}, 0.0, 1.0)
        core = ControllerCore(ControllerConfig(  # the FMU's defaults, hold compensation too
            gains=GAINS, c=C, d=D, inner=InnerLoopParameters(), plant=PlantParameters(),
            hold_compensation=DEFAULT_HOLD_COMPENSATION))
        for k, x in enumerate(seq):
            ctrl.set_values(dict(zip(names, x, strict=True)))
            assert ctrl.get_real(["u"]) == [core.evaluate(*x)]  # inputs set: the law at x
            ctrl.call("doStep", k * h, h)
            core.advance(h)
        last, before = seq[-1], seq[-2]
        if held == 0:
            x_hat = [a + (a - b) for a, b in zip(last[:4], before[:4], strict=True)] + [last[4]]
        else:
            x_hat = list(last)
        u = core.evaluate(*x_hat)
        assert ctrl.get_real(["u", "F_cmd", "dF_cmd"]) == [u, core.F_cmd, core.dF_cmd]
        assert (core.dF_cmd == 0.0) == (held == 1)
        ctrl.call("doStep", 3 * h, h)  # no inputs set: the step takes the held ones
        core.evaluate(*last)
        core.advance(h)
        ctrl.set_values(dict(zip(names, after, strict=True)))
        u = core.evaluate(*after)
        assert ctrl.get_real(["u", "dF_cmd", "zc"]) == [u, core.dF_cmd, core.zc]


def test_plant_outputs_in_any_order_are_those_of_its_state(fmus):
    outs = ["z1", "z2", "z3", "z4", "F", "body_acc", "road", "stop_force"]
    with FMUInstance(fmus.plant) as plant:
        plant.initialize({"bump_amplitude": 0.12, "bump_start": 0.0, "passive": True}, 0.0, 1.0)
        plant.set_values({"u": 0.002})
        t = 0.0
        for _ in range(1500):  # into the stop: travel beyond z1_max = 0.08 m
            plant.call("doStep", t, 1e-4)
            t += 1e-4
            if abs(plant.get_real(["z1"])[0]) > 0.08:
                break
        y = plant.get_real(outs)
        assert abs(y[0]) > 0.08
        c = qc.PlantConstants(PlantParameters(), True)
        fs = qc.stop_force(y[0], y[1], c.zmax, c.ks, c.cs)
        assert fs != 0.0 and y[7] == fs
        assert y[5] == qc.body_acceleration(y[0], y[1], y[4], c)
        assert math.isclose(y[6], 0.06 * (1.0 - math.cos(2.0 * math.pi * t / 0.25)),
                            rel_tol=1e-12)
        assert plant.get_real(outs[::-1]) == y[::-1]
        assert plant.get_real(["Mb", "F", "u", "z1"]) == [290.0, y[4], 0.002, y[0]]
