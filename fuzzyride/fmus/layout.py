"""Where the FMUs and what goes into them live: the slave scripts, the shared modules,
the FMU folder, the two kinds of FMU (pythonfmu's and the native C ones) and the paths of
a set of FMUs. Read by both builds (build.py, native_build.py)."""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

from .interface import CONTROLLER_MODEL, PLANT_MODEL, VEHICLE_PLANT_MODEL

HERE = Path(__file__).parent
CORE_MODULES = ("parameters.py", "quarter_car.py", "vehicle.py", "membership.py",
                "control_law.py", "fmi_support.py", "interface.py")
SLAVES = {
    PLANT_MODEL: HERE / "slaves" / "quarter_car_plant.py",
    CONTROLLER_MODEL: HERE / "slaves" / "suspension_controller.py",
    VEHICLE_PLANT_MODEL: HERE / "slaves" / "vehicle_plant.py",
}
#: The kinds of FMU (``--fmus``): ``python`` the pythonfmu FMUs (the default product: the
#: Python model runs inside, in the host's interpreter), ``native`` the C FMUs built from
#: ``native/`` (sources and a binary; no Python in the host). docs/native.md says when to
#: pick which.
FMU_KINDS = ("python", "native")
DEFAULT_FMU_KIND = "python"


@dataclass(frozen=True)
class FMUPaths:
    """Paths of the FMUs: the quarter-car plant, the controller and the vehicle plant
    (None where a caller names only the first two, e.g. exported quarter-car FMUs)."""

    plant: Path
    controller: Path
    vehicle: Path | None = None


def default_fmu_dir() -> Path:
    """Where the library keeps its FMUs: $FUZZYRIDE_FMU_DIR or ~/.cache/fuzzyride/fmus."""
    env = os.environ.get("FUZZYRIDE_FMU_DIR")
    if env:
        return Path(env)
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return cache / "fuzzyride" / "fmus"


def fmu_kind_refusal(kind) -> str | None:
    """Why ``kind`` is not a kind of FMU (FMU_KINDS), or None."""
    if kind in FMU_KINDS:
        return None
    return f"fmus = {kind!r} must be one of {', '.join(FMU_KINDS)}"


def resource_text(path: Path, name: str) -> str | None:
    """The text of the FMU's ``resources/<name>`` (stripped), None if the file is not an
    FMU or has no such resource: the marks the builds leave to tell a stale FMU."""
    try:
        with zipfile.ZipFile(path) as z:
            return z.read(f"resources/{name}").decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def fmu_paths(out: Path) -> FMUPaths:
    """The three FMUs' paths in the folder ``out``."""
    return FMUPaths(plant=out / f"{PLANT_MODEL}.fmu",
                    controller=out / f"{CONTROLLER_MODEL}.fmu",
                    vehicle=out / f"{VEHICLE_PLANT_MODEL}.fmu")
