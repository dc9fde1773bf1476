"""The native FMUs' closed-loop SSP in Jacobi masters (fmpy's SSP simulator, libcosim):
they ask the controller for its outputs before they set its new inputs, so its
extrapolation of held inputs (held_inputs 0) and its lazy evaluation run; the peaks equal
the pythonfmu FMUs' SSP in the same master exactly."""

from __future__ import annotations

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
