"""The native (C) FMUs under tools and in hosts that are not our master:

* ``fmpy validate`` finds no problem in any of the three;
* their binaries need libc and libm only (no libpython, no run path) and export the FMI
  functions only;
* as source FMUs (binaries/ removed, the sources listed in modelDescription.xml and
  sources/buildDescription.xml) ``fmpy compile`` rebuilds the quarter car's two with
  CMake, and the closed loop of the rebuilt FMUs gives the originals' paper-C2fs 5 cm
  trace bit for bit (x86_64: without -mfma the compiler cannot fuse a multiply-add, so
  CMake's Release flags, which lack -ffp-contract=off, change nothing); a rebuilt binary
  keeps its table of variables and its hooks to itself beside another rebuilt FMU in the
  process's global scope (RTLD_GLOBAL); it does not load in a host without libm (fmpy's
  CMake links none: a strict xfail, the limitation recorded);
* built with AddressSanitizer and UndefinedBehaviorSanitizer, the three run bumps (the
  bump stop hit), a car bump, a ride and the FMI misuse (the wrong states, outputs set,
  values that are not finite, refused parameters, FMU state get/set/serialise, reset, two
  instances) with no report; and the same set-up does report a fault in a library, so
  the check can fail;
* a C host without Python (compiled here, dlopen) runs each of them under valgrind
  memcheck - the FMI calls of a whole life, 2000 steps, state rollback - with no error
  and nothing lost; ``fmpy simulate`` of the native plant under memcheck too (slow).

(ecos, a C++ host, with the native SSPs and under strace: test_native_ecos.py.)

Each check skips, saying why, where its tool is missing."""

from __future__ import annotations

import os
import platform
import re
import shutil
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.errors import FMUFileError
from fuzzyride.fmus.binaries import c_compiler
from fuzzyride.fmus.build import ensure_fmus
from fuzzyride.fmus.layout import FMUPaths
from fuzzyride.fmus.native_build import MODELS, build_native_fmu, fmi_headers, native_reason
from fuzzyride.interop.memcheck import memcheck, parse_report, valgrind
from fuzzyride.synthesis.design import resolve_design

pytestmark = pytest.mark.skipif(native_reason() is not None,
                                reason=native_reason() or "native FMUs")

BIN = Path(sys.executable).parent
ROLES = ("plant", "controller", "vehicle")
#: The binaries' folder in an FMU (FMI 2.0, Linux x86_64).
BINARIES = "binaries/linux64/"


def _tool(name: str) -> str | None:
    return shutil.which(name, path=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")


def _needs(name: str, why: str):
    return pytest.mark.skipif(_tool(name) is None, reason=f"{why} needs {name} (not found)")


@pytest.fixture(scope="module")
def native(fmu_dir) -> FMUPaths:
    return ensure_fmus(fmu_dir, kind="native")


def _model(fmu: Path) -> str:
    return read_model_description(str(fmu)).coSimulation.modelIdentifier


def _extract(fmu: Path, out: Path) -> Path:
    """Unpack ``fmu`` into ``out``; the path of its Linux binary."""
    with zipfile.ZipFile(fmu) as z:
        z.extractall(out)
    return out / BINARIES / f"{_model(fmu)}.so"


# -- 1. fmpy validate ----------------------------------------------------------------------
@pytest.mark.parametrize("role", ROLES)
def test_fmpy_validate_finds_no_problems(native, role):
    fmu = getattr(native, role)
    assert validate_fmu(str(fmu)) == []
    cli = _tool("fmpy")
    if cli:  # the command line as a user runs it: its exit code is the count of problems
        proc = subprocess.run([cli, "validate", str(fmu)], capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "No problems found." in proc.stdout


# -- 2. what the binaries need -------------------------------------------------------------
def _readelf(*args: str) -> str:
    return subprocess.run(["readelf", "-W", *args], check=True, capture_output=True,
                          text=True).stdout


def _exported(binary: Path) -> set[str]:
    """The global symbols ``binary`` defines in its dynamic table."""
    names = set()
    for line in _readelf("--dyn-syms", str(binary)).splitlines():
        cols = line.split()
        if len(cols) >= 8 and cols[4] in ("GLOBAL", "WEAK") and cols[6] != "UND":
            names.add(cols[7].split("@")[0])
    return names


@_needs("readelf", "reading the binaries' dynamic section")
@pytest.mark.parametrize("role", ROLES)
def test_the_binaries_need_only_libc_and_libm(native, role, tmp_path):
    binary = _extract(getattr(native, role), tmp_path)
    dynamic = _readelf("-d", str(binary))
    needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dynamic))
    assert "libc.so.6" in needed and needed <= {"libc.so.6", "libm.so.6"}, needed
    assert not any("python" in n for n in needed)
    assert "RPATH" not in dynamic and "RUNPATH" not in dynamic
    exported = _exported(binary)
    assert exported and all(n.startswith("fmi2") for n in exported), sorted(exported)


# -- 3. the source FMU, rebuilt by fmpy compile --------------------------------------------
def _source_fmu(fmu: Path, out: Path) -> Path:
    """``fmu`` without its binaries/: what a host must compile."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for name in src.namelist():
            if not name.startswith("binaries/"):
                dst.writestr(name, src.read(name))
    return out


def _listed_sources(fmu: Path) -> tuple[list[str], list[str], set[str]]:
    """(<SourceFiles> of modelDescription.xml, the C files of sources/buildDescription.xml,
    the FMU's entries)."""
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        md = ElementTree.fromstring(z.read("modelDescription.xml"))
        bd = ElementTree.fromstring(z.read("sources/buildDescription.xml"))
    listed = [f.get("name") for f in md.findall("CoSimulation/SourceFiles/File")]
    built = [f.get("name") for f in bd.iter("SourceFile")]
    return listed, built, names


@pytest.fixture(scope="module")
def rebuilt(native, tmp_path_factory) -> FMUPaths:
    """The quarter car's native FMUs as source FMUs, rebuilt by ``fmpy compile``."""
    if _tool("fmpy") is None or _tool("cmake") is None:
        pytest.skip("fmpy compile needs fmpy's command line and cmake (not found)")
    out = tmp_path_factory.mktemp("rebuilt")
    paths = {}
    for role in ("plant", "controller"):
        fmu = _source_fmu(getattr(native, role), out / getattr(native, role).name)
        proc = subprocess.run([_tool("fmpy"), "compile", str(fmu)], cwd=out,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
        paths[role] = fmu
    return FMUPaths(**paths)


@pytest.mark.parametrize("role", ["plant", "controller"])
def test_the_source_fmu_lists_its_sources(native, role, tmp_path):
    fmu = _source_fmu(getattr(native, role), tmp_path / "source.fmu")
    listed, built, names = _listed_sources(fmu)
    assert "sources/buildDescription.xml" in names
    assert not any(n.startswith("binaries/") for n in names)
    c_files = sorted(n[len("sources/"):] for n in names
                     if n.startswith("sources/") and n.endswith(".c"))
    assert sorted(listed) == sorted(built) == c_files
    assert "fmi2_cs.c" in c_files and "sources/config.h" in names


def test_the_rebuilt_source_fmus_give_the_originals_trace(native, rebuilt):
    """paper-C2fs, 5 cm bump, the whole trace of every signal: bit for bit on x86_64 (no
    fused multiply-add without -mfma, which CMake's Release flags do not add); where the
    compiler may fuse (another machine, CFLAGS with -mfma or -march), within 1e-12
    relative, and a warning says it was not bit for bit."""
    for role in ("plant", "controller"):
        assert f"{BINARIES}{_model(getattr(native, role))}.so" in zipfile.ZipFile(
            getattr(rebuilt, role)).namelist()
    design = resolve_design("paper-C2fs")
    traces = []
    for f in (native, rebuilt):
        with BumpRunner(design, fmus=FMUPaths(plant=f.plant, controller=f.controller)) as r:
            traces.append(r.trace(0.05))
    ours, theirs = traces
    assert ours.names == theirs.names and len(ours.data) == len(theirs.data) > 1000
    differ = {n: float(np.max(np.abs(ours[n] - theirs[n])))
              for n in ours.names if not np.array_equal(ours[n], theirs[n])}
    cflags = os.environ.get("CFLAGS", "")
    exact = platform.machine() in ("x86_64", "AMD64") and not re.search(
        r"-mfma|-march|-ffp-contract=fast", cflags)
    if exact or not differ:
        assert differ == {}, f"not bit for bit on {platform.machine()}: {differ}"
        return
    for name in differ:
        scale = float(np.max(np.abs(ours[name])))
        np.testing.assert_allclose(theirs[name], ours[name], rtol=1e-12, atol=1e-12 * scale)
    warnings.warn(f"the rebuilt FMUs are within 1e-12 of the originals but not bit for bit "
                  f"on {platform.machine()} (CFLAGS {cflags!r}): {sorted(differ)}",
                  stacklevel=1)


# -- a C host with no Python in it -----------------------------------------------------------
HOST_C = r"""
/* A host with no Python in it: dlopens an FMI 2.0 Co-Simulation binary and drives it.
 *
 *   host [-g LIB]... LIBRARY GUID STEPS STEP [r VR X | i VR N | b VR 0/1 | u VR A | o VR]...
 *
 * -g: a library loaded first into the global scope (RTLD_GLOBAL); r, i, b: a Real, an
 * Integer, a Boolean start value (set in initialization mode); u: an input set before
 * every step to A sin(31.4 t); o: a Real output read after every step. Two instances step
 * side by side; half-way the first one's FMU state is taken and serialised (the bytes are
 * written to /dev/null: memcheck sees whether they are all defined), the second half is
 * run again from that state and, in the second instance, from its deserialised bytes:
 * every output bit for bit. Then what the FMU must refuse (a wrong GUID, doStep before
 * initialization and after terminate, an output set, a NaN input, bytes that are not a
 * state), reset and the same run again, terminate, free, dlclose. Exit 0 and "ok ..." on
 * stdout when every check holds. */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define MAXV 128

static int errors_logged;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void)env;
    if (status >= fmi2Error)
        errors_logged++;
    fprintf(stderr, "[%s] %s %d: ", category ? category : "", name ? name : "", status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

#define FAIL(...) do { fprintf(stderr, "host: " __VA_ARGS__); fputc('\n', stderr); \
                       exit(1); } while (0)
#define OK(call) do { fmi2Status s_ = (call); if (s_ != fmi2OK) \
                      FAIL("%s returned %d (line %d)", #call, s_, __LINE__); } while (0)
#define REFUSED(call) do { fmi2Status s_ = (call); if (s_ < fmi2Error) \
                      FAIL("%s returned %d, not an error (line %d)", #call, s_, __LINE__); \
                      } while (0)

static void *lib;
static void *sym(const char *name)
{
    void *f = dlsym(lib, name);
    if (!f)
        FAIL("%s: %s", name, dlerror());
    return f;
}

#define F(name) static name##TYPE *name
F(fmi2GetVersion); F(fmi2GetTypesPlatform); F(fmi2Instantiate); F(fmi2FreeInstance);
F(fmi2SetupExperiment); F(fmi2EnterInitializationMode); F(fmi2ExitInitializationMode);
F(fmi2Terminate); F(fmi2Reset); F(fmi2GetReal); F(fmi2SetReal); F(fmi2SetInteger);
F(fmi2SetBoolean); F(fmi2DoStep); F(fmi2GetFMUstate); F(fmi2SetFMUstate);
F(fmi2FreeFMUstate); F(fmi2SerializedFMUstateSize); F(fmi2SerializeFMUstate);
F(fmi2DeSerializeFMUstate);
#define LOAD(name) name = (name##TYPE *)sym(#name)

static fmi2ValueReference rv[MAXV], iv[MAXV], bv[MAXV], uv[MAXV], ov[MAXV];
static fmi2Real rx[MAXV], ux[MAXV];
static fmi2Integer ix[MAXV];
static fmi2Boolean bx[MAXV];
static size_t nr, ni, nb, nu, no;
static double h;

static void initialize(fmi2Component c)
{
    OK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    OK(fmi2EnterInitializationMode(c));
    if (nr)
        OK(fmi2SetReal(c, rv, nr, rx));
    if (ni)
        OK(fmi2SetInteger(c, iv, ni, ix));
    if (nb)
        OK(fmi2SetBoolean(c, bv, nb, bx));
    OK(fmi2ExitInitializationMode(c));
}

/* steps k0..k1-1 of c, the outputs after each into out */
static void run(fmi2Component c, int k0, int k1, double *out)
{
    fmi2Real in[MAXV];
    int k;
    size_t j;
    for (k = k0; k < k1; k++) {
        double t = k * h;
        for (j = 0; j < nu; j++)
            in[j] = ux[j] * sin(31.4 * t);
        if (nu)
            OK(fmi2SetReal(c, uv, nu, in));
        OK(fmi2DoStep(c, t, h, fmi2True));
        OK(fmi2GetReal(c, ov, no, out + (size_t)(k - k0) * no));
    }
}

int main(int argc, char **argv)
{
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component a, b;
    fmi2FMUstate state = NULL, again = NULL;
    const char *guid;
    int steps, half, i, before, first_arg = 1;
    size_t size, n;
    double *first, *second, *third, *other;
    fmi2Byte *bytes;
    fmi2Real nan_ = NAN;
    FILE *sink;

    while (first_arg + 1 < argc && !strcmp(argv[first_arg], "-g")) {
        if (!dlopen(argv[first_arg + 1], RTLD_NOW | RTLD_GLOBAL))
            FAIL("dlopen -g: %s", dlerror());
        first_arg += 2;
    }
    if (argc - first_arg < 4)
        FAIL("usage: host [-g LIB]... LIBRARY GUID STEPS STEP [r|i|b|u VR X | o VR]...");
    guid = argv[first_arg + 1];
    steps = atoi(argv[first_arg + 2]);
    h = atof(argv[first_arg + 3]);
    half = steps / 2;
    for (i = first_arg + 4; i < argc; i++) {
        char kind = argv[i][0];
        if (kind == 'o' && i + 1 < argc) {
            ov[no++] = (fmi2ValueReference)strtoul(argv[++i], NULL, 10);
        } else if (i + 2 < argc && kind && strchr("ribu", kind)) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i + 1], NULL, 10);
            double v = atof(argv[i + 2]);
            if (kind == 'r') { rv[nr] = vr; rx[nr++] = v; }
            if (kind == 'i') { iv[ni] = vr; ix[ni++] = (fmi2Integer)v; }
            if (kind == 'b') { bv[nb] = vr; bx[nb++] = v != 0.0; }
            if (kind == 'u') { uv[nu] = vr; ux[nu++] = v; }
            i += 2;
        } else {
            FAIL("bad argument %s", argv[i]);
        }
        if (nr >= MAXV || ni >= MAXV || nb >= MAXV || nu >= MAXV || no >= MAXV)
            FAIL("too many variables");
    }
    if (!no || half < 1)
        FAIL("no output to read (o VR) or too few steps");
    n = (size_t)steps * no;

    lib = dlopen(argv[first_arg], RTLD_NOW | RTLD_LOCAL);
    if (!lib)
        FAIL("dlopen: %s", dlerror());
    LOAD(fmi2GetVersion); LOAD(fmi2GetTypesPlatform); LOAD(fmi2Instantiate);
    LOAD(fmi2FreeInstance); LOAD(fmi2SetupExperiment); LOAD(fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationMode); LOAD(fmi2Terminate); LOAD(fmi2Reset);
    LOAD(fmi2GetReal); LOAD(fmi2SetReal); LOAD(fmi2SetInteger); LOAD(fmi2SetBoolean);
    LOAD(fmi2DoStep); LOAD(fmi2GetFMUstate); LOAD(fmi2SetFMUstate); LOAD(fmi2FreeFMUstate);
    LOAD(fmi2SerializedFMUstateSize); LOAD(fmi2SerializeFMUstate);
    LOAD(fmi2DeSerializeFMUstate);
    if (strcmp(fmi2GetVersion(), "2.0") || strcmp(fmi2GetTypesPlatform(), "default"))
        FAIL("version %s, types platform %s", fmi2GetVersion(), fmi2GetTypesPlatform());

    /* refused instantiations: a wrong GUID, no name, Model Exchange */
    before = errors_logged;
    if (fmi2Instantiate("x", fmi2CoSimulation, "{not-the-guid}", "", &cb, fmi2False,
                        fmi2False)
        || fmi2Instantiate("", fmi2CoSimulation, guid, "", &cb, fmi2False, fmi2False)
        || fmi2Instantiate("x", fmi2ModelExchange, guid, "", &cb, fmi2False, fmi2False))
        FAIL("an instantiation that must fail did not");
    if (errors_logged != before + 3)
        FAIL("the refused instantiations logged %d errors, not 3", errors_logged - before);

    a = fmi2Instantiate("a", fmi2CoSimulation, guid, "", &cb, fmi2False, fmi2True);
    b = fmi2Instantiate("b", fmi2CoSimulation, guid, "", &cb, fmi2False, fmi2False);
    if (!a || !b)
        FAIL("fmi2Instantiate returned NULL");
    REFUSED(fmi2DoStep(a, 0.0, h, fmi2True)); /* before initialization */
    OK(fmi2Reset(a));
    initialize(a);
    initialize(b);

    first = calloc(n, sizeof *first);
    second = calloc(n, sizeof *second);
    third = calloc(n, sizeof *third);
    other = calloc(n, sizeof *other);
    if (!first || !second || !third || !other)
        FAIL("out of memory");
    run(a, 0, half, first);
    run(b, 0, half, other);
    OK(fmi2GetFMUstate(a, &state));
    OK(fmi2GetFMUstate(a, &state)); /* into the state given */
    OK(fmi2SerializedFMUstateSize(a, state, &size));
    bytes = malloc(size);
    if (!bytes)
        FAIL("out of memory");
    OK(fmi2SerializeFMUstate(a, state, bytes, size));
    sink = fopen("/dev/null", "wb");
    if (!sink || fwrite(bytes, 1, size, sink) != size)
        FAIL("cannot write the state");
    fclose(sink);
    run(a, half, steps, first + (size_t)half * no);
    run(b, half, steps, other + (size_t)half * no);
    if (memcmp(first, other, n * sizeof *first))
        FAIL("the two instances differ");

    OK(fmi2SetFMUstate(a, state));
    run(a, half, steps, second);
    if (memcmp(first + (size_t)half * no, second, (n - (size_t)half * no) * sizeof *first))
        FAIL("the second half from the FMU state differs");
    REFUSED(fmi2DeSerializeFMUstate(b, bytes, size - 1, &again));
    bytes[0] ^= 1;
    REFUSED(fmi2DeSerializeFMUstate(b, bytes, size, &again));
    bytes[0] ^= 1;
    OK(fmi2DeSerializeFMUstate(b, bytes, size, &again));
    OK(fmi2DeSerializeFMUstate(b, bytes, size, &again)); /* into the state given */
    OK(fmi2SetFMUstate(b, again));
    run(b, half, steps, third);
    if (memcmp(second, third, (n - (size_t)half * no) * sizeof *first))
        FAIL("the second half from the deserialised state differs");
    OK(fmi2FreeFMUstate(a, &state));
    OK(fmi2FreeFMUstate(b, &again));
    if (state || again)
        FAIL("fmi2FreeFMUstate left the state pointer set");

    /* misuse: an output set, a NaN input, doStep in the error state and after terminate */
    before = errors_logged;
    REFUSED(fmi2SetReal(b, ov, 1, first));
    if (nu) {
        REFUSED(fmi2SetReal(b, uv, 1, &nan_));
        REFUSED(fmi2DoStep(b, steps * h, h, fmi2True));
    }
    OK(fmi2Terminate(a));
    REFUSED(fmi2DoStep(a, steps * h, h, fmi2True));
    if (errors_logged <= before)
        FAIL("the refusals logged nothing");

    /* reset: the same run again */
    OK(fmi2Reset(a));
    initialize(a);
    run(a, 0, steps, second);
    if (memcmp(first, second, n * sizeof *first))
        FAIL("the run after fmi2Reset differs");
    OK(fmi2Terminate(a));
    fmi2FreeInstance(a);
    fmi2FreeInstance(b);
    free(first);
    free(second);
    free(third);
    free(other);
    free(bytes);
    if (dlclose(lib))
        FAIL("dlclose: %s", dlerror());
    printf("ok %d steps of %zu outputs, %zu bytes of state\n", steps, no, size);
    return 0;
}
"""

#: The inputs' amplitudes in the host, by the start of their names (a valve command, a
#: road, a displacement, a force).
HOST_INPUTS = {"u": 0.01, "road_in": 0.02, "z": 0.05, "F": 3000.0}
HOST_STEPS, HOST_STEP = 2000, 5e-4


@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    cc = c_compiler()
    if cc is None:
        pytest.skip("the C host needs a C compiler (cc or gcc, or $CC)")
    folder = tmp_path_factory.mktemp("host")
    (folder / "host.c").write_text(HOST_C)
    proc = subprocess.run([cc, "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror",
                           f"-I{fmi_headers()}", "-o", str(folder / "host"),
                           str(folder / "host.c"), "-ldl", "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return folder / "host"


def host_command(host: Path, fmu: Path, binary: Path, *global_libs: Path) -> list[str]:
    """The host's command line for ``fmu`` (unpacked, its ``binary``): every input driven,
    every Real output read; the plant and the car with an 11 cm bump and the lift-off
    tire on."""
    md = read_model_description(str(fmu))
    args = []
    starts = {"bump_amplitude": ("r", "0.11"), "tire_lift_off": ("b", "1")}
    for v in md.modelVariables:
        vr = str(v.valueReference)
        if v.causality == "output" and v.type == "Real":
            args += ["o", vr]
        elif v.causality == "input":
            amp = next(a for p, a in HOST_INPUTS.items() if v.name.startswith(p))
            args += ["u", vr, repr(amp)]
        elif v.name in starts:
            kind, value = starts[v.name]
            args += [kind, vr, value]
    extra = [x for lib in global_libs for x in ("-g", str(lib))]
    return [str(host), *extra, str(binary), md.guid, str(HOST_STEPS), repr(HOST_STEP), *args]


@_needs("readelf", "reading the binaries' dynamic symbols")
def test_a_rebuilt_fmu_keeps_its_own_table_beside_another_in_the_global_scope(
        rebuilt, c_host, tmp_path):
    """fmpy's CMake build exports every symbol that is not hidden; the layer's table of
    variables and hooks are hidden in the sources themselves (fmi2_cs.c), so the rebuilt
    controller, loaded after the rebuilt plant put into the global scope (RTLD_GLOBAL, as
    some hosts load their FMUs), runs with its own. (Before: it took the plant's 34
    variables for its 81 and read past them; AddressSanitizer: SEGV in fmi2GetReal.)"""
    plant = _extract(rebuilt.plant, tmp_path / "plant")
    controller = _extract(rebuilt.controller, tmp_path / "controller")
    for binary in (plant, controller):
        exported = _exported(binary)
        assert not {"fr_variables", "fr_model_reset", "fr_model_do_step"} & exported
    proc = subprocess.run(host_command(c_host, rebuilt.controller, controller, plant),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("ok")


LOAD_ONLY_C = r"""
#include <dlfcn.h>
#include <stdio.h>
int main(int argc, char **argv)
{
    (void)argc;
    if (!dlopen(argv[1], RTLD_NOW | RTLD_LOCAL)) {
        fprintf(stderr, "%s\n", dlerror());
        return 1;
    }
    return 0;
}
"""


def _loads_without_libm(binary: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    """dlopen(RTLD_NOW) of ``binary`` in a C program linked with nothing but libc."""
    (tmp_path / "load.c").write_text(LOAD_ONLY_C)
    subprocess.run([c_compiler(), "-o", str(tmp_path / "load"), str(tmp_path / "load.c"),
                    "-ldl"], check=True)
    return subprocess.run([str(tmp_path / "load"), str(binary)], capture_output=True,
                          text=True, timeout=60)


def test_a_host_without_libm_loads_the_native_binaries(native, tmp_path):
    for role in ROLES:
        proc = _loads_without_libm(_extract(getattr(native, role), tmp_path / role), tmp_path)
        assert proc.returncode == 0, f"{role}: {proc.stderr}"


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="fmpy compile's CMakeLists links no library: the rebuilt binary "
                   "leaves cos, pow, sqrt undefined (no NEEDED libm) and loads only in a "
                   "host that has libm already (a Python process, a host linked with -lm)")
def test_a_host_without_libm_loads_the_rebuilt_binary(rebuilt, tmp_path):
    proc = _loads_without_libm(_extract(rebuilt.plant, tmp_path / "fmu"), tmp_path)
    assert proc.returncode == 0, proc.stderr


# -- 4. AddressSanitizer and UndefinedBehaviorSanitizer --------------------------------------
SANITIZE = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer",
            "-fno-sanitize-recover=undefined")
SANITIZER_REPORTS = ("ERROR: AddressSanitizer", "runtime error:", "ERROR: LeakSanitizer")

#: What the sanitized FMUs run (argv: plant, controller, vehicle); prints what it did.
SANITIZED_RUN = r"""
import math
import sys

from fmpy.fmi1 import FMICallException

from fuzzyride.cosim.fmu import FMUInstance
from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.errors import FMUError
from fuzzyride.fmus.layout import FMUPaths
from fuzzyride.synthesis.design import resolve_design

plant, controller, vehicle = sys.argv[1:4]
fmus = FMUPaths(plant=plant, controller=controller, vehicle=vehicle)
design = resolve_design("paper-C2fs")
done = []


def refused(call, *args):
    try:
        call(*args)
    except (FMICallException, FMUError):
        return True
    return False


with BumpRunner(design, fmus=fmus) as runner:
    assert runner.run(0.05).peak_body_acc > 0 and runner.run(0.11).peak_body_acc > 0
with BumpRunner(None, fmus=fmus) as runner:  # passive: the bump stop is hit
    assert runner.run(0.11).stop_contacts > 0
done.append("bumps 5, 11 cm")
with BumpRunner(design, vehicle=Vehicle.car(), fmus=fmus) as car:
    assert car.run(0.11, "diagonal").stop_contacts > 0
done.append("car bump")
road = road_from_spec("iso8608:C", speed=20.0, length=20.0, seed=1)
assert ride(design, road, fmus=fmus).rms_body_acc > 0
done.append("class C ride")

with FMUInstance(plant) as inst:
    fmu = inst.fmu
    assert refused(fmu.doStep, 0.0, 1e-4)  # before exitInitializationMode
    fmu.reset()
    inst.initialize({"bump_amplitude": 0.05})
    fmu.doStep(0.0, 1e-4)
    assert refused(fmu.setReal, [inst.vr("z1")], [0.0])  # an output
    assert refused(fmu.getReal, [10 ** 6])  # no such value reference
    assert refused(fmu.getInteger, [inst.vr("z1")])  # a Real
    assert refused(fmu.setString, [inst.vr("z1")], ["x"])  # no String variables
    assert refused(fmu.doStep, 1e-4, -1.0)  # a negative step
    fmu.reset()
    inst.initialize({"bump_amplitude": 0.05})
    fmu.doStep(0.0, 1e-4)
    fmu.terminate()
    assert refused(fmu.doStep, 1e-4, 1e-4)  # after terminate
    assert refused(fmu.terminate)
    fmu.reset()
done.append("states")

for path, values in [(plant, {"u": math.nan}), (plant, {"Mb": math.inf}),
                     (controller, {"z1": math.nan}), (vehicle, {"u_fl": math.nan})]:
    with FMUInstance(path) as inst:
        inst.call("setupExperiment", None, 0.0, None)
        inst.call("enterInitializationMode")
        assert refused(inst.set_values, values), (path, values)
        inst.fmu.reset()
with FMUInstance(plant) as inst:  # NaN between steps: the error state
    inst.initialize({"bump_amplitude": 0.05})
    inst.fmu.doStep(0.0, 1e-4)
    assert refused(inst.fmu.setReal, [inst.vr("u")], [math.nan])
    assert refused(inst.fmu.doStep, 1e-4, 1e-4)
    inst.fmu.reset()
done.append("NaN")

for path, values in [(plant, {"Mb": -1.0}), (plant, {"bump_duration": 0.0}),
                     (controller, {"n_rules": 9}), (controller, {"n_rules": 0}),
                     (controller, {"n_rules": -5}),
                     (controller, {"n_rules": 2, "c[1]": 0.05, "d[1]": 0.04}),
                     (controller, {"F1": 4000.0}), (controller, {"k_c": 0.0}),
                     (controller, {"hold_compensation": 3}),
                     (vehicle, {"seat_x": 10.0}), (vehicle, {"bump_pattern": 7}),
                     (vehicle, {"bump_pattern": -1}), (vehicle, {"Mw": -1.0})]:
    with FMUInstance(path) as inst:
        assert refused(inst.initialize, values), (path, values)
        inst.fmu.reset()
        inst.initialize({})  # the defaults after the reset
done.append("bad parameters")

for path in (plant, controller, vehicle):
    a, b = FMUInstance(path), FMUInstance(path)
    with a, b:
        for inst in (a, b):
            inst.initialize({} if path == controller else {"bump_amplitude": 0.05})
        outputs = [v.valueReference for v in a.md.modelVariables
                   if v.causality == "output" and v.type == "Real"]
        for k in range(200):
            for inst in (a, b):
                inst.fmu.doStep(k * 1e-3, 1e-3)
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        ref = [a.fmu.getReal(outputs)]
        for k in range(200, 300):
            a.fmu.doStep(k * 1e-3, 1e-3)
            ref.append(a.fmu.getReal(outputs))
        a.fmu.setFMUstate(state)
        a.fmu.freeFMUstate(state)
        again = b.fmu.deSerializeFMUstate(blob)  # a's state into b
        b.fmu.setFMUstate(again)
        b.fmu.deSerializeFMUstate(blob, again)  # into the state given
        b.fmu.freeFMUstate(again)
        for inst in (a, b):
            out = [inst.fmu.getReal(outputs)]
            for k in range(200, 300):
                inst.fmu.doStep(k * 1e-3, 1e-3)
                out.append(inst.fmu.getReal(outputs))
            assert out == ref
        assert refused(b.fmu.deSerializeFMUstate, blob[:-1])
        assert refused(b.fmu.deSerializeFMUstate, bytes(len(blob)))
        assert refused(b.fmu.deSerializeFMUstate, blob + b"x")
        a.fmu.reset()
        a.initialize({})
        a.fmu.doStep(0.0, 1e-3)
        a.fmu.terminate()
done.append("FMU state, reset, two instances")
print("; ".join(done))
"""
SANITIZED_DONE = ("bumps 5, 11 cm; car bump; class C ride; states; NaN; bad parameters; "
                  "FMU state, reset, two instances")


def _libasan() -> str | None:
    """The compiler's AddressSanitizer runtime, None where it has none."""
    cc = c_compiler()
    if cc is None:
        return None
    out = subprocess.run([cc, "-print-file-name=libasan.so"], capture_output=True,
                         text=True).stdout.strip()
    return out if os.path.isabs(out) and os.path.exists(out) else None


def _sanitized_env(tmp_path: Path) -> dict[str, str]:
    """The environment of a Python process that loads sanitized libraries: the ASan runtime
    preloaded (the interpreter is not built with it, and it must come first), leak
    detection off (CPython does not free everything at exit and LeakSanitizer would
    report the interpreter's own allocations; the FMUs' leaks are valgrind's part), its
    own FMU folder (the FMUs are unpacked there)."""
    return dict(os.environ, LD_PRELOAD=_libasan(), ASAN_OPTIONS="detect_leaks=0",
                UBSAN_OPTIONS="print_stacktrace=1", FUZZYRIDE_FMU_DIR=str(tmp_path / "cache"))


needs_asan = pytest.mark.skipif(_libasan() is None,
                                reason="the C compiler has no AddressSanitizer runtime "
                                       "(cc -print-file-name=libasan.so)")


@needs_asan
def test_the_sanitizers_find_nothing_in_the_native_fmus(tmp_path):
    """The three FMUs built with ASan and UBSan (an error aborts: -fno-sanitize-recover),
    run by SANITIZED_RUN in a Python process with the ASan runtime preloaded; leak
    detection is off there (the interpreter's own), valgrind checks the leaks."""
    try:
        sanitized = [build_native_fmu(m, tmp_path / "fmus", extra_flags=SANITIZE)
                     for m in MODELS]
    except FMUFileError as exc:
        pytest.skip(f"the compiler cannot build with the sanitizers: {exc}")
    proc = subprocess.run([sys.executable, "-c", SANITIZED_RUN, *map(str, sanitized)],
                          env=_sanitized_env(tmp_path), capture_output=True, text=True,
                          timeout=600)
    found = [r for r in SANITIZER_REPORTS if r in proc.stderr]
    assert proc.returncode == 0 and not found, proc.stderr[-4000:]
    assert proc.stdout.strip() == SANITIZED_DONE


BROKEN_C = r"""
#include <limits.h>
#include <stdlib.h>
int overflow(int n) { int *p = malloc(n * sizeof *p), r; p[n] = 1; r = p[0]; free(p);
                      return r; }
int add(int a, int b) { return a + b; }
"""
BROKEN_RUN = "import ctypes, sys; getattr(ctypes.CDLL(sys.argv[1]), sys.argv[2])(4, 2**31 - 1)"


@needs_asan
@pytest.mark.parametrize("function,report", [("overflow", "ERROR: AddressSanitizer"),
                                             ("add", "runtime error:")])
def test_the_sanitized_run_reports_a_fault_in_a_loaded_library(tmp_path, function, report):
    """The check can fail: a library built with the same flags, loaded by ctypes in the
    same environment, a heap overflow or a signed overflow in it is reported."""
    (tmp_path / "broken.c").write_text(BROKEN_C)
    lib = tmp_path / "broken.so"
    subprocess.run([c_compiler(), "-shared", "-fPIC", "-O1", *SANITIZE, "-o", str(lib),
                    str(tmp_path / "broken.c")], check=True)
    proc = subprocess.run([sys.executable, "-c", BROKEN_RUN, str(lib), function],
                          env=_sanitized_env(tmp_path), capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode != 0 and report in proc.stderr, proc.stderr[-2000:]


# -- 5. valgrind memcheck ---------------------------------------------------------------------
needs_valgrind = pytest.mark.skipif(valgrind() is None, reason="valgrind is not installed")


@needs_valgrind
@pytest.mark.parametrize("role", ROLES)
def test_the_c_host_runs_each_native_fmu_clean_under_memcheck(native, c_host, role,
                                                              tmp_path):
    """No error of any kind in the whole process (it is the host, libc and the FMU: no
    interpreter to excuse), nothing definitely or indirectly lost (every block the FMU
    allocated freed by its own functions)."""
    fmu = getattr(native, role)
    binary = _extract(fmu, tmp_path / "fmu")
    report = tmp_path / "memcheck.xml"
    proc = subprocess.run([valgrind(), "--tool=memcheck", "--leak-check=full",
                           "--show-leak-kinds=definite,indirect",
                           "--errors-for-leak-kinds=definite,indirect", "--track-origins=yes",
                           "--error-exitcode=99", "--xml=yes", f"--xml-file={report}",
                           *host_command(c_host, fmu, binary)],
                          capture_output=True, text=True, timeout=600)
    in_fmu, kinds = parse_report(report.read_text(errors="replace"))
    assert proc.returncode == 0, (proc.returncode, dict(kinds), proc.stderr[-2000:])
    assert proc.stdout.startswith(f"ok {HOST_STEPS} steps")
    assert not in_fmu and not kinds, dict(kinds)


@needs_valgrind
@pytest.mark.slow
def test_fmpy_simulate_of_the_native_plant_is_clean(native, tmp_path):
    """``fmpy simulate`` of the native plant, an 11 cm bump, under memcheck (PYTHONMALLOC=
    malloc): no invalid read, write or free in the FMU's binary (CPython's and ld.so's own
    reports are counted apart: fuzzyride/interop/memcheck.py). About 9 s."""
    if _tool("fmpy") is None:
        pytest.skip("fmpy's command line is not installed")
    out = tmp_path / "out.csv"
    result = memcheck([_tool("fmpy"), "simulate", str(native.plant), "--stop-time", "0.8",
                       "--start-values", "bump_amplitude", "0.11", "--output-file",
                       str(out)], cwd=tmp_path)
    assert result.returncode == 0, result.summary()
    assert result.clean, result.summary()
    assert out.stat().st_size > 0
