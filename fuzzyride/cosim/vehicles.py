"""A vehicle is corners on a body. The quarter car is the one-corner vehicle with no body
(its corner's signals unsuffixed: z1, body_acc, ...); the full car has four corners (fl,
fr, rl, rr: z1_fl ...) on a body that heaves, pitches and rolls, met by a bump pattern at
a speed. Everything a run needs to know about which vehicle it runs is here, once: its
plant FMU and wiring, its start values, its corners' signal suffixes, its bump.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fuzzyride.checks import check_positive
from fuzzyride.fmus import interface
from fuzzyride.fmus.build import FMUPaths
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.fmus.vehicle import (
    BUMP_PATTERNS,
    CORNERS,
    VEHICLE_UNITS,
    VehicleParameters,
    vehicle_refusal,
)

from .master import EarlyStop
from .plants import plant_changes, plant_value, plant_variant, setting_value
from .wiring import QUARTER_CAR, VEHICLE, Wiring

#: The car's default forward speed [m/s] on a bump: 20 m/s = 72 km/h, the rear wheels
#: meet the bump (a + b)/V = 0.14 s after the front ones (default car).
DEFAULT_SPEED = 20.0


def vehicle_values(vehicle: VehicleParameters, plant: PlantParameters) -> dict:
    """The vehicle plant's start values of ``vehicle`` and the corner ``plant`` (Mb, the
    quarter car's body, is not a corner parameter of the car: the body is ``mass``)."""
    values = vehicle.as_dict()
    values.update({k: v for k, v in plant.as_dict().items() if k != "Mb"})
    return values


def body_changes(body: VehicleParameters) -> dict[str, float]:
    """The body parameters of ``body`` that differ from the default car's, by name (the
    body's counterpart of plants.plant_changes)."""
    nominal = VehicleParameters().as_dict()
    return {k: v for k, v in body.as_dict().items() if v != nominal[k]}


def check_vehicle(vehicle: VehicleParameters) -> VehicleParameters:
    """``vehicle`` if every value is one the plant takes, else ValueError (one line)."""
    reason = vehicle_refusal(vehicle.as_dict())
    if reason:
        raise ValueError(f"vehicle: {reason}")
    return vehicle


def check_pattern(pattern: str) -> str:
    if pattern not in BUMP_PATTERNS:
        raise ValueError(f"bump pattern {pattern!r} must be one of {', '.join(BUMP_PATTERNS)}")
    return pattern


@dataclass(frozen=True)
class Vehicle:
    """The corner of every wheel (``corner``) on the car's ``body`` at ``speed`` [m/s], or
    the quarter car (``body`` None: one corner, its own body mass Mb, no speed)."""

    corner: PlantParameters = field(default_factory=PlantParameters)
    body: VehicleParameters | None = None
    speed: float = DEFAULT_SPEED

    @classmethod
    def quarter(cls, plant: PlantParameters | None = None) -> Vehicle:
        return cls(corner=plant or PlantParameters())

    @classmethod
    def car(cls, body: VehicleParameters | None = None, plant: PlantParameters | None = None,
            speed: float = DEFAULT_SPEED) -> Vehicle:
        """The full car: ``body`` (default the car of docs/vehicle.md) with ``plant`` (default
        the body's corner) at every wheel; ValueError for a quarter car's body mass Mb
        (the car's sprung mass is the body's), a body the plant refuses or a speed that is
        not a finite number > 0."""
        body = body or VehicleParameters()
        plant = plant or body.corner
        if plant.Mb != PlantParameters().Mb:
            raise ValueError(f"plant Mb = {plant.Mb!r} kg: the car has no Mb; its sprung "
                             "mass is the vehicle's mass (each corner carries its share)")
        speed = check_positive("speed", speed, "m/s")
        return cls(corner=plant, body=check_vehicle(body.replace(corner=plant)), speed=speed)

    @property
    def is_car(self) -> bool:
        return self.body is not None

    @property
    def corners(self) -> tuple[str, ...]:
        """The corners' names: ("",) for the quarter car, CORNERS for the car."""
        return CORNERS if self.is_car else ("",)

    @staticmethod
    def suffix(corner: str) -> str:
        """The suffix of ``corner``'s signals: "" (the quarter car), "_fl" ..."""
        return f"_{corner}" if corner else ""

    @property
    def wiring(self) -> Wiring:
        return VEHICLE if self.is_car else QUARTER_CAR

    def plant_fmu(self, fmus: FMUPaths):
        """The plant FMU of this vehicle among ``fmus``."""
        return fmus.vehicle if self.is_car else fmus.plant

    def plant_values(self, passive: bool) -> dict:
        """The plant's start values: the quarter car's changes from the nominal corner, the
        car's every body and corner value and its speed; ``passive`` last."""
        if self.is_car:
            values = vehicle_values(self.body, self.corner)
            values.update(passive=passive, speed=self.speed)
            return values
        return dict(plant_changes(self.corner), passive=passive)

    def bump_values(self, pattern: str | None) -> dict:
        """The start values of the bump ``pattern`` (the car's; None: axle), {} for the
        quarter car, which has no pattern (ValueError if one is given)."""
        if not self.is_car:
            if pattern is not None:
                raise ValueError(f"bump pattern {pattern!r}: the quarter car has one wheel "
                                 "(patterns are the car's)")
            return {}
        return {"bump_pattern": interface.BUMP_PATTERN_CODES[check_pattern(pattern or "axle")]}

    def early_stop(self, bump_end: float) -> EarlyStop:
        """The early stop of a bump run (master.EarlyStop) on this vehicle: from the end of
        the bump (``bump_end`` [s]; on the car its rear wheels', a wheelbase later at its
        speed) on, once travel, body acceleration and force of every corner have died
        out."""
        if not self.is_car:
            return EarlyStop(after=bump_end)
        return EarlyStop(after=bump_end + self.body.wheelbase / self.speed,
                         signals=tuple(f"{s}{self.suffix(k)}" for k in self.corners
                                       for s in EarlyStop.signals))

    def with_changes(self, changes: dict[str, float]) -> Vehicle:
        """This vehicle with ``changes`` (name -> value, SI units): the quarter car's
        corner parameters; on the car its body's (mass, Ixx, Iyy, a, b, ...) and its
        corners' (every corner alike; not Mb: the car's sprung mass is ``mass``).
        ValueError (one line) for an unknown name or a value the plant would refuse."""
        if not self.is_car:
            return Vehicle.quarter(self.corner.replace(**_corner_changes(changes)))
        body = {k: v for k, v in changes.items() if k in VEHICLE_UNITS}
        corner = {k: v for k, v in changes.items() if k not in VEHICLE_UNITS}
        if "Mb" in corner:
            raise ValueError("Mb: the car has no Mb; its sprung mass is the body's mass "
                             "(each corner carries its share)")
        plant = self.corner.replace(**_corner_changes(corner, also=tuple(VEHICLE_UNITS)))
        return Vehicle.car(self.body.replace(**body, corner=plant), plant, self.speed)

    def value(self, name: str, text: str) -> float:
        """A parameter's value from text: in its SI unit, or ``+P%`` / ``-P%`` of this
        vehicle's value (the car's body parameters too); ValueError (one line)."""
        if self.is_car and name in VEHICLE_UNITS:
            return setting_value(name, text, getattr(self.body, name), "vehicle setting")
        if not self.is_car and name in VEHICLE_UNITS:
            raise ValueError(f"{name} is the car's body: add --vehicle full")
        if self.is_car and name == "Mb":
            raise ValueError("Mb: the car has no Mb; its sprung mass is the body's mass "
                             "(each corner carries its share)")
        return plant_value(name, text)

    def controller_values(self, front, rear=None):
        """The controllers' start values: the quarter car's one dict, the car's per corner
        (``rear`` on the rear axle, default ``front``); None without a design."""
        if front is None:
            return None
        values = front.controller_start_values()
        if not self.is_car:
            return values
        back = (rear or front).controller_start_values()
        return [values if k.startswith("f") else back for k in CORNERS]


def _corner_changes(changes: dict[str, float], also: tuple[str, ...] = ()) -> dict:
    """``changes`` checked as corner (plant) parameters (plants.plant_variant's check;
    ``also``: more names the caller takes, said in the error)."""
    try:
        plant_variant(changes)
    except ValueError as exc:
        if also and "is not one of" in str(exc):
            raise ValueError(f"{exc}, or of the car's body: {', '.join(also)}") from None
        raise
    return dict(changes)
