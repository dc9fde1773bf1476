"""The native physics (fuzzyride/fmus/native: corner.c, control.c) against the Python
model, function by function, bit for bit, on random states that reach every branch; and
a planted bug in either copy fails the comparison."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from fuzzyride.fmus import control_law as law
from fuzzyride.fmus import membership as mf
from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus.binaries import NATIVE, c_compiler
from fuzzyride.fmus.native_build import compile_physics, compile_shared
from fuzzyride.fmus.parameters import InnerLoopParameters, PlantParameters, bump_road

from .native_lib import Physics

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="needs a C compiler (cc)")

P = PlantParameters()
BUMP = (0.08, 0.5, 0.25)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return Physics(compile_physics(tmp_path_factory.mktemp("physics")))


def _hex(values):
    return [float(v).hex() for v in values]


def _random_state(rng):
    """A corner state: travel within, at and beyond the stop on both sides, forces up to
    and beyond the valve's supply limit."""
    z1 = rng.choice([rng.normal(scale=0.03), rng.uniform(0.079, 0.09) * rng.choice([-1, 1])])
    F = rng.choice([rng.uniform(-3400, 3400), rng.uniform(3400, 3600) * rng.choice([-1, 1]),
                    P.max_force * rng.choice([-1.0, 1.0])])
    return (float(z1), float(rng.normal(scale=0.5)), float(rng.normal(scale=0.02)),
            float(rng.normal(scale=0.5)), float(F))


def _cases(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = _random_state(rng)
        u = float(rng.choice([0.0, rng.uniform(-0.05, 0.05), rng.uniform(-1e-3, 1e-3)]))
        t = float(rng.choice([0.1, rng.uniform(0.45, 0.8)]))
        h = float(rng.choice([1e-5, 5e-5, 2e-4, 1e-3]))
        r = float(rng.normal(scale=0.01))
        passive = bool(rng.random() < 0.1)
        lift = bool(rng.random() < 0.5)
        yield x, u, t, h, r, passive, lift


def test_constants_are_the_python_ones(lib):
    for passive in (False, True):
        for lift in (False, True):
            c, py = lib.constants(P, passive, lift), qc.PlantConstants(P, passive, lift)
            for name, _ in type(c)._fields_:
                assert float(getattr(c, name)).hex() == float(getattr(py, name)).hex(), name


def test_corner_functions_bit_for_bit(lib):
    branches = {"stop": 0, "stop_below": 0, "lift": 0, "stiff": 0, "rk4": 0, "u0": 0}
    for x, u, t, h, r, passive, lift in _cases(3000, 1):
        c, py = lib.constants(P, passive, lift), qc.PlantConstants(P, passive, lift)
        z1, z2, z3, z4, F = x
        assert _hex(lib.derivatives(*x, u, r, c)) == _hex(qc.derivatives(*x, u, r, py))
        assert lib.lib.fr_stop_force(z1, z2, P.z1_max, py.ks, py.cs) == qc.stop_force(
            z1, z2, P.z1_max, py.ks, py.cs)
        assert _hex([lib.lib.fr_valve_flow(F, u, py.Ps, py.inv_Ap)]) == _hex(
            [qc.valve_flow(F, u, py.Ps, py.inv_Ap)])
        assert lib.lib.fr_tire_force(z3, r, c) == qc.tire_force(z3, r, py)
        fs = qc.stop_force(z1, z2, py.zmax, py.ks, py.cs)
        assert lib.lib.fr_body_acceleration(z1, z2, F, c, fs) == qc.body_acceleration(
            z1, z2, F, py, fs)
        assert lib.lib.fr_force_stiffness(F, u, c) == qc.force_stiffness(F, u, py)
        assert lib.lib.fr_implicit_force(F, z2, u, h, c) == qc.implicit_force(F, z2, u, h, py)
        assert lib.lib.fr_stop_step_hint(z1, z2, py.zmax) == _hint(z1, z2, py.zmax)
        for name in ("rk4_step", "stiff_step", "step"):
            got = getattr(lib, name)(x, t, h, u, r, BUMP, c)
            assert _hex(got) == _hex(getattr(qc, name)(x, t, h, u, r, BUMP, py)), name
        sf = (F * 0.9, F * 0.7)
        assert _hex(lib.rk4_step(x, t, h, u, r, BUMP, c, sf)) == _hex(
            qc.rk4_step(x, t, h, u, r, BUMP, py, sf))
        y = qc.rk4_step(x, t, h, u, r, BUMP, py)
        branches["rk4" if qc.step(x, t, h, u, r, BUMP, py) == y else "stiff"] += 1
        branches["stop"] += z1 > P.z1_max
        branches["stop_below"] += z1 < -P.z1_max
        branches["lift"] += lift and P.Kt * (r - z3) < -py.static_load
        branches["u0"] += u == 0.0
    assert all(n > 20 for n in branches.values()), branches


def _hint(z1, z2, zmax):
    from fuzzyride.fmus.fmi_support import stop_step_hint

    return stop_step_hint(z1, z2, zmax)


def test_integrate_substeps_and_bump_bit_for_bit(lib):
    rng = np.random.default_rng(2)
    c, py = lib.constants(P), qc.PlantConstants(P, False)
    for _ in range(300):
        x = _random_state(rng)
        h, sub = float(rng.choice([1e-4, 7.9e-4, 2e-3])), float(rng.choice([5e-4, 1e-4]))
        u, t = float(rng.uniform(-0.03, 0.03)), float(rng.uniform(0.4, 0.8))
        assert lib.lib.fr_substeps(h, sub) == qc.substeps(h, sub)
        assert _hex(lib.integrate(x, t, h, u, 0.0, BUMP, c, sub)) == _hex(
            qc.integrate(x, t, h, u, 0.0, BUMP, py, sub))
        assert lib.lib.fr_bump_road(t, *BUMP) == bump_road(t, *BUMP)
    for s0 in (0.0, 1e-7, 0.3, 1.0, 1.7, 40.0, 1e13):
        assert _hex(lib.transient_moments(s0)) == _hex(qc._transient_moments(s0))


def test_memberships_and_fsum_bit_for_bit(lib):
    rng = np.random.default_rng(3)
    for m in range(1, 9):
        for _ in range(200):
            edges = np.sort(rng.uniform(0.0, 0.08, 2 * (m - 1)))
            c, d = list(edges[0::2]), list(edges[1::2])
            h = float(rng.uniform(0.0, 0.09))
            assert _hex(lib.memberships(h, c, d)) == _hex(mf.memberships(h, c, d))
            assert _hex(lib.memberships(h, c, d, True)) == _hex(
                mf.normalized_memberships(h, c, d))
            for i in range(m - 1):
                assert lib.lib.fr_smoothstep7(h, c[i], d[i]) == mf.smoothstep7(h, c[i], d[i])
    for _ in range(500):  # fsum's partials and half-even correction
        v = list(rng.choice([1.0, 1e-16, 1e16, -1e16, 0.1, 3.0]) * rng.uniform(0.5, 2, 8))
        arr = (lib.lib.fr_fsum.argtypes[0]._type_ * 8)(*v)
        assert lib.lib.fr_fsum(arr, 8) == math.fsum(v)


def _law_cases(seed, n_steps=400):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 9))
    edges = np.sort(rng.uniform(0.0, 0.08, 2 * (m - 1)))
    gains = rng.normal(scale=[3e4, 3e3, 3e4, 3e3], size=(m, 4)).tolist()
    options = dict(envelope_tau=float(rng.choice([0.0, 0.05])),
                   fcmd_derivative=int(rng.integers(0, 2)),
                   hold_compensation=int(rng.integers(0, 3)))
    inputs = [(_random_state(rng), float(rng.choice([5e-5, 1e-4, 7e-4]))) for _ in
              range(n_steps)]
    return gains, list(edges[0::2]), list(edges[1::2]), options, inputs


@pytest.mark.parametrize("seed", range(12))
def test_control_law_bit_for_bit_over_steps(lib, seed):
    gains, c, d, options, inputs = _law_cases(seed)
    inner, plant = InnerLoopParameters(), PlantParameters()
    core = lib.controller(gains, c, d, inner, plant, **options)
    py = law.ControllerCore(law.ControllerConfig(gains=gains, c=c, d=d, inner=inner,
                                                 plant=plant, **options))
    hints = set()
    for x, h in inputs:
        assert lib.lib.fr_controller_evaluate(core, *x) == py.evaluate(*x)
        got = (core.h, *core.eta[:len(gains)], core.F_cmd, core.dF_cmd, core.u,
               core.step_limit, core.zc)
        want = (py.h, *py.eta, py.F_cmd, py.dF_cmd, py.u, py.step_limit, py.zc)
        assert _hex(got) == _hex(want)
        hints.add(py.step_limit)
        lib.lib.fr_controller_advance(core, h)
        py.advance(h)
    assert len(hints) >= 2  # tracking and saturating (or pumped) both met


def test_a_planted_bug_in_the_c_fails_the_comparison(lib, tmp_path):
    """The comparison can fail: the corner's RK4 with k3's weight 2 one ulp off
    (2.0000000000000004) is caught on the first random case."""
    src = tmp_path / "src"
    shutil.copytree(NATIVE, src)
    text = (src / "corner.c").read_text()
    planted = text.replace("2.0 * k3[i]", "2.0000000000000004 * k3[i]")
    assert planted != text
    (src / "corner.c").write_text(planted)
    bad = Physics(compile_shared([src / "corner.c", src / "control.c"], tmp_path / "bad.so",
                                 "-DFR_EXPORT_PHYSICS", what="planted"))
    c, py = bad.constants(P), qc.PlantConstants(P, False)
    x, u, t, h, r, _, _ = next(_cases(1, 1))
    assert _hex(bad.step(x, t, h, u, r, BUMP, c)) != _hex(qc.step(x, t, h, u, r, BUMP, py))
    assert _hex(lib.step(x, t, h, u, r, BUMP, c)) == _hex(qc.step(x, t, h, u, r, BUMP, py))


def test_a_planted_bug_in_the_python_fails_the_comparison(lib, monkeypatch):
    """The damper's coefficient 1e-9 off in the Python copy is caught."""
    c, py = lib.constants(P), qc.PlantConstants(P, False)
    x, u, t, h, r, _, _ = next(_cases(1, 1))
    assert _hex(lib.step(x, t, h, u, r, BUMP, c)) == _hex(qc.step(x, t, h, u, r, BUMP, py))
    monkeypatch.setattr(py, "Ca", py.Ca * (1.0 + 1e-9))
    assert _hex(lib.step(x, t, h, u, r, BUMP, c)) != _hex(qc.step(x, t, h, u, r, BUMP, py))
