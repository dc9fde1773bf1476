"""The vehicle plant FMU (fuzzyride/fmus/slaves/vehicle_plant.py): its interface, its
declared dependencies, its runs against fuzzyride.fmus.vehicle called directly, its
refusals, its per-corner wiring and its stop contacts."""

import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from fuzzyride.cosim.fmu import FMUInstance
from fuzzyride.errors import FMUError
from fuzzyride.fmus import build, interface
from fuzzyride.fmus import vehicle as vh
from fuzzyride.fmus.fmi_support import CONTACT_SUBSTEPS

H = 5e-5
NO_ROAD = (0.0, 0.0, 0.0, 0.0)
DIAGONAL = interface.BUMP_PATTERN_CODES["diagonal"]


def _reference(steps, us=(0.0,) * 4, amplitude=0.0, pattern="axle", passive=False,
               refine=True, h=H, vp=None):
    """The slave's loop written with the pure functions: fmpy's communication points
    (t_k = k h, steps of (k + 1) h - k h), the stop-contact refinement, the outputs at
    each step's end in OUTPUT_NAMES order. Returns (rows, contacts per corner)."""
    vp = vp or vh.VehicleParameters()
    vc = vh.VehicleConstants(vp, passive=passive)
    bumps = vh.corner_bumps(amplitude, pattern, 20.0, vp)
    x, rows, contacts, inside = vh.rest_state(), [], [0] * 4, [False] * 4
    for k in range(steps):
        t, t_end = k * h, (k + 1) * h
        y = vh.integrate(x, t, t_end - t, us, NO_ROAD, bumps, vc)
        if refine and vh.stop_engaged(y, vc) != vh.stop_engaged(x, vc):
            y = vh.integrate(x, t, t_end - t, us, NO_ROAD, bumps, vc,
                             (t_end - t) / CONTACT_SUBSTEPS)
        x = y
        rows.append(vh.measure_vector(x, vh.corner_roads(t_end, NO_ROAD, bumps), vc))
        for i, z1 in enumerate(rows[-1][0::len(vh.CORNER_OUTPUTS)][:4]):
            contacts[i] += abs(z1) >= vc.zmax and not inside[i]
            inside[i] = abs(z1) >= vc.zmax
    return np.array(rows), contacts


def test_the_vehicle_fmu_is_built_with_the_others_and_validates(fmus):
    assert fmus.vehicle is not None and fmus.vehicle.name == "VehiclePlant.fmu"
    assert build.fmu_core_name(fmus.vehicle) == build.fmu_core_name(fmus.plant)
    assert build.ensure_fmus(fmus.plant.parent) == fmus
    assert validate_fmu(str(fmus.vehicle)) == []


def test_interface_names_units_and_connections(fmus):
    md = read_model_description(str(fmus.vehicle))
    real_outputs = [v.name for v in md.modelVariables
                    if v.causality == "output" and v.type == "Real"]
    assert real_outputs == [s.name for s in interface.VEHICLE_OUTPUTS]
    assert real_outputs[:-1] == list(vh.OUTPUT_NAMES)
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == [f"u_{k}" for k in vh.CORNERS] + [f"road_in_{k}" for k in vh.CORNERS]
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert set(vh.vehicle_field_names()) | set(vh.CORNER_PARAMETERS) <= params
    assert "Mb" not in params and {"bump_pattern", "speed", "passive"} <= params
    units = interface.units()
    for v in md.modelVariables:
        if v.type == "Real" and v.causality in ("input", "output"):
            assert units[v.name] == v.unit, v.name
    # corner k's controller takes z1_k..F_k as z1..F and gives u to u_k
    pairs = [(a, b) for _, a, _, b in interface.corner_connections("rl")]
    assert pairs == [("z1_rl", "z1"), ("z2_rl", "z2"), ("z3_rl", "z3"), ("z4_rl", "z4"),
                     ("F_rl", "F"), ("u", "u_rl")]
    assert len(interface.VEHICLE_CONNECTIONS) == 24
    assert {c[2] for c in interface.VEHICLE_CONNECTIONS[:5]} == {"controller_fl"}


def test_model_structure_declares_road_feedthrough_per_corner(fmus):
    md = read_model_description(str(fmus.vehicle))
    deps = {o.variable.name: [d.name for d in o.dependencies] for o in md.outputs}
    for k in vh.CORNERS:
        for name in ("road", "tire_force", "tire_load", "tire_deflection"):
            assert deps.pop(f"{name}_{k}") == [f"road_in_{k}"]
    assert all(v == [] for v in deps.values())
    assert len(deps) == 48 - 12 + 5  # + stop_contacts and its four corners


def test_passive_diagonal_bump_under_fmpy_is_vehicle_integrate(fmus):
    """fmpy's simulate_fmu at 5e-5 s against the slave's loop written with the pure
    functions: the same to the last bit (measured: 0 difference in every output)."""
    path = fmus.vehicle
    steps = 30000
    result = simulate_fmu(str(path), stop_time=steps * H, step_size=H, output_interval=H,
                          start_values={"bump_amplitude": 0.05, "bump_pattern": DIAGONAL,
                                        "passive": True},
                          output=list(vh.OUTPUT_NAMES))
    ref, _ = _reference(steps, amplitude=0.05, pattern="diagonal", passive=True)
    got = np.column_stack([result[n] for n in vh.OUTPUT_NAMES])[1:]
    scale = np.maximum(np.max(np.abs(ref), axis=0), 1e-300)
    assert np.max(np.abs(got - ref) / scale) <= 1e-9
    assert np.array_equal(got, ref)  # measured: bit for bit
    assert np.max(np.abs(result["roll_acc"])) > 3.0  # the diagonal bump rolls the body


@pytest.mark.parametrize("values, words", [
    ({"a": -1.0}, "a = -1.0 m must be a finite number > 0"),
    ({"Iyy": 0.0}, "Iyy = 0.0 kg.m2 must be a finite number > 0"),
    ({"seat_y": 0.9}, "seat_y = 0.9 m is outside the body"),
    ({"Kt": 0.0}, "Kt = 0.0 N/m must be a finite number > 0"),
    ({"stop_damping": -1.0}, "stop_damping"),
    ({"bump_pattern": 4}, "bump_pattern = 4 must be one of 0 (axle), 1 (left)"),
    ({"speed": 0.0}, "speed = 0.0 m/s must be a finite number > 0"),
    ({"bump_duration": 0.0}, "bump_duration"),
    ({"max_substep": -1e-4}, "max_substep"),
    ({"u_rl": math.nan}, "input u_rl = nan is not finite"),
])
def test_bad_parameters_are_refused_with_their_reason(fmus, values, words):
    with FMUInstance(fmus.vehicle) as plant:
        with pytest.raises(FMUError, match="refused its start values") as info:
            plant.initialize(values, 0.0, 1.0)
        log = "\n".join(info.value.log)
        assert f"VehiclePlant refuses its parameters: {words}" in log
        assert sum(m.startswith("[error]") for m in info.value.log) == 1
        with pytest.raises(FMUError, match="returned discard.*after an error"):
            plant.call("doStep", 0.0, H)


def test_the_corner_mass_is_not_a_parameter_of_the_car(fmus):
    with FMUInstance(fmus.vehicle) as plant, pytest.raises(FMUError, match="'Mb'"):
        plant.initialize({"Mb": 300.0}, 0.0, 1.0)


@pytest.mark.parametrize("corner", vh.CORNERS)
def test_a_valve_input_drives_its_own_corner(fmus, corner):
    """u_k drives corner k's actuator: its force is 10x the others' (which follow only
    their travel rates through the body), the body lifts at that corner, and the run is
    vehicle.integrate with the valve input at corner k's place."""
    i = vh.CORNERS.index(corner)
    us = tuple(0.02 if j == i else 0.0 for j in range(4))
    steps = 400
    with FMUInstance(fmus.vehicle) as plant:
        plant.initialize({f"u_{corner}": 0.02}, 0.0, 1.0)
        for k in range(steps):
            plant.call("doStep", k * H, (k + 1) * H - k * H)
        got = plant.get_real(list(vh.OUTPUT_NAMES))
    ref, _ = _reference(steps, us=us)
    assert got == list(ref[-1])
    forces = [abs(got[vh.OUTPUT_NAMES.index(f"F_{k}")]) for k in vh.CORNERS]
    assert forces[i] > 1000.0 and forces[i] > 10 * max(f for j, f in enumerate(forces)
                                                         if j != i)
    roll, pitch = (got[vh.OUTPUT_NAMES.index(n)] for n in ("roll", "pitch"))
    assert roll * (1.0 if corner.endswith("l") else -1.0) > 0.0  # that side lifts
    assert pitch * (1.0 if corner.startswith("f") else -1.0) > 0.0  # and that end


def test_road_inputs_are_wired_per_corner(fmus):
    """road_in_k adds to corner k's road only: one step with road_in_rr held at 1 cm."""
    with FMUInstance(fmus.vehicle) as plant:
        plant.initialize({"road_in_rr": 0.01}, 0.0, 1.0)
        plant.call("doStep", 0.0, H)
        roads = plant.get_real([f"road_{k}" for k in vh.CORNERS])
        tires = plant.get_real([f"tire_force_{k}" for k in vh.CORNERS])
        wheels = plant.get_real([f"z3_{k}" for k in vh.CORNERS])
    assert roads == [0.0, 0.0, 0.0, 0.01]
    # the others move by rounding only within the step (through the body, RK4's stages)
    assert wheels[3] > 1e-8 and max(map(abs, wheels[:3])) < 1e-6 * wheels[3]
    assert max(map(abs, tires[:3])) < 1e-9 and 0.9 * 1900.0 < tires[3] < 1900.0


def test_stop_contacts_on_a_large_bump_with_the_contact_refinement(fmus):
    """An 11 cm passive axle bump: every corner hits its stop; the FMU's run is the
    slave's loop with the refinement (steps in which a stop engages or releases taken
    again in CONTACT_SUBSTEPS substeps), bit for bit, and differs from one without it;
    the counts per corner and their total."""
    steps = 24000
    names = [f"stop_contacts_{k}" for k in vh.CORNERS]
    with FMUInstance(fmus.vehicle) as plant:
        plant.initialize({"bump_amplitude": 0.11, "passive": True}, 0.0, 1.0)
        for k in range(steps):
            plant.call("doStep", k * H, (k + 1) * H - k * H)
        got = plant.get_real(list(vh.OUTPUT_NAMES))
        counts = plant.get_integer(names)
        total = plant.get_integer(["stop_contacts"])[0]
    ref, ref_counts = _reference(steps, amplitude=0.11, passive=True)
    coarse, _ = _reference(steps, amplitude=0.11, passive=True, refine=False)
    assert got == list(ref[-1])
    assert not np.array_equal(ref, coarse)
    assert counts == ref_counts and total == sum(counts)
    assert all(c >= 1 for c in counts) and counts[0] == counts[1] and counts[2] == counts[3]


def test_stop_step_limit_is_the_smallest_corner_hint(fmus):
    from fuzzyride.fmus.fmi_support import stop_step_hint

    steps = 11000  # the front wheels on the 5 cm diagonal bump's way up
    with FMUInstance(fmus.vehicle) as plant:
        plant.initialize({"bump_amplitude": 0.05, "bump_pattern": DIAGONAL,
                          "passive": True}, 0.0, 1.0)
        for k in range(steps):
            plant.call("doStep", k * H, (k + 1) * H - k * H)
        got = dict(zip(vh.OUTPUT_NAMES, plant.get_real(list(vh.OUTPUT_NAMES)),
                       strict=True))
        hint = plant.get_real(["stop_step_limit"])[0]
    hints = [stop_step_hint(got[f"z1_{k}"], got[f"z2_{k}"], 0.08) for k in vh.CORNERS]
    assert hint == min(hints) < 1.0
