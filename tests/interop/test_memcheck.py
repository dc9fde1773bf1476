"""The FMUs leave their hosts clean at exit: valgrind memcheck finds no invalid read, write
or free in an FMU binary, for ``fmpy simulate`` of the plant FMU and for ``fuzzyride
simulate`` of a closed loop; and the same check fails on PythonFMU's own binary (the
use-after-free at exit it was built to find), so it can fail."""

from __future__ import annotations

import os
import sys
import zipfile
from pathlib import Path

import pytest

from fuzzyride.fmus.binaries import EXPORT_LIBRARY, LINUX_BINARIES, is_exit_safe
from fuzzyride.interop.memcheck import memcheck, valgrind

pytestmark = pytest.mark.skipif(valgrind() is None or not sys.platform.startswith("linux"),
                                reason="valgrind on Linux")

BIN = Path(sys.executable).parent


def _fmpy_simulate(fmu: Path, tmp_path: Path):
    return memcheck([str(BIN / "fmpy"), "simulate", str(fmu), "--stop-time", "0.05",
                     "--output-file", str(tmp_path / "out.csv")], cwd=tmp_path)


def _pythonfmu_binary_only(fmu: Path, out: Path) -> Path:
    """The same FMU with PythonFMU's export library back as its linux64 binary."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        names = src.namelist()
        (own,) = [n for n in names if n.startswith(LINUX_BINARIES) and n.endswith(".so")
                  and not n.endswith(EXPORT_LIBRARY)]
        for name in names:
            if name == own:
                continue
            data = src.read(name)
            dst.writestr(own if name.endswith(EXPORT_LIBRARY) else name, data)
    return out


def test_fmpy_simulate_of_the_plant_fmu_is_clean(fmus, tmp_path):
    assert is_exit_safe(fmus.plant)
    result = _fmpy_simulate(fmus.plant, tmp_path)
    assert result.returncode == 0, result.summary()
    assert result.clean, result.summary()
    assert (tmp_path / "out.csv").stat().st_size > 0


@pytest.mark.slow
def test_the_check_finds_pythonfmus_use_after_free_at_exit(fmus, tmp_path):
    bare = _pythonfmu_binary_only(fmus.plant, tmp_path / "QuarterCarPlant.fmu")
    assert not is_exit_safe(bare)
    result = _fmpy_simulate(bare, tmp_path)
    assert not result.clean
    assert any("finalizePythonInterpreter" in f for e in result.fmu_errors
               for f in e.fmu_frames), result.summary()


@pytest.mark.slow
@pytest.mark.parametrize("kind,vehicle", [("python", "quarter"), ("native", "quarter"),
                                          ("native", "full")])
def test_fuzzyride_simulate_of_a_closed_loop_is_clean(fmu_dir, tmp_path, kind, vehicle):
    """Our CLI with the pythonfmu FMUs or the native ones (the quarter car and the car)."""
    env = dict(os.environ, FUZZYRIDE_FMU_DIR=str(fmu_dir))
    result = memcheck([str(BIN / "fuzzyride"), "simulate", "--design", "paper-C2fs",
                       "--amplitude", "0.11", "--stop-time", "0.8", "--json", "--fmus", kind,
                       "--vehicle", vehicle], env=env, cwd=tmp_path)
    assert result.returncode == 0, result.summary()
    assert result.clean, result.summary()
