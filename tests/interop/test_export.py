"""``export``: a controller FMU whose defaults are a design's, simulated with the plant FMU
by a plain fmpy loop that sets no start values but the bump amplitude, reproduces the
design's peaks from BumpRunner.

Tolerance: relative 1e-9 on the peaks; the loop is the library master's Gauss-Seidel order
on the same time grid (from t = 0: BumpRunner with ``start_at_bump=False``), so the peaks
agree to round-off. Short horizon (1.0 s) and step (2e-4 s) to keep the test fast. At this
coarse step the 11 cm peak (a stop contact) is very sensitive: a 1e-12 relative change of
a gain moves it by about 7e-5, and BumpRunner's default start at the bump (another time
grid) by about 4e-8, which is why the grid and the exact start values matter here.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from fuzzyride.cosim.fmu import extract_once
from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.interop.export import carries_defaults, export_design, exported_start_values
from fuzzyride.synthesis.design import load_design, resolve_design

STOP, STEP = 1.0, 2e-4
INPUTS = ("z1", "z2", "z3", "z4", "F")


def plain_fmpy_loop(plant_fmu, controller_fmu, amplitude, stop_time=STOP, step=STEP):
    """Peaks |body_acc| [m/s^2] and |z1| [m] of a bump, with plain fmpy calls and no start
    values except the plant's bump_amplitude."""
    slaves = []
    for path in (plant_fmu, controller_fmu):
        md = read_model_description(str(path))
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract_once(Path(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=f"plain_{md.modelName}")
        s.instantiate()
        s.setupExperiment(startTime=0.0, stopTime=stop_time)
        s.enterInitializationMode()
        slaves.append((s, {v.name: v.valueReference for v in md.modelVariables}))
    (plant, pv), (ctrl, cv) = slaves
    plant.setReal([pv["bump_amplitude"]], [amplitude])
    plant.exitInitializationMode()
    ctrl.exitInitializationMode()
    y_vr = [pv[s] for s in INPUTS] + [pv["body_acc"]]
    n = int(round(stop_time / step))
    acc, z1 = np.empty(n + 1), np.empty(n + 1)
    try:
        for k in range(n + 1):
            t = k * step
            y = plant.getReal(y_vr)
            acc[k], z1[k] = y[5], y[0]
            ctrl.setReal([cv[s] for s in INPUTS], y[:5])
            u = ctrl.getReal([cv["u"]])
            if k == n:
                break
            plant.setReal([pv["u"]], u)
            ctrl.doStep(t, step)
            plant.doStep(t, step)
    finally:
        for s, _ in slaves:
            s.terminate()
            s.fmi2FreeInstance(s.component)  # no dlclose (see cosim/fmu.py)
    return float(np.max(np.abs(acc))), float(np.max(np.abs(z1)))


@pytest.fixture(scope="module")
def design():
    return resolve_design("paper-C3fs")


@pytest.fixture(scope="module")
def exported(design, fmus, tmp_path_factory):
    return export_design(design, tmp_path_factory.mktemp("export"), fmus=fmus)


def test_export_writes_valid_self_contained_fmus(exported, fmus):
    assert exported.controller.name == "SuspensionController.fmu"
    assert validate_fmu(str(exported.controller)) == []
    assert validate_fmu(str(exported.plant)) == []
    assert carries_defaults(exported.controller) and not carries_defaults(fmus.controller)


def test_model_description_start_values_are_the_designs(exported, design, fmus):
    found = exported_start_values(exported.controller)
    assert found == {**found, **design.controller_start_values()}  # exact, every digit
    assert found["n_rules"] == 3 and found["c[2]"] == pytest.approx(0.053997)
    assert load_design(exported.design_file).to_dict() == design.to_dict()
    # the library's own controller keeps its neutral defaults
    assert exported_start_values(fmus.controller)["n_rules"] == 1


@pytest.mark.parametrize("amplitude", [0.05, 0.11])
def test_plain_fmpy_loop_reproduces_the_design(exported, design, fmus, amplitude):
    acc, travel = plain_fmpy_loop(exported.plant, exported.controller, amplitude)
    with BumpRunner(design, fmus=fmus, stop_time=STOP, step=STEP, start_at_bump=False) as r:
        ref = r.run(amplitude)
    assert acc == pytest.approx(ref.peak_body_acc, rel=1e-9)
    assert travel == pytest.approx(ref.peak_travel, rel=1e-9)
    if amplitude == 0.05:  # the library's controller FMU, without the defaults, differs
        neutral, _ = plain_fmpy_loop(exported.plant, fmus.controller, amplitude)
        assert abs(neutral - acc) > 0.05 * acc


def test_reset_returns_to_the_designs_values(exported, design):
    md = read_model_description(str(exported.controller))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract_once(Path(exported.controller)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="reset")
    s.instantiate()
    try:
        s.setReal([vr["K[1,1]"]], [0.0])
        s.reset()
        assert s.getReal([vr["K[1,1]"]])[0] == design.gains[0][0]
        assert s.getInteger([vr["n_rules"]])[0] == 3
    finally:
        s.fmi2FreeInstance(s.component)


def test_export_cli(cli_env, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", "export", "paper-C2fs",
                           "--out", str(out), "--json"], env=cli_env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["start_values"]["n_rules"] == 2 and data["start_values"]["c[1]"] == 0.044539
    assert (out / "SuspensionController.fmu").is_file() and (out / "QuarterCarPlant.fmu").is_file()
    bad = subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", "export", "no-such",
                          "--out", str(out)], env=cli_env, capture_output=True, text=True,
                         timeout=300)
    assert bad.returncode == 2 and "no-such" in bad.stderr


def test_an_export_folder_holds_one_design(fmus, tmp_path):
    """An export without --ssp into the folder of an earlier --ssp export of another design
    leaves no closed_loop.ssp of the old design beside the new one; export.json names the
    design and its files."""
    import json

    from fuzzyride.interop.export import MANIFEST, export_design

    export_design("paper-C2fs", tmp_path, fmus=fmus, ssp=True)
    assert (tmp_path / "closed_loop.ssp").is_file()
    export_design("paper-C3fs", tmp_path, fmus=fmus)
    manifest = json.loads((tmp_path / MANIFEST).read_text())
    assert manifest == {"design": "paper-C3fs", "files": [
        "SuspensionController.fmu", "QuarterCarPlant.fmu", "design.toml"],
        "linked_python": None}
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*manifest["files"], MANIFEST])
