"""Build the FMUs with pythonfmu: the quarter-car plant, the controller and the vehicle
plant (the full car).

Each FMU carries its slave script plus a copy of the shared modules of this package
(parameters, quarter_car, vehicle, membership, control_law, fmi_support, interface) under
the package name ``fuzzyride_fmus_<hash>``, where the hash covers every file that goes in
(the script's import of fmi_support is pointed at it), and its slave script is named with
the same hash (``quarter_car_plant_<hash>.py``: pythonfmu imports the
script by its name, and Python keeps one module per name in a process). So an FMU is
self-contained, two FMUs of one build share one copy in a process, and FMUs of different
builds never pick up each other's code. The same hash tells whether an FMU on disk is
stale (``ensure_fmus``).
"""

from __future__ import annotations

import hashlib
import json
import shutil
import sys
import tempfile
from pathlib import Path

import pythonfmu
from pythonfmu.builder import FmuBuilder

from . import binaries, native_build
from .fmi_support import SOURCE_PACKAGE
from .interface import CONTROLLER_MODEL, PLANT_MODEL, VEHICLE_PLANT_MODEL
from .layout import (  # noqa: F401 - FMUPaths and default_fmu_dir: the callers' names
    CORE_MODULES,
    DEFAULT_FMU_KIND,
    HERE,
    SLAVES,
    FMUPaths,
    default_fmu_dir,
    fmu_kind_refusal,
    fmu_paths,
    resource_text,
)

#: The FMU's resource naming its copy of the shared modules (its content hash: ensure_fmus).
CORE_FILE = "fuzzyride_core.txt"
#: Optional resource of a controller FMU: start values (by variable name) that replace the
#: slave's defaults, written by :func:`build_controller_fmu` (``fuzzyride export``).
DEFAULTS_FILE = "controller_defaults.json"


def source_hash() -> str:
    """Hash of everything that goes into the FMUs (sources, pythonfmu's version, this
    module, which lays them out, and the exit-safe binary's source if it goes in)."""
    h = hashlib.sha256(pythonfmu.__version__.encode())
    h.update(Path(__file__).read_bytes())
    if binaries.exit_safe_reason() is None:
        h.update(binaries.EXIT_SAFE_SOURCE.read_bytes())
    for name in CORE_MODULES:
        h.update(name.encode())
        h.update((HERE / name).read_bytes())
    for name, path in sorted(SLAVES.items()):
        h.update(name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def core_package_name() -> str:
    return f"fuzzyride_fmus_{source_hash()}"


def _script_for(script: Path, core: str) -> str:
    """The slave script with its import of the shared modules pointed at ``core``, the
    FMU's own copy (fmi_support.core_importer)."""
    text = script.read_text()
    source = f'importlib.import_module("{SOURCE_PACKAGE}.fmi_support")'
    if text.count(source) != 1:
        raise ValueError(f"{script}: expected one line with {source}")
    return text.replace(source, f'importlib.import_module("{core}.fmi_support")')


def _build_one(model: str, out_dir: Path, core: str, defaults: dict | None = None) -> Path:
    script = SLAVES[model]
    with tempfile.TemporaryDirectory(prefix="fuzzyride_build_") as tmp:
        stage = Path(tmp)
        pkg = stage / core
        pkg.mkdir()
        (pkg / "__init__.py").write_text('"""Shared fuzzyride modules embedded in the FMU."""\n')
        for name in CORE_MODULES:
            shutil.copy2(HERE / name, pkg / name)
        (stage / CORE_FILE).write_text(core + "\n")
        extra = []
        if defaults is not None:
            (stage / DEFAULTS_FILE).write_text(json.dumps(defaults, indent=2) + "\n")
            extra.append(stage / DEFAULTS_FILE)
        staged_script = stage / f"{script.stem}_{core.rsplit('_', 1)[-1]}.py"
        staged_script.write_text(_script_for(script, core))
        dest = out_dir / f"{model}.fmu"
        saved_path = list(sys.path)
        try:
            FmuBuilder.build_FMU(
                staged_script,
                dest=dest,
                project_files=[pkg, stage / CORE_FILE, *extra],
                needsExecutionTool=False,
            )
        finally:
            # pythonfmu leaves the script's folder on sys.path and the module imported
            sys.path[:] = saved_path
            for mod in [m for m in sys.modules
                        if m == staged_script.stem or m.split(".")[0] == core]:
                del sys.modules[mod]
        library = binaries.exit_safe_library()
        if library is not None:
            binaries.make_exit_safe(dest, library)
        return dest


def _check_kind(kind: str) -> None:
    reason = fmu_kind_refusal(kind)
    if reason:
        raise ValueError(reason)


def build_fmus(out_dir: str | Path | None = None, kind: str = DEFAULT_FMU_KIND) -> FMUPaths:
    """Build QuarterCarPlant.fmu, SuspensionController.fmu and VehiclePlant.fmu into
    ``out_dir``: pythonfmu's (``kind`` "python") or the native C ones ("native", into
    ``out_dir`` itself; ensure_fmus keeps them in its ``native/``)."""
    _check_kind(kind)
    if kind == "native":
        return native_build.build_native_fmus(
            out_dir if out_dir is not None else native_build.native_fmu_dir())
    out = Path(out_dir) if out_dir is not None else default_fmu_dir()
    out.mkdir(parents=True, exist_ok=True)
    core = core_package_name()
    return FMUPaths(plant=_build_one(PLANT_MODEL, out, core),
                    controller=_build_one(CONTROLLER_MODEL, out, core),
                    vehicle=_build_one(VEHICLE_PLANT_MODEL, out, core))


def build_controller_fmu(out_dir: str | Path, defaults: dict[str, float | int],
                         kind: str = DEFAULT_FMU_KIND) -> Path:
    """Build SuspensionController.fmu into ``out_dir`` with ``defaults`` (start values by
    variable name, e.g. ``Design.controller_start_values()``) as its parameters' defaults:
    they become the start values in modelDescription.xml and the values the slave starts
    from (also after fmi2Reset). The pythonfmu FMU carries them in its resources, the
    native one (``kind`` "native") in its generated config.h."""
    _check_kind(kind)
    if kind == "native":
        return native_build.build_native_fmu(CONTROLLER_MODEL, out_dir, dict(defaults))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return _build_one(CONTROLLER_MODEL, out, core_package_name(), defaults=dict(defaults))


def fmu_core_name(path: Path) -> str | None:
    """The embedded core package name of an FMU built here, or None if unreadable."""
    return resource_text(path, CORE_FILE)


def ensure_fmus(out_dir: str | Path | None = None, kind: str = DEFAULT_FMU_KIND) -> FMUPaths:
    """Return the FMUs of ``kind`` (layout.FMU_KINDS: "python" the pythonfmu FMUs in
    ``out_dir``, "native" the C ones in its ``native/``), (re)building them when missing
    or stale."""
    _check_kind(kind)
    if kind == "native":
        return native_build.ensure_native_fmus(out_dir)
    out = Path(out_dir) if out_dir is not None else default_fmu_dir()
    paths = fmu_paths(out)
    core = core_package_name()
    if all(fmu_core_name(p) == core for p in (paths.plant, paths.controller, paths.vehicle)):
        return paths
    return build_fmus(out)
