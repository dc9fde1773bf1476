"""Checkpoints of a tuning run: the pickled algorithm and the run's records, written
atomically after every generation, read back to resume the run to the same result.

Format ``fuzzyride-tuning-checkpoint``, version :data:`CHECKPOINT_VERSION`:

* 1: evaluations with fields per bump (X5, X11, ...), modules under ``fuzzyride.cosim``;
* 2: evaluations keyed by named scenario, modules under ``fuzzyride.tuning``;
* 3: one bump score and one ride score for both vehicles (``fuzzyride.tuning.scores``;
  the car's CarBumpScore and CarRideScore are gone).

A checkpoint of another version is refused with a one-line message naming both versions
(its classes may no longer exist: the version is read without them).
"""

from __future__ import annotations

import pickle
from pathlib import Path

from fuzzyride.errors import TuningError
from fuzzyride.files import atomic_write

CHECKPOINT_FORMAT = "fuzzyride-tuning-checkpoint"
CHECKPOINT_VERSION = 3


def save_checkpoint(path: str | Path, state: dict) -> None:
    """Pickle the run state (algorithm, records) to ``path`` atomically."""
    payload = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, **state}
    atomic_write(Path(path), pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL))


class _Placeholder:
    """Stands in for a class a checkpoint names but this fuzzyride lacks."""

    def __init__(self, *args, **kwargs):
        pass

    def __setstate__(self, state):
        pass


class _HeaderReader(pickle.Unpickler):
    """Reads a checkpoint whose classes may be gone, to learn its format and version."""

    def find_class(self, module, name):
        try:
            return super().find_class(module, name)
        except (ImportError, AttributeError):
            return _Placeholder


def _header(path: Path) -> tuple[object, object]:
    try:
        with open(path, "rb") as f:
            state = _HeaderReader(f).load()
    except Exception:  # noqa: BLE001 - anything unreadable has no header
        return None, None
    if not isinstance(state, dict):
        return None, None
    return state.get("format"), state.get("version")


def load_checkpoint(path: str | Path) -> dict:
    """Read a checkpoint written by :func:`save_checkpoint`. A checkpoint is a pickle:
    load only checkpoints you wrote yourself."""
    path = Path(path)
    if not path.is_file():
        raise TuningError(f"{path}: no checkpoint to resume from")
    try:
        with open(path, "rb") as f:
            state = pickle.load(f)
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, TypeError) as exc:
        fmt, version = _header(path)
        if fmt == CHECKPOINT_FORMAT and version != CHECKPOINT_VERSION:
            raise TuningError(f"{path}: checkpoint version {version}, this fuzzyride reads "
                              f"version {CHECKPOINT_VERSION}") from None
        raise TuningError(f"{path}: unreadable checkpoint ({exc})") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise TuningError(f"{path}: not a fuzzyride tuning checkpoint")
    if state.get("version") != CHECKPOINT_VERSION:
        raise TuningError(f"{path}: checkpoint version {state.get('version')}, "
                          f"this fuzzyride reads version {CHECKPOINT_VERSION}")
    return state


def check_same_run(saved: dict, wanted: dict, path: Path) -> None:
    """Raise TuningError naming the first setting in which the checkpoint's run (``saved``,
    its run config) differs from this one (``wanted``)."""

    def flat(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict) and not k.startswith("open_loop"):
                yield from flat(v, f"{prefix}{k}.")
            else:
                yield f"{prefix}{k}", v

    a, b = dict(flat(saved)), dict(flat(wanted))
    for k in sorted(set(a) | set(b)):
        if k == "settings.open_loop_peak_body_acc":
            continue  # recomputed from the same FMUs; the checkpoint's values are used
        if a.get(k) != b.get(k):
            raise TuningError(f"{path}: the checkpoint is of another run: {k} is "
                              f"{a.get(k)!r} there, {b.get(k)!r} here")
