"""Reference results (docs/refs/, FMI cross-check layout) are what ``fuzzyride refs``
produces now: regenerated into a temporary folder by the command and compared column by
column, max |diff| within 1e-6 of the column's largest value (the runs are deterministic;
the tolerance leaves room for another platform's last bits)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from fmpy.util import read_ref_opt_file

from fuzzyride.interop.refs import REL_TOL, START, STEP, STOP, compare, read_csv, write_csv

REFS = Path(__file__).parents[2] / "docs" / "refs"
MODELS = ("QuarterCarPlant", "SuspensionController")


def test_refs_regenerate(cli_env, tmp_path):
    done = subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", "refs", "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=300,
                          env=cli_env)
    assert done.returncode == 0, done.stderr[-2000:]
    assert len(done.stdout.split()) == 6
    for model in MODELS:
        for kind in ("in.csv", "ref.csv"):
            name = f"{model}/{model}_{kind}"
            assert compare(REFS / name, tmp_path / name) == [], name
        opt = f"{model}/{model}_ref.opt"
        assert (tmp_path / opt).read_text() == (REFS / opt).read_text()
        assert (REFS / opt).read_text().startswith("StartTime, 0.0\nStopTime, 1.5\nStepSize,")
        assert read_ref_opt_file(REFS / opt) == {"StartTime": START, "StopTime": STOP,
                                                 "StepSize": STEP, "RelTol": REL_TOL}
    # the runs do something: the plant moves, the controller commands a force
    plant = read_csv(REFS / "QuarterCarPlant/QuarterCarPlant_ref.csv")
    ctrl = read_csv(REFS / "SuspensionController/SuspensionController_ref.csv")
    assert np.max(np.abs(plant["F"])) > 100.0 and np.max(np.abs(plant["z3"])) > 0.005
    assert np.max(np.abs(ctrl["F_cmd"])) > 100.0


def test_compare_finds_a_change(tmp_path):
    ref = REFS / "QuarterCarPlant/QuarterCarPlant_ref.csv"
    table = read_csv(ref)
    table["z1"][700] *= 1.0 + 1e-4
    changed = tmp_path / "changed.csv"
    write_csv(changed, table)
    assert [m.split(":")[0] for m in compare(ref, changed)] == ["z1"]
    write_csv(changed, read_csv(ref))  # written as shipped: the same bytes
    assert changed.read_bytes() == ref.read_bytes()
    assert compare(ref, ref) == []


def test_the_plant_reference_is_the_equations_solution():
    """docs/refs' plant run against an ODE of SPEC §1-2 written here (not the FMU's code):
    the inputs held over each 1 ms row as the cross-check's masters hold them, scipy's
    RK45 per row (rtol 1e-10); the five states within 1e-5 of each column's largest
    value (measured: 1e-11 to 6e-9), so the shipped references are the model's, not only
    our own output read back."""
    from scipy.integrate import solve_ivp

    from fuzzyride.fmus.parameters import PlantParameters

    p = PlantParameters()
    inputs = read_csv(REFS / "QuarterCarPlant/QuarterCarPlant_in.csv")
    ref = read_csv(REFS / "QuarterCarPlant/QuarterCarPlant_ref.csv")
    M = 1.0 / (1.0 / p.Mb + 1.0 / p.Mw)

    def rhs(_t, x, u, r):
        z1, z2, z3, z4, F = x
        dp = p.Ps - np.sign(u) * F / p.A_p
        valve = np.sign(dp) * np.sqrt(abs(dp))
        body = (-p.Ka * z1 - p.Ca * z2 + F) / p.Mb
        wheel = (p.Ka * z1 + p.Ca * z2 - F - p.Kt * (z3 - r)) / p.Mw
        assert abs(z1) < p.z1_max and M > 0  # the stop stays out of it
        return [z2, body - wheel, z4, wheel,
                -p.beta * F - p.alpha * p.A_p**2 * z2 + p.gamma * p.A_p * valve * u]

    t = inputs["time"]
    x = np.zeros(5)
    states = [x]
    for k in range(len(t) - 1):
        sol = solve_ivp(rhs, (t[k], t[k + 1]), x, args=(inputs["u"][k], inputs["road_in"][k]),
                        rtol=1e-10, atol=1e-13, method="RK45")
        x = sol.y[:, -1]
        states.append(x)
    states = np.array(states)
    for i, name in enumerate(("z1", "z2", "z3", "z4", "F")):
        scale = np.max(np.abs(ref[name]))
        assert np.max(np.abs(ref[name] - states[:, i])) < 1e-5 * scale, name
