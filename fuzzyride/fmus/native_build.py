"""Native (C) FMUs: the three models compiled from ``native/`` into FMI 2.0 Co-Simulation
FMUs that carry their sources and a binary, beside the pythonfmu ones (docs/native.md).

The C is a port of the Python model, which stays the reference: ``corner.c`` is
quarter_car.py, ``control.c`` membership.py and control_law.py, ``vehicle.c`` vehicle.py,
each function in the same operations and order. Compiled without floating-point
contraction (``NATIVE_CFLAGS``) it gives the Python model's numbers bit for bit
(tests/fmus/test_native_*.py).
"""

from __future__ import annotations

import hashlib
import importlib.util
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pythonfmu

from fuzzyride.errors import FMUFileError
from fuzzyride.files import atomic_open

from .binaries import NATIVE, c_compiler
from .interface import CONTROLLER_MODEL, PLANT_MODEL, VEHICLE_PLANT_MODEL
from .layout import (
    CORE_MODULES,
    HERE,
    SLAVES,
    FMUPaths,
    default_fmu_dir,
    fmu_paths,
    resource_text,
)

#: The physics, no FMI in it (corner.c: the quarter car; control.c: the controller's law;
#: vehicle.c: the full car's body on four corners).
PHYSICS_SOURCES = ("corner.c", "control.c", "vehicle.c")
#: C99, optimised, no floating-point contraction (a fused multiply-add rounds once where
#: the Python model rounds twice) and no fast-math: the Python model's numbers exactly.
NATIVE_CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-fPIC",
                 "-Wall", "-Wextra")


def compile_shared(sources, out: Path, *flags: str, include=(), what: str) -> Path:
    """Compile C ``sources`` into the shared library ``out`` with NATIVE_CFLAGS (and
    ``flags``, ``include`` folders); FMUFileError in one line without a compiler or when it
    fails."""
    cc = c_compiler()
    if not cc:
        raise FMUFileError(f"{what} needs a C compiler (cc or gcc, or $CC)")
    cmd = [cc, "-shared", *NATIVE_CFLAGS, *flags, *(f"-I{p}" for p in include),
           "-o", str(out), *map(str, sources), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FMUFileError(f"compiling {what} failed: {proc.stderr.strip()[-600:]}")
    return out


def compile_physics(out_dir: str | Path, *flags: str) -> Path:
    """The physics alone as a shared library ``libfuzzyride_physics.so`` in ``out_dir``: what
    the function-level tests call through ctypes, against the Python model."""
    sources = [NATIVE / s for s in PHYSICS_SOURCES]
    return compile_shared(sources, Path(out_dir) / "libfuzzyride_physics.so",
                          "-DFR_EXPORT_PHYSICS", *flags, what="the native physics")


# -- the FMUs ---------------------------------------------------------------------------
#: Per model: its file of variables' mapping (no physics, no FMI: fmi2_cs.h's hooks), its
#: header (its own state) and the physics it uses.
MODELS = {
    PLANT_MODEL: ("plant_model.c", "plant_model.h", ("corner",)),
    CONTROLLER_MODEL: ("controller_model.c", "controller_model.h", ("corner", "control")),
    VEHICLE_PLANT_MODEL: ("vehicle_model.c", "vehicle_model.h", ("corner", "vehicle")),
}
#: The FMI 2.0 Co-Simulation layer every native FMU shares.
LAYER = ("fmi2_cs.c", "fmi2_cs.h")
#: The FMU's resource holding the hash of what built it (ensure_native_fmus: stale or not).
NATIVE_FILE = "fuzzyride_native.txt"
#: Capabilities the native FMUs declare beyond pythonfmu's (docs/native.md).
NATIVE_OPTIONS = {"needsExecutionTool": "false", "canGetAndSetFMUstate": "true",
                  "canSerializeFMUstate": "true", "canBeInstantiatedOnlyOncePerProcess": "false",
                  "canHandleVariableCommunicationStepSize": "true",
                  "canNotUseMemoryManagementFunctions": "true"}
_GUID_NAMESPACE = uuid.UUID("6f1c4f3e-4b0a-4c1e-9f3a-2d8f0e4a7b11")


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 headers the binaries are compiled with (fmpy ships them;
    a host compiling the sources brings its own)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def native_hash() -> str:
    """Hash of everything a native FMU is made of: the C, this module, and what its
    modelDescription.xml comes from (the slaves' variables: interface.py and the shared
    modules, pythonfmu's version)."""
    h = hashlib.sha256(pythonfmu.__version__.encode())
    h.update(Path(__file__).read_bytes())
    for name in sorted({s for m in MODELS for s in _sources(m)} - {"config.h"}):
        h.update(name.encode())
        h.update((NATIVE / name).read_bytes())
    for name in CORE_MODULES:
        h.update((HERE / name).read_bytes())
    for _, path in sorted(SLAVES.items()):
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def _slave_instance(model: str, defaults: dict | None):
    """The pythonfmu slave of ``model`` instantiated here (as pythonfmu's builder does) with
    ``defaults`` (start values by name) applied: the one source of the variables."""
    script = SLAVES[model]
    spec = importlib.util.spec_from_file_location(f"_fuzzyride_native_{script.stem}", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    slave = getattr(module, model)(instance_name="native-build", resources=None)
    if defaults:
        from pythonfmu import Integer

        by_name = {v.name: v for v in slave.vars.values()}
        for name, value in defaults.items():
            var = by_name.get(name)
            if var is None or var.setter is None:
                raise FMUFileError(f"{model}: {name!r} is not a parameter to give a start "
                                   "value")
            var.setter(int(value) if isinstance(var, Integer) else float(value))
    return slave


def model_description(model: str, defaults: dict | None = None,
                      sources: tuple[str, ...] = ()) -> ElementTree.Element:
    """The native FMU's modelDescription.xml: the pythonfmu slave's (the same variables,
    value references, causalities, variabilities, start values, units and ModelStructure)
    with the native capabilities, a GUID derived from its content and ``sources`` listed
    under <SourceFiles>."""
    slave = _slave_instance(model, defaults)
    root = slave.to_xml(dict(NATIVE_OPTIONS))  # pythonfmu sets each on <CoSimulation>
    root.set("generationTool", f"fuzzyride native build ({native_hash()})")
    cs = root.find("CoSimulation")
    if sources:
        files = ElementTree.SubElement(cs, "SourceFiles")
        for name in sources:
            if name.endswith(".c"):
                ElementTree.SubElement(files, "File", name=name)
    # the GUID: of everything but the build's time (the same sources, the same GUID)
    date = root.attrib.pop("generationDateAndTime", None)
    root.set("guid", "")
    text = ElementTree.tostring(root)
    root.set("guid", "{" + str(uuid.uuid5(_GUID_NAMESPACE, hashlib.sha256(text).hexdigest()))
             + "}")
    if date is not None:
        root.set("generationDateAndTime", date)
    return root


def _c_name(name: str) -> str:
    return re.sub(r"\W", "_", name).strip("_")


def config_header(model: str, root: ElementTree.Element) -> str:
    """config.h of ``model``'s FMU from its modelDescription.xml: identifier, GUID, a
    VR_<name> per variable, arrays of the indexed ones (c[i], K[i,j], eta[i]) and the table
    of every variable (fmi2_cs.h's fr_variable)."""
    variables = root.findall("ModelVariables/ScalarVariable")
    header, entries, arrays = [], [], {}
    causalities = {"parameter": "FR_PARAMETER", "input": "FR_INPUT", "output": "FR_OUTPUT"}
    types = {"Real": "FR_REAL", "Integer": "FR_INTEGER", "Boolean": "FR_BOOLEAN"}
    for v in variables:
        vr, name = int(v.get("valueReference")), v.get("name")
        if vr != len(entries):
            raise FMUFileError(f"{model}: value references are not 0, 1, 2, ... ({name})")
        typed = v[0]
        start = typed.get("start", "0")
        start = {"true": "1", "false": "0"}.get(start, start)
        unit = typed.get("unit", "")
        header.append(f"#define VR_{_c_name(name)} {vr}u")
        entries.append(f'    {{"{name}", {types[typed.tag]}, {causalities[v.get("causality")]}, '
                       f'{float(start)!r}, "{unit}"}},')
        m = re.fullmatch(r"(\w+)\[([\d,]+)\]", name)
        if m:
            arrays.setdefault(m.group(1), {})[tuple(int(i) for i in m.group(2).split(","))] = vr
    lines = [
        f"/* config.h of the native {model} FMU: generated by fuzzyride/fmus/native_build.py",
        " * from its modelDescription.xml (itself from fuzzyride/fmus/interface.py); not to "
        "be edited. */",
        "#ifndef FUZZYRIDE_CONFIG_H", "#define FUZZYRIDE_CONFIG_H", "",
        f"#define MODEL_IDENTIFIER {model}",
        f'#define MODEL_IDENTIFIER_STRING "{model}"',
        f'#define MODEL_GUID "{root.get("guid")}"',
        f'#define MODEL_HEADER "{MODELS[model][1]}"',
        f"#define N_VARIABLES {len(entries)}u", "", *header, "",
    ]
    for base, cells in arrays.items():
        keys = sorted(cells)
        if len(keys[0]) == 1:
            body = ", ".join(f"{cells[k]}u" for k in keys)
        else:
            rows = sorted({k[0] for k in keys})
            body = ", ".join("{" + ", ".join(f"{cells[k]}u" for k in keys if k[0] == r) + "}"
                             for r in rows)
        lines.append(f"#define VR_{base.upper()}_ARRAY {{{body}}}")
    lines += ["", "#ifdef FR_DEFINE_VARIABLES",
              "const fr_variable fr_variables[N_VARIABLES] = {", *entries, "};", "#endif", "",
              "#endif", ""]
    return "\n".join(lines)


def _sources(model: str) -> tuple[str, ...]:
    main, header, physics = MODELS[model]
    return (*LAYER, main, header, *(f"{p}.{x}" for p in physics for x in ("c", "h")),
            "config.h")


def build_description(model: str, sources: tuple[str, ...]) -> str:
    """sources/buildDescription.xml (FMI 2.0.4, FMI 3.0's format): the C files, C99."""
    files = "\n".join(f'      <SourceFile name="{s}"/>' for s in sources if s.endswith(".c"))
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration modelIdentifier="{model}">\n'
            '    <SourceFileSet language="C99">\n'
            f"{files}\n"
            "    </SourceFileSet>\n"
            "  </BuildConfiguration>\n"
            "</fmiBuildDescription>\n")


def native_reason() -> str | None:
    """Why this machine builds no native FMUs (None: it does)."""
    if not sys.platform.startswith("linux"):
        return f"the native FMUs' binaries are compiled on Linux (this is {sys.platform})"
    if not c_compiler():
        return "no C compiler (cc or gcc, or $CC) to compile the native FMUs"
    return None


def build_native_fmu(model: str, out_dir: str | Path, defaults: dict | None = None,
                     extra_flags: tuple[str, ...] = ()) -> Path:
    """Build the native ``model`` FMU into ``out_dir``: modelDescription.xml, sources/ (the
    C, config.h, buildDescription.xml) and binaries/linux64/<model>.so compiled here.
    ``defaults``: start values by variable name (an exported design). FMUFileError in one
    line without a compiler (native_reason)."""
    reason = native_reason()
    if reason:
        raise FMUFileError(f"cannot build the native {model} FMU: {reason}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sources = _sources(model)
    root = model_description(model, defaults, sources)
    with tempfile.TemporaryDirectory(prefix="fuzzyride-native-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name in sources[:-1]:
            shutil.copy2(NATIVE / name, src / name)
        (src / "config.h").write_text(config_header(model, root))
        (src / "buildDescription.xml").write_text(build_description(model, sources))
        binary = compile_shared([src / s for s in sources if s.endswith(".c")],
                                Path(tmp) / f"{model}.so", "-fvisibility=hidden",
                                *extra_flags,
                                include=(src, fmi_headers()), what=f"the native {model} FMU")
        dest = out / f"{model}.fmu"
        ElementTree.indent(root)
        with atomic_open(dest, binary=True) as f, zipfile.ZipFile(f, "w",
                                                                   zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml",
                       ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True))
            for path in sorted(src.iterdir()):
                z.write(path, f"sources/{path.name}")
            z.write(binary, f"binaries/linux64/{model}.so")
            z.writestr(f"resources/{NATIVE_FILE}", native_hash() + "\n")
    return dest


def native_fmu_dir(out_dir: str | Path | None = None) -> Path:
    """Where the native FMUs of the FMU folder ``out_dir`` live: its ``native/``."""
    return (Path(out_dir) if out_dir is not None else default_fmu_dir()) / "native"


def native_fmu_hash(path: Path) -> str | None:
    """The build hash a native FMU carries, or None (not one, unreadable)."""
    return resource_text(path, NATIVE_FILE)


def build_native_fmus(out_dir: str | Path) -> FMUPaths:
    """Build the three native FMUs into ``out_dir``."""
    return FMUPaths(*(build_native_fmu(m, out_dir) for m in MODELS))


def ensure_native_fmus(out_dir: str | Path | None = None) -> FMUPaths:
    """The native FMUs of the FMU folder ``out_dir``, (re)built when missing or stale."""
    out = native_fmu_dir(out_dir)
    paths = fmu_paths(out)
    current = native_hash()
    if all(native_fmu_hash(p) == current for p in (paths.plant, paths.controller,
                                                   paths.vehicle)):
        return paths
    return build_native_fmus(out)
