"""The native FMUs' closed-loop SSPs (``fuzzyride export paper-C2fs --fmus native --ssp``,
the quarter car and ``--vehicle full``) in the ``ecos`` command line (C++, the ecospy
wheel's) with an empty environment (``env -i``: no PATH, HOME, PYTHONHOME, LD_* at all),
against our master's peaks; and, under strace, that no Python is loaded: no libpython, no
``.py`` file opened, no Python process started.

ecos is a Jacobi master, ours Gauss-Seidel (fuzzyride/cosim/master.py); both at 5e-5 s,
1.5 s, the SSP's bump (5 cm at 0.5 s; the car: axle pattern, 20 m/s). Measured: the
quarter car's peaks within 0.005 % of ours (ecos's CSV has 6 decimals); the car's within
0.01 % except the front wheels' body acceleration, 0.221 % above ours (1.615071 against
1.611509 m/s^2), as with the pythonfmu FMUs (docs/elsewhere.md): the Jacobi master's
one-step delay, not the FMUs - fmpy's SSP simulator, also Jacobi, gives 1.6150711 on the
same SSP. Held to 0.1 %, those two to 0.3 %."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.fmus.binaries import c_compiler
from fuzzyride.interop.ssp import CAR_PARAMETER_SET
from fuzzyride.interop.ssp_run import CAR_PEAK_SIGNALS, PEAK_SIGNALS

from .test_hosts import ECOSPY, ecos, read_ecos_csv  # noqa: F401 (ecos: a fixture)

pytestmark = [
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux hosts"),
    pytest.mark.skipif(ECOSPY is None, reason="ecospy (the test extra) is not installed"),
    pytest.mark.skipif(c_compiler() is None, reason="the native FMUs need a C compiler (cc)"),
    pytest.mark.skipif(shutil.which("unzip") is None, reason="ecos unpacks with unzip"),
]

STEP, STOP = 5e-5, 1.5
AMPLITUDE, SPEED = 0.05, 20.0  # the export's defaults (bump, car speed)
TOLERANCE = 1e-3
#: the Jacobi master's one-step delay on the car's front body acceleration (docstring)
JACOBI = {"body_acc_fl": 3e-3, "body_acc_fr": 3e-3}
#: what ecos leaves in the temporary folder (the unpacked SSP; the FMUs' it removes)
ECOS_TMP = re.compile(r"ecos_(ssp|QuarterCarPlant|SuspensionController|VehiclePlant)_[-0-9a-f]+")
CSV_CONFIG = """<?xml version="1.0" encoding="UTF-8"?>
<ecos:CsvConfig xmlns:ecos="http://github.com/Ecos-platform/libecos/resources/schema/CsvConfig"
  decimationFactor="1">
  <ecos:components>
    <ecos:component name="plant">
{}
    </ecos:component>
  </ecos:components>
</ecos:CsvConfig>
"""
CASES = {"quarter": ("closed_loop", PEAK_SIGNALS, "plant"),
         "car": ("closed_loop_car", CAR_PEAK_SIGNALS, CAR_PARAMETER_SET)}


@pytest.fixture(scope="module")
def native(fmu_dir):
    from fuzzyride.fmus.build import ensure_fmus

    return ensure_fmus(fmu_dir, kind="native")


@pytest.fixture(scope="module")
def ssps(native, fmu_dir, tmp_path_factory) -> dict[str, Path]:
    """The two SSPs as the command line exports them."""
    out = {}
    for case, extra in (("quarter", []), ("car", ["--vehicle", "full"])):
        folder = tmp_path_factory.mktemp(f"native-{case}")
        cmd = [sys.executable, "-m", "fuzzyride.cli.main", "export", "paper-C2fs", "--out",
               str(folder), "--fmu-dir", str(fmu_dir), "--fmus", "native", "--ssp", *extra]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        out[case] = folder / f"{CASES[case][0]}.ssp"
        assert out[case].is_file()
    return out


@pytest.fixture(scope="module")
def ours(native) -> dict[str, dict[str, float]]:
    """Our master's peaks at ecos's step: the quarter car and the car."""
    with BumpRunner("paper-C2fs", fmus=native, step=STEP) as runner:
        r = runner.run(AMPLITUDE)
    quarter = {"body_acc": r.peak_body_acc, "z1": r.peak_travel, "F": r.peak_force}
    with BumpRunner("paper-C2fs", vehicle=Vehicle.car(speed=SPEED), fmus=native,
                    step=STEP) as runner:
        result = runner.run(AMPLITUDE, "axle")
    car = {f"{s}_{k}": getattr(c, name) for k, c in result.corners.items()
           for s, name in (("body_acc", "peak_body_acc"), ("z1", "peak_travel"),
                           ("F", "peak_force"))}
    return {"quarter": quarter, "car": car}


def run_ecos_empty_env(program: Path, case: str, ssp: Path, cwd: Path, *wrapper: str):
    """ecos on ``ssp`` with an empty environment (as ``env -i``), its CSV limited to the
    plant's peak signals; ``wrapper`` (strace ...) runs it. ecos unpacks into /tmp then
    (no TMPDIR): what it leaves there from this run is removed."""
    name, signals, parameter_set = CASES[case]
    config = cwd / "csv_config.xml"
    config.write_text(CSV_CONFIG.format("\n".join(
        f'      <ecos:variable name="{s}"/>' for s in signals)))
    tmp = Path("/tmp")
    before = set(tmp.iterdir())
    try:
        proc = subprocess.run([*wrapper, str(program), "simulate", "--path", str(ssp),
                               "--stopTime", str(STOP), "--stepSize", str(STEP), "-l", "warn",
                               "--parameterSet", parameter_set, "--csvConfig", str(config)],
                              cwd=cwd, env={}, capture_output=True, text=True, timeout=300)
    finally:
        for left in set(tmp.iterdir()) - before:
            if ECOS_TMP.fullmatch(left.name) and left.is_dir():
                shutil.rmtree(left, ignore_errors=True)
    return proc, cwd / f"{name}.csv"


def _peaks(csv: Path, signals) -> dict[str, float]:
    rec = read_ecos_csv(csv)
    assert rec["time"][-1] == pytest.approx(STOP - STEP, abs=1e-9)  # 30000 rows
    return {s: float(np.max(np.abs(rec[f"plant::{s}[REAL]"]))) for s in signals}


@pytest.mark.parametrize("case", ["quarter", "car"])
def test_native_ssp_runs_in_ecos_with_an_empty_environment(ecos, ssps, ours, case,  # noqa: F811
                                                           tmp_path):
    start = time.perf_counter()
    proc, csv = run_ecos_empty_env(ecos, case, ssps[case], tmp_path)
    seconds = time.perf_counter() - start
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Missing" not in proc.stdout + proc.stderr  # every CSV variable was found
    theirs = _peaks(csv, CASES[case][1])
    for s, value in theirs.items():
        assert value > 0.0, s
        assert value == pytest.approx(ours[case][s], rel=JACOBI.get(s, TOLERANCE)), \
            (s, value, ours[case][s])
    assert seconds < 60


@pytest.mark.skipif(shutil.which("strace") is None, reason="no strace (apt-get install strace)")
@pytest.mark.parametrize("case", ["quarter", "car"])
def test_ecos_loads_no_python_for_the_native_fmus(ecos, ssps, case, tmp_path):  # noqa: F811
    """Every file ecos (and what it starts: unzip, chmod) opens, and every program it
    runs: no libpython, no .py/.pyc, no python; the FMUs' own .so files are opened."""
    log = tmp_path / "strace.txt"
    strace = shutil.which("strace")
    proc, csv = run_ecos_empty_env(ecos, case, ssps[case], tmp_path, strace, "-f", "-e",
                                   "trace=openat,open,execve", "-o", str(log))
    if proc.returncode != 0 and "ptrace" in proc.stderr:
        pytest.skip(f"strace cannot trace here: {proc.stderr.strip().splitlines()[-1]}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = log.read_text().splitlines()
    opened = [m.group(1) for m in (re.search(r'open(?:at)?\((?:[^,]+, )?"([^"]*)"', line)
                                   for line in lines if "open" in line) if m]
    ran = [m.group(1) for m in (re.search(r'execve\("([^"]*)"', line) for line in lines) if m]
    assert opened and ran, log.read_text()[:2000]
    assert not [p for p in opened if "libpython" in p], "libpython opened"
    assert not [p for p in opened if re.search(r"\.py[cdw]?$", p)], "a .py file opened"
    assert not [p for p in ran if "python" in Path(p).name], ran
    models = ["QuarterCarPlant", "SuspensionController"] if case == "quarter" else \
        ["VehiclePlant", "SuspensionController"]
    for model in models:
        assert any(p.endswith(f"/binaries/linux64/{model}.so") for p in opened), model
    assert csv.is_file()
