"""The native FMUs against the pythonfmu ones: the same variables, every output at every
communication point bit for bit over the bumps and a ride (under step control and at the
fixed step), and FMI done where pythonfmu does not: the state machine, reset, several
instances, FMU state get/set and serialisation, bad values refused naming the variable."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from fuzzyride.cosim.fmu import FMUInstance
from fuzzyride.cosim.master import ClosedLoop
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.errors import FMUError
from fuzzyride.fmus.binaries import c_compiler
from fuzzyride.synthesis.design import resolve_design

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="needs a C compiler (cc)")


@pytest.fixture(scope="module")
def native(native_fmus):
    return native_fmus


def _variables(path):
    md = read_model_description(path)
    return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial,
             v.start, v.unit) for v in md.modelVariables], [
        (u.variable.name, tuple(d.name for d in u.dependencies or ()))
        for u in md.outputs]


@pytest.mark.parametrize("role", ["plant", "controller", "vehicle"])
def test_same_variables_and_model_structure(fmus, native, role):
    assert _variables(getattr(native, role)) == _variables(getattr(fmus, role))
    md = read_model_description(getattr(native, role))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert not md.coSimulation.needsExecutionTool


def _same(a, b) -> tuple[int, int, float]:
    """(signals bit for bit, signals, largest difference) of two traces."""
    assert a.names == b.names and len(a.data) == len(b.data)
    same, worst = 0, 0.0
    for name in a.names:
        x, y = a[name], b[name]
        if np.array_equal(x, y):
            same += 1
        else:
            worst = max(worst, float(np.max(np.abs(x - y))))
    return same, len(a.names), worst


CASES = [(None, 0.05, "auto"), ("paper-C2fs", 0.05, "auto"), ("paper-C2fs", 0.11, "auto"),
         ("tuned-m2", 0.11, "auto"), ("paper-C2fs", 0.05, 5e-5), ("paper-C2fs", 0.11, 5e-5),
         ("tuned-m2", 0.11, 5e-5)]


@pytest.mark.parametrize("design,amplitude,step", CASES)
def test_bump_traces_bit_for_bit(fmus, native, design, amplitude, step):
    d = resolve_design(design) if design else None
    traces = []
    for f in (fmus, native):
        with BumpRunner(d, fmus=f, step=step) as runner:
            traces.append(runner.trace(amplitude, eta_signals=2 if d else 0))
    same, n, worst = _same(*traces)
    assert (same, worst) == (n, 0.0)
    assert traces[0].stop_contacts == traces[1].stop_contacts
    assert n >= 13 and len(traces[0].data) > 1000


def test_ride_with_lift_off_bit_for_bit(fmus, native):
    """paper-C2fs on 40 m of class E with the lift-off tire (the wheel leaves the ground)."""
    design = resolve_design("paper-C2fs")
    road = road_from_spec("iso8608:E", speed=20.0, length=40.0, seed=3)
    traces = []
    for f in (fmus, native):
        with ClosedLoop(f.plant, f.controller) as loop:
            traces.append(loop.run({"tire_lift_off": True}, design.controller_start_values(),
                                   stop_time=road.duration, road=road))
    assert np.min(traces[0]["tire_load"]) == 0.0  # lift-off reached
    same, n, worst = _same(*traces)
    assert (same, worst) == (n, 0.0)


# -- FMI done properly ---------------------------------------------------------------------
def _instance(path):
    return FMUInstance(path, role="native")


def test_state_machine_refuses_calls_in_the_wrong_state(native):
    with _instance(native.plant) as inst:
        fmu = inst.fmu
        with pytest.raises(FMICallException):
            fmu.doStep(0.0, 1e-4)  # before exitInitializationMode
        assert any("fmi2DoStep: not allowed in state instantiated" in m for m in inst.log)
        fmu.reset()
        inst.initialize({"bump_amplitude": 0.05})
        fmu.doStep(0.0, 1e-4)
        fmu.terminate()
        with pytest.raises(FMICallException):
            fmu.doStep(1e-4, 1e-4)  # after terminate
        assert any("not allowed in state terminated" in m for m in inst.log)
        with pytest.raises(FMICallException):
            fmu.setReal([inst.vr("z1")], [0.0])  # an output
    with _instance(native.plant) as inst:  # no String variables: none is fine, one an error
        fmu = inst.fmu
        assert fmu.getString([]) == []
        for call in (lambda: fmu.getString([0]), lambda: fmu.setString([0], ["x"])):
            with pytest.raises(FMICallException):
                call()
        for name in ("fmi2GetString", "fmi2SetString"):
            assert any(f"{name}: QuarterCarPlant has no String variables" in m
                       for m in inst.log), inst.log


@pytest.mark.parametrize("name,value,message", [
    ("Mb", float("nan"), "parameter Mb = nan kg"),
    ("u", float("inf"), "input u = inf"),
])
def test_values_that_are_not_finite_are_errors_naming_the_variable(native, name, value,
                                                                   message):
    with _instance(native.plant) as inst:
        inst.call("setupExperiment", None, 0.0, None)
        inst.call("enterInitializationMode")
        with pytest.raises(FMUError):
            inst.set_values({name: value})
        assert any(message in m and m.startswith("[error]") for m in inst.log), inst.log


@pytest.mark.parametrize("path,values,message", [
    ("plant", {"Mb": -1.0}, "Mb = -1 kg must be a finite number > 0"),
    ("plant", {"bump_duration": 0.0}, "bump_duration = 0 s must be a finite number > 0"),
    ("controller", {"n_rules": 9}, "n_rules = 9 must be between 1 and 8"),
    ("controller", {"n_rules": 2, "c[1]": 0.05, "d[1]": 0.04}, "c1 = 0.05 m must be < d1"),
    ("controller", {"F1": 4000.0}, "F1 = 4000 N must be < Ps*A_p"),
])
def test_non_physical_parameters_are_refused_naming_them(native, path, values, message):
    with _instance(getattr(native, path)) as inst, pytest.raises(FMUError) as err:
        inst.initialize(values)
    assert "fmi2ExitInitializationMode returned error" in str(err.value)
    assert any(message in m for m in inst.log), inst.log


def _run(fmu, vrs, steps, h=5e-5):
    out = []
    for k in steps:
        fmu.doStep(k * h, h)
        out.append(fmu.getReal(vrs))
    return np.array(out)


def test_reset_several_instances_and_state_rollback_give_the_same_trace(native):
    a, b = _instance(native.plant), _instance(native.plant)
    with a, b:
        vrs = [a.vr(n) for n in ("z1", "body_acc", "F")]
        for inst in (a, b):
            inst.initialize({"bump_amplitude": 0.05})
            inst.fmu.setReal([inst.vr("u")], [0.01])
        whole = _run(a.fmu, vrs, range(12000))
        first = _run(b.fmu, vrs, range(10000))
        state = b.fmu.getFMUstate()
        blob = b.fmu.serializeFMUstate(state)
        b.fmu.freeFMUstate(state)
        rest = _run(b.fmu, vrs, range(10000, 12000))
        assert np.array_equal(np.vstack([first, rest]), whole)
        b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))  # roll back 2000 steps
        assert np.array_equal(_run(b.fmu, vrs, range(10000, 12000)), rest)
        a.fmu.reset()
        a.initialize({"bump_amplitude": 0.05})
        a.fmu.setReal([a.vr("u")], [0.01])
        assert np.array_equal(_run(a.fmu, vrs, range(12000)), whole)


@pytest.mark.parametrize("design,pattern,step,bars", [
    ("paper-C2fs", "diagonal", "auto", True), ("paper-C2fs", "diagonal", 5e-5, True),
    ("tuned-m2", "axle", "auto", False), (None, "left", 5e-5, True)])
def test_car_bump_traces_bit_for_bit(fmus, native, design, pattern, step, bars):
    """The car's 11 cm bump (stop contact, saturated valves), with anti-roll bars."""
    from fuzzyride.cosim.vehicles import Vehicle
    from fuzzyride.fmus.vehicle import VehicleParameters

    vehicle = VehicleParameters(anti_roll_front=2e4, anti_roll_rear=1e4) if bars else None
    traces = []
    for f in (fmus, native):
        with BumpRunner(design, vehicle=Vehicle.car(vehicle), fmus=f, step=step) as runner:
            traces.append(runner.trace(0.11, pattern))
    same, n, worst = _same(*traces)
    assert (same, worst) == (n, 0.0)
    assert n >= 52 and traces[0].stop_contacts > 0
    assert traces[0].corner_contacts == traces[1].corner_contacts


def _eight_rules(rng) -> dict:
    """Start values of a controller of the most rules the FMU takes (8), random gains."""
    edges = np.sort(rng.uniform(0.0, 0.08, 14))
    values = {"n_rules": 8}
    for i in range(7):
        values[f"c[{i + 1}]"], values[f"d[{i + 1}]"] = float(edges[2 * i]), float(
            edges[2 * i + 1])
    for i in range(8):
        for j, scale in enumerate((3e4, 3e3, 3e4, 3e3)):
            values[f"K[{i + 1},{j + 1}]"] = float(rng.normal(scale=scale))
    return values


@pytest.mark.parametrize("rules", [3, 8])
@pytest.mark.parametrize("held_inputs", [0, 1])
def test_controller_driven_jacobi_style_bit_for_bit(fmus, native, held_inputs, rules):
    """Both controllers driven alike with random inputs, a Jacobi master's way on some
    steps (outputs read before the new inputs are set: the held inputs extrapolated, or
    held), with the law's options varied: paper-C3fs and eight random rules."""
    base = (resolve_design("paper-C3fs").controller_start_values() if rules == 3
            else _eight_rules(np.random.default_rng(7)))
    values = dict(base, held_inputs=held_inputs, envelope_tau=0.02,
                  hold_compensation=1 + held_inputs, fcmd_derivative=held_inputs)
    inputs = ["z1", "z2", "z3", "z4", "F"]
    outputs = ["u", "F_cmd", "dF_cmd", "h", "zc", "step_limit",
               *(f"eta[{i + 1}]" for i in range(8))]
    got = []
    for path in (fmus.controller, native.controller):
        rng = np.random.default_rng(held_inputs)
        with FMUInstance(path, role="controller") as inst:
            inst.initialize(values)
            fmu, vin, vout = inst.fmu, [inst.vr(n) for n in inputs], [inst.vr(n)
                                                                      for n in outputs]
            rows = []
            t = 0.0
            for _ in range(3000):
                h = float(rng.choice([5e-5, 1e-4]))
                x = [rng.normal(scale=0.04), rng.normal(scale=0.5), rng.normal(scale=0.02),
                     rng.normal(scale=0.5), rng.uniform(-3600, 3600)]
                if rng.random() < 0.5:  # Jacobi: read first, then set
                    rows.append(fmu.getReal(vout))
                    fmu.setReal(vin, x)
                else:
                    fmu.setReal(vin, x)
                    rows.append(fmu.getReal(vout))
                fmu.doStep(t, h)
                t += h
            got.append(np.array(rows))
    assert np.array_equal(got[0], got[1])
    blended = (got[0][:, 6:] > 0.0).sum(axis=1) >= 2
    assert blended.sum() > 5  # transitions between rules crossed


def test_without_a_compiler_one_line_and_nothing_written(monkeypatch, tmp_path):
    from fuzzyride.errors import FMUFileError
    from fuzzyride.fmus import native_build

    monkeypatch.setattr(native_build, "c_compiler", lambda: None)
    with pytest.raises(FMUFileError, match="^cannot build the native QuarterCarPlant FMU: "
                       "no C compiler") as err:
        native_build.build_native_fmu("QuarterCarPlant", tmp_path / "out")
    assert "\n" not in str(err.value) and not (tmp_path / "out").exists()


def test_the_guid_is_the_content_s():
    """The same sources and start values give the same GUID whenever built; other start
    values (an exported design) another one."""
    import time

    from fuzzyride.fmus.native_build import model_description

    first = model_description("SuspensionController")
    time.sleep(1.05)  # the build's time (seconds) moves on
    second = model_description("SuspensionController")
    assert second.get("generationDateAndTime") != first.get("generationDateAndTime")
    assert second.get("guid") == first.get("guid")
    first = first.get("guid")
    assert model_description("SuspensionController", {"n_rules": 2}).get("guid") != first


@pytest.mark.parametrize("kind", ["plant", "controller", "vehicle"])
def test_the_shipped_sources_compile_with_every_warning_an_error(native, tmp_path, kind):
    """Each FMU's sources/ as a host compiles them, with the build's flags and -Werror:
    no warning (an undeclared function, a variable maybe used uninitialised) that a
    stricter compiler would make an error."""
    import subprocess
    import zipfile

    from fuzzyride.fmus.native_build import NATIVE_CFLAGS, fmi_headers

    with zipfile.ZipFile(getattr(native, kind)) as z:
        names = [n for n in z.namelist() if n.startswith("sources/")]
        z.extractall(tmp_path, members=names)
    sources = sorted((tmp_path / "sources").glob("*.c"))
    assert sources
    proc = subprocess.run([c_compiler(), "-fsyntax-only", *NATIVE_CFLAGS, "-Werror",
                           f"-I{fmi_headers()}", f"-I{tmp_path / 'sources'}",
                           *map(str, sources)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
