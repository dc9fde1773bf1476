"""Named scenarios a candidate is simulated on: bumps and rides, each on a plant variant.

A scenario's name is its whole definition, so evaluations, checkpoints and metrics files
key their results by it:

* ``bump:A`` - the bump of amplitude A [m] on the nominal car (the paper's scenarios);
* ``ride:CLASS,SPEED,LENGTH,SEED`` - an ISO 8608 random road of class CLASS (A-H) at
  SPEED [m/s] over LENGTH [m] with road seed SEED (``fuzzyride ride``'s road);
* either with ``@NAME=VALUE[,NAME=VALUE...]``: on the nominal car with those plant
  parameters changed (SI units; :func:`fuzzyride.cosim.plants.plant_variant`), e.g.
  ``bump:0.11@Mb=350.0``.

Numbers are written as Python's repr, so a name gives back the exact floats.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from fuzzyride.cosim.plants import plant_variant
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.fmus.vehicle import VEHICLE_UNITS, vehicle_parameter_refusal

#: A plant variant: (name, value) pairs in name order; () is the nominal car.
Variant = tuple[tuple[str, float], ...]
ROAD_CLASSES = "ABCDEFGH"


def as_variant(changes: Mapping[str, float] | Variant | None) -> Variant:
    """A plant variant in its canonical form (sorted, floats); ValueError (one line) for a
    parameter the plant does not have or a value it would refuse. The car's body
    parameters (mass, Ixx, ...) are names of a variant too (of the car's runs only)."""
    items = dict(changes or {})
    for name, value in items.items():
        if name in VEHICLE_UNITS:
            reason = vehicle_parameter_refusal(name, value)
            if reason:
                raise ValueError(f"vehicle parameter {reason}")
    plant_variant({k: v for k, v in items.items() if k not in VEHICLE_UNITS})
    return tuple(sorted((str(k), float(v)) for k, v in items.items()))


def variant_text(variant: Variant) -> str:
    """``Mb=350.0,Kt=171000.0`` ("" for the nominal car)."""
    return ",".join(f"{k}={v!r}" for k, v in variant)


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario name (module docstring); lengths in m, speeds in m/s."""

    kind: str  # "bump" or "ride"
    amplitude: float = math.nan
    road_class: str = ""
    speed: float = math.nan
    length: float = math.nan
    road_seed: int = 0
    variant: Variant = ()

    @property
    def name(self) -> str:
        if self.kind == "bump":
            base = f"bump:{self.amplitude!r}"
        else:
            base = (f"ride:{self.road_class},{self.speed!r},{self.length!r},"
                    f"{self.road_seed}")
        return f"{base}@{variant_text(self.variant)}" if self.variant else base

    def plant(self, nominal: PlantParameters | None = None) -> PlantParameters:
        """The plant of this scenario: ``nominal`` (default the nominal car) with the
        variant's changes."""
        return (nominal or PlantParameters()).replace(**dict(self.variant))


def bump_on(amplitude: float, variant: Variant = ()) -> str:
    """The name of a bump of ``amplitude`` [m] on ``variant``."""
    return Scenario("bump", amplitude=float(amplitude), variant=as_variant(variant)).name


def ride_on(road_class: str, speed: float, length: float, road_seed: int,
            variant: Variant = ()) -> str:
    """The name of a ride (ISO 8608 class, m/s, m, road seed) on ``variant``."""
    return parse_scenario(Scenario("ride", road_class=road_class, speed=float(speed),
                                   length=float(length), road_seed=int(road_seed),
                                   variant=as_variant(variant)).name).name


def parse_scenario(name: str) -> Scenario:
    """The scenario of a name (module docstring); ValueError (one line) otherwise."""
    base, _, changes = str(name).partition("@")
    kind, _, arg = base.partition(":")
    try:
        variant: Variant = ()
        if changes:
            pairs = [p.partition("=") for p in changes.split(",")]
            if any(not sep or not k for k, sep, _ in pairs):
                raise ValueError("the plant changes must be NAME=VALUE,...")
            variant = as_variant({k.strip(): float(v) for k, _, v in pairs})
        if kind == "bump":
            amplitude = float(arg)
            if not (math.isfinite(amplitude) and amplitude > 0.0):
                raise ValueError("the amplitude must be a number > 0 (metres)")
            return Scenario("bump", amplitude=amplitude, variant=variant)
        if kind == "ride":
            road_class, speed, length, seed = arg.split(",")
            out = Scenario("ride", road_class=road_class.strip().upper(),
                           speed=float(speed), length=float(length), road_seed=int(seed),
                           variant=variant)
            if (len(out.road_class) != 1 or out.road_class not in ROAD_CLASSES
                    or not (out.speed > 0 and out.length > 0 and math.isfinite(out.speed)
                            and math.isfinite(out.length)) or out.road_seed < 0):
                raise ValueError("need an ISO 8608 class A-H, a speed and a length > 0 "
                                 "and a seed >= 0")
            return out
    except ValueError as exc:
        raise ValueError(f"scenario {name!r}: {exc}") from None
    raise ValueError(f"scenario {name!r} must be bump:AMPLITUDE or "
                     "ride:CLASS,SPEED,LENGTH,SEED, optionally @NAME=VALUE,... "
                     "(e.g. bump:0.11@Mb=350.0)")
