"""Each FMU's interface, once: variable names, units and descriptions of the signals, the
start-value naming of a design, the connections of the closed loop, the default experiment.

The slaves register their variables from these tables; the master, the SSP writer, the
reference results and the design's start values read the same tables. Standard library
only: copied into the FMUs' resources with the other shared modules.
"""

from __future__ import annotations

from dataclasses import dataclass

PLANT_MODEL = "QuarterCarPlant"
CONTROLLER_MODEL = "SuspensionController"


@dataclass(frozen=True)
class Signal:
    """One Real input or output of an FMU: its variable name, unit and description."""

    name: str
    unit: str
    description: str


#: The plant's Real outputs, in the order the slave keeps them; the first five are the
#: measurements the controller takes (STATE_SIGNALS).
PLANT_OUTPUTS = (
    Signal("z1", "m", "Suspension travel x_b - x_w"),
    Signal("z2", "m/s", "Suspension travel rate"),
    Signal("z3", "m", "Wheel displacement x_w"),
    Signal("z4", "m/s", "Wheel velocity"),
    Signal("F", "N", "Actuator force on the body (reaction on the wheel)"),
    Signal("body_acc", "m/s2", "Body acceleration x_b''"),
    Signal("road", "m", "Total road displacement r"),
    Signal("stop_force", "N", "Force of the bump stop (0 inside the rattle space)"),
    Signal("tire_force", "N", "Dynamic tire load Kt (r - x_w), positive compressing the "
           "tire (more load on the ground); with tire_lift_off never below minus the "
           "static load"),
    Signal("tire_load", "N", "Total tire load on the ground: static (Mb + Mw) g plus "
           "tire_force (<= 0: the wheel would leave the ground, or has with tire_lift_off)"),
    Signal("stop_step_limit", "s", "Half the time the travel needs at its present rate to "
           "reach the bump stop (or to leave it): a step hint so that a master with step "
           "control meets the contact at a communication point (1 s when not approaching)"),
)
#: The plant's Real inputs.
PLANT_INPUTS = (
    Signal("u", "1", "Servo-valve input"),
    Signal("road_in", "m", "Road displacement added to the built-in bump"),
)
#: The measurements z = [z1 z2 z3 z4 F]: plant outputs and controller inputs, in this order.
STATE_SIGNALS = tuple(s.name for s in PLANT_OUTPUTS[:5])
#: The controller's Real inputs (the plant's measurements).
CONTROLLER_INPUTS = tuple(Signal(s.name, s.unit, f"Measured {s.name}") for s in PLANT_OUTPUTS[:5])
#: The controller's Real outputs before the memberships, u first (it feeds the plant).
CONTROLLER_OUTPUTS = (
    Signal("u", "1", "Servo-valve input"),
    Signal("F_cmd", "N", "Force command of the fuzzy PDC"),
    Signal("dF_cmd", "N/s", "Rate of the force command used by the inner loop"),
    Signal("h", "m", "Scheduling variable (suspension travel amplitude)"),
    Signal("zc", "N", "Anti-saturation state z_c of the inner loop"),
    Signal("step_limit", "s", "Largest communication step the sampled loops are accurate "
           "for at the present inputs (a hint for a master with step control; a fixed-step "
           "master may ignore it)"),
)
#: Direct feedthrough (ModelStructure): the inputs each output depends on within one
#: communication point; an output not listed depends on the state only. The plant has
#: none but ``road`` (road_in plus the built-in bump) and the tire loads; the controller
#: computes from its inputs at once (sampled law, no delay), except z_c, its state.
OUTPUT_DEPENDENCIES = {
    PLANT_MODEL: {"road": ("road_in",), "tire_force": ("road_in",),
                  "tire_load": ("road_in",)},
    CONTROLLER_MODEL: {
        "u": STATE_SIGNALS,
        "F_cmd": STATE_SIGNALS[:4],
        "dF_cmd": STATE_SIGNALS[:4],
        "h": ("z1",),
        "step_limit": STATE_SIGNALS,
        "eta": ("z1",),  # every eta[i]: memberships of h
    },
}


def output_dependencies(model: str, output: str) -> tuple[str, ...]:
    """The inputs ``output`` of ``model`` depends on directly (see OUTPUT_DEPENDENCIES)."""
    deps = OUTPUT_DEPENDENCIES.get(model, {})
    return tuple(deps.get(output, deps.get(output.split("[", 1)[0], ()))
                 if output.endswith("]") else deps.get(output, ()))


#: Units of the state-feedback gains on z1..z4.
GAIN_UNITS = ("N/m", "N.s/m", "N/m", "N.s/m")

#: Component names of the closed loop (SSP, cross-checks) and every connection in it as
#: (from component, variable, to component, variable).
PLANT, CONTROLLER = "plant", "controller"
CONNECTIONS = (
    *((PLANT, s, CONTROLLER, s) for s in STATE_SIGNALS),
    (CONTROLLER, "u", PLANT, "u"),
)

#: The default experiment of both FMUs [s]: the bump runs from 0.5 to 0.75 s and its
#: peaks are over well before 1.5 s; the step: docs/cosim.md (measured error, and why
#: not 1e-4 s).
DEFAULT_START_TIME = 0.0
DEFAULT_STOP_TIME = 1.5
DEFAULT_STEP = 5e-5


# -- start-value naming of a design (1-based, as in the paper) ---------------------------
def abscissa_name(kind: str, i: int) -> str:
    """``c[i]`` or ``d[i]`` (``kind`` 'c' or 'd', i from 1): where the transition from rule
    i to rule i + 1 starts or ends [m]."""
    return f"{kind}[{i}]"


def gain_name(i: int, j: int) -> str:
    """``K[i,j]``: the gain of rule i (from 1) on z_j (j from 1 to 4)."""
    return f"K[{i},{j}]"


def eta_name(i: int) -> str:
    """``eta[i]``: the normalised membership of rule i (from 1), a controller output."""
    return f"eta[{i}]"


def units() -> dict[str, str]:
    """The unit of every recorded signal by name (time included)."""
    out = {"time": "s"}
    for s in (*PLANT_OUTPUTS, *PLANT_INPUTS, *CONTROLLER_OUTPUTS):
        out.setdefault(s.name, s.unit)
    return out
