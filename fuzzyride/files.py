"""Writing results so that nothing is lost when a run is stopped."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` so that a crash leaves either the old or the new file:
    temp file in the same folder, flush, fsync, rename, fsync of the folder. Text is
    written as UTF-8."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, binary=True) as f:
        f.write(data.encode("utf-8") if isinstance(data, str) else data)
    try:
        fd = os.open(path.parent, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return path
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    return path


@contextmanager
def atomic_open(path: str | Path, binary: bool = False):
    """A file to write an output into as it is made (text, UTF-8, unless ``binary``): a
    temp file in the same folder, flushed, fsynced and renamed to ``path`` when the block
    ends without error, removed otherwise (a stopped or failed run leaves no half-written
    file)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with (open(tmp, "wb") if binary else open(tmp, "w", encoding="utf-8", newline="")
              ) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _probe(folder: Path) -> None:
    """Create ``folder`` (and its parents) and write and remove a probe file in it;
    ValueError naming the folder and the reason if that fails."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=".fuzzyride-probe-", dir=folder)
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise ValueError(f"cannot write into {folder}: {exc.strerror or exc}") from None


def check_output_file(path: str | Path) -> Path:
    """``path`` as a Path if a file can be written there: not a folder (nor a name ending
    in a slash), its folder created if missing and writable. ValueError otherwise, raised
    before any work is done."""
    text = str(path)
    p = Path(text)
    if text.endswith(("/", os.sep)) or p.is_dir():
        raise ValueError(f"{text} is a folder: give a file name (e.g. {p / 'out'}.png)")
    _probe(p.parent if str(p.parent) else Path("."))
    return p


def check_output_dir(path: str | Path) -> Path:
    """``path`` as a Path if it is (or can be made) a writable folder; ValueError
    otherwise, raised before any work is done."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{p} is a file, not a folder")
    _probe(p)
    return p


LOCK_NAME = ".fuzzyride.lock"


@contextmanager
def folder_lock(folder: str | Path):
    """Hold ``folder`` for one run: a second run that asks for it while this one holds it
    gets a ValueError at once (an advisory lock, released however the run ends)."""
    import fcntl

    folder = check_output_dir(folder)
    path = folder / LOCK_NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            raise ValueError(f"{folder} is in use by another run (process {holder}): give "
                             "another output folder or wait for it") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield folder
        finally:
            path.unlink(missing_ok=True)
    finally:
        os.close(fd)
