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

from .interface import output_dependencies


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
        self._readers: dict[tuple, Callable[[], list]] = {}
        self._writers: dict[tuple, Callable[[list], None]] = {}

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
    # call. A master asks for the same references at every step, so each list of
    # references gets its reader or writer built once (keyed by the tuple of references).
    # A slave that keeps outputs in a list (``_vector``, its references in
    # ``_vector_index``: reference -> position) is read straight from it; other Reals
    # through their getters and setters. A list with a reference that is not a settable
    # Real takes pythonfmu's path, which reports it.
    _vector: list | None = None
    _vector_index: dict | None = None

    def get_real(self, vrs):
        key = tuple(vrs)
        read = self._readers.get(key)
        if read is None:
            read = self._readers[key] = self._make_reader(key)
        return read()

    def set_real(self, vrs, values):
        key = tuple(vrs)
        write = self._writers.get(key)
        if write is None:
            write = self._writers[key] = self._make_writer(key)
        write(values)

    def _make_reader(self, key: tuple) -> Callable[[], list]:
        index, vec = self._vector_index, self._vector
        if index is not None and all(vr in index for vr in key):
            positions = tuple(index[vr] for vr in key)
            return lambda: [vec[i] for i in positions]
        if not all(isinstance(self.vars.get(vr), Real) for vr in key):
            return lambda: Fmi2Slave.get_real(self, list(key))
        getters = tuple(self.vars[vr].getter for vr in key)
        return lambda: [float(g()) for g in getters]

    def _make_writer(self, key: tuple) -> Callable[[list], None]:
        if not all(isinstance(self.vars.get(vr), Real) and self.vars[vr].setter is not None
                   for vr in key):
            return lambda values: Fmi2Slave.set_real(self, list(key), values)
        setters = tuple(self.vars[vr].setter for vr in key)

        def write(values):
            for s, v in zip(setters, values):
                s(v)

        return write

    def to_xml(self, model_options=None):  # noqa: D401 - pythonfmu hook
        root = super().to_xml(model_options or {})
        self._declare_dependencies(root)
        if self._units:
            units = Element("UnitDefinitions")
            for u in self._units:
                SubElement(units, "Unit", attrib={"name": u})
            root.insert(1, units)  # right after <CoSimulation>, as the schema orders it
        return root

    #: The slave's model name in interface.OUTPUT_DEPENDENCIES (None: pythonfmu's
    #: default, no dependencies declared).
    interface_model: str | None = None

    def _declare_dependencies(self, root: Element) -> None:
        """Give every output's Unknown in ModelStructure its ``dependencies`` (1-based
        indices of the inputs it depends on directly; "" for none), so that a master
        sees no algebraic loop in the closed loop."""
        if self.interface_model is None:
            return
        variables = root.find("ModelVariables")
        names = [v.get("name") for v in variables.findall("ScalarVariable")]
        index = {n: i for i, n in enumerate(names, start=1)}
        for unknown in root.iterfind("ModelStructure/Outputs/Unknown"):
            name = names[int(unknown.get("index")) - 1]
            deps = output_dependencies(self.interface_model, name)
            unknown.set("dependencies", " ".join(str(index[d]) for d in deps))

    # -- errors -------------------------------------------------------------------------
    def error(self, reason: str) -> None:
        """Log ``reason`` with status error (shown by any master with logging on)."""
        self.log(reason, Fmi2Status.error)

    def refuse_initialisation(self, reason: str) -> None:
        """Log why the parameters are refused; every later doStep fails with that reason."""
        self._error = reason
        self.error(reason)

    def step_refusal(self, current_time: float, step_size: float, initialised: bool,
                     inputs: dict[str, float]) -> str | None:
        """Why a doStep cannot be taken (after an error, before exitInitializationMode, a
        step that is not a finite number > 0, an input that is not finite), or None."""
        if self._error:
            return f"doStep at t={current_time} s after an error: {self._error}"
        if not initialised:
            return f"doStep at t={current_time} s before exitInitializationMode"
        if not (math.isfinite(step_size) and step_size > 0.0):
            return f"communication step {step_size!r} s at t={current_time} s must be > 0"
        for name, value in inputs.items():
            if not math.isfinite(value):
                return f"input {name} = {value!r} at t={current_time} s"
        return None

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
