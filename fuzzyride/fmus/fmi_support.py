"""Helpers shared by the two pythonfmu slaves: variables with units, unit definitions,
and the error handling every slave call goes through.

A Python exception inside a pythonfmu slave becomes fmi2Fatal with an unreadable message,
and pythonfmu (0.7) then releases the slave's Python objects twice when the instance is
freed, which corrupts the host interpreter. So no exception may leave a slave: the slaves
catch their own errors, log the reason with the slave's logger (status error, naming
variable, value and time) and return an error status where FMI lets them: do_step returns
False (fmi2Discard). exitInitializationMode cannot return a status from Python, so a
refused initialisation logs the reason (a master with logging on sees it at once; ours
raises on it) and every later doStep is refused with fmi2Discard.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status


class RealWithUnit(Real):
    """pythonfmu Real with a ``unit`` attribute (declared in UnitDefinitions)."""

    def __init__(self, name: str, unit: str | None = None, **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self) -> Element:
        node = super().to_xml()
        real = node.find("Real")
        if self.unit:
            real.set("unit", self.unit)
        if self.start is not None:  # repr round-trips; pythonfmu's 16 digits may not
            real.set("start", repr(float(self.start)))
        return node


class SlaveBase(Fmi2Slave):
    """Common machinery: unit-aware registration, UnitDefinitions, error logging."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._units: list[str] = []
        self._error: str | None = None

    # -- registration -----------------------------------------------------------------
    def real(
        self,
        name: str,
        causality: Fmi2Causality,
        description: str,
        unit: str | None,
        getter: Callable[[], float] | None = None,
        setter: Callable[[float], None] | None = None,
        variability: Fmi2Variability | None = None,
    ) -> None:
        initial = Fmi2Initial.exact if causality == Fmi2Causality.output else None
        if variability is None:
            variability = (
                Fmi2Variability.fixed
                if causality == Fmi2Causality.parameter
                else Fmi2Variability.continuous
            )
        if unit and unit not in self._units:
            self._units.append(unit)
        self.register_variable(
            RealWithUnit(
                name, unit=unit, causality=causality, description=description,
                variability=variability, initial=initial, getter=getter, setter=setter,
            ),
            nested=False,
        )

    # -- data exchange (the hot path: called at every communication point) --------------
    # pythonfmu's get_real/set_real look every variable up and check its type on each
    # call; the getters and setters of the Real variables are fixed once registered, so
    # they are gathered on first use. A reference that is not a Real takes pythonfmu's
    # path, which reports it.
    def _real_accessors(self) -> tuple[dict, dict]:
        acc = self.__dict__.get("_real_acc")
        if acc is None:
            reals = [(vr, v) for vr, v in self.vars.items() if isinstance(v, Real)]
            acc = ({vr: v.getter for vr, v in reals},
                   {vr: v.setter for vr, v in reals if v.setter is not None})
            self._real_acc = acc
        return acc

    def get_real(self, vrs):
        getters = self._real_accessors()[0]
        try:
            return [float(getters[vr]()) for vr in vrs]
        except KeyError:
            return super().get_real(vrs)

    def set_real(self, vrs, values):
        setters = self._real_accessors()[1]
        try:
            for vr, value in zip(vrs, values, strict=True):
                setters[vr](value)
        except KeyError:
            super().set_real(vrs, values)

    def to_xml(self, model_options=None):  # noqa: D401 - pythonfmu hook
        root = super().to_xml(model_options or {})
        if self._units:
            units = Element("UnitDefinitions")
            for u in self._units:
                SubElement(units, "Unit", attrib={"name": u})
            root.insert(1, units)  # right after <CoSimulation>, as the schema orders it
        return root

    # -- errors -------------------------------------------------------------------------
    def error(self, reason: str) -> None:
        """Log ``reason`` with status error (shown by any master with logging on)."""
        self.log(reason, Fmi2Status.error)

    def refuse_initialisation(self, reason: str) -> None:
        """Log why the parameters are refused; every later doStep fails with that reason."""
        self._error = reason
        self.error(reason)

    def fail_step(self, reason: str) -> bool:
        self._error = reason
        self.error(reason)
        return False


def check_finite(name: str, value: float, unit: str) -> str | None:
    if not math.isfinite(value):
        return f"{name} = {value!r} {unit} is not finite"
    return None


def check_positive(name: str, value: float, unit: str) -> str | None:
    if not (math.isfinite(value) and value > 0.0):
        return f"{name} = {value!r} {unit} must be a finite number > 0"
    return None


def check_nonnegative(name: str, value: float, unit: str) -> str | None:
    if not (math.isfinite(value) and value >= 0.0):
        return f"{name} = {value!r} {unit} must be a finite number >= 0"
    return None
