"""Export a design as a pair of FMUs ready for another tool.

``export_design(D, out)`` writes into ``out``:

* ``SuspensionController.fmu``: the controller FMU whose parameter defaults - and so the
  start values in its modelDescription.xml - are the design's (n_rules, abscissas c[i] and
  d[i], gains K[i,j], inner loop, scheduling). The values travel in the FMU's resources
  (``controller_defaults.json``), so the FMU stays self-contained; a master that sets no
  start values at all simulates the design;
* ``QuarterCarPlant.fmu``: the plant FMU (a copy of the library's build);
* ``design.toml``: the design with its gains;
* with ``single_fmu=True``, ``closed_loop.fmu``: both FMUs in one container FMU;
* with ``ssp=True``, ``closed_loop.ssp``: both FMUs, every connection, the design's and
  the plant's parameters as parameter sets and a default experiment
  (:mod:`fuzzyride.interop.ssp`), validated against the SSP 1.0 schemas;
* with a ``vehicle``, the full car instead: ``VehiclePlant.fmu`` for the plant, the same
  controller FMU (the front axle's design), ``rear_design.toml`` for a rear axle's design
  of its own and, with ``ssp=True``, ``closed_loop_car.ssp``: the vehicle plant and four
  instances of the controller FMU, each bound to its axle's design (docs/elsewhere.md);
* ``export.json``: the design's name, the files above and, with ``link_python=True``,
  the Python both FMUs are linked with (:mod:`fuzzyride.fmus.linking`: FMUs that load in
  hosts that are not Python processes with no environment variable).

A folder holds one export: the files of an earlier export that this one does not write
(an earlier ``closed_loop.ssp``) are removed.

The start values in modelDescription.xml are written so that they round-trip (Python's
repr), so the description, the FMU's defaults and the design agree to the last bit: a tool
that sets the described start values and one that sets none simulate the same.
"""

from __future__ import annotations

import json
import math
import shutil
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

from fmpy import read_model_description

from fuzzyride.errors import FMUFileError
from fuzzyride.files import atomic_write
from fuzzyride.fmus.build import DEFAULTS_FILE, FMUPaths, build_controller_fmu, ensure_fmus
from fuzzyride.fmus.interface import PLANT_MODEL, VEHICLE_PLANT_MODEL
from fuzzyride.fmus.layout import DEFAULT_FMU_KIND, fmu_kind_refusal
from fuzzyride.fmus.vehicle import VehicleParameters
from fuzzyride.synthesis.design import Design, resolve_design

#: What an export folder holds: the design's name and the files of that export.
MANIFEST = "export.json"
#: The full car's rear-axle design, when it has one of its own.
REAR_DESIGN_FILE = "rear_design.toml"


@dataclass(frozen=True)
class ExportResult:
    """Paths written by :func:`export_design` and the controller's start values."""

    controller: Path
    plant: Path
    design_file: Path
    start_values: dict[str, float | int]
    ssp: Path | None = None
    container: Path | None = None
    rear_design_file: Path | None = None


def resolve_export_design(ref: str | Path | Design) -> Design:
    """A design object, a design file or shipped name, or the output folder of
    ``fuzzyride tune`` (its ``best.toml``); gains are synthesized when missing."""
    if not isinstance(ref, Design) and Path(ref).is_dir():
        best = Path(ref) / "best.toml"
        if not best.is_file():
            raise FMUFileError(f"{ref}: a folder without best.toml (not a tuning output)")
        ref = best
    return resolve_design(ref)


def export_design(design: str | Path | Design, out_dir: str | Path, *,
                  fmus: FMUPaths | None = None, ssp: bool = False,
                  bump_amplitude: float = 0.05, link_python: bool = False,
                  single_fmu: bool = False, vehicle: VehicleParameters | None = None,
                  rear_design: str | Path | Design | None = None,
                  bump_pattern: str = "axle", speed: float | None = None,
                  kind: str = DEFAULT_FMU_KIND) -> ExportResult:
    """Write the controller FMU of ``design``, the plant FMU and the design file into
    ``out_dir`` (see the module docstring); checks the exported start values. With
    ``ssp``, also closed_loop.ssp whose plant parameter set has a bump of
    ``bump_amplitude`` [m]. ``link_python``: both FMUs linked with this Python (before
    the SSP is written, so it carries the linked FMUs). ``single_fmu``: also
    closed_loop.fmu, both FMUs in one container (:mod:`fuzzyride.interop.container`) with
    the same bump.

    ``vehicle`` (a VehicleParameters): the full car instead. VehiclePlant.fmu instead of
    the quarter car's plant, the one controller FMU (the defaults of ``design``, the front
    axle's), design.toml and, for a ``rear_design`` on the rear axle, rear_design.toml;
    with ``ssp``, closed_loop_car.ssp (:func:`fuzzyride.interop.ssp.write_car_ssp`: four
    controller instances, each bound to its axle's design; the plant's set has the bump
    of ``bump_amplitude`` [m] in ``bump_pattern`` at ``speed`` [m/s], default 20).
    ``rear_design``, ``bump_pattern`` and ``speed`` are for the car only (ValueError); the
    car's ``single_fmu`` is closed_loop_car.fmu (the vehicle plant and four controller
    instances, the rear ones with the rear design's start values, the plant's those of
    the SSP's parameter set).

    ``kind``: the FMUs exported, "python" (pythonfmu's) or "native" (the C ones: sources
    and a binary, the design's start values in the controller's modelDescription and its
    generated config.h; no ``link_python``, ValueError). ``fmus``, when given, must be of
    that kind."""
    reason = fmu_kind_refusal(kind)
    if reason:
        raise ValueError(reason)
    if kind == "native" and link_python:
        raise ValueError("link_python is for the python FMUs: the native ones embed no "
                         "Python")
    if not (math.isfinite(bump_amplitude) and bump_amplitude >= 0.0):
        raise ValueError(f"bump amplitude {bump_amplitude!r} m must be a finite number >= 0")
    car = vehicle is not None
    if not car and (rear_design is not None or speed is not None or bump_pattern != "axle"):
        raise ValueError("a rear design, a bump pattern and a speed are for the full car "
                         "(vehicle)")
    d = resolve_export_design(design)
    rear = resolve_export_design(rear_design) if rear_design is not None else None
    plant_values = None
    if car and (ssp or single_fmu):  # checked before anything is written
        from fuzzyride.interop.ssp import car_plant_start_values

        plant_values = car_plant_start_values(vehicle, bump_amplitude, bump_pattern, speed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from fuzzyride.interop.container import CAR_CONTAINER_FILE, CONTAINER_FILE
    from fuzzyride.interop.ssp import CAR_SSP_FILE, SSP_FILE

    written = {SSP_FILE: ssp and not car, CAR_SSP_FILE: ssp and car,
               CONTAINER_FILE: single_fmu and not car, CAR_CONTAINER_FILE: single_fmu and car,
               REAR_DESIGN_FILE: rear is not None}
    for name, wanted in written.items():
        if not wanted:  # an earlier export's: the folder holds one design (the plant FMUs
            # stay: the folder may be the library's FMU folder itself)
            (out / name).unlink(missing_ok=True)
    values = d.controller_start_values()
    controller = build_controller_fmu(out, values, kind=kind)
    paths = fmus or ensure_fmus(kind=kind)
    src = paths.vehicle if car else paths.plant
    if src is None:
        raise FMUFileError("no vehicle plant FMU among the FMUs given (FMUPaths.vehicle)")
    plant = out / f"{VEHICLE_PLANT_MODEL if car else PLANT_MODEL}.fmu"
    if Path(src).resolve() != plant.resolve():
        shutil.copyfile(src, plant)
    design_file = d.save(out / "design.toml")
    rear_file = rear.save(out / REAR_DESIGN_FILE) if rear is not None else None
    found = exported_start_values(controller)
    wrong = {k: (v, found.get(k)) for k, v in values.items() if found.get(k) != v}
    if wrong:  # pragma: no cover - a build problem, not a user error
        raise FMUFileError(f"{controller}: start values differ from the design: {wrong}")
    linked = None
    if link_python:
        from fuzzyride.fmus.linking import link_fmus

        linked = link_fmus(FMUPaths(plant=plant, controller=controller))
    ssp_file = None
    if ssp and car:
        from fuzzyride.interop.ssp import validate_ssp, write_car_ssp

        back = rear or d
        ssp_file = write_car_ssp(out / CAR_SSP_FILE, controller, plant, values,
                                 back.controller_start_values(), plant_values,
                                 front_name=d.name, rear_name=back.name)
        validate_ssp(ssp_file)
    elif ssp:
        from fuzzyride.interop.ssp import plant_start_values, validate_ssp, write_ssp

        ssp_file = write_ssp(out / SSP_FILE, controller, plant, values,
                             plant_start_values(bump_amplitude), design_name=d.name)
        validate_ssp(ssp_file)
    container = None
    if single_fmu and car:
        from fuzzyride.fmus.vehicle import CORNERS
        from fuzzyride.interop.container import write_car_container

        back = rear.controller_start_values() if rear is not None else {}
        container = write_car_container(
            plant, controller, out / CAR_CONTAINER_FILE, plant_values=plant_values,
            controller_values={k: {} if k.startswith("f") else back for k in CORNERS})
    elif single_fmu:
        from fuzzyride.interop.container import write_container

        container = write_container(plant, controller, out / CONTAINER_FILE,
                                    bump_amplitude=bump_amplitude,
                                    z3_source=values.get("z3_source", 0))
    files = [p.name for p in (controller, plant, design_file, rear_file, ssp_file, container)
             if p is not None]
    manifest = {"design": d.name, "files": files,
                "linked_python": asdict(linked) if linked else None}
    if car:
        manifest.update(vehicle="full", rear_design=(rear or d).name)
    atomic_write(out / MANIFEST, json.dumps(manifest, indent=2) + "\n")
    return ExportResult(controller=controller, plant=plant, design_file=design_file,
                        start_values=values, ssp=ssp_file, container=container,
                        rear_design_file=rear_file)


def exported_start_values(path: str | Path) -> dict[str, float | int]:
    """Start values of the parameters in a controller FMU's modelDescription.xml."""
    md = read_model_description(str(path), validate=False)
    out: dict[str, float | int] = {}
    for v in md.modelVariables:
        if v.causality == "parameter" and v.start is not None:
            out[v.name] = int(v.start) if v.type == "Integer" else float(v.start)
    return out


def carries_defaults(path: str | Path) -> bool:
    """Whether a controller FMU carries a design's defaults (an exported FMU)."""
    try:
        with zipfile.ZipFile(path) as z:
            return f"resources/{DEFAULTS_FILE}" in z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False
