"""Plant variants: the nominal car with some parameters changed (a heavier body, a softer
tire...), for runs that judge a design off its nominal plant. The controller keeps the
gains designed for the nominal car; nothing is re-synthesized."""

from __future__ import annotations

import math

from fuzzyride.fmus.parameters import (
    NONNEGATIVE_PLANT_PARAMETERS,
    PLANT_UNITS,
    POSITIVE_PLANT_PARAMETERS,
    PlantParameters,
    plant_field_names,
)


def plant_changes(plant: PlantParameters | None) -> dict[str, float]:
    """The parameters of ``plant`` that differ from the nominal car's, by name."""
    if plant is None:
        return {}
    nominal = PlantParameters()
    return {k: v for k, v in plant.as_dict().items() if v != getattr(nominal, k)}


def plant_variant(changes: dict[str, float]) -> PlantParameters:
    """The nominal car with ``changes`` (name -> value, SI units); ValueError (one line)
    naming an unknown parameter or a value the plant FMU would refuse."""
    names = plant_field_names()
    for name, value in changes.items():
        if name not in names:
            raise ValueError(f"plant parameter {name!r} is not one of {', '.join(names)}")
        unit = PLANT_UNITS[name]
        if not math.isfinite(value):
            raise ValueError(f"plant parameter {name} = {value!r} {unit} must be finite")
        if name in POSITIVE_PLANT_PARAMETERS and value <= 0:
            raise ValueError(f"plant parameter {name} = {value!r} {unit} must be > 0")
        if name in NONNEGATIVE_PLANT_PARAMETERS and value < 0:
            raise ValueError(f"plant parameter {name} = {value!r} {unit} must be >= 0")
    return PlantParameters().replace(**changes)
