"""``export --vehicle full --ssp``: closed_loop_car.ssp holds the vehicle plant and four
instances of the one controller FMU (controller_fl .. controller_rr), each bound to its
axle's design, the 24 connections and the plant's parameter set (bump, pattern, speed),
and runs in fmpy's SSP simulator and in ecos (a C++ host, bare environment, linked FMUs)
as in our master.

paper-C2fs on all four corners, a 5 cm diagonal bump at 20 m/s. Both foreign masters are
Jacobi masters and agree with each other to ecos's CSV digits (measured: every peak equal
to 7 digits). Against our master (BumpRunner on Vehicle.car, Gauss-Seidel, 5e-5 s) they
differ by at most 0.22 % (body acceleration; travel and force 0.01 %; docs/elsewhere.md),
the controller answering a Jacobi master's read for z1..z4 extrapolated to the output
time (held_inputs 0; with the inputs as held body acceleration was up to 6.1 % low): held
to the issue's 1.5 % on every peak.
"""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile

import pytest
from lxml import etree

from fuzzyride.cosim.runner import BumpRunner
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.fmus.interface import VEHICLE_CONNECTIONS
from fuzzyride.fmus.vehicle import CORNERS, VehicleParameters
from fuzzyride.interop.export import export_design
from fuzzyride.interop.ssp import CAR_PARAMETER_SET, NS, bound_parameters, validate_ssp
from fuzzyride.interop.ssp_run import CAR_PEAK_SIGNALS
from fuzzyride.synthesis.design import resolve_design

from .test_hosts import ECOSPY, ecos, read_ecos_csv, run_ecos  # noqa: F401 (ecos: a fixture)
from .test_ssp import run_tool

STEP = 5e-5
AMPLITUDE, PATTERN, SPEED = 0.05, "diagonal", 20.0
#: Jacobi masters against ours, relative, by signal (see the module docstring)
TOLERANCES = {"body_acc": 0.015, "z1": 0.015, "F": 0.015}
TOOLS_AGREE = 1e-5  # ecos's CSV carries 7 significant digits


def _tolerance(signal: str) -> float:
    return TOLERANCES[signal.rsplit("_", 1)[0]]


@pytest.fixture(scope="module")
def car_export(fmus, tmp_path_factory):
    """Linked (ecos is not a Python process); fmpy runs linked FMUs as any others."""
    return export_design("paper-C2fs", tmp_path_factory.mktemp("car"), fmus=fmus, ssp=True,
                         vehicle=VehicleParameters(), bump_amplitude=AMPLITUDE,
                         bump_pattern=PATTERN, speed=SPEED, link_python=True)


@pytest.fixture(scope="module")
def ours(fmus):
    with BumpRunner("paper-C2fs", vehicle=Vehicle.car(speed=SPEED), fmus=fmus,
                    step=STEP) as runner:
        result = runner.run(AMPLITUDE, PATTERN)
    return {f"{s}_{k}": getattr(r, name) for k, r in result.corners.items()
            for s, name in (("body_acc", "peak_body_acc"), ("z1", "peak_travel"),
                            ("F", "peak_force"))}


def test_car_ssp_holds_the_plant_four_controllers_and_24_connections(car_export):
    ssp = car_export.ssp
    assert ssp is not None and ssp.name == "closed_loop_car.ssp"
    assert validate_ssp(ssp) == ["SystemStructure.ssd",
                                 *(f"resources/controller_{k}.ssv" for k in CORNERS),
                                 "resources/plant.ssv"]
    with zipfile.ZipFile(ssp) as z:
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
        fmus = sorted(n for n in z.namelist() if n.endswith(".fmu"))
    assert fmus == ["resources/SuspensionController.fmu", "resources/VehiclePlant.fmu"]
    sources = {c.get("name"): c.get("source") for c in ssd.iterfind(".//ssd:Component", NS)}
    assert sources == {"plant": "resources/VehiclePlant.fmu",
                       **{f"controller_{k}": "resources/SuspensionController.fmu"
                          for k in CORNERS}}
    found = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector")) for c in ssd.iterfind(".//ssd:Connection", NS)]
    assert found == list(VEHICLE_CONNECTIONS) and len(found) == 24
    exp = ssd.find("ssd:DefaultExperiment", NS)
    assert (float(exp.get("startTime")), float(exp.get("stopTime"))) == (0.0, 1.5)
    step = exp.find(".//osp:FixedStepAlgorithm", NS).get("baseStepSize")
    assert float(step) == STEP
    bound = bound_parameters(ssp)
    design = resolve_design("paper-C2fs").controller_start_values()
    for k in CORNERS:
        values = {n: (int(v) if isinstance(design[n], int) else float(v))
                  for n, v in bound[f"controller_{k}"].items()}
        assert values == design, k
    plant = bound["plant"]
    assert (float(plant["bump_amplitude"]), int(plant["bump_pattern"]),
            float(plant["speed"])) == (AMPLITUDE, 3, SPEED)
    assert "passive" not in plant  # no Boolean: fmpy would set it true


def test_car_ssp_runs_in_fmpy_as_in_our_master(car_export, ours):
    """fmpy's SSP simulator (Jacobi), the bump moved to t = 0, 1.0 s: our 0.5-1.5 s."""
    fm = run_tool("fmpy", car_export.ssp, 1.0, STEP, **{"plant.bump_start": 0.0})
    assert set(fm) == set(CAR_PEAK_SIGNALS)
    for s in CAR_PEAK_SIGNALS:
        assert fm[s] == pytest.approx(ours[s], rel=_tolerance(s)), (s, fm[s], ours[s])


@pytest.mark.slow  # 30000 steps of five FMUs, every variable written to CSV: 1-4 minutes
@pytest.mark.skipif(ECOSPY is None or not sys.platform.startswith("linux"),
                    reason="ecos: the ecospy wheel (test extra), Linux")
def test_linked_car_ssp_runs_in_ecos_as_in_our_master(ecos, car_export, ours,  # noqa: F811
                                                      tmp_path):
    """ecos, bare environment, all five parameter sets applied by their one name; the
    SSP's own bump at 0.5 s, 1.5 s: our window."""
    proc = run_ecos(ecos, car_export.ssp, tmp_path, 1.5, "--parameterSet", CAR_PARAMETER_SET)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rec = read_ecos_csv(tmp_path / "closed_loop_car.csv")
    assert rec["time"][-1] == pytest.approx(1.5, abs=1e-4)
    theirs = {s: float(abs(rec[f"plant::{s}[REAL]"]).max()) for s in CAR_PEAK_SIGNALS}
    for s in CAR_PEAK_SIGNALS:
        assert theirs[s] == pytest.approx(ours[s], rel=_tolerance(s)), (s, theirs[s], ours[s])
        assert theirs[s] > 0.0


def test_cli_exports_the_car_with_a_rear_design(fmu_dir, tmp_path):
    out = tmp_path / "car"
    cmd = [sys.executable, "-m", "fuzzyride.cli.main", "export", "paper-C2fs", "--out",
           str(out), "--fmu-dir", str(fmu_dir), "--vehicle", "full", "--ssp",
           "--rear-design", "tuned-m2", "--bump-pattern", "left", "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    info = json.loads(done.stdout)
    assert info["ssp"] == str(out / "closed_loop_car.ssp")
    assert info["plant"] == str(out / "VehiclePlant.fmu")
    assert info["rear_design"] == str(out / "rear_design.toml")
    bound = bound_parameters(info["ssp"])
    front = resolve_design("paper-C2fs").controller_start_values()
    rear = resolve_design("tuned-m2").controller_start_values()
    for k in CORNERS:
        want = front if k.startswith("f") else rear
        assert {n: float(v) for n, v in bound[f"controller_{k}"].items()} == \
            {n: float(v) for n, v in want.items()}, k
    assert int(bound["plant"]["bump_pattern"]) == 1  # left
    with zipfile.ZipFile(info["ssp"]) as z:
        rl = etree.fromstring(z.read("resources/controller_rl.ssv"))
    assert (rl.get("name"), rl.get("description")) == (CAR_PARAMETER_SET,
                                                       "tuned-m2 (rear axle)")


@pytest.mark.parametrize("extra, message", [
    (["--rear-design", "tuned-m2"], "--rear-design is for the car: add --vehicle full"),
    (["--vehicle", "full", "--speed", "15"],
     "--bump-pattern and --speed set the bump of closed_loop_car.ssp or closed_loop_car.fmu: "
     "they need --ssp or --single-fmu"),
])
def test_cli_refuses_car_options_in_one_line(fmu_dir, tmp_path, extra, message):
    out = tmp_path / "refused"
    cmd = [sys.executable, "-m", "fuzzyride.cli.main", "export", "paper-C2fs", "--out",
           str(out), "--fmu-dir", str(fmu_dir), *extra]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [f"fuzzyride: error: {message}"]
    assert not any(out.glob("*"))


CAR_CONTAINER_RUN = """
import json, sys
import numpy as np
from fmpy import simulate_fmu
r = simulate_fmu(sys.argv[1], stop_time=1.5, step_size=5e-5, output_interval=5e-5,
                 output=[f"{s}_{k}" for s in ("body_acc", "z1", "F") for k in sys.argv[2:]])
print(json.dumps({n: float(np.max(np.abs(r[n]))) for n in r.dtype.names if n != "time"}))
"""


@pytest.mark.parametrize("kind", ["native", "python"])
def test_the_single_car_fmu_runs_in_fmpy_as_our_master(fmus, native_fmus, tmp_path, kind):
    """export --vehicle full --single-fmu: closed_loop_car.fmu (the vehicle plant and four
    controller instances in fmu-manipulation-toolbox's sequential container, the rear
    axle's with the rear design's start values, the body's mass from --vehicle-param) in
    fmpy: each corner's peaks within 1.5 % of our master's on the same car (measured
    paper-C2fs / paper-C3fs rear, diagonal 5 cm at 20 m/s, mass 1300 kg: the body
    accelerations -0.32 to +0.65 %, travels and forces within 0.74 %, as the quarter car's
    container: docs/elsewhere.md)."""
    vehicle = VehicleParameters(mass=1300.0)
    f = native_fmus if kind == "native" else fmus
    ex = export_design("paper-C2fs", tmp_path / "car", fmus=f, vehicle=vehicle,
                       rear_design="paper-C3fs", single_fmu=True, bump_pattern="diagonal",
                       kind=kind)
    assert ex.container.name == "closed_loop_car.fmu"
    done = subprocess.run([sys.executable, "-c", CAR_CONTAINER_RUN, str(ex.container),
                           *CORNERS], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    peaks = json.loads(done.stdout.strip().splitlines()[-1])
    with BumpRunner("paper-C2fs", vehicle=Vehicle.car(vehicle), rear_design="paper-C3fs",
                    fmus=f, step=5e-5) as car:
        ours = car.run(0.05, "diagonal")
    for k in CORNERS:
        c = ours.corners[k]
        for key, value in (("body_acc", c.peak_body_acc), ("z1", c.peak_travel),
                           ("F", c.peak_force)):
            assert peaks[f"{key}_{k}"] == pytest.approx(value, rel=0.015), (k, key)
