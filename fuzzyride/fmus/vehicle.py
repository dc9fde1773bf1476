"""The full car (SPEC §12): a rigid sprung body on four of the paper's corners, as plain
functions.

Conventions (body frame at the centre of gravity, ISO 8855 axes: x forward, y left,
z up; small angles):

- heave z [m] up; pitch theta [rad] positive NOSE UP (a right-hand rotation about -y,
  i.e. minus ISO 8855's pitch angle, so that SPEC §12's formulas hold as written); roll
  phi [rad] positive LEFT SIDE UP (ISO 8855's right-hand roll about x);
- corner i at (x_i, y_i): fl (+a, +tf/2), fr (+a, -tf/2), rl (-b, +tr/2), rr (-b, -tr/2);
  the body's height there z_i = z + x_i theta + y_i phi;
- body:   m z'' = sum f_i,   Iyy theta'' = sum x_i f_i,   Ixx phi'' = sum y_i f_i
  with f_i = -Ka z1_i - Ca z2_i + F_i - s_i (+ the anti-roll bar's b_i) the force of
  corner i on the body; wheel i: Mw x_w,i'' = -f_i + tire load (the quarter car's).

State x, a tuple of 18 floats (``STATE_NAMES``): the body's (z, z', theta, theta', phi,
phi') and per corner, in ``CORNERS`` order, (z3, z4, F): wheel displacement [m], wheel
velocity [m/s], actuator force [N]. The corner's travel z1_i = z_i - z3_i and its rate
z2_i are DERIVED (:func:`corner_states`), not states: 3 body and 4 wheel coordinates
are the car's 7 degrees of freedom, and four stored travels would be a second copy of
them. A controller of corner i is fed ``corner_states(x, vc)[i]`` = (z1, z2, z3, z4, F)
exactly as the quarter car's is fed its state.

The corner's physics is the quarter car's, called, not copied: per corner,
:func:`fuzzyride.fmus.quarter_car.derivatives` gives the wheel's acceleration (spring,
damper, actuator, stop, tire with its lift-off option) and the actuator's force rate; the
stiff-valve scheme (force_stiffness, implicit_force, _transient_moments) is applied per
corner. Inputs: the four valve inputs u_i and road inputs road_i, held over a step (an
FMI 2 co-simulation input is constant over doStep; our master sets it to the road's
value at the step's midpoint), plus a built-in (1 - cos) bump per corner evaluated at the
stage times (:func:`corner_bumps`: the rear wheels meet it a wheelbase later), as the
quarter car does with road_in and its bump.

Standard library only: this module runs inside the vehicle plant FMU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from . import quarter_car as qc
from .parameters import GRAVITY, PlantParameters, bump_road

#: The corners, in the order of every per-corner tuple of this module.
CORNERS = ("fl", "fr", "rl", "rr")
#: Names of the 18 states, in order.
STATE_NAMES = ("z", "z_dot", "theta", "theta_dot", "phi", "phi_dot") + tuple(
    f"{n}_{k}" for k in CORNERS for n in ("z3", "z4", "F"))
#: Index of the first of a corner's three states (z3, z4, F) in the state tuple.
CORNER_OFFSET = (6, 9, 12, 15)
_ZEROS = (0.0,) * len(STATE_NAMES)  # k of derivatives at x itself (_rates)
#: Each corner's outputs of :func:`measure`, named with the corner's suffix (z1_fl ...).
CORNER_OUTPUTS = ("z1", "z2", "z3", "z4", "F", "body_acc", "road", "stop_force",
                  "tire_force", "tire_load", "tire_deflection")
#: The body's outputs of :func:`measure`.
BODY_OUTPUTS = ("heave", "pitch", "roll", "heave_acc", "pitch_acc", "roll_acc", "seat_acc")
#: Every output of :func:`measure_vector`, in its order: corner by corner, then the body.
OUTPUT_NAMES = tuple(f"{n}_{k}" for k in CORNERS for n in CORNER_OUTPUTS) + BODY_OUTPUTS
#: One-track bump patterns of :func:`corner_bumps`: which corners meet the bump.
BUMP_PATTERNS = {
    "axle": (True, True, True, True),
    "left": (True, False, True, False),
    "right": (False, True, False, True),
    "diagonal": (True, False, False, True),  # front-left, then rear-right (twist)
}


@dataclass(frozen=True)
class VehicleParameters:
    """The sprung body, its geometry and the corner shared by its four wheels.

    Defaults: a front-engined passenger car whose corners are the paper's. Geometry and
    inertias are those of the full-vehicle model of Ikenaga, Lewis, Campos & Davis,
    "Active suspension control of ground vehicle based on a full-vehicle model", Proc.
    American Control Conference 2000, pp. 4019-4024 (sprung mass 1460 kg, Ixx 460 kg m^2,
    Iyy 2460 kg m^2, a 1.011 m, b 1.803 m, tracks 1.522 / 1.510 m) with the sprung mass set
    to 4 x 290 kg = 1160 kg (the paper's four quarter-car bodies: the total load of the
    corners the controllers were designed for) and the inertias scaled with it (same
    radii of gyration: 0.561 m in roll, 1.298 m in pitch). Seat: a driver's seat of a
    left-hand-drive car, 0.3 m behind the centre of gravity and 0.37 m left of it (our
    choice, not the source's). docs/vehicle.md.

    Attributes (units in brackets):
        mass: sprung (body) mass [kg]
        Ixx: roll moment of inertia about the centre of gravity [kg m^2]
        Iyy: pitch moment of inertia about the centre of gravity [kg m^2]
        a: centre of gravity to the front axle [m]
        b: centre of gravity to the rear axle [m]
        track_front, track_rear: distance between the left and right wheels [m]
        seat_x, seat_y: the seat point, where comfort is measured [m] (x forward, y left)
        anti_roll_front, anti_roll_rear: anti-roll bar stiffness per axle [N m/rad]
            (the bar's moment is -k (z1_left - z1_right) / track, applied as opposite
            vertical forces at the axle's two corners, on body and wheels)
        corner: the corner of every wheel (Mw, Ka, Ca, Kt, actuator, stop); its Mb is
            unused (each corner's static sprung load is the body's share, see
            :func:`corner_sprung_masses`)
    """

    mass: float = 1160.0
    Ixx: float = 460.0 * 1160.0 / 1460.0
    Iyy: float = 2460.0 * 1160.0 / 1460.0
    a: float = 1.011
    b: float = 1.803
    track_front: float = 1.522
    track_rear: float = 1.510
    seat_x: float = -0.3
    seat_y: float = 0.37
    anti_roll_front: float = 0.0
    anti_roll_rear: float = 0.0
    corner: PlantParameters = field(default_factory=PlantParameters)

    @property
    def wheelbase(self) -> float:
        """a + b [m]."""
        return self.a + self.b

    def positions(self) -> tuple[tuple[float, float], ...]:
        """(x_i, y_i) [m] of the four corners, in CORNERS order."""
        hf, hr = 0.5 * self.track_front, 0.5 * self.track_rear
        return ((self.a, hf), (self.a, -hf), (-self.b, hr), (-self.b, -hr))

    def replace(self, **changes) -> VehicleParameters:
        return replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        """The body's parameters by name (``VEHICLE_UNITS``; the corner's are
        ``self.corner.as_dict()``)."""
        return {name: getattr(self, name) for name in VEHICLE_UNITS}


VEHICLE_UNITS = {
    "mass": "kg", "Ixx": "kg.m2", "Iyy": "kg.m2", "a": "m", "b": "m", "track_front": "m",
    "track_rear": "m", "seat_x": "m", "seat_y": "m", "anti_roll_front": "N.m/rad",
    "anti_roll_rear": "N.m/rad",
}
#: The corner's parameters the car takes (PlantParameters' but Mb: a corner's sprung load
#: is its share of the body's mass, :func:`corner_sprung_masses`).
CORNER_PARAMETERS = tuple(f.name for f in fields(PlantParameters) if f.name != "Mb")
#: Body parameters that must be > 0, and those that must be >= 0.
POSITIVE_VEHICLE_PARAMETERS = ("mass", "Ixx", "Iyy", "a", "b", "track_front", "track_rear")
NONNEGATIVE_VEHICLE_PARAMETERS = ("anti_roll_front", "anti_roll_rear")


def vehicle_field_names() -> tuple[str, ...]:
    """Names of the body's scalar parameters (every field but ``corner``)."""
    return tuple(f.name for f in fields(VehicleParameters) if f.name != "corner")


def vehicle_parameter_refusal(name: str, value: float) -> str | None:
    """Why the car refuses ``value`` for its body parameter ``name`` (unknown name, not
    finite, <= 0 for a mass, inertia, distance or track, < 0 for an anti-roll bar), or
    None. The seat's place is checked with the others (:func:`vehicle_refusal`)."""
    if name not in VEHICLE_UNITS:
        return (f"unknown vehicle parameter {name!r} (known: "
                + ", ".join(VEHICLE_UNITS) + ")")
    unit = VEHICLE_UNITS[name]
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return f"{name} = {value!r} must be a number [{unit}]"
    if not math.isfinite(value):
        return f"{name} = {value!r} {unit} is not finite"
    if name in POSITIVE_VEHICLE_PARAMETERS and not value > 0.0:
        return f"{name} = {value!r} {unit} must be a finite number > 0"
    if name in NONNEGATIVE_VEHICLE_PARAMETERS and not value >= 0.0:
        return f"{name} = {value!r} {unit} must be a finite number >= 0"
    return None


def vehicle_refusal(values: dict) -> str | None:
    """Why a car with the body parameters ``values`` (name -> value; missing ones take
    their defaults) is refused, or None: the first refusal of
    :func:`vehicle_parameter_refusal`, then a seat outside the body's footprint (the
    trapezoid of the four wheel contact points: -b <= seat_x <= a, |seat_y| at most the
    half-track interpolated between the axles at seat_x)."""
    for name, value in values.items():
        reason = vehicle_parameter_refusal(name, value)
        if reason:
            return reason
    v = VehicleParameters().as_dict()
    v.update(values)
    x, y, a, b = v["seat_x"], v["seat_y"], v["a"], v["b"]
    if not -b <= x <= a:
        return (f"seat_x = {x!r} m is outside the body: it must lie between the rear "
                f"axle (-b = {-b!r} m) and the front axle (a = {a!r} m)")
    half = 0.5 * (v["track_rear"] + (x + b) / (a + b) * (v["track_front"] - v["track_rear"]))
    if abs(y) > half:
        return (f"seat_y = {y!r} m is outside the body: |seat_y| must be at most the "
                f"half-track {half!r} m at seat_x = {x!r} m")
    return None


def corner_sprung_masses(vp: VehicleParameters) -> tuple[float, ...]:
    """Each corner's share of the sprung mass at rest [kg] (centre of gravity on the
    centre line, equal springs left and right): m b / (2 (a + b)) at the front, m a /
    (2 (a + b)) at the rear. Sets each corner's static tire load (lift-off)."""
    front = 0.5 * vp.mass * vp.b / vp.wheelbase
    rear = 0.5 * vp.mass * vp.a / vp.wheelbase
    return (front, front, rear, rear)


class VehicleConstants:
    """Precomputed constants of the car, built once per initialisation: a
    :class:`~fuzzyride.fmus.quarter_car.PlantConstants` per corner (its Mb the corner's
    sprung share, which only sets the static tire load: the body side of the quarter
    car's equations is not used), the corners' positions and the body's inverse inertias."""

    __slots__ = ("corners", "x", "y", "inv_m", "inv_Iyy", "inv_Ixx", "arb", "passive",
                 "seat_x", "seat_y", "zmax", "has_bars", "geometry", "fast")

    def __init__(self, vp: VehicleParameters, passive: bool = False, lift_off: bool = False):
        shares = corner_sprung_masses(vp)
        self.corners = tuple(qc.PlantConstants(vp.corner.replace(Mb=s), passive, lift_off)
                             for s in shares)
        pos = vp.positions()
        self.x = tuple(p[0] for p in pos)
        self.y = tuple(p[1] for p in pos)
        # per corner (its PlantConstants, x_i, y_i), the loop of derivatives
        self.geometry = tuple(zip(self.corners, self.x, self.y))
        # per corner (PlantConstants, x_i, y_i, state offset, Ka, Ca, z1_max): _rates'
        self.fast = tuple((c, xi, yi, j, c.Ka, c.Ca, c.zmax)
                          for (c, xi, yi), j in zip(self.geometry, CORNER_OFFSET))
        self.inv_m = 1.0 / vp.mass
        self.inv_Iyy = 1.0 / vp.Iyy
        self.inv_Ixx = 1.0 / vp.Ixx
        # anti-roll bars: force on the left corner's body -k/t^2 (z1_l - z1_r), per axle
        self.arb = (vp.anti_roll_front / vp.track_front ** 2,
                    vp.anti_roll_rear / vp.track_rear ** 2)
        self.has_bars = bool(vp.anti_roll_front or vp.anti_roll_rear)
        self.passive = passive
        self.seat_x = vp.seat_x
        self.seat_y = vp.seat_y
        self.zmax = vp.corner.z1_max


def corner_bumps(amplitude: float, pattern: str, speed: float, vp: VehicleParameters,
                 start: float = 0.5, duration: float = 0.25) -> tuple[tuple[float, float,
                                                                               float], ...]:
    """The built-in bump of each corner, (amplitude [m], start [s], duration [s]) in
    CORNERS order: the corners of ``pattern`` (BUMP_PATTERNS: axle, left, right,
    diagonal) meet the paper's bump, the rear ones (a + b) / speed [s] later; the others
    get amplitude 0."""
    if pattern not in BUMP_PATTERNS:
        raise ValueError(f"unknown bump pattern {pattern!r} (known: "
                         + ", ".join(BUMP_PATTERNS) + ")")
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f"speed = {speed!r} m/s must be a finite number > 0")
    delay = vp.wheelbase / speed
    starts = (start, start, start + delay, start + delay)
    return tuple((amplitude if hit else 0.0, s, duration)
                 for hit, s in zip(BUMP_PATTERNS[pattern], starts))


def _roads_at(t: float, h: float, roads, bumps) -> tuple[tuple[float, ...], ...]:
    """Each corner's road [m] at the three RK4 stage times t, t + h/2, t + h: the held
    input plus the corner's bump (0 without a bump call when the whole step is off it,
    as quarter_car.rk4_step; one tuple for all three when no corner is on its bump)."""
    if all([a == 0.0 or t - t0 > T or (t + h) - t0 < 0.0 for a, t0, T in bumps]):
        r = tuple([extra + 0.0 for extra in roads])  # the usual case: off every bump
        return r, r, r
    r0, rm, r1 = [], [], []
    for extra, (a, t0, T) in zip(roads, bumps):
        if a == 0.0 or t - t0 > T or (t + h) - t0 < 0.0:
            r = extra + 0.0
            r0.append(r)
            rm.append(r)
            r1.append(r)
        else:
            r0.append(extra + bump_road(t, a, t0, T))
            rm.append(extra + bump_road(t + 0.5 * h, a, t0, T))
            r1.append(extra + bump_road(t + h, a, t0, T))
    return tuple(r0), tuple(rm), tuple(r1)


def corner_roads(t: float, roads, bumps) -> tuple[float, ...]:
    """Each corner's road displacement [m] at time t: input plus built-in bump."""
    return tuple([extra + (0.0 if a == 0.0 or t - t0 < 0.0 or t - t0 > T
                           else bump_road(t, a, t0, T))
                  for extra, (a, t0, T) in zip(roads, bumps)])


def _travels(x, vc: VehicleConstants):
    """Per corner (z1, z2): the body's height and its rate at the corner minus the
    wheel's."""
    z, zd, th, thd, ph, phd = x[0], x[1], x[2], x[3], x[4], x[5]
    out = []
    for i in range(4):
        j = CORNER_OFFSET[i]
        xi, yi = vc.x[i], vc.y[i]
        out.append((z + xi * th + yi * ph - x[j], zd + xi * thd + yi * phd - x[j + 1]))
    return out


def _bar_forces(tr, vc: VehicleConstants) -> tuple[float, float, float, float]:
    """The anti-roll bars' forces on the body at each corner [N] (the wheels get minus
    these): -k/t^2 (z1_l - z1_r) on the left corner, the opposite on the right."""
    kf, kr = vc.arb
    bf = -kf * (tr[0][0] - tr[1][0]) if kf else 0.0
    br = -kr * (tr[2][0] - tr[3][0]) if kr else 0.0
    return bf, -bf, br, -br


def corner_forces(x, vc: VehicleConstants, tr=None, bars=None
                  ) -> tuple[tuple[float, float], ...]:
    """Per corner (f_i, s_i): the force of the corner on the body [N] (spring, damper,
    actuator, stop and anti-roll bar) and the stop force s_i [N] alone (``tr``, ``bars``:
    the travels and bar forces if already known)."""
    if tr is None:
        tr = _travels(x, vc)
    if bars is None:
        bars = _bar_forces(tr, vc)
    out = []
    for i in range(4):
        c = vc.corners[i]
        z1, z2 = tr[i]
        s = qc.stop_force(z1, z2, c.zmax, c.ks, c.cs) if z1 > c.zmax or z1 < -c.zmax else 0.0
        out.append((-c.Ka * z1 - c.Ca * z2 + x[CORNER_OFFSET[i] + 2] - s + bars[i], s))
    return tuple(out)


def derivatives(x, us, roads, vc: VehicleConstants) -> list[float]:
    """Time derivatives of the 18 states for the valve inputs ``us`` and the corners'
    roads ``roads`` [m] (one value each, at this instant)."""
    if vc.has_bars:
        return _derivatives_with_bars(x, us, roads, vc)
    return _rates(x, _ZEROS, 0.0, us, roads, vc)


def _rates(x, k, hk: float, us, roads, vc: VehicleConstants) -> list[float]:
    """:func:`derivatives` (no bars) at x + hk k, as :func:`_stage` builds it, unbuilt."""
    z, zd, th = x[0] + hk * k[0], x[1] + hk * k[1], x[2] + hk * k[2]
    thd, ph, phd = x[3] + hk * k[3], x[4] + hk * k[4], x[5] + hk * k[5]
    out = [zd, 0.0, thd, 0.0, phd, 0.0]
    fz = mth = mph = 0.0
    corner = qc.derivatives
    for (c, xi, yi, j, Ka, Ca, zmax), u, r in zip(vc.fast, us, roads):
        z3, z4, F = x[j] + hk * k[j], x[j + 1] + hk * k[j + 1], x[j + 2] + hk * k[j + 2]
        z1 = z + xi * th + yi * ph - z3
        z2 = zd + xi * thd + yi * phd - z4
        s = qc.stop_force(z1, z2, zmax, c.ks, c.cs) if z1 > zmax or z1 < -zmax else 0.0
        f = -Ka * z1 - Ca * z2 + F - s  # the corner's force on the body
        fz += f
        mth += xi * f
        mph += yi * f
        d = corner(z1, z2, z3, z4, F, u, r, c)  # the corner's wheel and actuator
        out += (z4, d[3], d[4])
    out[1] = fz * vc.inv_m
    out[3] = mth * vc.inv_Iyy
    out[5] = mph * vc.inv_Ixx
    return out


def _derivatives_with_bars(x, us, roads, vc: VehicleConstants) -> list[float]:
    """:func:`derivatives` with anti-roll bars: their forces act on the body and, opposite,
    on the wheels."""
    tr = _travels(x, vc)
    bars = _bar_forces(tr, vc)
    fz = mth = mph = 0.0
    wheels = []
    for i, (f, _) in enumerate(corner_forces(x, vc, tr, bars)):
        fz += f
        mth += vc.x[i] * f
        mph += vc.y[i] * f
        c, j = vc.corners[i], CORNER_OFFSET[i]
        d = qc.derivatives(tr[i][0], tr[i][1], x[j], x[j + 1], x[j + 2], us[i], roads[i], c)
        wheels.extend((x[j + 1], d[3] - bars[i] * c.inv_Mw, d[4]))
    return [x[1], fz * vc.inv_m, x[3], mth * vc.inv_Iyy, x[5], mph * vc.inv_Ixx] + wheels


def _stage(x, k, h: float, stage_forces, which: int) -> list[float]:
    """The state x + h k at which RK4 evaluates a stage, with the given corners' force
    replaced by their stage force ``which`` (0: midpoint, 1: end)."""
    xs = [a + h * d for a, d in zip(x, k)]
    if stage_forces is not None:
        for i, sf in enumerate(stage_forces):
            if sf is not None:
                xs[CORNER_OFFSET[i] + 2] = sf[which]
    return xs


def _rk4(x, h, us, stage_roads, vc, k1=None, stage_forces=None):
    """One classical RK4 step of length h [s]; ``stage_forces``: per corner None or (Fm,
    Fe), that corner's actuator force at the midpoint stages and the end stage instead of
    RK4's own (as quarter_car.rk4_step). Returns (the new state, k1)."""
    r0, rm, r1 = stage_roads
    if k1 is None:
        k1 = derivatives(x, us, r0, vc)
    h2 = 0.5 * h
    if stage_forces is None and not vc.has_bars:  # the usual case: no state built
        k2 = _rates(x, k1, h2, us, rm, vc)
        k3 = _rates(x, k2, h2, us, rm, vc)
        k4 = _rates(x, k3, h, us, r1, vc)
    else:
        k2 = derivatives(_stage(x, k1, h2, stage_forces, 0), us, rm, vc)
        k3 = derivatives(_stage(x, k2, h2, stage_forces, 0), us, rm, vc)
        k4 = derivatives(_stage(x, k3, h, stage_forces, 1), us, r1, vc)
    h6 = h / 6.0
    y = tuple([a + h6 * (p + 2.0 * q + 2.0 * r + s)
               for a, p, q, r, s in zip(x, k1, k2, k3, k4)])
    return y, k1


def _stiff(F: float, u: float, h: float, c) -> bool:
    """True if the actuator force is stiff over a step h at force F (h times
    quarter_car.force_stiffness beyond quarter_car.STIFF_LIMIT)."""
    return h * qc.force_stiffness(F, u, c) > qc.STIFF_LIMIT


def _soft_band(u: float, h: float, c) -> float:
    """A band [N] about F_supply outside which the force is surely not stiff over h
    (:func:`_stiff` False; quarter_car.step's test, widened against rounding)."""
    room = qc.STIFF_LIMIT - c.beta * h
    if not room > 0.0:
        return math.inf
    k = c.stiff_rate * (u if u > 0.0 else -u) * h / room
    return k * k * c.A_p * (1.0 + 1e-6) + 1e-9


def _surely_holds(x, y, i: int, u: float, band, vc: VehicleConstants) -> bool:
    """True if corner i's RK4 step surely passes :func:`_rk4_fails` (end force outside
    ``band``, None: unknown, on the start's side of F_supply); False: unsure."""
    if band is None:
        return False
    j, fs = CORNER_OFFSET[i] + 2, vc.corners[i].F_supply
    d0 = (x[j] if u > 0.0 else -x[j]) - fs
    d1 = (y[j] if u > 0.0 else -y[j]) - fs
    return (d1 > band or d1 < -band) and (d0 > 0.0) == (d1 > 0.0)


def _rk4_fails(F0: float, F1: float, u: float, h: float, c) -> bool:
    """quarter_car.step's end test of an RK4 step of one corner not stiff at its start:
    stiff at its end, or the force carried across the valve's supply limit."""
    if _stiff(F1, u, h, c):
        return True
    sigma = 1.0 if u > 0.0 else -1.0
    return (c.F_supply - sigma * F0) * (c.F_supply - sigma * F1) <= 0.0


def stiff_step(x, t, h, us, roads, bumps, vc: VehicleConstants, stiff, stage_roads=None,
               k1=None):
    """One step of length h [s] with the actuator force of the corners ``stiff`` (indices)
    stiff: their F by backward Euler and the mechanics by RK4 with those corners' stage
    forces, as quarter_car.stiff_step does for the one corner (the travel rate at the
    step's midpoint predicted by Euler, the stage forces from the force's path)."""
    if stage_roads is None:
        stage_roads = _roads_at(t, h, roads, bumps)
    if k1 is None:
        k1 = derivatives(x, us, stage_roads[0], vc)
    stage_forces = [None, None, None, None]
    implicit = {}
    for i in stiff:
        c = vc.corners[i]
        j = CORNER_OFFSET[i]
        F, u = x[j + 2], us[i]
        z2 = x[1] + vc.x[i] * x[3] + vc.y[i] * x[5] - x[j + 1]
        z2_rate = k1[1] + vc.x[i] * k1[3] + vc.y[i] * k1[5] - k1[j + 1]
        F1 = qc.implicit_force(F, z2 + 0.5 * h * z2_rate, u, h, c)
        I0, I1 = qc._transient_moments(h * (qc.force_stiffness(F, u, c) - c.beta))
        fm = 0.5 * (6.0 * I1 - 1.0)
        fe = 6.0 * I0 - 1.0 - 4.0 * fm
        stage_forces[i] = (F1 + (F - F1) * fm, F1 + (F - F1) * fe)
        implicit[i] = F1
    y, _ = _rk4(x, h, us, stage_roads, vc, k1, stage_forces)
    y = list(y)
    for i, F1 in implicit.items():
        y[CORNER_OFFSET[i] + 2] = F1
    return tuple(y)


def step(x, t: float, h: float, us, roads, bumps, vc: VehicleConstants) -> tuple:
    """One step of length h [s] from time t [s] with the valve inputs ``us`` and road
    inputs ``roads`` [m] held and the built-in bumps ``bumps`` (per corner (amplitude,
    start, duration)) at the stage times: RK4 unless a corner's actuator force is stiff
    over it (quarter_car.step's test, per corner), then :func:`stiff_step` for those
    corners (repeated with more corners if another one's force turns out stiff)."""
    stage_roads = _roads_at(t, h, roads, bumps)
    if vc.passive:
        return _rk4(x, h, us, stage_roads, vc)[0]
    active, stiff, soft = [], [], {}
    for i, j, c, u in zip(range(4), CORNER_OFFSET, vc.corners, us):
        if u != 0.0:  # u = 0: the force's stiffness is beta, never stiff
            band = _soft_band(u, h, c)
            if abs((x[j + 2] if u > 0.0 else -x[j + 2]) - c.F_supply) > band:
                soft[i] = band  # surely not stiff: _stiff's test spared
                active.append(i)
            else:
                (stiff if _stiff(x[j + 2], u, h, c) else active).append(i)
    k1 = None
    if not stiff:
        y, k1 = _rk4(x, h, us, stage_roads, vc)
        stiff = [i for i in active if not _surely_holds(x, y, i, us[i], soft.get(i), vc)
                 and _rk4_fails(x[CORNER_OFFSET[i] + 2], y[CORNER_OFFSET[i] + 2], us[i], h,
                                vc.corners[i])]
        if not stiff:
            return y
    while True:
        y = stiff_step(x, t, h, us, roads, bumps, vc, stiff, stage_roads, k1)
        more = [i for i in active if i not in stiff and _rk4_fails(
            x[CORNER_OFFSET[i] + 2], y[CORNER_OFFSET[i] + 2], us[i], h, vc.corners[i])]
        if not more:
            return y
        stiff = stiff + more


def integrate(x, t: float, h: float, us, roads, bumps, vc: VehicleConstants,
              max_substep: float = qc.MAX_SUBSTEP) -> tuple:
    """Advance the state over a communication step h [s] in equal substeps no longer than
    ``max_substep`` [s] (quarter_car.substeps), each taken by :func:`step`."""
    n = qc.substeps(h, max_substep)
    dt = h / n
    for i in range(n):
        x = step(x, t + i * dt, dt, us, roads, bumps, vc)
    return x


def rest_state() -> tuple:
    """The static equilibrium: every state 0."""
    return (0.0,) * len(STATE_NAMES)


def corner_states(x, vc: VehicleConstants) -> tuple[tuple[float, float, float, float,
                                                            float], ...]:
    """Per corner the quarter car's state (z1, z2, z3, z4, F): travel [m], travel rate
    [m/s], wheel displacement [m], wheel velocity [m/s], actuator force [N] - what that
    corner's controller is fed."""
    tr = _travels(x, vc)
    return tuple((tr[i][0], tr[i][1], x[j], x[j + 1], x[j + 2])
                 for i, j in enumerate(CORNER_OFFSET))


def stop_engaged(x, vc: VehicleConstants) -> tuple[bool, ...]:
    """Per corner: is the travel beyond the rattle-space limit (the stop compressed)?"""
    z, th, ph, zmax = x[0], x[2], x[4], vc.zmax
    return tuple([abs(z + xi * th + yi * ph - x[j]) > zmax
                  for xi, yi, j in zip(vc.x, vc.y, CORNER_OFFSET)])


def body_accelerations(x, vc: VehicleConstants, forces=None) -> tuple[float, float, float]:
    """(z'' [m/s^2], theta'' [rad/s^2], phi'' [rad/s^2]) of the body (they depend on the
    state only; ``forces``: :func:`corner_forces` if already known)."""
    fz = mth = mph = 0.0
    for i, (f, _) in enumerate(corner_forces(x, vc) if forces is None else forces):
        fz += f
        mth += vc.x[i] * f
        mph += vc.y[i] * f
    return fz * vc.inv_m, mth * vc.inv_Iyy, mph * vc.inv_Ixx


def point_acceleration(acc: tuple[float, float, float], px: float, py: float) -> float:
    """Vertical acceleration [m/s^2] of the body point (px, py) [m]: z'' + px theta'' +
    py phi''."""
    return acc[0] + px * acc[1] + py * acc[2]


def seat_acceleration(x, vc: VehicleConstants) -> float:
    """Vertical acceleration of the seat point [m/s^2]: z'' + x_s theta'' + y_s phi''."""
    return point_acceleration(body_accelerations(x, vc), vc.seat_x, vc.seat_y)


def tire_forces(x, road_now, vc: VehicleConstants) -> tuple[float, ...]:
    """Per corner the dynamic tire load [N] (quarter_car.tire_force, lift-off included)
    for the corners' roads ``road_now`` [m] at this instant."""
    return tuple(qc.tire_force(x[j], r, c)
                 for j, r, c in zip(CORNER_OFFSET, road_now, vc.corners))


def measure_vector(x, road_now, vc: VehicleConstants) -> list[float]:
    """Every output for the corners' roads ``road_now`` [m] at this instant, in
    ``OUTPUT_NAMES`` order (what :func:`measure` names; a slave keeps them in a list)."""
    tr = _travels(x, vc)
    forces = corner_forces(x, vc, tr)
    acc = body_accelerations(x, vc, forces)
    out = []
    for i, j in enumerate(CORNER_OFFSET):
        c, r = vc.corners[i], road_now[i]
        ft = qc.tire_force(x[j], r, c)
        out += (tr[i][0], tr[i][1], x[j], x[j + 1], x[j + 2],
                point_acceleration(acc, vc.x[i], vc.y[i]), r, forces[i][1], ft,
                c.static_load + ft, x[j] - r)
    out += (x[0], x[2], x[4], acc[0], acc[1], acc[2],
            point_acceleration(acc, vc.seat_x, vc.seat_y))
    return out


def measure(x, t: float, roads, bumps, vc: VehicleConstants) -> dict[str, float]:
    """Every output at time t [s], by name: per corner (suffix _fl ... _rr) z1, z2, z3,
    z4, F, body_acc (the body's vertical acceleration at the corner), road, stop_force,
    tire_force (dynamic), tire_load (total, >= 0 with lift-off), tire_deflection (z3 - r);
    for the body heave, pitch, roll (z [m], theta [rad] nose up, phi [rad] left up),
    heave_acc, pitch_acc, roll_acc and seat_acc."""
    return dict(zip(OUTPUT_NAMES, measure_vector(x, corner_roads(t, roads, bumps), vc)))


def static_tire_loads(vp: VehicleParameters) -> tuple[float, ...]:
    """Each corner's static tire load [N]: (sprung share + Mw) g."""
    return tuple((s + vp.corner.Mw) * GRAVITY for s in corner_sprung_masses(vp))


def check_state(x) -> bool:
    """True if all states are finite."""
    return all(math.isfinite(v) for v in x)
