"""One FMU instance driven through fmpy, with errors turned into :class:`FMUError`, and
the fast FMI call path a stepping loop uses.

The wrapper extracts each FMU file once per process, keeps the FMU's log messages (the
instance is created with logging on, so the slaves' error reasons reach us), checks
variable names before any call, and frees the instance on every path.

The fast path (:meth:`FMUInstance.fast_calls`, :class:`FastCalls`, :func:`loop_functions`)
is fmi2GetReal, fmi2SetReal and fmi2DoStep with every argument prepared once: no Python
wrapper per call, the FMI status returned for the caller to check. It is the one place
that reads fmpy's private attributes: the loaded library's handle and name (for the
functions without ctypes prototypes) and, failing those, fmpy's table of prototyped
functions; failing that too, fmpy's public wrapper methods.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import threading
import time
import zipfile
from collections import deque
from collections.abc import Callable, Sequence
from ctypes import CDLL, byref, c_double, c_int, c_size_t, c_uint, c_void_p
from functools import partial
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from fmpy import extract, platform, read_model_description, sharedLibraryExtension
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from fuzzyride.checks import is_number
from fuzzyride.errors import FMUError, FMUFileError
from fuzzyride.fmus.build import default_fmu_dir

_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]

# One logger for all instances; messages are routed by instance name.
_logs: dict[str, deque[str]] = {}
_lock = threading.Lock()
_counter = 0


def _log_message(env, instance_name, status, category, message):  # ctypes callback
    name = instance_name.decode("utf-8", "replace") if instance_name else "?"
    text = message.decode("utf-8", "replace") if message else ""
    label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
    queue = _logs.get(name)
    if queue is not None:
        queue.append(f"[{label}] {text}")


_callbacks = fmi2CallbackFunctions()
_callbacks.logger = fmi2CallbackLoggerTYPE(_log_message)
_callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
_callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
try:  # fmpy's proxy formats printf-style messages before they reach the callback
    from fmpy.logging import addLoggerProxy

    addLoggerProxy(byref(_callbacks))
except Exception:  # noqa: BLE001 - the proxy is optional; plain messages still arrive
    pass

_extracted: dict[tuple[str, int, int], tuple[str, Any]] = {}

#: How many extracted FMUs the extraction folder keeps (least recently used go first).
KEEP_EXTRACTED = 24


def extraction_root() -> Path:
    """Where FMUs are unpacked, once per content: ``extracted/`` in the library's FMU
    folder ($FUZZYRIDE_FMU_DIR or ~/.cache/fuzzyride/fmus), never TMPDIR, so that no run
    (also one stopped by Ctrl-C or killed) leaves a folder behind there."""
    return default_fmu_dir() / "extracted"


def extract_once(path: Path) -> str:
    """The folder holding the unpacked FMU ``path``, named by its content hash: unpacked
    on first use (into a temporary folder beside it, renamed when complete, so processes
    racing for it each see a whole folder), reused by every later process. The least
    recently used beyond :data:`KEEP_EXTRACTED` are removed."""
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:20]
    root = extraction_root()
    target = root / f"{path.stem}-{digest}"
    if (target / _COMPLETE).is_file():
        os.utime(target)  # used now: kept by the pruning
        return str(target)
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".unpacking-", dir=root))
    try:
        extract(str(path), str(tmp))
        (tmp / _COMPLETE).write_text(str(path) + "\n")
        try:
            os.rename(tmp, target)
        except OSError:  # another process was first: its folder is as good as ours
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _prune(root, keep=target)
    return str(target)


_COMPLETE = ".fuzzyride-complete"


def _prune(root: Path, keep: Path) -> None:
    now = time.time()
    for d in root.glob(".unpacking-*"):  # a process killed while unpacking
        if now - d.stat().st_mtime > 3600:
            shutil.rmtree(d, ignore_errors=True)
    done = [d for d in root.iterdir() if (d / _COMPLETE).is_file() and d != keep]
    done.sort(key=lambda d: d.stat().st_mtime, reverse=True)
    for old in done[KEEP_EXTRACTED - 1:]:
        shutil.rmtree(old, ignore_errors=True)


def _fmi_version(xml: bytes, path: Path) -> str | None:
    """The fmiVersion attribute of a model description, read without fmpy's parser."""
    from xml.etree.ElementTree import ParseError, fromstring

    try:
        return fromstring(xml).get("fmiVersion")
    except ParseError as exc:
        raise FMUFileError(f"{path}: unreadable modelDescription.xml ({exc})") from None


def load_fmu(path: str | Path) -> tuple[str, Any]:
    """Extract ``path`` (once per process and file version); return (folder, model description).

    Raises FMUFileError for a missing, corrupt or non-co-simulation FMU, or one whose zip
    entries would land outside the extraction folder.
    """
    p = Path(path)
    if not p.is_file():
        raise FMUFileError(f"{p}: no such FMU file")
    st = p.stat()
    key = (str(p.resolve()), st.st_mtime_ns, st.st_size)
    if key in _extracted:
        return _extracted[key]
    try:
        with zipfile.ZipFile(p) as z:
            names = set(z.namelist())
            for entry in names:
                parts = Path(entry).parts
                if Path(entry).is_absolute() or ".." in parts:
                    raise FMUFileError(f"{p}: zip entry {entry!r} points outside the FMU")
            if "modelDescription.xml" not in names:
                raise FMUFileError(f"{p}: not an FMU (no modelDescription.xml)")
            version = _fmi_version(z.read("modelDescription.xml"), p)
            if version != "2.0":
                raise FMUFileError(f"{p}: FMI version {version}, only 2.0 is supported")
        md = read_model_description(str(p), validate=False)
    except FMUFileError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, KeyError) as exc:
        raise FMUFileError(f"{p}: corrupt FMU ({exc})") from exc
    except Exception as exc:  # lxml errors and the like from a damaged description
        raise FMUFileError(f"{p}: unreadable modelDescription.xml ({exc})") from exc
    if md.fmiVersion != "2.0":
        raise FMUFileError(f"{p}: FMI version {md.fmiVersion}, only 2.0 is supported")
    if md.coSimulation is None:
        raise FMUFileError(f"{p}: not a co-simulation FMU")
    binary = f"binaries/{platform}/{md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    if binary not in names:
        raise FMUFileError(f"{p}: no binary for this platform ({binary} is missing)")
    folder = extract_once(p)
    _extracted[key] = (folder, md)
    return folder, md


# -- the fast FMI call path -------------------------------------------------------------------
#: The FMI functions of the fast path, in the order :func:`loop_functions` returns them.
LOOP_FUNCTIONS = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")


def prototyped_function(fmu: FMU2Slave, name: str):
    """fmpy's ctypes function ``name`` (with its prototype) of ``fmu``, returning the FMI
    status unchecked. If this fmpy keeps its functions elsewhere, its wrapper method of
    that name, the status taken from the exception it raises."""
    funcs = getattr(fmu, "_functions", None)
    if isinstance(funcs, dict) and name in funcs:
        return funcs[name]
    wrapped = getattr(fmu, name)

    def call(*args):
        try:
            return wrapped(*args)
        except FMICallException as exc:
            return exc.status

    return call


def prototyped_functions(fmu: FMU2Slave) -> tuple:
    """The :data:`LOOP_FUNCTIONS` of ``fmu`` as fmpy prototypes them (the fallback of
    :func:`loop_functions`)."""
    return tuple(prototyped_function(fmu, name) for name in LOOP_FUNCTIONS)


def loop_functions(fmu: FMU2Slave) -> tuple:
    """fmi2GetReal, fmi2SetReal and fmi2DoStep of ``fmu``, each returning the FMI status
    unchecked: looked up again in the FMU's loaded library without ctypes prototypes, so
    a call converts no argument (pass ready ctypes objects: c_void_p component, c_size_t
    counts, c_double times). Without a reachable library handle, fmpy's prototyped
    functions (:func:`prototyped_functions`), which take the same objects."""
    dll = getattr(fmu, "dll", None)
    handle = getattr(dll, "_handle", None)
    if not isinstance(handle, int):
        return prototyped_functions(fmu)
    lib = CDLL(getattr(dll, "_name", None), handle=handle)
    funcs = tuple(getattr(lib, name) for name in LOOP_FUNCTIONS)
    for f in funcs:
        f.restype, f.argtypes = c_int, None
    return funcs


class FastCalls(NamedTuple):
    """The fast FMI calls of one initialised instance, every argument prepared once (see
    :meth:`FMUInstance.fast_calls`). Each call returns the FMI status and raises nothing:
    0 ok, 1 warning, > 1 discard, error or fatal (:meth:`FMUInstance.status_error`).

    Each call is a functools.partial of the ctypes function (a C object, no Python frame);
    unpacked into locals (``get, set_, step, values, array = calls``) a loop pays one
    call per FMI call, as if it called the ctypes function itself.
    """

    #: ``get()``: fmi2GetReal of the outputs into ``values``
    get: Callable[[], int]
    #: ``set(buffer)``: fmi2SetReal of the inputs from the first len(inputs) doubles of
    #: ``buffer``, a ctypes double array (another instance's ``values``)
    set: Callable[[Any], int]
    #: ``step()``: fmi2DoStep from ``clock.value`` over the step
    step: Callable[[], int]
    #: ctypes double array, the outputs in order, filled by ``get()``
    values: Any
    #: numpy view of ``values`` (no copy)
    array: np.ndarray

    @classmethod
    def prepare(cls, inst: FMUInstance, outputs: Sequence[str], inputs: Sequence[str],
                step: float | c_double, clock: c_double) -> FastCalls:
        """The calls of ``inst`` reading ``outputs``, setting ``inputs`` and stepping by
        ``step`` [s] (a number, or a c_double the caller changes between steps) from the
        time in ``clock``; FMUError if a name is not a variable."""
        out_vr = (c_uint * len(outputs))(*[inst.vr(s) for s in outputs])
        in_vr = (c_uint * len(inputs))(*[inst.vr(s) for s in inputs])
        values = (c_double * len(outputs))()
        get_real, set_real, do_step = loop_functions(inst.fmu)
        comp = c_void_p(inst.fmu.component)
        return cls(
            get=partial(get_real, comp, out_vr, c_size_t(len(outputs)), values),
            set=partial(set_real, comp, in_vr, c_size_t(len(inputs))),
            # 1: noSetFMUStatePriorToCurrentPoint (no state before t is restored)
            step=partial(do_step, comp, clock,
                         step if isinstance(step, c_double) else c_double(step), 1),
            values=values,
            array=np.ctypeslib.as_array(values),
        )


class FMUInstance:
    """A co-simulation instance of one FMU, with named access and error context."""

    def __init__(self, path: str | Path, role: str | None = None):
        global _counter
        self.path = Path(path)
        self.folder, self.md = load_fmu(self.path)
        self.model = self.md.modelName
        self.label = role or self.model
        self.vars = {v.name: v for v in self.md.modelVariables}
        with _lock:
            _counter += 1
            self.instance_name = f"{self.model}_{_counter}"
        self.log: deque[str] = deque(maxlen=200)
        _logs[self.instance_name] = self.log
        self.time = 0.0
        self.fatal = False  # an fmi2Fatal makes the instance unsafe to free (see free())
        self.fmu: FMU2Slave | None = None
        try:
            self.fmu = FMU2Slave(
                guid=self.md.guid,
                unzipDirectory=self.folder,
                modelIdentifier=self.md.coSimulation.modelIdentifier,
                instanceName=self.instance_name,
            )
            self.fmu.instantiate(callbacks=_callbacks, loggingOn=True)
        except FMUError:
            raise
        except Exception as exc:
            self._drop_library()
            raise FMUError(
                f"cannot instantiate ({exc})", fmu=self.label, function="fmi2Instantiate",
                log=tuple(self.log),
            ) from exc

    # -- helpers --------------------------------------------------------------------------
    def vr(self, name: str) -> int:
        try:
            return self.vars[name].valueReference
        except KeyError:
            raise FMUError(
                f"has no variable {name!r}", fmu=self.label, variable=name
            ) from None

    def error(self, exc: Exception, function: str, variable: str | None = None) -> FMUError:
        status = getattr(exc, "status", None)
        what = _STATUS[status] if isinstance(status, int) and 0 <= status < 6 else str(exc)
        return FMUError(
            f"{function} returned {what}", fmu=self.label, function=function, time=self.time,
            variable=variable, log=tuple(m for m in self.log if not m.startswith("[ok]")),
        )

    def status_error(self, function: str, status: int, time: float) -> FMUError:
        """The FMUError for ``status`` > 1 returned by ``function`` through the fast path
        at ``time`` [s] (a fatal status marks the instance, see free())."""
        self.time = time
        if status == 4:
            self.fatal = True
        return self.error(FMICallException(function=function, status=status), function)

    def call(self, function: str, *args, variable: str | None = None):
        """Call a method of fmpy's FMU2Slave, raising FMUError with context on failure."""
        try:
            return getattr(self.fmu, function)(*args)
        except FMICallException as exc:
            if exc.status == 4:
                self.fatal = True
            raise self.error(exc, exc.function, variable) from None

    # -- start values -----------------------------------------------------------------------
    def set_values(self, values: dict[str, float | int | bool]) -> None:
        """Set variables by name; checks names and types before the first call."""
        by_type: dict[str, tuple[list[int], list]] = {}
        for name, value in values.items():
            v = self.vars.get(name)
            if v is None:
                raise FMUError(f"has no variable {name!r}", fmu=self.label, variable=name)
            if v.type == "Real":
                if not is_number(value):
                    raise FMUError(f"{name} = {value!r} is not a number", fmu=self.label,
                                   variable=name)
                value = float(value)
            elif v.type == "Integer":
                if isinstance(value, bool) or int(value) != value:
                    raise FMUError(f"{name} = {value!r} is not an integer", fmu=self.label,
                                   variable=name)
                value = int(value)
            elif v.type == "Boolean":
                value = bool(value)
            vrs, vals = by_type.setdefault(v.type, ([], []))
            vrs.append(v.valueReference)
            vals.append(value)
        setters = {"Real": "setReal", "Integer": "setInteger", "Boolean": "setBoolean"}
        for typ, (vrs, vals) in by_type.items():
            names = [n for n in values if self.vars[n].type == typ]
            self.call(setters[typ], vrs, vals, variable=names[0] if len(names) == 1 else None)

    def get_real(self, names: list[str]) -> list[float]:
        return self.call("getReal", [self.vr(n) for n in names])

    def get_integer(self, names: list[str]) -> list[int]:
        return self.call("getInteger", [self.vr(n) for n in names])

    # -- the fast path ------------------------------------------------------------------------
    def fast_calls(self, outputs: Sequence[str], inputs: Sequence[str],
                   step: float | c_double, clock: c_double | None = None) -> FastCalls:
        """fmi2GetReal of ``outputs``, fmi2SetReal of ``inputs`` and fmi2DoStep by ``step``
        [s] from ``clock.value`` (a c_double the caller moves; several instances may share
        one), prepared once for a stepping loop; see :class:`FastCalls`. They hold this
        live instance's component: not for use after free()."""
        return FastCalls.prepare(self, outputs, inputs, step,
                                 c_double() if clock is None else clock)

    # -- life cycle ---------------------------------------------------------------------------
    def initialize(self, start_values: dict, start_time: float = 0.0,
                   stop_time: float | None = None) -> None:
        self.time = start_time
        self.log.clear()
        self.call("setupExperiment", None, start_time, stop_time)
        self.call("enterInitializationMode")
        if start_values:
            self.set_values(start_values)
        self.call("exitInitializationMode")
        # a Python slave cannot return an error status from exitInitializationMode; the
        # slaves log the reason with status error instead (fuzzyride/fmus/fmi_support.py)
        if any(m.startswith("[error]") for m in self.log):
            raise FMUError("refused its start values", fmu=self.label,
                           function="fmi2ExitInitializationMode", time=start_time,
                           log=tuple(self.log))

    def reset(self) -> None:
        self.call("reset")

    def _drop_library(self) -> None:
        # nothing was instantiated; the library stays loaded (see free())
        self.fmu = None

    def free(self) -> None:
        """Terminate (if possible) and free the instance; safe to call twice."""
        if self.fmu is None:
            return
        fmu, self.fmu = self.fmu, None
        _logs.pop(self.instance_name, None)
        if self.fatal:
            # pythonfmu 0.7 has already released the slave's Python objects on the fatal
            # error and would release them again in fmi2FreeInstance, corrupting the
            # interpreter: the (small) instance is left allocated instead.
            return
        try:
            fmu.terminate()
        except Exception:  # noqa: BLE001 - an instance in error state may refuse terminate
            pass
        try:
            # fmi2FreeInstance only: fmpy's freeInstance() would also dlclose the shared
            # library, and unloading and reloading pythonfmu's library in one process
            # crashes the interpreter later (seen as a segfault in the garbage collector).
            # The library stays loaded for the life of the process, shared by all instances
            # of the FMU.
            fmu.fmi2FreeInstance(fmu.component)
        except Exception:  # noqa: BLE001
            pass

    def __enter__(self) -> FMUInstance:
        return self

    def __exit__(self, *exc) -> None:
        self.free()
