"""The native FMUs' closed-loop SSP in Jacobi masters (fmpy's SSP simulator, libcosim):
they ask the controller for its outputs before they set its new inputs, so its
extrapolation of held inputs (held_inputs 0) and its lazy evaluation run; the peaks equal
the pythonfmu FMUs' SSP in the same master exactly."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzyride.fmus.binaries import c_compiler
from fuzzyride.interop.export import export_design

from .test_ssp import STEP, STOP, run_tool

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="needs a C compiler (cc)")


@pytest.fixture(scope="module")
def ssps(fmus, native_fmus, tmp_path_factory):
    native = native_fmus
    return {kind: export_design("tuned-m2", tmp_path_factory.mktemp(kind), fmus=f, ssp=True,
                                kind=kind).ssp
            for kind, f in (("python", fmus), ("native", native))}


@pytest.mark.parametrize("tool", ["fmpy", "libcosim"])
def test_jacobi_masters_give_the_python_fmus_peaks(ssps, tool):
    if tool == "libcosim":
        pytest.importorskip("libcosimpy")
    overrides = {"plant.bump_amplitude": 0.11, "plant.bump_start": 0.0}
    python = run_tool(tool, ssps["python"], STOP, STEP, **overrides)
    native = run_tool(tool, ssps["native"], STOP, STEP, **overrides)
    assert native == python


@pytest.fixture(scope="module")
def containers(fmus, native_fmus, tmp_path_factory):
    return {kind: export_design("paper-C2fs", tmp_path_factory.mktemp(f"c-{kind}"), fmus=f,
                                single_fmu=True, kind=kind).container
            for kind, f in (("python", fmus), ("native", native_fmus))}


def test_the_single_closed_loop_fmu_gives_the_python_fmus_trace(containers):
    """closed_loop.fmu (fmu-manipulation-toolbox's container, its own sequential master)
    of the native FMUs in fmpy: the python FMUs' container's body acceleration, travel and
    force at every step (each in a process of its own, as tests/interop/test_hosts.py)."""
    import subprocess
    import sys

    script = """
import sys
import numpy as np
from fmpy import simulate_fmu
r = simulate_fmu(sys.argv[1], stop_time=1.0, step_size=5e-5, output_interval=5e-5,
                 output=["body_acc", "z1", "F"],
                 start_values={"bump_amplitude": 0.11})
np.save(sys.argv[2], np.column_stack([r["body_acc"], r["z1"], r["F"]]))
"""
    out = {}
    for kind, path in containers.items():
        npy = path.with_suffix(".npy")
        proc = subprocess.run([sys.executable, "-c", script, str(path), str(npy)],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        out[kind] = np.load(npy)
    assert out["native"].shape[0] > 19000 and np.array_equal(out["native"], out["python"])
