"""The native FMUs on win64: their sources cross-compiled with MinGW-w64, run under Wine.

    python benchmarks/native_win64.py [--out DIR] [--amplitude 0.11] [--json]

Needs ``x86_64-w64-mingw32-gcc`` and Wine (Debian: ``apt-get install gcc-mingw-w64-x86-64
wine64``). What it does:

1. builds the three native FMUs here (``ensure_fmus(..., kind="native")``) and
   cross-compiles each one's own ``sources/`` (config.h and GUID included) into
   ``<model>.dll``: NATIVE_CFLAGS without -fPIC, ``-shared -static-libgcc``; the FMI
   functions are exported by fmi2Functions.h's FMI2_Export (``__declspec(dllexport)``
   under _WIN32), checked in the DLL's export table;
2. writes ``win64/<model>.fmu``: the FMU with ``binaries/win64/<model>.dll`` added;
3. compiles a small C master (LOADER_C below: LoadLibrary/GetProcAddress on Windows,
   dlopen/dlsym elsewhere) for win64 and for this machine, and runs the quarter-car closed
   loop (plant + controller, paper-C2fs start values from
   ``resolve_design("paper-C2fs").controller_start_values()``, the 11 cm bump, fixed
   5e-5 s step) as our master's BumpRunner does: from the bump's start (start_at_bump,
   0.5 s) to 1.5 s, Gauss-Seidel (plant outputs -> controller inputs -> controller's u,
   F_cmd -> plant's u -> step controller, step plant). The DLLs and the .so are taken out
   of the FMUs. Start values and times go to the loader in a text file as the IEEE-754
   bit patterns of the doubles, and it prints the peaks the same way: no decimal
   conversion by either C runtime in between;
4. compares the peaks |body_acc|, |z1|, |F| of the win64 loader (Wine), of the same loader
   on Linux (the .so) and of our master
   (``BumpRunner(design, fmus=native, step=5e-5).run(0.11)``).

The work folder (default: a temporary one) keeps the FMUs, the DLLs, the loader and its
input. Wine runs in a prefix of its own in that folder (WINEPREFIX), quiet (WINEDEBUG).
Not run by CI; tests/interop/test_native_win64.py (slow) runs the same.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

MINGW_CC = "x86_64-w64-mingw32-gcc"
MINGW_OBJDUMP = "x86_64-w64-mingw32-objdump"
DESIGN = "paper-C2fs"
AMPLITUDE = 0.11  # m
STEP = 5e-5  # s
PEAKS = ("body_acc", "z1", "F")

#: The master in C. Its input file: one record a line, tokens separated by spaces;
#: doubles as 16 hex digits of their bits. Prints one line per peak, "peak NAME BITS %.17g",
#: and "steps N"; with a record "trace PATH" it writes every communication point's plant
#: outputs and controller outputs there (raw little-endian doubles, one row a point).
LOADER_C = r"""
/* A fixed-step co-simulation master of two FMI 2.0 CS FMUs (plant, controller), written
 * for benchmarks/native_win64.py: the loop of fuzzyride's ClosedLoop._loop. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE lib_t;
static lib_t lib_open(const char *path) { return LoadLibraryA(path); }
static void *lib_sym(lib_t lib, const char *name)
{
    return (void *)GetProcAddress(lib, name);
}
#else
#include <dlfcn.h>
typedef void *lib_t;
static lib_t lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(lib_t lib, const char *name) { return dlsym(lib, name); }
#endif

#define MAXV 256

typedef struct {
    lib_t lib;
    fmi2Component c;
    char path[1024], guid[128], name[64];
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_int;
    fmi2SetBooleanTYPE *set_bool;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    int nr, ni, nb;
    fmi2ValueReference rvr[MAXV], ivr[MAXV], bvr[MAXV];
    fmi2Real rval[MAXV];
    fmi2Integer ival[MAXV];
    fmi2Boolean bval[MAXV];
} fmu_t;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void)env;
    fprintf(stderr, "[%s %d %s] ", name ? name : "?", (int)status, category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static double from_bits(const char *hex)
{
    unsigned long long bits = 0;
    double x;
    for (; *hex; hex++) {
        int c = *hex, d = c >= '0' && c <= '9' ? c - '0'
                       : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
        if (d < 0) {
            fprintf(stderr, "bad hex digit in %s\n", hex);
            exit(2);
        }
        bits = bits << 4 | (unsigned long long)d;
    }
    memcpy(&x, &bits, sizeof x);
    return x;
}

static void print_bits(const char *what, double x)
{
    unsigned long long bits;
    char hex[17];
    int i;
    memcpy(&bits, &x, sizeof bits);
    for (i = 15; i >= 0; i--, bits >>= 4)
        hex[i] = "0123456789abcdef"[bits & 15u];
    hex[16] = '\0';
    printf("peak %s %s %.17g\n", what, hex, x);
}

static void *need(fmu_t *f, const char *name)
{
    void *p = lib_sym(f->lib, name);
    if (!p) {
        fprintf(stderr, "%s: no function %s\n", f->path, name);
        exit(3);
    }
    return p;
}

static void load(fmu_t *f)
{
    f->lib = lib_open(f->path);
    if (!f->lib) {
        fprintf(stderr, "cannot load %s\n", f->path);
        exit(3);
    }
    f->instantiate = (fmi2InstantiateTYPE *)need(f, "fmi2Instantiate");
    f->setup = (fmi2SetupExperimentTYPE *)need(f, "fmi2SetupExperiment");
    f->enter = (fmi2EnterInitializationModeTYPE *)need(f, "fmi2EnterInitializationMode");
    f->exit_ = (fmi2ExitInitializationModeTYPE *)need(f, "fmi2ExitInitializationMode");
    f->get_real = (fmi2GetRealTYPE *)need(f, "fmi2GetReal");
    f->set_real = (fmi2SetRealTYPE *)need(f, "fmi2SetReal");
    f->set_int = (fmi2SetIntegerTYPE *)need(f, "fmi2SetInteger");
    f->set_bool = (fmi2SetBooleanTYPE *)need(f, "fmi2SetBoolean");
    f->do_step = (fmi2DoStepTYPE *)need(f, "fmi2DoStep");
    f->terminate = (fmi2TerminateTYPE *)need(f, "fmi2Terminate");
    f->free_instance = (fmi2FreeInstanceTYPE *)need(f, "fmi2FreeInstance");
}

static void check(fmi2Status s, fmu_t *f, const char *what, double t)
{
    if (s > fmi2Warning) {
        fprintf(stderr, "%s: %s returned %d at t=%.17g\n", f->name, what, (int)s, t);
        exit(4);
    }
}

static void init(fmu_t *f, double t0, double t1)
{
    f->c = f->instantiate(f->name, fmi2CoSimulation, f->guid, NULL, &callbacks, fmi2False,
                          fmi2False);
    if (!f->c) {
        fprintf(stderr, "%s: fmi2Instantiate failed\n", f->name);
        exit(4);
    }
    check(f->setup(f->c, fmi2False, 0.0, t0, fmi2True, t1), f, "fmi2SetupExperiment", t0);
    check(f->enter(f->c), f, "fmi2EnterInitializationMode", t0);
    if (f->nr)
        check(f->set_real(f->c, f->rvr, (size_t)f->nr, f->rval), f, "fmi2SetReal", t0);
    if (f->ni)
        check(f->set_int(f->c, f->ivr, (size_t)f->ni, f->ival), f, "fmi2SetInteger", t0);
    if (f->nb)
        check(f->set_bool(f->c, f->bvr, (size_t)f->nb, f->bval), f, "fmi2SetBoolean", t0);
    check(f->exit_(f->c), f, "fmi2ExitInitializationMode", t0);
}

static int read_vrs(FILE *in, fmi2ValueReference *vr)
{
    int n, k;
    unsigned int v;
    if (fscanf(in, "%d", &n) != 1 || n < 0 || n > MAXV)
        exit(2);
    for (k = 0; k < n; k++) {
        if (fscanf(in, "%u", &v) != 1)
            exit(2);
        vr[k] = v;
    }
    return n;
}

int main(int argc, char **argv)
{
    static fmu_t plant, ctrl;
    fmi2ValueReference p_out[MAXV], c_in[MAXV], c_out[MAXV], p_in[1];
    fmi2Real y[MAXV], u[MAXV], peak[MAXV];
    char key[64], a[1024], b[1024], c[64], peak_name[MAXV][64], trace[1024] = "";
    FILE *out = NULL;
    int np = 0, nc_in = 0, nc_out = 0, npk = 0, peak_at[MAXV];
    long n = 0, k, i;
    double t0 = 0.0, t1 = 0.0, h = 0.0, t;
    FILE *in;
    if (argc != 2 || !(in = fopen(argv[1], "r"))) {
        fprintf(stderr, "usage: loader INPUT\n");
        return 2;
    }
    strcpy(plant.name, "plant");
    strcpy(ctrl.name, "controller");
    while (fscanf(in, "%63s", key) == 1) {
        if (!strcmp(key, "fmu")) {  /* fmu plant|controller PATH GUID */
            if (fscanf(in, "%63s %1023s %1023s", c, a, b) != 3)
                return 2;
            fmu_t *f = !strcmp(c, "plant") ? &plant : &ctrl;
            strcpy(f->path, a);
            strcpy(f->guid, b);
        } else if (!strcmp(key, "time")) {  /* time T0 T1 H N */
            if (fscanf(in, "%1023s %1023s %63s %ld", a, b, c, &n) != 4)
                return 2;
            t0 = from_bits(a);
            t1 = from_bits(b);
            h = from_bits(c);
        } else if (!strcmp(key, "start")) {  /* start plant|controller R|I|B VR VALUE */
            unsigned int vr;
            char who[64];
            if (fscanf(in, "%63s %63s %u %1023s", who, c, &vr, a) != 4)
                return 2;
            fmu_t *f = !strcmp(who, "plant") ? &plant : &ctrl;
            if (c[0] == 'R') {
                f->rvr[f->nr] = vr;
                f->rval[f->nr++] = from_bits(a);
            } else if (c[0] == 'I') {
                f->ivr[f->ni] = vr;
                f->ival[f->ni++] = atoi(a);
            } else {
                f->bvr[f->nb] = vr;
                f->bval[f->nb++] = atoi(a) ? fmi2True : fmi2False;
            }
        } else if (!strcmp(key, "plant_outputs")) {
            np = read_vrs(in, p_out);
        } else if (!strcmp(key, "controller_inputs")) {
            nc_in = read_vrs(in, c_in);
        } else if (!strcmp(key, "controller_outputs")) {
            nc_out = read_vrs(in, c_out);
        } else if (!strcmp(key, "plant_input")) {
            if (read_vrs(in, p_in) != 1)
                return 2;
        } else if (!strcmp(key, "trace")) {  /* trace PATH */
            if (fscanf(in, "%1023s", trace) != 1)
                return 2;
        } else if (!strcmp(key, "peak")) {  /* peak NAME INDEX-IN-PLANT-OUTPUTS */
            if (fscanf(in, "%63s %d", peak_name[npk], &peak_at[npk]) != 2)
                return 2;
            peak[npk++] = 0.0;
        } else {
            fprintf(stderr, "unknown record %s\n", key);
            return 2;
        }
    }
    fclose(in);
    load(&plant);
    load(&ctrl);
    init(&plant, t0, t1);
    init(&ctrl, t0, t1);
    if (trace[0] && !(out = fopen(trace, "wb"))) {
        fprintf(stderr, "cannot write %s\n", trace);
        return 2;
    }
    for (k = 0; k <= n; k++) {
        t = t0 + (double)k * h;
        check(plant.get_real(plant.c, p_out, (size_t)np, y), &plant, "fmi2GetReal", t);
        for (i = 0; i < npk; i++) {
            double v = y[peak_at[i]] < 0.0 ? -y[peak_at[i]] : y[peak_at[i]];
            if (v > peak[i])
                peak[i] = v;
        }
        check(ctrl.set_real(ctrl.c, c_in, (size_t)nc_in, y), &ctrl, "fmi2SetReal", t);
        check(ctrl.get_real(ctrl.c, c_out, (size_t)nc_out, u), &ctrl, "fmi2GetReal", t);
        if (out && (fwrite(y, sizeof *y, (size_t)np, out) != (size_t)np
                    || fwrite(u, sizeof *u, (size_t)nc_out, out) != (size_t)nc_out)) {
            fprintf(stderr, "cannot write %s\n", trace);
            return 2;
        }
        if (k == n)
            break;
        check(plant.set_real(plant.c, p_in, 1, u), &plant, "fmi2SetReal", t);
        check(ctrl.do_step(ctrl.c, t, h, fmi2True), &ctrl, "fmi2DoStep", t);
        check(plant.do_step(plant.c, t, h, fmi2True), &plant, "fmi2DoStep", t);
    }
    for (i = 0; i < npk; i++)
        print_bits(peak_name[i], peak[i]);
    printf("steps %ld\n", n);
    if (out && fclose(out) != 0)
        return 2;
    plant.terminate(plant.c);
    ctrl.terminate(ctrl.c);
    plant.free_instance(plant.c);
    ctrl.free_instance(ctrl.c);
    return 0;
}
"""


def bits(x: float) -> str:
    return struct.pack(">d", float(x)).hex()


def from_bits(hex_: str) -> float:
    return struct.unpack(">d", bytes.fromhex(hex_))[0]


def win64_cflags() -> tuple[str, ...]:
    """NATIVE_CFLAGS without -fPIC (PE code is position-independent as it is)."""
    from fuzzyride.fmus.native_build import NATIVE_CFLAGS

    return tuple(f for f in NATIVE_CFLAGS if f != "-fPIC")


def wine_command() -> str | None:
    """The 64-bit Wine loader: wine64 on PATH, Debian's /usr/lib/wine/wine64, or wine."""
    for name in ("wine64", "/usr/lib/wine/wine64", "wine"):
        found = shutil.which(name)
        if found:
            return found
    return None


def missing_tools() -> str | None:
    """Why this machine cannot run the win64 check (None: it can)."""
    if not shutil.which(MINGW_CC):
        return f"no {MINGW_CC} (Debian: apt-get install gcc-mingw-w64-x86-64)"
    if not wine_command():
        return "no Wine (Debian: apt-get install wine64)"
    return None


def _run(cmd, **kw) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n"
                           f"{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return proc


#: The FMI 2.0 functions every CS FMU exports (fmi2Functions.h, common and CS parts).
FMI2_CS_FUNCTIONS = (
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal",
    "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger",
    "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate", "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives", "fmi2DoStep",
    "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus",
)


def dll_exports(dll: Path) -> list[str]:
    """The names in a PE DLL's export table (objdump -p)."""
    out = _run([MINGW_OBJDUMP, "-p", dll]).stdout
    table = out.split("[Ordinal/Name Pointer] Table", 1)
    if len(table) < 2:
        return []
    names = []
    for line in table[1].splitlines()[1:]:
        m = re.match(r"\s*\[\s*\d+\]\s+(\S+)\s*$", line)
        if not m:
            break
        names.append(m.group(1))
    return names


def dll_imports(dll: Path) -> list[str]:
    return re.findall(r"DLL Name: (\S+)", _run([MINGW_OBJDUMP, "-p", dll]).stdout)


def cross_compile(fmu: Path, work: Path) -> Path:
    """``<model>.dll`` from the FMU's own sources/ (its config.h: its GUID), for win64."""
    from fuzzyride.fmus.native_build import fmi_headers

    model = fmu.stem
    src = work / "src" / model
    if src.exists():
        shutil.rmtree(src)
    with zipfile.ZipFile(fmu) as z:
        for name in z.namelist():
            if name.startswith("sources/"):
                z.extract(name, work / "src" / "_x")
    shutil.move(work / "src" / "_x" / "sources", src)
    shutil.rmtree(work / "src" / "_x")
    dll = work / "dll" / f"{model}.dll"
    dll.parent.mkdir(parents=True, exist_ok=True)
    _run([MINGW_CC, "-shared", *win64_cflags(), "-static-libgcc", f"-I{src}",
          f"-I{fmi_headers()}", "-o", dll, *sorted(src.glob("*.c")), "-lm"])
    missing = set(FMI2_CS_FUNCTIONS) - set(dll_exports(dll))
    if missing:
        raise RuntimeError(f"{dll} does not export {sorted(missing)}")
    return dll


def add_win64_binary(fmu: Path, dll: Path, out: Path) -> Path:
    """A copy of ``fmu`` at ``out`` with ``binaries/win64/<model>.dll`` added."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename != f"binaries/win64/{dll.name}":
                dst.writestr(info, src.read(info))
        dst.write(dll, f"binaries/win64/{dll.name}")
    return out


def compile_loader(work: Path, win64: bool) -> Path:
    from fuzzyride.fmus.binaries import c_compiler
    from fuzzyride.fmus.native_build import NATIVE_CFLAGS, fmi_headers

    source = work / "loader.c"
    source.write_text(LOADER_C)
    if win64:
        exe = work / "loader.exe"
        _run([MINGW_CC, *win64_cflags(), "-static-libgcc", f"-I{fmi_headers()}", "-o", exe,
              source])
    else:
        exe = work / "loader"
        _run([c_compiler(), *NATIVE_CFLAGS, f"-I{fmi_headers()}", "-o", exe, source, "-ldl"])
    return exe


@dataclass
class Variables:
    guid: str
    by_name: dict = field(default_factory=dict)  # name -> (vr, type)


def read_variables(fmu: Path) -> Variables:
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    out = Variables(root.get("guid"))
    for v in root.iter("ScalarVariable"):
        out.by_name[v.get("name")] = (int(v.get("valueReference")), v[0].tag)
    return out


def wiring(ctrl_values: dict):
    """Our master's quarter-car wiring for these controller start values (its z3 source)."""
    from fuzzyride.cosim.wiring import QUARTER_CAR

    return QUARTER_CAR.reading([ctrl_values.get("z3_source", 0)])


#: The controller outputs the loader reads at each point, u first (BumpRunner.run's).
CONTROLLER_READ = ("u", "F_cmd")


def loader_input(plant: Variables, ctrl: Variables, paths: tuple[str, str],
                 plant_values: dict, ctrl_values: dict, t0: float, t1: float, h: float,
                 n: int, trace: str | None = None) -> str:
    """The loader's input: the two FMUs, the times, start values and the wiring of
    fuzzyride's quarter car (:func:`wiring`; the controller's CONTROLLER_READ read)."""
    from fuzzyride.cosim.wiring import CONTROLLER_INPUTS

    w = wiring(ctrl_values)
    lines = [f"fmu plant {paths[0]} {plant.guid}", f"fmu controller {paths[1]} {ctrl.guid}",
             f"time {bits(t0)} {bits(t1)} {bits(h)} {n}"]
    if trace:
        lines.append(f"trace {trace}")
    for who, variables, values in (("plant", plant, plant_values),
                                   ("controller", ctrl, ctrl_values)):
        for name, value in values.items():
            vr, typ = variables.by_name[name]
            if typ == "Real":
                lines.append(f"start {who} R {vr} {bits(value)}")
            elif typ == "Integer":
                lines.append(f"start {who} I {vr} {int(value)}")
            else:
                lines.append(f"start {who} B {vr} {int(bool(value))}")
    outputs = list(w.outputs)
    lines.append("plant_outputs " + " ".join(
        [str(len(outputs)), *(str(plant.by_name[s][0]) for s in outputs)]))
    # the controller's inputs are the plant's first outputs (its corner's state)
    assert tuple(outputs[: len(CONTROLLER_INPUTS)]) == w.state[0]
    lines.append("controller_inputs " + " ".join(
        [str(len(CONTROLLER_INPUTS)), *(str(ctrl.by_name[s][0]) for s in CONTROLLER_INPUTS)]))
    lines.append("controller_outputs " + " ".join(
        [str(len(CONTROLLER_READ)), *(str(ctrl.by_name[s][0]) for s in CONTROLLER_READ)]))
    lines.append(f"plant_input 1 {plant.by_name['u'][0]}")
    lines += [f"peak {s} {outputs.index(s)}" for s in PEAKS]
    return "\n".join(lines) + "\n"


def parse_loader(stdout: str) -> dict[str, float]:
    peaks = {}
    for line in stdout.splitlines():
        parts = line.split()
        if parts[:1] == ["peak"]:
            peaks[parts[1]] = from_bits(parts[2])
    return peaks


def compare_traces(theirs: np.ndarray, ours: np.ndarray, names) -> dict:
    """How a loader's record differs from our master's trace (same rows, same columns):
    samples differing in any bit, and the largest difference relative to each signal's
    peak magnitude."""
    if theirs.shape != ours.shape:
        return {"shape": list(theirs.shape), "expected": list(ours.shape)}
    differ = theirs.view(np.uint64) != ours.view(np.uint64)
    scale = np.maximum(np.abs(ours).max(axis=0), np.finfo(float).tiny)
    rel = np.abs(theirs - ours).max(axis=0) / scale
    return {"samples": int(ours.size), "differing_samples": int(differ.sum()),
            "differing_signals": [s for s, d in zip(names, differ.any(axis=0), strict=True) if d],
            "max_relative_to_peak": float(rel.max())}


def _extract(fmu: Path, member: str, dest: Path) -> Path:
    dest.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as z:
        dest.write_bytes(z.read(member))
    return dest


def wine_env(prefix: Path) -> dict:
    return {**os.environ, "WINEPREFIX": str(prefix), "WINEDEBUG": "-all",
            "WINEDLLOVERRIDES": "mscoree,mshtml="}


def stop_wineserver(prefix: Path) -> None:
    """End the wineserver of our own prefix (it lingers a few seconds otherwise)."""
    server = shutil.which("wineserver") or shutil.which("/usr/lib/wine/wineserver64")
    if server and prefix.exists():
        subprocess.run([server, "-k"], env=wine_env(prefix), capture_output=True, timeout=60)


def run(work: Path, amplitude: float = AMPLITUDE, step: float = STEP) -> dict:
    """Everything of the module docstring in ``work``; a dict of the figures."""
    from fuzzyride.cosim.scenarios import BUMP_START, BumpRunner
    from fuzzyride.fmus.build import ensure_fmus
    from fuzzyride.fmus.interface import CONTROLLER_MODEL, PLANT_MODEL
    from fuzzyride.fmus.layout import fmu_paths
    from fuzzyride.synthesis.design import resolve_design

    reason = missing_tools()
    if reason:
        raise RuntimeError(reason)
    work.mkdir(parents=True, exist_ok=True)
    timings = {}
    t = time.perf_counter()
    native = ensure_fmus(work / "fmus", kind="native")
    timings["native_build_s"] = time.perf_counter() - t

    t = time.perf_counter()
    win = {}
    for fmu in (native.plant, native.controller, native.vehicle):
        dll = cross_compile(fmu, work)
        win[fmu.stem] = add_win64_binary(fmu, dll, work / "win64" / fmu.name)
    win_paths = fmu_paths(work / "win64")
    exe = compile_loader(work, win64=True)
    host_exe = compile_loader(work, win64=False)
    timings["cross_compile_s"] = time.perf_counter() - t

    design = resolve_design(DESIGN)
    ctrl_values = design.controller_start_values()
    plant_values = {"passive": False, "bump_amplitude": float(amplitude)}
    t0, t1 = BUMP_START, 1.5
    n = int(round((t1 - t0) / step))
    plant_vars = read_variables(win_paths.plant)
    ctrl_vars = read_variables(win_paths.controller)

    # win64: the DLLs out of the win64 FMUs, beside the loader (paths relative to it)
    run_dir = work / "run-win64"
    for model, fmu in ((PLANT_MODEL, win_paths.plant), (CONTROLLER_MODEL, win_paths.controller)):
        _extract(fmu, f"binaries/win64/{model}.dll", run_dir / f"{model}.dll")
    shutil.copy(exe, run_dir / exe.name)
    (run_dir / "input.txt").write_text(loader_input(
        plant_vars, ctrl_vars, (f".\\{PLANT_MODEL}.dll", f".\\{CONTROLLER_MODEL}.dll"),
        plant_values, ctrl_values, t0, t1, step, n, trace="trace.bin"))
    prefix = work / "wineprefix"
    wine = wine_command()
    t = time.perf_counter()
    try:
        proc = _run([wine, exe.name, "input.txt"], cwd=run_dir, env=wine_env(prefix),
                    timeout=600)
    finally:
        stop_wineserver(prefix)
    timings["wine_run_s"] = time.perf_counter() - t
    win_peaks = parse_loader(proc.stdout)

    # the same loader on this machine, on the linux64 binaries of the same FMUs
    host_dir = work / "run-linux64"
    libs = [_extract(fmu, f"binaries/linux64/{m}.so", host_dir / f"{m}.so")
            for m, fmu in ((PLANT_MODEL, win_paths.plant),
                           (CONTROLLER_MODEL, win_paths.controller))]
    (host_dir / "input.txt").write_text(loader_input(
        plant_vars, ctrl_vars, tuple(str(p) for p in libs), plant_values, ctrl_values, t0,
        t1, step, n, trace="trace.bin"))
    t = time.perf_counter()
    host_peaks = parse_loader(_run([host_exe, "input.txt"], cwd=host_dir, timeout=600).stdout)
    timings["linux_loader_s"] = time.perf_counter() - t

    t = time.perf_counter()
    with BumpRunner(design, fmus=native, step=step) as runner:
        assert runner.start_at_bump  # run() steps from BUMP_START, as the loader does
        r = runner.run(amplitude)
        timings["our_master_s"] = time.perf_counter() - t
        trace = runner.trace(amplitude, start_time=t0, record_controller=CONTROLLER_READ)
    ours = {"body_acc": r.peak_body_acc, "z1": r.peak_travel, "F": r.peak_force}
    names = [*wiring(ctrl_values).outputs, *CONTROLLER_READ]
    reference = np.column_stack([trace[s] for s in names])
    traces = {where: compare_traces(np.fromfile(folder / "trace.bin").reshape(
        -1, len(names)), reference, names)
        for where, folder in (("win64_wine", run_dir), ("linux64_loader", host_dir))}

    rel = {s: (win_peaks[s] - ours[s]) / ours[s] for s in PEAKS}
    return {
        "design": DESIGN, "amplitude": amplitude, "step": step, "start": t0, "stop": t1,
        "steps": n, "ours": ours, "win64_wine": win_peaks, "linux64_loader": host_peaks,
        "relative_win64_vs_ours": rel,
        "bit_for_bit_win64": all(bits(win_peaks[s]) == bits(ours[s]) for s in PEAKS),
        "bit_for_bit_linux_loader": all(bits(host_peaks[s]) == bits(ours[s]) for s in PEAKS),
        "traces_vs_ours": traces,
        "dll_imports": {m: dll_imports(work / "dll" / f"{m}.dll") for m in win},
        "dll_exports": {m: len(dll_exports(work / "dll" / f"{m}.dll")) for m in win},
        "win64_fmus": {m: str(p) for m, p in win.items()},
        "cflags": list(win64_cflags()), "timings": timings,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None, help="work folder (kept)")
    parser.add_argument("--amplitude", type=float, default=AMPLITUDE)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    reason = missing_tools()
    if reason:
        print(f"native_win64: {reason}", file=sys.stderr)
        return 2
    if args.out is None:
        with tempfile.TemporaryDirectory(prefix="fuzzyride-win64-") as tmp:
            out = run(Path(tmp), args.amplitude)
    else:
        out = run(args.out, args.amplitude)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{DESIGN}, {100 * args.amplitude:g} cm bump, step {STEP:g} s, "
          f"{out['start']:g}-{out['stop']:g} s ({out['steps']} steps)")
    print(f"{'peak':10}{'our master':>24}{'win64 (Wine)':>24}{'linux64 loader':>24}"
          f"{'rel. win64':>12}")
    for s in PEAKS:
        print(f"{s:10}{out['ours'][s]:24.17g}{out['win64_wine'][s]:24.17g}"
              f"{out['linux64_loader'][s]:24.17g}{out['relative_win64_vs_ours'][s]:12.3g}")
    print(f"bit for bit: win64 {out['bit_for_bit_win64']}, linux64 loader "
          f"{out['bit_for_bit_linux_loader']}")
    for where, cmp in out["traces_vs_ours"].items():
        print(f"whole trace, {where} against our master: {cmp}")
    print("DLL imports:", out["dll_imports"], "exports:", out["dll_exports"])
    print("timings [s]:", {k: round(v, 2) for k, v in out["timings"].items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
