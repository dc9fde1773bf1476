"""One FMU holding the closed loop, for tools that take a single block.

``write_container(plant, controller, out)`` makes ``closed_loop.fmu``: an FMI 2.0
Co-Simulation container of fmu-manipulation-toolbox (its C runtime, linux64 and win64)
that carries both FMUs, makes the closed loop's connections inside (plant z1..z4, F ->
controller; controller u -> plant) and steps them at the container's step in its
sequential mode (each FMU stepped in the list's order, plant then controller, the values
passed on after each). The container exposes:

* parameters: the bump (``bump_amplitude`` with the export's value as its start,
  ``bump_start``, ``bump_duration``) and the plant's masses and tire stiffness;
* an input ``road_in`` (a road for ``fmpy simulate --input-file``);
* outputs: every plant output (``body_acc``, ``z1`` ... ``tire_load``) and the controller's
  ``u``, ``F_cmd`` and ``h``.

The controller inside is the export's, so the design travels as its start values. With
``--link-python`` the inner FMUs are the linked ones, and the container loads in hosts that
are not Python processes too (docs/elsewhere.md).
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
from pathlib import Path

from fuzzyride.errors import FMUFileError
from fuzzyride.files import atomic_write
from fuzzyride.fmus import interface

CONTAINER_FILE = "closed_loop.fmu"
#: Plant parameters the container exposes (with the bump's), by name.
EXPOSED_PARAMETERS = ("bump_amplitude", "bump_start", "bump_duration", "Mb", "Mw", "Kt")
#: Controller outputs the container exposes.
CONTROLLER_OUTPUTS = ("u", "F_cmd", "h")


def container_description(plant: str, controller: str, step: float,
                          bump_amplitude: float, z3_source: int = 0) -> dict:
    """The container's description in fmu-manipulation-toolbox's JSON form; the
    controller's z3 wired as ``z3_source`` says (interface.Z3_SOURCES)."""
    links = [[plant if a == interface.PLANT else controller, va,
              plant if b == interface.PLANT else controller, vb]
             for a, va, b, vb in interface.reading_z3(interface.CONNECTIONS,
                                                      {interface.CONTROLLER: z3_source})]
    outputs = [[plant, s.name, s.name] for s in interface.PLANT_OUTPUTS]
    outputs += [[controller, name, name] for name in CONTROLLER_OUTPUTS]
    inputs = [[name, plant, name] for name in (*EXPOSED_PARAMETERS, "road_in")]
    return {
        "name": CONTAINER_FILE, "step_size": step, "sequential": True, "mt": False,
        "auto_link": False, "auto_input": False, "auto_output": False,
        "auto_parameter": False, "auto_local": False,
        "fmu": [plant, controller], "link": links, "output": outputs, "input": inputs,
        "start": [[plant, "bump_amplitude", bump_amplitude]],
    }


def write_container(plant_fmu: str | Path, controller_fmu: str | Path, out: str | Path, *,
                    step: float = interface.DEFAULT_STEP, bump_amplitude: float = 0.05,
                    z3_source: int = 0) -> Path:
    """Build ``closed_loop.fmu`` from the two FMUs into the file ``out`` (module
    docstring), the controller's z3 wired as ``z3_source`` says (the design's start
    value). FMUFileError (one line) if the toolbox refuses."""
    def lay_out(folder: Path) -> dict:
        names = []
        for src in (plant_fmu, controller_fmu):
            shutil.copy(src, folder / Path(src).name)
            names.append(Path(src).name)
        return container_description(*names, step, bump_amplitude, z3_source)

    return _assemble(lay_out, CONTAINER_FILE, Path(out), step)


#: The car's container file.
CAR_CONTAINER_FILE = "closed_loop_car.fmu"
#: The vehicle plant's parameters the car's container exposes.
CAR_EXPOSED_PARAMETERS = ("bump_amplitude", "bump_start", "bump_duration", "bump_pattern",
                          "speed", "mass", "Ixx", "Iyy")


def car_container_description(plant: str, controllers: dict[str, str], step: float,
                              plant_values: dict, controller_values: dict[str, dict]
                              ) -> dict:
    """The car's container in fmu-manipulation-toolbox's JSON form: the vehicle plant
    ``plant`` and a controller FMU file per corner (``controllers``: corner -> its copy of
    the controller FMU), the car's connections (interface.VEHICLE_CONNECTIONS, each
    corner's z3 as its ``z3_source`` says), the plant's start values ``plant_values`` and
    each corner's controller's ``controller_values`` (corner -> name -> value: the rear
    axle's design, where it has its own)."""
    comp = {interface.PLANT: plant, **{interface.controller_component(k): f
                                       for k, f in controllers.items()}}
    sources = {interface.controller_component(k): v.get("z3_source", 0)
               for k, v in controller_values.items()}
    links = [[comp[a], va, comp[b], vb]
             for a, va, b, vb in interface.reading_z3(interface.VEHICLE_CONNECTIONS, sources)]
    outputs = [[plant, s.name, s.name] for s in interface.VEHICLE_OUTPUTS]
    outputs += [[controllers[k], name, f"{name}_{k}"] for k in controllers
                for name in CONTROLLER_OUTPUTS]
    inputs = [[name, plant, name] for name in CAR_EXPOSED_PARAMETERS]
    inputs += [[s.name, plant, s.name] for s in interface.VEHICLE_INPUTS
               if s.name.startswith("road_in")]
    start = [[plant, name, value] for name, value in plant_values.items()]
    start += [[controllers[k], name, value] for k, values in controller_values.items()
              for name, value in values.items()]
    return {
        "name": CAR_CONTAINER_FILE, "step_size": step, "sequential": True, "mt": False,
        "auto_link": False, "auto_input": False, "auto_output": False,
        "auto_parameter": False, "auto_local": False,
        "fmu": [plant, *controllers.values()], "link": links, "output": outputs,
        "input": inputs, "start": start,
    }


def write_car_container(plant_fmu: str | Path, controller_fmu: str | Path, out: str | Path,
                        *, plant_values: dict, controller_values: dict[str, dict],
                        step: float = interface.DEFAULT_STEP) -> Path:
    """Build the car's ``closed_loop_car.fmu`` into the file ``out``: the vehicle plant and
    four instances of the controller (a copy of its FMU per corner: the toolbox takes an
    FMU once), stepped in sequence (plant, then fl, fr, rl, rr), with the plant's and the
    controllers' start values (:func:`car_container_description`). FMUFileError (one
    line) if the toolbox refuses."""
    from fuzzyride.fmus.vehicle import CORNERS

    def lay_out(folder: Path) -> dict:
        plant = Path(plant_fmu).name
        shutil.copy(plant_fmu, folder / plant)
        controllers = {}
        for k in CORNERS:
            controllers[k] = f"{Path(controller_fmu).stem}_{k}.fmu"
            shutil.copy(controller_fmu, folder / controllers[k])
        return car_container_description(plant, controllers, step, plant_values,
                                          controller_values)

    return _assemble(lay_out, CAR_CONTAINER_FILE, Path(out), step)


def _assemble(lay_out, name: str, out: Path, step: float) -> Path:
    """The toolbox's container ``name`` of the FMUs ``lay_out(folder)`` puts into a
    temporary folder (returning the description) written to ``out``."""
    try:
        from fmu_manipulation_toolbox.assembly import Assembly
    except ImportError:  # pragma: no cover - a dependency
        raise FMUFileError("a single closed-loop FMU needs fmu-manipulation-toolbox "
                           "(pip install fmu-manipulation-toolbox)") from None
    with tempfile.TemporaryDirectory(prefix="fuzzyride-container-") as tmp:
        folder = Path(tmp)
        description = folder / "closed_loop.json"
        description.write_text(json.dumps(lay_out(folder)))
        # its warnings name every controller output left unconnected (the memberships,
        # by design) and the loop through the plant: expected here, so not shown
        log = logging.getLogger("fmu_manipulation_toolbox")
        level, log.level = log.level, logging.ERROR
        try:
            assembly = Assembly(description, default_step_size=step, fmu_directory=folder)
            assembly.make_fmu()
        except Exception as exc:  # noqa: BLE001 - the toolbox's own error types vary
            raise FMUFileError(f"fmu-manipulation-toolbox could not build the container: "
                               f"{exc}") from None
        finally:
            log.setLevel(level)
        built = folder / name
        if not built.is_file():
            raise FMUFileError("fmu-manipulation-toolbox wrote no container FMU")
        atomic_write(out, built.read_bytes())
    return out
