"""Reference results (docs/refs/, FMI cross-check layout) are what ``fuzzyride refs``
produces now: regenerated into a temporary folder by the command and compared column by
column, max |diff| within 1e-6 of the column's largest value (the runs are deterministic;
the tolerance leaves room for another platform's last bits). ``refs --vehicle full`` adds
the vehicle plant's reference (not shipped), checked against the car's equations."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_ref_opt_file

from fuzzyride.interop.refs import (
    REL_TOL,
    START,
    STEP,
    STOP,
    VEHICLE_INPUTS,
    VEHICLE_OUTPUTS,
    compare,
    read_csv,
    vehicle_inputs,
    vehicle_job,
    write_csv,
    write_reference,
)

REFS = Path(__file__).parents[2] / "docs" / "refs"
MODELS = ("QuarterCarPlant", "SuspensionController")
VEHICLE = "VehiclePlant"


def _refs(args, env):
    return subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", "refs", *args],
                          capture_output=True, text=True, timeout=300, env=env)


@pytest.mark.parametrize("car,fmu_kind", [(False, "python"), (False, "native"),
                                          (True, "python"), (True, "native")],
                         ids=["quarter", "quarter-native", "vehicle-full",
                              "vehicle-full-native"])
def test_refs_regenerate(cli_env, tmp_path, request, fmus, car, fmu_kind):
    """The quarter car's files as shipped, with or without --vehicle full, from the python
    or the native FMUs; with --vehicle full also VehiclePlant/ (the model name of the
    vehicle FMU's modelDescription), the native one's the python one's (within 1e-6)."""
    if fmu_kind == "native":
        request.getfixturevalue("native_fmus")  # built into the session's FMU folder
    done = _refs(["--out", str(tmp_path), "--fmus", fmu_kind,
                  *(["--vehicle", "full"] if car else [])], cli_env)
    assert done.returncode == 0, done.stderr[-2000:]
    assert len(done.stdout.split()) == (9 if car else 6)
    assert (tmp_path / VEHICLE).is_dir() == car
    if car:
        assert [Path(p).name for p in done.stdout.split()[6:]] == [
            f"{VEHICLE}_in.csv", f"{VEHICLE}_ref.csv", f"{VEHICLE}_ref.opt"]
        assert (tmp_path / VEHICLE / f"{VEHICLE}_ref.opt").read_text() == (
            REFS / "QuarterCarPlant/QuarterCarPlant_ref.opt").read_text()
    if fmu_kind == "native" and car:
        python = write_reference(tmp_path / "python", *vehicle_job(fmus.vehicle))
        assert compare(python[1], tmp_path / VEHICLE / f"{VEHICLE}_ref.csv") == []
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


def _vehicle_ode(inputs):
    """The car of SPEC §12 in matrix form, written here (not the FMU's code nor
    fuzzyride.fmus.vehicle): generalized coordinates q = (z, theta, phi), corner heights
    G q, M q'' = G^T f with f = -Ka z1 - Ca z2 + F, Mw xw'' = -f + Kt (r - xw), each
    corner's actuator the quarter car's; the inputs held over each row, scipy's RK45
    (rtol 1e-10) over each run of rows with the same inputs. Returns the times' states
    (q, q', xw, xw', F) as an (n, 18) array, G and the body accelerations (n, 3)."""
    from scipy.integrate import solve_ivp

    from fuzzyride.fmus.parameters import PlantParameters
    from fuzzyride.fmus.vehicle import VehicleParameters

    vp, p = VehicleParameters(), PlantParameters()
    hf, hr = vp.track_front / 2, vp.track_rear / 2
    G = np.array([[1, vp.a, hf], [1, vp.a, -hf], [1, -vp.b, hr], [1, -vp.b, -hr]])
    m_inv = np.array([1 / vp.mass, 1 / vp.Iyy, 1 / vp.Ixx])

    def body_forces(x):
        z1, z2 = G @ x[0:3] - x[6:10], G @ x[3:6] - x[10:14]
        assert np.all(np.abs(z1) < p.z1_max)  # the stops stay out of it
        return z2, -p.Ka * z1 - p.Ca * z2 + x[14:18]

    def rhs(_t, x, u, r):
        z2, f = body_forces(x)
        dp = p.Ps - np.sign(u) * x[14:18] / p.A_p
        valve = np.sign(dp) * np.sqrt(np.abs(dp))
        return np.concatenate([
            x[3:6], m_inv * (G.T @ f), x[10:14], (-f + p.Kt * (r - x[6:10])) / p.Mw,
            -p.beta * x[14:18] - p.alpha * p.A_p**2 * z2 + p.gamma * p.A_p * valve * u])

    t = inputs["time"]
    held = np.column_stack([inputs[n] for n in VEHICLE_INPUTS])
    scale = np.repeat([1e-2, 1e-1, 1e-2, 1e-1, 1e3], [3, 3, 4, 4, 4])
    states = np.zeros((t.size, 18))
    k = 0
    while k < t.size - 1:
        j = k + 1
        while j < t.size - 1 and np.array_equal(held[j], held[k]):
            j += 1
        sol = solve_ivp(rhs, (t[k], t[j]), states[k], t_eval=t[k + 1:j + 1],
                        args=(held[k, :4], held[k, 4:]), rtol=1e-10, atol=1e-12 * scale)
        states[k + 1:j + 1] = sol.y.T
        k = j
    acc = np.array([m_inv * (G.T @ body_forces(x)[1]) for x in states])
    return states, G, acc, vp


def test_the_vehicle_reference_is_the_equations_solution(fmus, tmp_path):
    """The vehicle plant's reference (as ``refs --vehicle full`` writes it) against
    :func:`_vehicle_ode`: every state and body acceleration within 1e-5 of its column's
    largest value (measured: 4.9e-6 on z2, the FMU's RK4 at its 0.5 ms substeps; 2.1e-7 or
    less on the others); the road and tire outputs those of the input held over the step
    that ends at the row."""
    files = write_reference(tmp_path, *vehicle_job(fmus.vehicle))
    assert [f.name for f in files] == [f"{VEHICLE}_in.csv", f"{VEHICLE}_ref.csv",
                                       f"{VEHICLE}_ref.opt"]
    inputs, ref = read_csv(files[0]), read_csv(files[1])
    assert inputs.dtype.names == ("time", *VEHICLE_INPUTS)
    assert ref.dtype.names == ("time", *VEHICLE_OUTPUTS) and ref.size == inputs.size == 1501
    assert np.array_equal(inputs["time"], ref["time"])
    write_csv(tmp_path / "again.csv", vehicle_inputs())
    assert (tmp_path / "again.csv").read_bytes() == files[0].read_bytes()
    assert read_ref_opt_file(files[2]) == {"StartTime": START, "StopTime": STOP,
                                           "StepSize": STEP, "RelTol": REL_TOL}
    # the rear-left dip is the front-left one a wheelbase later at 20 m/s; the right
    # track's roads stay flat, the built-in bump is off
    states, G, acc, vp = _vehicle_ode(inputs)
    lag = int(round(vp.wheelbase / 20.0 / STEP))
    assert np.max(np.abs(inputs["road_in_rl"][lag:] - inputs["road_in_fl"][:-lag])) < 3e-4
    assert not inputs["road_in_fr"].any() and not inputs["road_in_rr"].any()

    def close(name, col, tol=1e-5):
        scale = np.max(np.abs(col))
        assert scale > 0 and np.max(np.abs(ref[name] - col)) < tol * scale, name

    road = np.vstack([np.zeros(4), np.column_stack(
        [inputs[f"road_in_{k}"] for k in ("fl", "fr", "rl", "rr")])[:-1]])
    for i, k in enumerate(("fl", "fr", "rl", "rr")):
        close(f"z1_{k}", states[:, 0:3] @ G[i] - states[:, 6 + i])
        close(f"z2_{k}", states[:, 3:6] @ G[i] - states[:, 10 + i])
        for j, name in ((6, "z3"), (10, "z4"), (14, "F")):
            close(f"{name}_{k}", states[:, j + i])
        close(f"body_acc_{k}", acc @ G[i])
        assert np.array_equal(ref[f"road_{k}"], road[:, i]), k
        close(f"tire_force_{k}", vp.corner.Kt * (road[:, i] - states[:, 6 + i]))
        assert not ref[f"stop_force_{k}"].any()
    for j, name in enumerate(("heave", "pitch", "roll")):
        close(name, states[:, j])
        close(f"{name}_acc", acc[:, j])
    close("seat_acc", acc @ np.array([1.0, vp.seat_x, vp.seat_y]))
    # the run does something: the pulses and the dip move the body in all three ways
    assert min(np.max(np.abs(ref[n])) for n in ("heave", "pitch", "roll")) > 0.005


@pytest.mark.parametrize("flag,value", [
    ("--vehicle-param", "mass=1300"), ("--rear-design", "paper-C2fs"),
    ("--bump-pattern", "left"), ("--speed", "15")])
def test_refs_refuses_the_cars_settings(cli_env, tmp_path, flag, value):
    """A car setting is refused in one line naming it (exit 2), before anything is
    written: the references run every start value at its default."""
    out = tmp_path / "out"
    done = _refs(["--vehicle", "full", flag, value, "--out", str(out)], cli_env)
    assert done.returncode == 2 and done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"fuzzyride: error: {flag} "), done.stderr
    assert "no meaning for refs" in lines[0]
    assert not out.exists() or not any(out.iterdir())
