"""The closed loop as an SSP 1.0 file (System Structure and Parameterization).

``write_ssp(out, controller_fmu, plant_fmu, controller_values, plant_values)`` writes
``closed_loop.ssp``, a zip archive holding

* ``SystemStructure.ssd``: the system ``closed_loop`` with two components, ``plant``
  (resources/QuarterCarPlant.fmu) and ``controller`` (resources/SuspensionController.fmu),
  every connection of the closed loop (plant z1 z2 z3 z4 F -> controller inputs, controller
  u -> plant u), one connector per FMU variable that the connections or the parameter sets
  use, and a default experiment (0 to 1.5 s; an Open Simulation Platform annotation gives
  libcosim its fixed step); the system carries an OpenModelica annotation (a fixed-step
  master at the same step, see :func:`omsimulator_annotation`), without which OMSimulator's
  SSP import refuses the system;
* ``resources/controller.ssv``: the design's parameters (the controller's start values);
* ``resources/plant.ssv``: the plant's parameters and the bump of the scenario.

The writer is :func:`write_system`, for any number of components (instances of one FMU
share its file in the archive) and connections; :func:`write_ssp` is the quarter car's and
:func:`write_car_ssp` the full car's ``closed_loop_car.ssp``: the component ``plant``
(resources/VehiclePlant.fmu), four instances of resources/SuspensionController.fmu
(``controller_fl`` .. ``controller_rr``) each bound to a parameter set of its own
(``resources/controller_<corner>.ssv``: its axle's design), the 24 connections and
``resources/plant.ssv`` (the car, its bump, pattern and speed).

The parameter sets are bound to their components by ``source``. Names in a set are the
component's variable names. Real values are written with Python's repr, so they round-trip.
The XML is built with ElementTree (prefixes ssd, ssc, ssv, osp, oms registered for :data:`NS`)
and written as UTF-8 with an XML declaration, so any name or text is escaped. The prefixes are
part of the format for OMSimulator: its importer (pugixml, no namespace processing) matches
qualified names such as ``ssd:System`` and ``oms:FixedStepMaster`` literally.

:func:`validate_ssp` checks the .ssd and the .ssv files against the SSP 1.0 XML schemas
that fmpy ships (``fmpy/ssp/schema``), with lxml.

Which tools read what (measured, docs/elsewhere.md): libcosim applies the bound parameter
sets and reads the step from the annotation; fmpy's ``simulate_ssp`` reads the structure
but applies only the parameter set passed to it (:func:`fmpy_parameter_set` builds that
from the bound sets) and needs ``stop_time`` and ``step_size`` given; OMSimulator's SSP import
(``oms_importFile``: its command line, the C API) reads the structure, the bound parameter
sets, the default experiment's times and the master and step of the OpenModelica annotation
(:func:`fuzzyride.interop.ssp_run.run_omsimulator_ssp`).
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description

from fuzzyride.errors import FMUFileError
from fuzzyride.files import atomic_write
from fuzzyride.fmus import interface
from fuzzyride.fmus.interface import CONTROLLER, PLANT
from fuzzyride.fmus.vehicle import CORNERS

SSP_FILE = "closed_loop.ssp"
SSD_NAME = "SystemStructure.ssd"
#: (from component, variable) -> (to component, variable): every connection of the loop.
CONNECTIONS = interface.CONNECTIONS
#: Outputs declared as connectors though unconnected, so a tool can record them.
OBSERVED = {PLANT: tuple(s.name for s in interface.PLANT_OUTPUTS[5:]),
            CONTROLLER: tuple(s.name for s in interface.CONTROLLER_OUTPUTS[1:])}
#: The full car's SSP (:func:`write_car_ssp`): its file and system name, and the vehicle
#: plant's outputs declared as connectors though unconnected (the body's, every corner's).
CAR_SSP_FILE = "closed_loop_car.ssp"
CAR_SYSTEM = "closed_loop_car"
#: The name of every parameter set of the car's SSP (one name: ecos applies one by name).
CAR_PARAMETER_SET = CAR_SYSTEM
CAR_OBSERVED = tuple(s.name for s in interface.VEHICLE_OUTPUTS
                     if s.name not in {c[1] for c in interface.VEHICLE_CONNECTIONS})
DEFAULT_START = interface.DEFAULT_START_TIME  # s
DEFAULT_STOP = interface.DEFAULT_STOP_TIME  # s
DEFAULT_STEP = interface.DEFAULT_STEP  # s

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    # the namespace OMSimulator writes for its own annotations (its schema's address)
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
#: ssc:Annotation type of OMSimulator's annotations, its fixed-step master algorithm ("ma":
#: every FMU steps, then the values pass along the FMUs' declared dependencies) and the
#: relative tolerance it writes with it (its default).
OMS_ANNOTATION = "org.openmodelica"
OMS_MASTER = "oms-ma"
OMS_TOLERANCE = 1e-4
#: The solver OMSimulator 3's Python classes give every co-simulation FMU that names none
#: (their name for it, and their name of the master method).
OMS3_DEFAULT_SOLVER, OMS3_MASTER = "oms_ma_default", "oms_ma"
_TYPE = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def _el(parent: ET.Element | None, tag: str, **attrs: str) -> ET.Element:
    """An element ``prefix:name`` of :data:`NS` (as a child of ``parent`` if given),
    attributes in the order given."""
    prefix, name = tag.split(":")
    qname = f"{{{NS[prefix]}}}{name}"
    return ET.Element(qname, attrs) if parent is None else ET.SubElement(parent, qname, attrs)


def _document(root: ET.Element) -> str:
    """The text of an XML file: declaration (UTF-8), ``root`` indented by two spaces."""
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True).decode("utf-8") + "\n"


def _variables(fmu: Path) -> dict:
    try:
        md = read_model_description(str(fmu), validate=False)
    except Exception as exc:  # fmpy raises several types for a bad file
        raise FMUFileError(f"{fmu}: not a readable FMU ({exc})") from None
    return {v.name: v for v in md.modelVariables}


def _value_text(kind: str, value) -> str:
    if kind == "Real":
        return repr(float(value))
    if kind == "Integer":
        return str(int(value))
    return "true" if value else "false"


def _parameter_set(name: str, values: dict, variables: dict, fmu: Path,
                   description: str | None = None) -> str:
    extra = {} if description is None else {"description": description}
    root = _el(None, "ssv:ParameterSet", version="1.0", name=name, **extra)
    params = _el(root, "ssv:Parameters")
    for key, value in values.items():
        var = variables.get(key)
        if var is None or var.causality != "parameter":
            raise FMUFileError(f"{fmu}: {key!r} is not a parameter of this FMU")
        kind = _TYPE.get(var.type)
        if kind is None:
            raise FMUFileError(f"{fmu}: parameter {key!r} has unsupported type {var.type}")
        unit = {"unit": var.unit} if kind == "Real" and var.unit else {}
        _el(_el(params, "ssv:Parameter", name=key), f"ssv:{kind}",
            value=_value_text(kind, value), **unit)
    return _document(root)


@dataclass(frozen=True)
class Component:
    """One FMU instance of an SSP system: its ``name``, the FMU file ``fmu``, stored in the
    archive as ``resources/<model>.fmu`` (one file for every instance of it), its parameter
    set ``values`` (start values by variable name, named ``set_name``, bound by ``source``
    from ``resources/<name>.ssv``) and outputs declared as connectors though unconnected
    (``observed``), so that a tool can record them."""

    name: str
    fmu: Path
    model: str
    values: dict
    set_name: str
    observed: tuple[str, ...] = ()
    description: str | None = None

    @property
    def source(self) -> str:
        return f"resources/{self.model}.fmu"

    @property
    def ssv(self) -> str:
        return f"resources/{self.name}.ssv"


def _component(parent: ET.Element, comp: Component, variables: dict, names: list[str]) -> None:
    element = _el(parent, "ssd:Component", name=comp.name, source=comp.source,
                  type="application/x-fmu-sharedlibrary")
    connectors = _el(element, "ssd:Connectors")
    for key in names:
        var = variables[key]
        kind = {"input": "input", "output": "output"}.get(var.causality, "parameter")
        _el(_el(connectors, "ssd:Connector", name=key, kind=kind), f"ssc:{_TYPE[var.type]}")
    _el(_el(element, "ssd:ParameterBindings"), "ssd:ParameterBinding", source=comp.ssv)


def omsimulator_annotation(system: ET.Element, step: float) -> ET.Element:
    """Append to ``system`` (an ssd:System) the annotation OMSimulator needs to create it::

        <ssd:Annotations>
          <ssc:Annotation type="org.openmodelica">
            <oms:Annotations>
              <oms:SimulationInformation name="oms_ma_default" method="oms_ma"
                                         fixedStepSize="5e-05">
                <oms:FixedStepMaster description="oms-ma" stepSize="5e-05"
                                     relativeTolerance="0.0001"/>

    OMSimulator's SSP import (``oms_importFile``: its command line, OMEdit, the C API)
    takes the system's type from the FixedStepMaster (a weakly coupled system, i.e. FMUs
    for co-simulation under a master; without the annotation the type is none and the
    import stops: "[NewSystem] internal error", "Unable to add System"), and the master and
    its step from it (``stepSize`` [s]). That child is the form OMSimulator writes itself
    for a weakly coupled system under the fixed-step master (SystemWC's
    exportToSSD_SimulationInformation); the import ignores the element's attributes.

    OMSimulator 3's Python classes (``OMSimulator.SSP``) read only those attributes: a
    system's solvers (name, method, step); an FMU that names none gets the solver named
    ``oms_ma_default``, made at OMSimulator's default step (1e-3 s) unless the system has
    one of that name. So ours is named so, to give them the same master and step (this
    leans on their name for the default; were it renamed, they would fall back to 1e-3 s).

    The choice: the fixed-step master at ``step``, the step of the default experiment, as
    libcosim runs it; the tolerance is OMSimulator's default (the FMUs here use none). The
    SSP 1.0 schema allows any content in an ssc:Annotation (processContents lax), so the
    file stays valid."""
    annotation = _el(_el(system, "ssd:Annotations"), "ssc:Annotation", type=OMS_ANNOTATION)
    info = _el(_el(annotation, "oms:Annotations"), "oms:SimulationInformation",
               name=OMS3_DEFAULT_SOLVER, method=OMS3_MASTER, fixedStepSize=repr(step))
    return _el(info, "oms:FixedStepMaster", description=OMS_MASTER, stepSize=repr(step),
               relativeTolerance=repr(OMS_TOLERANCE))


def system_structure(components: list[Component], variables: dict[str, dict],
                     connections, *, name: str, description: str, start_time: float,
                     stop_time: float, step: float) -> str:
    """Text of SystemStructure.ssd for the system ``name`` of ``components`` (their FMUs'
    variables by component name) and ``connections`` (from component, variable, to
    component, variable); see the module docstring. Each component's connectors: the
    variables its connections use, in their order, then its observed outputs and its
    parameters."""
    used: dict[str, list[str]] = {c.name: [] for c in components}
    for a, sa, b, sb in connections:
        for comp, s in ((a, sa), (b, sb)):
            if comp not in used:
                raise FMUFileError(f"connection {a}.{sa} -> {b}.{sb}: no component {comp!r}")
            if s not in used[comp]:
                used[comp].append(s)
    for c in components:
        used[c.name] += [s for s in c.observed if s not in used[c.name]]
        used[c.name] += [k for k in c.values if k not in used[c.name]]
        missing = [s for s in used[c.name] if s not in variables[c.name]]
        if missing:
            raise FMUFileError(f"{c.name} FMU has no variable {missing[0]!r}")
    root = _el(None, "ssd:SystemStructureDescription", version="1.0", name=name,
               generationTool="fuzzyride")
    system = _el(root, "ssd:System", name=name, description=description)
    elements = _el(system, "ssd:Elements")
    for c in components:
        _component(elements, c, variables[c.name], used[c.name])
    links = _el(system, "ssd:Connections")
    for a, sa, b, sb in connections:
        _el(links, "ssd:Connection", startElement=a, startConnector=sa, endElement=b,
            endConnector=sb)
    omsimulator_annotation(system, step)  # last: ssd:Annotations ends an ssd:System
    experiment = _el(root, "ssd:DefaultExperiment", startTime=repr(start_time),
                     stopTime=repr(stop_time))
    annotation = _el(_el(experiment, "ssd:Annotations"), "ssc:Annotation",
                     type="com.opensimulationplatform")
    _el(_el(annotation, "osp:Algorithm"), "osp:FixedStepAlgorithm", baseStepSize=repr(step))
    return _document(root)


def write_system(out: str | Path, components: list[Component], connections, *,
                 name: str, description: str, start_time: float = DEFAULT_START,
                 stop_time: float = DEFAULT_STOP, step: float = DEFAULT_STEP) -> Path:
    """Write the SSP archive ``out`` (a file path) of the system ``name``: any number of
    components (instances of one FMU share its file), their ``connections`` and parameter
    sets, a default experiment (times in s); return its path. Raises FMUFileError for an
    unreadable FMU or a name that is not one of its variables or parameters, ValueError for
    a bad experiment."""
    if not (0.0 <= start_time < stop_time and step > 0.0 and step <= stop_time - start_time):
        raise ValueError(f"SSP default experiment: need 0 <= start {start_time} < stop "
                         f"{stop_time} s and 0 < step {step} s <= stop - start")
    by_file: dict[Path, dict] = {}
    for c in components:
        if Path(c.fmu) not in by_file:
            by_file[Path(c.fmu)] = _variables(Path(c.fmu))
    variables = {c.name: by_file[Path(c.fmu)] for c in components}
    ssd = system_structure(components, variables, connections, name=name,
                           description=description, start_time=start_time,
                           stop_time=stop_time, step=step)
    sets = {c.ssv: _parameter_set(c.set_name, c.values, variables[c.name], Path(c.fmu),
                                  c.description) for c in components}
    buffer = io.BytesIO()  # the archive is a few MB: built in memory, written atomically
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(SSD_NAME, ssd)
        for ssv in sorted(sets):
            z.writestr(ssv, sets[ssv])
        for source, fmu in {c.source: Path(c.fmu) for c in components}.items():
            z.write(fmu, source)
    return atomic_write(out, buffer.getvalue())


def write_ssp(out: str | Path, controller_fmu: str | Path, plant_fmu: str | Path,
              controller_values: dict, plant_values: dict, *,
              start_time: float = DEFAULT_START, stop_time: float = DEFAULT_STOP,
              step: float = DEFAULT_STEP, design_name: str = "design") -> Path:
    """Write the SSP archive ``out`` (a file path) of the quarter car's closed loop; return
    its path.

    ``controller_values`` / ``plant_values``: start values by variable name (the design's
    parameters; the plant's parameters and bump), written as the parameter sets.
    Times in s. Raises FMUFileError for an unreadable FMU or a name that is not one of
    its parameters, ValueError for a bad experiment."""
    components = [
        Component(PLANT, Path(plant_fmu), interface.PLANT_MODEL, plant_values, "plant",
                  OBSERVED[PLANT]),
        Component(CONTROLLER, Path(controller_fmu), interface.CONTROLLER_MODEL,
                  controller_values, design_name, OBSERVED[CONTROLLER]),
    ]
    connections = interface.reading_z3(  # z3 as the design reads it (interface.Z3_SOURCES)
        CONNECTIONS, {CONTROLLER: controller_values.get("z3_source", 0)})
    return write_system(out, components, connections, name="closed_loop",
                        description="Quarter car with hydraulic actuator under the fuzzy "
                        "suspension controller", start_time=start_time,
                        stop_time=stop_time, step=step)


def write_car_ssp(out: str | Path, controller_fmu: str | Path, vehicle_fmu: str | Path,
                  front_values: dict, rear_values: dict, plant_values: dict, *,
                  start_time: float = DEFAULT_START, stop_time: float = DEFAULT_STOP,
                  step: float = DEFAULT_STEP, front_name: str = "front",
                  rear_name: str = "rear") -> Path:
    """Write the SSP archive ``out`` of the full car's closed loop: the component ``plant``
    (the vehicle plant FMU, ``plant_values`` its parameter set ``plant``) and four instances
    of the one controller FMU, ``controller_fl`` .. ``controller_rr``
    (:func:`~fuzzyride.fmus.interface.controller_component`), each bound to a parameter set
    of its own: ``front_values`` on fl and fr, ``rear_values`` on rl and rr; the 24
    connections of VEHICLE_CONNECTIONS. Every set is named :data:`CAR_PARAMETER_SET`, so a
    tool that applies sets by name (ecos: ``--parameterSet closed_loop_car``) applies all
    five at once; a controller's set says its design in its description ("paper-C2fs
    (front axle)", from ``front_name`` / ``rear_name``). Times in s; errors as
    :func:`write_system`."""
    corners = [Component(PLANT, Path(vehicle_fmu), interface.VEHICLE_PLANT_MODEL,
                         plant_values, CAR_PARAMETER_SET, CAR_OBSERVED,
                         "the vehicle plant and its bump")]
    for k in CORNERS:
        front = k.startswith("f")
        corners.append(Component(
            interface.controller_component(k), Path(controller_fmu),
            interface.CONTROLLER_MODEL, front_values if front else rear_values,
            CAR_PARAMETER_SET, description=f"{front_name} (front axle)" if front
            else f"{rear_name} (rear axle)"))
    connections = interface.reading_z3(interface.VEHICLE_CONNECTIONS, {
        c.name: c.values.get("z3_source", 0) for c in corners[1:]})
    return write_system(out, corners, connections, name=CAR_SYSTEM,
                        description="Full car (body in heave, pitch and roll on four "
                        "corners) under one fuzzy suspension controller per corner",
                        start_time=start_time, stop_time=stop_time, step=step)


def car_plant_start_values(vehicle=None, bump_amplitude: float = 0.05,
                           bump_pattern: str = "axle", speed: float | None = None) -> dict:
    """The vehicle plant's parameter set of the car's SSP: every body and corner parameter
    of ``vehicle`` (a VehicleParameters, default the nominal car; its corner on all four
    wheels), the built-in bump of ``bump_amplitude`` [m] in ``bump_pattern`` (its Integer
    code) and the car's ``speed`` [m/s] (default the car runs' 20 m/s). No Boolean: the
    plant's ``passive`` keeps its default, false (see :func:`fmpy_parameter_set`)."""
    from fuzzyride.cosim.vehicles import DEFAULT_SPEED, check_pattern, check_vehicle, vehicle_values
    from fuzzyride.fmus.parameters import RoadBump
    from fuzzyride.fmus.vehicle import VehicleParameters

    vehicle = check_vehicle(vehicle or VehicleParameters())
    bump = RoadBump()
    return {**vehicle_values(vehicle, vehicle.corner), "bump_amplitude": float(bump_amplitude),
            "bump_start": bump.start, "bump_duration": bump.duration,
            "bump_pattern": interface.BUMP_PATTERN_CODES[check_pattern(bump_pattern)],
            "speed": float(DEFAULT_SPEED if speed is None else speed)}


def _schema(name: str):
    from pathlib import Path as _P

    import fmpy
    from lxml import etree

    return etree.XMLSchema(file=str(_P(fmpy.__file__).parent / "ssp" / "schema" / name))


def validate_ssp(path: str | Path) -> list[str]:
    """Validate the .ssd and every .ssv of an SSP archive against the SSP 1.0 schemas
    shipped with fmpy. Returns the names checked; raises FMUFileError (one line, the
    first schema error) if one does not validate."""
    from lxml import etree

    path = Path(path)
    checked = []
    try:
        z = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as exc:
        raise FMUFileError(f"{path}: not an SSP archive ({exc})") from None
    with z:
        names = z.namelist()
        if SSD_NAME not in names:
            raise FMUFileError(f"{path}: no {SSD_NAME} in the archive")
        todo = [(SSD_NAME, "SystemStructureDescription.xsd")]
        todo += [(n, "SystemStructureParameterValues.xsd") for n in names if n.endswith(".ssv")]
        for name, xsd in todo:
            schema = _schema(xsd)
            try:
                doc = etree.fromstring(z.read(name))
            except etree.XMLSyntaxError as exc:
                raise FMUFileError(f"{path}:{name}: not XML ({exc})") from None
            if not schema.validate(doc):
                err = schema.error_log[0]
                raise FMUFileError(f"{path}:{name} line {err.line}: {err.message}")
            checked.append(name)
    return checked


def bound_parameters(path: str | Path) -> dict[str, dict[str, str]]:
    """The parameter sets bound to each component of an SSP written here:
    component name -> {variable name: value text}."""
    from fmpy.ssp.ssd import find_components, read_ssd

    ssd = read_ssd(str(path))
    out: dict[str, dict[str, str]] = {}
    for comp in find_components(ssd.system):
        values = out.setdefault(comp.name, {})
        for binding in comp.parameterBindings:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    values[p.name] = p.value
    return out


def fmpy_parameter_set(path: str | Path, overrides: dict[str, float] | None = None):
    """A ``fmpy.ssp.ssd.ParameterSet`` for ``fmpy.ssp.simulation.simulate_ssp`` that
    applies the SSP's bound parameter sets (which simulate_ssp does not apply by itself),
    plus ``overrides`` by 'component.variable' name. Boolean parameters are left out:
    simulate_ssp would set any Boolean text to true."""
    from fmpy.ssp.ssd import Parameter, ParameterSet

    params = []
    for comp, values in bound_parameters(path).items():
        for name, value in values.items():
            full = f"{comp}.{name}"
            if overrides and full in overrides:
                continue
            if value in ("true", "false"):
                continue
            params.append(Parameter(name=full, value=value))
    for full, value in (overrides or {}).items():
        params.append(Parameter(name=full, value=repr(float(value))))
    return ParameterSet(name="fuzzyride", parameters=params)


def plant_start_values(bump_amplitude: float = 0.05) -> dict[str, float]:
    """The plant's parameter set of the SSP: every plant parameter (the library's values)
    and the built-in bump of ``bump_amplitude`` [m]."""
    from fuzzyride.fmus.parameters import PlantParameters, RoadBump

    bump = RoadBump()
    return {**PlantParameters().as_dict(), "bump_amplitude": float(bump_amplitude),
            "bump_start": bump.start, "bump_duration": bump.duration}


# -- running the SSP in other tools -------------------------------------------------------
