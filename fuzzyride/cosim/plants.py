"""Plant variants: the nominal car with some parameters changed (a heavier body, a softer
tire...), for runs that judge a design off its nominal plant. The controller keeps the
gains designed for the nominal car; nothing is re-synthesized."""

from __future__ import annotations

from fuzzyride.fmus.parameters import (
    PlantParameters,
    plant_field_names,
    plant_parameter_refusal,
)


def plant_changes(plant: PlantParameters | None) -> dict[str, float]:
    """The parameters of ``plant`` that differ from the nominal car's, by name."""
    if plant is None:
        return {}
    nominal = PlantParameters()
    return {k: v for k, v in plant.as_dict().items() if v != getattr(nominal, k)}


def plant_variant(changes: dict[str, float]) -> PlantParameters:
    """The nominal car with ``changes`` (name -> value, SI units); ValueError (one line)
    naming an unknown parameter or a value the plant FMU would refuse (its own check,
    :func:`~fuzzyride.fmus.parameters.plant_parameter_refusal`)."""
    names = plant_field_names()
    for name, value in changes.items():
        if name not in names:
            raise ValueError(f"plant parameter {name!r} is not one of {', '.join(names)}")
        reason = plant_parameter_refusal(name, value)
        if reason:
            raise ValueError(f"plant parameter {reason}")
    return PlantParameters().replace(**changes)


def plant_value(name: str, text: str) -> float:
    """A plant parameter's value from text: in its SI unit, or ``+P%`` / ``-P%`` of its
    nominal value. ValueError (one line) for an unknown name or a text that is neither."""
    nominal = PlantParameters().as_dict()
    if name not in nominal:
        plant_variant({name: 0.0})  # raises, naming the parameters there are
    return setting_value(name, text, nominal[name], "plant setting")


def setting_value(name: str, text: str, nominal: float, what: str) -> float:
    """``text`` as a value: a number in SI units, or ``+P%`` / ``-P%`` of ``nominal``;
    ValueError (one line, ``what`` naming the setting) otherwise."""
    try:
        if text.endswith("%"):
            return nominal * (1.0 + float(text[:-1]) / 100.0)
        return float(text)
    except ValueError:
        raise ValueError(f"{what} {name}={text}: {text!r} is not a number or "
                         "+P% / -P%") from None
