"""``export --ssp``: closed_loop.ssp validates against the SSP 1.0 schemas, carries every
connection and the design's parameters, and runs in fmpy's SSP simulator and in libcosim.

Both tools step Jacobi-style (every component steps, then the connections are applied), so
at the same step they must agree with each other to round-off: measured 1e-13 relative,
asserted 1e-9. They read the controller's u before they set its new inputs; the controller
then answers for z1..z4 extrapolated to the output time (held_inputs 0). Against our
Gauss-Seidel master at the same step 5e-5 s: 5 cm within 0.01 %, 11 cm +0.81 % |acc|,
+0.02 % |z1|, +0.53 % |F| (with the inputs as held: +0.07 % to +1.24 %): asserted within
1 % either way. docs/elsewhere.md has the table.
The bump is moved to t = 0 by the override plant.bump_start and the runs stop at 1.0 s
(the plant is at rest before the bump: the same peaks as our 0.5-1.5 s window).

OMSimulator (module OMSimulator, pip package omsimulator; skipped where it is not installed)
loads the SSP through its SSP import and through its Python classes, both at the step of the
SSP's OpenModelica annotation. Its master passes the values along the FMUs' declared
dependencies (plant outputs -> controller -> u) after each step, so it is not Jacobi: its
peaks equal ours at 5e-5 s to the 12 digits of its CSV result (measured: 5 cm |acc|
1.83338951978 against 1.8333895197799, 11 cm 23.3157852324 against 23.315785232422; every
peak within 1e-12 relative), asserted 1e-9. Without the annotation its import refuses the
system ("[NewSystem] internal error", "Unable to add System"); at its default step 1e-3 s
the 11 cm peak |acc| would be 64.6 m/s^2.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import zipfile
from pathlib import Path
from types import SimpleNamespace

import pytest
from lxml import etree

from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.errors import FMUFileError
from fuzzyride.fmus.build import FMUPaths
from fuzzyride.interop import ssp as ssp_module
from fuzzyride.interop.export import export_design
from fuzzyride.interop.ssp import (
    CONNECTIONS,
    NS,
    bound_parameters,
    validate_ssp,
    write_ssp,
)
from fuzzyride.synthesis.design import resolve_design

STEP, STOP = 5e-5, 1.0
JACOBI_TOL = 0.01
TOOLS_AGREE = 1e-9
#: OMSimulator against our master at the same step: equal to the digits of its CSV result
OMS_AGREE = 1e-9
needs_omsimulator = pytest.mark.skipif(
    importlib.util.find_spec("OMSimulator") is None,
    reason="OMSimulator is not installed (pip package omsimulator: a source package that "
           "downloads OMSimulator's native library from build.openmodelica.org when it is "
           "installed)")


def run_tool(tool, ssp, stop_time, step, **overrides):
    """Peaks from fmpy's, libcosim's or OMSimulator's run of the SSP (``step`` None: the
    SSP's annotation), in a process of its own (the tools unload the FMU libraries at the
    end, which pythonfmu's library does not survive if it is loaded again in the same
    process)."""
    done = run_process(tool, ssp, stop_time, step, **overrides)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def run_process(tool, ssp, stop_time, step, **overrides):
    cmd = [sys.executable, "-m", "fuzzyride.interop.ssp_run", tool, str(ssp), "--stop-time",
           repr(stop_time)]
    cmd += [] if step is None else ["--step", repr(step)]
    cmd += [f"--set={k}={v!r}" for k, v in overrides.items()]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def exported(fmus, tmp_path_factory):
    return export_design("paper-C2fs", tmp_path_factory.mktemp("ssp"), fmus=fmus, ssp=True)


@pytest.fixture(scope="module")
def ours(exported):
    paths = FMUPaths(plant=exported.plant, controller=exported.controller)
    with BumpRunner(resolve_design("paper-C2fs"), fmus=paths, step=STEP) as runner:
        return {a: runner.run(a) for a in (0.05, 0.11)}


def test_ssp_validates_and_holds_the_loop(exported):
    assert exported.ssp is not None and exported.ssp.name == "closed_loop.ssp"
    assert validate_ssp(exported.ssp) == ["SystemStructure.ssd", "resources/controller.ssv",
                                          "resources/plant.ssv"]
    with zipfile.ZipFile(exported.ssp) as z:
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
        names = set(z.namelist())
    assert {"resources/QuarterCarPlant.fmu", "resources/SuspensionController.fmu"} <= names
    found = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector")) for c in ssd.iterfind(".//ssd:Connection", NS)}
    assert found == set(CONNECTIONS) and len(found) == 6
    exp = ssd.find("ssd:DefaultExperiment", NS)
    assert (float(exp.get("startTime")), float(exp.get("stopTime"))) == (0.0, 1.5)
    bound = bound_parameters(exported.ssp)
    ctrl = {k: (int(v) if isinstance(exported.start_values[k], int) else float(v))
            for k, v in bound["controller"].items()}
    assert ctrl == exported.start_values  # the design, to the last bit
    assert float(bound["plant"]["bump_amplitude"]) == 0.05


def test_validation_names_the_schema_error(exported, tmp_path):
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(exported.ssp) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b'kind="input"', b'kind="sideways"', 1)
            dst.writestr(item, data)
    with pytest.raises(FMUFileError, match=r"SystemStructure.ssd line \d+: .*sideways"):
        validate_ssp(bad)
    with pytest.raises(FMUFileError, match="not an SSP archive"):
        validate_ssp(exported.plant.with_suffix(".toml"))


def test_markup_in_names_round_trips(fmus, tmp_path, monkeypatch):
    """A set name, a parameter name and a unit holding XML's special characters (and a
    non-ASCII one) are written by write_ssp, validate, and parse back unchanged."""
    odd = 'K & <\u00b5> "q" \'s\''
    unit = 'N<&>"m"'
    variables = ssp_module._variables

    def with_odd_parameter(fmu):
        out = variables(fmu)
        if Path(fmu) == Path(fmus.controller):
            out[odd] = SimpleNamespace(name=odd, causality="parameter", type="Real", unit=unit)
        return out

    monkeypatch.setattr(ssp_module, "_variables", with_odd_parameter)
    path = write_ssp(tmp_path / "odd.ssp", fmus.controller, fmus.plant,
                     {odd: 0.25, "n_rules": 2}, {"bump_amplitude": 0.05}, design_name=odd)
    assert validate_ssp(path)[1:] == ["resources/controller.ssv", "resources/plant.ssv"]
    with zipfile.ZipFile(path) as z:
        ssv = etree.fromstring(z.read("resources/controller.ssv"))
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
    assert ssv.getroottree().docinfo.encoding == "UTF-8"
    assert ssv.get("name") == odd
    params = ssv.findall("ssv:Parameters/ssv:Parameter", NS)
    assert [p.get("name") for p in params] == [odd, "n_rules"]
    real = params[0].find("ssv:Real", NS)
    assert (real.get("value"), real.get("unit")) == ("0.25", unit)
    comp = ssd.find(".//ssd:Component[@name='controller']", NS)
    assert odd in [c.get("name") for c in comp.iterfind("ssd:Connectors/ssd:Connector", NS)]
    assert bound_parameters(path)["controller"] == {odd: "0.25", "n_rules": "2"}


@pytest.mark.parametrize("amplitude", [0.05, 0.11])
def test_ssp_runs_in_fmpy_and_libcosim(exported, ours, amplitude):
    pytest.importorskip("libcosimpy")
    overrides = {"plant.bump_amplitude": amplitude, "plant.bump_start": 0.0}
    fm = run_tool("fmpy", exported.ssp, STOP, STEP, **overrides)
    lc = run_tool("libcosim", exported.ssp, STOP, STEP, **overrides)
    mine = ours[amplitude]
    expected = {"body_acc": mine.peak_body_acc, "z1": mine.peak_travel, "F": mine.peak_force}
    for s, value in expected.items():
        assert fm[s] == pytest.approx(lc[s], rel=TOOLS_AGREE), s
        assert abs(fm[s] / value - 1.0) <= JACOBI_TOL, (s, fm[s], value)


def test_libcosim_uses_the_ssp_parameter_set(exported):
    """No override: libcosim's run is the SSP's own scenario (bump 5 cm at 0.5 s), and the
    FMUs' start values are those of the parameter sets."""
    pytest.importorskip("libcosimpy")
    lc = run_tool("libcosim", exported.ssp, 1.0, 1e-4)
    shifted = run_tool("libcosim", exported.ssp, 0.5, 1e-4, **{"plant.bump_start": 0.0})
    assert lc["z1"] > 0.01
    assert lc == pytest.approx(shifted, rel=1e-6)


def test_cli_export_ssp(fmu_dir, tmp_path):
    out = tmp_path / "exp"
    cmd = [sys.executable, "-m", "fuzzyride.cli.main", "export", "paper-C2fs", "--out",
           str(out), "--fmu-dir", str(fmu_dir), "--ssp", "--bump-amplitude", "0.08", "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    info = json.loads(done.stdout)
    assert info["ssp"] == str(out / "closed_loop.ssp")
    assert float(bound_parameters(info["ssp"])["plant"]["bump_amplitude"]) == 0.08
    bad = subprocess.run(cmd[:-4] + ["--bump-amplitude", "0.08"], capture_output=True,
                         text=True, timeout=300)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "fuzzyride: error: --bump-amplitude sets the bump of closed_loop.ssp or closed_loop.fmu:"
        " it needs --ssp or --single-fmu"]


def test_ssp_carries_the_omsimulator_master(exported):
    """The system ends with OMSimulator's annotation: the fixed-step master at the default
    experiment's step, under the literal prefixes OMSimulator's importer matches."""
    with zipfile.ZipFile(exported.ssp) as z:
        raw = z.read("SystemStructure.ssd")
    system = etree.fromstring(raw).find("ssd:System", NS)
    annotations = system[-1]
    assert annotations.tag == f"{{{NS['ssd']}}}Annotations"
    (annotation,) = annotations.findall("ssc:Annotation", NS)
    assert annotation.get("type") == "org.openmodelica"
    info = annotation.find("oms:Annotations/oms:SimulationInformation", NS)
    assert dict(info.attrib) == {"name": "oms_ma_default", "method": "oms_ma",
                                 "fixedStepSize": "5e-05"}
    master = info.find("oms:FixedStepMaster", NS)
    assert dict(master.attrib) == {"description": "oms-ma", "stepSize": "5e-05",
                                   "relativeTolerance": "0.0001"}
    for tag in (b"<ssd:System ", b"<ssc:Annotation ", b"<oms:Annotations>",
                b"<oms:SimulationInformation ", b"<oms:FixedStepMaster "):
        assert tag in raw, tag


@needs_omsimulator
@pytest.mark.parametrize("amplitude", [0.05, 0.11])
def test_ssp_runs_in_omsimulator(exported, ours, amplitude):
    """OMSimulator's SSP import (oms_importFile, as its command line) takes the master and the
    step from the annotation (no step given) and lands on our peaks; it says nothing (no
    warning: no algebraic loop, the FMUs declare their output dependencies)."""
    overrides = {"plant.bump_amplitude": amplitude, "plant.bump_start": 0.0}
    om = run_tool("omsimulator", exported.ssp, STOP, None, **overrides)
    mine = ours[amplitude]
    expected = {"body_acc": mine.peak_body_acc, "z1": mine.peak_travel, "F": mine.peak_force}
    for s, value in expected.items():
        assert om[s] == pytest.approx(value, rel=OMS_AGREE), (s, om[s], value)
    assert om["messages"] == []


@needs_omsimulator
def test_omsimulator_python_classes_run_the_ssp(exported, ours):
    """OMSimulator 3's Python classes (OMSimulator.SSP) read the master and step from the
    annotation's attributes: the 11 cm run (the one a coarser step would spoil) on ours."""
    overrides = {"plant.bump_amplitude": 0.11, "plant.bump_start": 0.0}
    om = run_tool("omsimulator-ssp", exported.ssp, STOP, None, **overrides)
    mine = ours[0.11]
    expected = {"body_acc": mine.peak_body_acc, "z1": mine.peak_travel, "F": mine.peak_force}
    for s, value in expected.items():
        assert om[s] == pytest.approx(value, rel=OMS_AGREE), (s, om[s], value)
    assert om["messages"] == []


@needs_omsimulator
def test_omsimulator_refuses_the_ssp_without_its_annotation(exported, tmp_path):
    """The user's report, reproduced: without the annotation OMSimulator's import cannot
    make the system."""
    bare = tmp_path / "bare.ssp"
    with zipfile.ZipFile(exported.ssp) as src, zipfile.ZipFile(bare, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "SystemStructure.ssd":
                doc = etree.fromstring(data)
                system = doc.find("ssd:System", NS)
                system.remove(system.find("ssd:Annotations", NS))
                data = etree.tostring(doc, xml_declaration=True, encoding="UTF-8")
            dst.writestr(item, data)
    validate_ssp(bare)
    done = run_process("omsimulator", bare, 0.01, None)
    assert done.returncode != 0
    assert 'Unable to add System "closed_loop"' in done.stderr, done.stderr[-2000:]
