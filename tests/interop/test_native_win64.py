"""The native FMUs' sources cross-compiled for win64 (MinGW-w64) and run under Wine by a
small C master (benchmarks/native_win64.py): the quarter-car closed loop of paper-C2fs
over the 11 cm bump, 5e-5 s, from the bump's start to 1.5 s as BumpRunner.run steps it,
gives our master's peaks (measured: equal bit for bit; of the whole trace only 4 samples
at t = 0.5425 s differ, by 1-2 ulp, in the road output and the tire outputs computed from
it: MinGW-w64's cos rounds one argument the other way from glibc's)."""

from __future__ import annotations

import importlib.util
import sys
import zipfile
from pathlib import Path

import pytest

from fuzzyride.fmus.binaries import c_compiler

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "native_win64.py"


def _module():
    spec = importlib.util.spec_from_file_location("native_win64", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(spec.name, module)  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


win64 = _module()
pytestmark = [
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="cross-compiles on Linux"),
    pytest.mark.skipif(c_compiler() is None, reason="the native FMUs need a C compiler (cc)"),
    pytest.mark.skipif(win64.missing_tools() is not None,
                       reason=str(win64.missing_tools())),
]


@pytest.mark.slow  # the Wine prefix is created anew (about 5 s), three DLLs, two runs
def test_the_win64_fmus_under_wine_give_our_masters_peaks(tmp_path):
    out = win64.run(tmp_path)
    for model, count in out["dll_exports"].items():
        assert count >= len(win64.FMI2_CS_FUNCTIONS), model
        assert out["dll_imports"][model] == ["KERNEL32.dll", "msvcrt.dll"], model
    for fmu in out["win64_fmus"].values():
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
        model = Path(fmu).stem
        assert {f"binaries/win64/{model}.dll", f"binaries/linux64/{model}.so"} <= names
    assert out["steps"] == 20000 and out["start"] == 0.5
    for s in win64.PEAKS:
        assert out["win64_wine"][s] == pytest.approx(out["ours"][s], rel=1e-9), s
        assert out["linux64_loader"][s] == out["ours"][s], s  # the loader is our loop
    assert out["ours"]["body_acc"] > 1.0  # a closed loop that ran over the bump
    cmp = out["traces_vs_ours"]["win64_wine"]
    assert cmp["max_relative_to_peak"] < 1e-9, cmp
    assert out["traces_vs_ours"]["linux64_loader"]["differing_samples"] == 0
