"""An independent master: libcosim (Open Simulation Platform, via libcosimpy) steps the
exported FMUs of paper-C2fs; the connections are made in libcosim, no code of fuzzyride is
in the loop. Its peaks are compared with our fmpy master's (BumpRunner, default step).

libcosim's fixed-step algorithm is Jacobi: every slave steps from the same values, then
the outputs are passed on, so each connection carries a one-step delay, and the
controller's outputs are read after its doStep with the inputs of the step before, where
its backward difference dF_cmd/dt reads about zero. At our step 5e-5 s that costs up to
+1.24 % on the peaks (measured, docs/elsewhere.md); at 1e-5 s in libcosim the peaks are
within 0.92 % of ours (5 cm: |acc| +0.87 %, |z1| +0.01 %, |F| +0.06 %; 11 cm: +0.42 %,
+0.92 %, +0.74 %). The rest does not shrink with the step: it is the dF_cmd term the
Jacobi order loses (our master with fcmd_derivative = "zero" is within 0.3 % of
libcosim at 1e-5 s).
Tolerance: 1 % relative on |body_acc|, |z1|, |F|.

The bump starts at t = 0 in libcosim (plant parameter bump_start) and the run stops at
1.0 s: the plant is at rest before the bump, so this is our 0.5-1.5 s window shifted, at a
third less cost (libcosimpy starts every execution at t = 0).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

libcosimpy = pytest.importorskip("libcosimpy")

from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

from fuzzyride.cosim.scenarios import BumpRunner  # noqa: E402
from fuzzyride.fmus.build import FMUPaths  # noqa: E402
from fuzzyride.interop.export import export_design  # noqa: E402
from fuzzyride.synthesis.design import resolve_design  # noqa: E402

LIBCOSIM_STEP = 1e-5  # s
STOP = 1.0  # s after the bump's start
TOL = 0.01
INPUTS = ("z1", "z2", "z3", "z4", "F")
PEAKS = ("body_acc", "z1", "F")


def libcosim_peaks(plant_fmu, controller_fmu, amplitude, step=LIBCOSIM_STEP, stop=STOP):
    """Peaks of |body_acc|, |z1|, |F| of a bump co-simulated by libcosim alone."""
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(int(round(step * 1e9)))  # ns
    p = ex.add_local_slave(CosimLocalSlave(fmu_path=str(plant_fmu), instance_name="plant"))
    c = ex.add_local_slave(CosimLocalSlave(fmu_path=str(controller_fmu),
                                           instance_name="controller"))
    assert p >= 0 and c >= 0, "libcosim could not load the FMUs"
    pv = {v.name.decode(): v.reference for v in ex.slave_variables(p)}
    cv = {v.name.decode(): v.reference for v in ex.slave_variables(c)}
    for s in INPUTS:
        assert ex.connect_real_variables(p, pv[s], c, cv[s]) == 0
    assert ex.connect_real_variables(c, cv["u"], p, pv["u"]) == 0
    assert ex.real_initial_value(p, pv["bump_amplitude"], amplitude)
    assert ex.real_initial_value(p, pv["bump_start"], 0.0)
    n = int(round(stop / step)) + 2
    obs = CosimObserver.create_time_series(buffer_size=n)
    assert ex.add_observer(obs)
    for s in PEAKS:
        assert obs.start_time_series(p, pv[s], CosimVariableType.REAL)
    stop_ns = int(round(stop * 1e9))
    # one step past the end: libcosimpy 0.0.6 drops the last sample it reads back
    assert ex.simulate_until(stop_ns + int(round(step * 1e9)))
    out = {}
    for s in PEAKS:
        times, _, values = obs.time_series_real_samples(p, pv[s], 0, n + 1)
        kept = np.asarray(values)[np.asarray(times) <= stop_ns]
        assert kept.size == int(round(stop / step)) + 1, (s, kept.size)
        out[s] = float(np.max(np.abs(kept)))
    return out


@pytest.fixture(scope="module")
def exported(fmus, tmp_path_factory):
    return export_design("paper-C2fs", tmp_path_factory.mktemp("libcosim"), fmus=fmus)


@pytest.fixture(scope="module")
def ours(exported):
    paths = FMUPaths(plant=exported.plant, controller=exported.controller)
    with BumpRunner(resolve_design("paper-C2fs"), fmus=paths) as runner:
        return {a: runner.run(a) for a in (0.05, 0.11)}


def libcosim_in_own_process(plant_fmu, controller_fmu, amplitude):
    """:func:`libcosim_peaks` in a process of its own: libcosim unloads the FMU libraries
    when the execution ends, which pythonfmu's library does not survive if it is loaded
    again in the same process (fuzzyride/cosim/fmu.py)."""
    cmd = [sys.executable, __file__, str(plant_fmu), str(controller_fmu), repr(amplitude)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("amplitude", [0.05, 0.11])
def test_libcosim_matches_our_master(exported, ours, amplitude):
    theirs = libcosim_in_own_process(exported.plant, exported.controller, amplitude)
    mine = ours[amplitude]
    expected = {"body_acc": mine.peak_body_acc, "z1": mine.peak_travel, "F": mine.peak_force}
    rel = {s: theirs[s] / expected[s] - 1.0 for s in PEAKS}
    assert all(abs(r) <= TOL for r in rel.values()), (amplitude, rel)
    # the bump did something: not two runs at rest agreeing
    assert expected["z1"] > 0.5 * amplitude and expected["F"] > 500.0


if __name__ == "__main__":
    plant, controller, a = Path(sys.argv[1]), Path(sys.argv[2]), float(sys.argv[3])
    print(json.dumps(libcosim_peaks(plant, controller, a)))
