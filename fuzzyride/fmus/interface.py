"""Each FMU's interface, once: variable names, units and descriptions of the signals, the
start-value naming of a design, the connections of the closed loop, the default experiment.

The slaves register their variables from these tables; the master, the SSP writer, the
reference results and the design's start values read the same tables. Standard library
only: copied into the FMUs' resources with the other shared modules.
"""

from __future__ import annotations

from dataclasses import dataclass

from .vehicle import BUMP_PATTERNS, CORNER_OUTPUTS, CORNERS

PLANT_MODEL = "QuarterCarPlant"
CONTROLLER_MODEL = "SuspensionController"
VEHICLE_PLANT_MODEL = "VehiclePlant"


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
    Signal("tire_deflection", "m", "Wheel height above the road z3 - r, from the static "
           "deflection (the tire's extension; -tire_force / Kt while on the ground): the "
           "third state of the road-velocity designs"),
    Signal("stop_step_limit", "s", "Half the time the travel needs at its present rate to "
           "reach the bump stop (or to leave it): a step hint so that a master with step "
           "control meets the contact at a communication point (1 s when not approaching)"),
)
#: The plant's Real inputs.
PLANT_INPUTS = (
    Signal("u", "1", "Servo-valve input"),
    Signal("road_in", "m", "Road displacement added to the built-in bump"),
)
#: What the controller's input z3 is wired to, by its parameter ``z3_source``: 0 the
#: wheel's displacement z3 = x_w (the paper's designs), 1 the tire deflection z3 - r (the
#: road-velocity designs, SPEC §13). The controller's law is the same; the master, the
#: exports and the SSP connect that plant output to its z3.
Z3_SOURCES = ("z3", "tire_deflection")


def z3_source_refusal(source) -> str | None:
    """Why ``source`` is not a z3_source (an index of Z3_SOURCES), or None."""
    if source in range(len(Z3_SOURCES)):
        return None
    return (f"z3_source = {source!r} must be one of {list(range(len(Z3_SOURCES)))} "
            f"({', '.join(Z3_SOURCES)})")


def z3_signal(source, suffix: str = "") -> str:
    """The plant output a controller of ``z3_source`` = ``source`` reads as its z3, with
    its corner's ``suffix`` ("_fl" ...; "" on the quarter car); ValueError for a source
    that is not one."""
    reason = z3_source_refusal(source)
    if reason:
        raise ValueError(reason)
    return Z3_SOURCES[int(source)] + suffix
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
#: Descriptions of the corner's parameters (fuzzyride.fmus.parameters.PlantParameters), as
#: both plant FMUs declare them.
PLANT_PARAMETER_DESCRIPTIONS = {
    "Mb": "Body (sprung) mass",
    "Mw": "Wheel (unsprung) mass",
    "Ka": "Suspension spring stiffness",
    "Ca": "Suspension damper coefficient",
    "Kt": "Tyre stiffness",
    "z1_max": "Rattle-space limit on |z1| (bump stop engages beyond it)",
    "alpha": "Actuator coefficient alpha",
    "beta": "Actuator leakage coefficient beta",
    "gamma": "Servo-valve coefficient gamma",
    "Ps": "Supply pressure",
    "A_p": "Piston area (the paper's L)",
    "stop_stiffness": "Bump-stop stiffness beyond |z1| = z1_max",
    "stop_damping": "Bump-stop damping while compressed",
}

# -- the vehicle plant (the full car, docs/vehicle.md) -----------------------------------
#: Descriptions of the car's body parameters (fuzzyride.fmus.vehicle.VehicleParameters).
VEHICLE_PARAMETER_DESCRIPTIONS = {
    "mass": "Sprung (body) mass",
    "Ixx": "Roll moment of inertia of the body about its centre of gravity",
    "Iyy": "Pitch moment of inertia of the body about its centre of gravity",
    "a": "Distance from the centre of gravity forward to the front axle",
    "b": "Distance from the centre of gravity back to the rear axle",
    "track_front": "Front track: distance between the front wheels",
    "track_rear": "Rear track: distance between the rear wheels",
    "seat_x": "Seat point (where comfort is measured), forward of the centre of gravity",
    "seat_y": "Seat point, left of the centre of gravity",
    "anti_roll_front": "Front anti-roll bar stiffness (0: none)",
    "anti_roll_rear": "Rear anti-roll bar stiffness (0: none)",
}
#: CORNERS (fl, fr, rl, rr: fuzzyride.fmus.vehicle, the order of every per-corner tuple)
#: spelled out.
CORNER_NAMES = {"fl": "front left", "fr": "front right", "rl": "rear left",
                "rr": "rear right"}


def corner_signal(name: str, corner: str) -> str:
    """The vehicle plant's variable ``name`` of ``corner``: ``z1_fl``, ``u_rr``, ..."""
    return f"{name}_{corner}"


#: The built-in bump's patterns (vehicle.BUMP_PATTERNS) by the code of the Integer
#: parameter ``bump_pattern``: 0 axle, 1 left, 2 right, 3 diagonal.
BUMP_PATTERN_CODES = {name: code for code, name in enumerate(BUMP_PATTERNS)}

_CORNER_SIGNALS = {s.name: s for s in PLANT_OUTPUTS}
_CORNER_SIGNALS["body_acc"] = Signal("body_acc", "m/s2", "Vertical acceleration of the "
                                     "body at the corner's point")
_CORNER_SIGNALS["tire_load"] = Signal(
    "tire_load", "N", "Total tire load on the ground: static (the corner's share of the "
    "body + Mw) g plus tire_force (<= 0: the wheel would leave the ground, or has with "
    "tire_lift_off)")
#: name: (unit, description), in vehicle.BODY_OUTPUTS order
_BODY_SIGNALS = {name: Signal(name, *what) for name, what in {
    "heave": ("m", "Heave z of the body's centre of gravity (up)"),
    "pitch": ("rad", "Pitch angle theta of the body, positive nose up"),
    "roll": ("rad", "Roll angle phi of the body, positive left side up"),
    "heave_acc": ("m/s2", "Heave acceleration z''"),
    "pitch_acc": ("rad/s2", "Pitch acceleration theta''"),
    "roll_acc": ("rad/s2", "Roll acceleration phi''"),
    "seat_acc": ("m/s2", "Vertical acceleration of the body at the seat point (seat_x, "
                 "seat_y)"),
}.items()}


def _of_corner(s: Signal, corner: str) -> Signal:
    return Signal(corner_signal(s.name, corner), s.unit,
                  f"{s.description} ({CORNER_NAMES[corner]})")


#: The vehicle plant's Real outputs, in the order the slave keeps them: corner by corner
#: (vehicle.OUTPUT_NAMES; z1_k..F_k are what corner k's controller takes as z1..F), the
#: body, then stop_step_limit (the smallest of the corners' hints, as the quarter car's).
VEHICLE_OUTPUTS = (
    *(_of_corner(_CORNER_SIGNALS[n], k) for k in CORNERS for n in CORNER_OUTPUTS),
    *_BODY_SIGNALS.values(),
    Signal("stop_step_limit", "s", "The smallest over the corners of half the time a "
           "corner's travel needs at its present rate to reach its bump stop (or to leave "
           "it): a step hint as the quarter car's (1 s when none is approaching)"),
)
#: The vehicle plant's Real inputs: per corner the valve input u_k and the road input
#: road_in_k (added to the corner's built-in bump; the output road_k is their sum).
VEHICLE_INPUTS = (
    *(Signal(corner_signal("u", k), "1", f"Servo-valve input ({CORNER_NAMES[k]})")
      for k in CORNERS),
    *(Signal(corner_signal("road_in", k), "m", "Road displacement added to the built-in "
             f"bump ({CORNER_NAMES[k]})") for k in CORNERS),
)


#: Direct feedthrough (ModelStructure): the inputs each output depends on within one
#: communication point; an output not listed depends on the state only. The plant has
#: none but ``road`` (road_in plus the built-in bump) and the tire loads; the controller
#: computes from its inputs at once (sampled law, no delay), except z_c, its state.
OUTPUT_DEPENDENCIES = {
    PLANT_MODEL: {"road": ("road_in",), "tire_force": ("road_in",),
                  "tire_load": ("road_in",), "tire_deflection": ("road_in",)},
    CONTROLLER_MODEL: {
        "u": STATE_SIGNALS,
        "F_cmd": STATE_SIGNALS[:4],
        "dF_cmd": STATE_SIGNALS[:4],
        "h": ("z1",),
        "step_limit": STATE_SIGNALS,
        "eta": ("z1",),  # every eta[i]: memberships of h
    },
    # the vehicle plant as the quarter car, per corner
    VEHICLE_PLANT_MODEL: {corner_signal(out, k): (corner_signal("road_in", k),)
                          for k in CORNERS
                          for out in ("road", "tire_force", "tire_load", "tire_deflection")},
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


def controller_component(corner: str) -> str:
    """The component name of ``corner``'s controller in the full car: ``controller_fl``."""
    return f"{CONTROLLER}_{corner}"


def corner_connections(corner: str, plant: str = PLANT,
                       controller: str | None = None) -> tuple[tuple[str, str, str, str], ...]:
    """The connections between the vehicle plant and ``corner``'s controller instance, as
    (from component, variable, to component, variable): z1_k..F_k to the controller's
    z1..F, then its u to u_k. ``controller`` defaults to :func:`controller_component`.
    A master takes the variable pairs: ``[(a, b) for _, a, _, b in corner_connections(k)]``."""
    ctrl = controller or controller_component(corner)
    return (*((plant, corner_signal(s, corner), ctrl, s) for s in STATE_SIGNALS),
            (ctrl, "u", plant, corner_signal("u", corner)))


#: The full car's: the vehicle plant and one controller per corner (controller_fl ...).
VEHICLE_CONNECTIONS = tuple(c for k in CORNERS for c in corner_connections(k))


def reading_z3(connections, sources: dict) -> tuple[tuple[str, str, str, str], ...]:
    """``connections`` with the input z3 of each controller component named in
    ``sources`` taken from the plant output ``Z3_SOURCES[sources[component]]`` of its
    corner (1: ``tire_deflection`` / ``tire_deflection_fl``, ... for ``z3`` / ``z3_fl``);
    ValueError for a source that is not one."""
    def source(comp: str, var: str) -> str:
        try:
            return z3_signal(sources[comp], var[len("z3"):])
        except ValueError as exc:
            raise ValueError(f"{comp}: {exc}") from None

    for comp in sources:  # every source checked, connected or not
        source(comp, "z3")
    return tuple((a, source(b, va) if vb == "z3" and b in sources else va, b, vb)
                 for a, va, b, vb in connections)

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
    for s in (*PLANT_OUTPUTS, *PLANT_INPUTS, *CONTROLLER_OUTPUTS, *VEHICLE_OUTPUTS,
              *VEHICLE_INPUTS):
        out.setdefault(s.name, s.unit)
    return out
