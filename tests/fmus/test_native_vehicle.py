"""The full car's C port (fuzzyride/fmus/native/vehicle.c) against the Python reference
(fuzzyride/fmus/vehicle.py), function by function, BIT FOR BIT: every float the C returns
is the Python's (compared by ``float.hex``, so -0.0 is not 0.0 and NaN is NaN), on random
cases drawn to reach every branch of the Python (the counts are asserted: a case mix
that stops reaching a branch fails here, not silently)."""

import ctypes
import math
from ctypes import POINTER, Structure, c_bool, c_double, c_int

import numpy as np
import pytest

from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus import vehicle as vh
from fuzzyride.fmus.binaries import c_compiler
from fuzzyride.fmus.parameters import PlantParameters

D4 = c_double * 4
D18 = c_double * 18
D2x4 = (c_double * 2) * 4
D5x4 = (c_double * 5) * 4
B4 = c_bool * 4
N_OUT = len(vh.OUTPUT_NAMES)
PATTERNS = tuple(vh.BUMP_PATTERNS)  # the C's codes 0..3


class PlantParams(Structure):
    _fields_ = [(f, c_double) for f in PlantParameters.__dataclass_fields__]


class PlantConstants(Structure):
    _fields_ = [(f, c_double) for f in (
        "Ka", "Ca", "Kt", "inv_Mb", "inv_Mw", "zmax", "ks", "cs", "alpha_Ap2", "beta",
        "gamma_Ap", "Ps", "inv_Ap", "static_load", "ft_min", "A_p", "F_supply",
        "stiff_rate")] + [("passive", c_bool)]


class Bump(Structure):
    _fields_ = [("a", c_double), ("t0", c_double), ("T", c_double)]


class VehicleParams(Structure):
    _fields_ = [(f, c_double) for f in vh.vehicle_field_names()] + [("corner", PlantParams)]


class VehicleConstants(Structure):
    _fields_ = [("corners", PlantConstants * 4), ("x", D4), ("y", D4), ("inv_m", c_double),
                ("inv_Iyy", c_double), ("inv_Ixx", c_double), ("arb", c_double * 2),
                ("seat_x", c_double), ("seat_y", c_double), ("zmax", c_double),
                ("has_bars", c_bool), ("passive", c_bool)]


class State(Structure):
    _fields_ = [("v", D18)]


class StageRoads(Structure):
    _fields_ = [("r", D4 * 3)]


class StageForces(Structure):
    _fields_ = [("has", B4), ("f", D2x4)]


_P = POINTER
_VP, _VC, _ST, _PC = _P(VehicleParams), _P(VehicleConstants), _P(State), _P(PlantConstants)
_DP, _BP = _P(c_double), _P(Bump)
PROTOTYPES = {
    "fr_vehicle_corner_offset": (c_int, [c_int]),
    "fr_vehicle_wheelbase": (c_double, [_VP]),
    "fr_vehicle_positions": (None, [_VP, _DP, _DP]),
    "fr_vehicle_corner_sprung_masses": (None, [_VP, _DP]),
    "fr_vehicle_static_tire_loads": (None, [_VP, _DP]),
    "fr_vehicle_constants_init": (None, [_VC, _VP, c_bool, c_bool]),
    "fr_vehicle_corner_bumps": (c_int, [c_double, c_int, c_double, _VP, c_double, c_double,
                                        _BP]),
    "fr_vehicle_roads_at": (None, [c_double, c_double, _DP, _BP, _P(StageRoads)]),
    "fr_vehicle_corner_roads": (None, [c_double, _DP, _BP, _DP]),
    "fr_vehicle_travels": (None, [_ST, _VC, _P(c_double * 2)]),
    "fr_vehicle_bar_forces": (None, [_P(c_double * 2), _VC, _DP]),
    "fr_vehicle_corner_forces": (None, [_ST, _VC, _P(c_double * 2), _DP, _P(c_double * 2)]),
    "fr_vehicle_derivatives": (None, [_ST, _DP, _DP, _VC, _DP]),
    "fr_vehicle_rates": (None, [_ST, _DP, c_double, _DP, _DP, _VC, _DP]),
    "fr_vehicle_derivatives_with_bars": (None, [_ST, _DP, _DP, _VC, _DP]),
    "fr_vehicle_stage": (State, [_ST, _DP, c_double, _P(StageForces), c_int]),
    "fr_vehicle_rk4": (State, [_ST, c_double, _DP, _P(StageRoads), _VC, _DP,
                               _P(StageForces), _DP]),
    "fr_vehicle_stiff": (c_bool, [c_double, c_double, c_double, _PC]),
    "fr_vehicle_soft_band": (c_double, [c_double, c_double, _PC]),
    "fr_vehicle_surely_holds": (c_bool, [_ST, _ST, c_int, c_double, c_bool, c_double, _VC]),
    "fr_vehicle_rk4_fails": (c_bool, [c_double, c_double, c_double, c_double, _PC]),
    "fr_vehicle_stiff_step": (State, [_ST, c_double, c_double, _DP, _DP, _BP, _VC,
                                      _P(c_int), c_int, _P(StageRoads), _DP]),
    "fr_vehicle_step": (State, [_ST, c_double, c_double, _DP, _DP, _BP, _VC]),
    "fr_vehicle_integrate": (State, [_ST, c_double, c_double, _DP, _DP, _BP, _VC, c_double]),
    "fr_vehicle_rest_state": (State, []),
    "fr_vehicle_corner_states": (None, [_ST, _VC, _P(c_double * 5)]),
    "fr_vehicle_stop_engaged": (None, [_ST, _VC, _P(c_bool)]),
    "fr_vehicle_body_accelerations": (None, [_ST, _VC, _P(c_double * 2), _DP]),
    "fr_vehicle_point_acceleration": (c_double, [_DP, c_double, c_double]),
    "fr_vehicle_seat_acceleration": (c_double, [_ST, _VC]),
    "fr_vehicle_tire_forces": (None, [_ST, _DP, _VC, _DP]),
    "fr_vehicle_measure_vector": (None, [_ST, _DP, _VC, _DP]),
    "fr_vehicle_measure": (None, [_ST, c_double, _DP, _BP, _VC, _DP]),
    "fr_vehicle_check_state": (c_bool, [_ST]),
}


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    if c_compiler() is None:
        pytest.skip("no C compiler (cc or gcc, or $CC) to build the native physics")
    from fuzzyride.fmus.native_build import compile_physics

    so = ctypes.CDLL(str(compile_physics(tmp_path_factory.mktemp("native_vehicle"))))
    for name, (restype, argtypes) in PROTOTYPES.items():
        fn = getattr(so, name)
        fn.restype, fn.argtypes = restype, argtypes
    return so


# ---- conversions and the bit-for-bit comparison ----------------------------------------

def hexes(values):
    return [float(v).hex() for v in values]


def ulps(a: float, b: float) -> float:
    """Distance of two floats in units in the last place (inf for NaN against a number)."""
    if math.isnan(a) or math.isnan(b):
        return 0.0 if math.isnan(a) and math.isnan(b) else math.inf
    if a == b:
        return 0.0
    return abs(a - b) / math.ulp(max(abs(a), abs(b)))


def assert_bits(c_values, py_values, what=""):
    c_values, py_values = [float(v) for v in c_values], [float(v) for v in py_values]
    assert len(c_values) == len(py_values), what
    if hexes(c_values) != hexes(py_values):
        pairs = enumerate(zip(c_values, py_values, strict=True))
        bad = [(k, c.hex(), p.hex(), ulps(c, p)) for k, (c, p) in pairs if c.hex() != p.hex()]
        raise AssertionError(f"{what}: C != Python at {len(bad)} of {len(c_values)} "
                             f"(index, C, Python, ulps): {bad[:6]}")


def c_params(vp: vh.VehicleParameters) -> VehicleParams:
    corner = PlantParams(*(getattr(vp.corner, f) for f, _ in PlantParams._fields_))
    return VehicleParams(*(getattr(vp, f) for f in vh.vehicle_field_names()), corner)


def c_constants(lib, vp, passive=False, lift_off=False) -> VehicleConstants:
    vc = VehicleConstants()
    lib.fr_vehicle_constants_init(ctypes.byref(vc), ctypes.byref(c_params(vp)), passive,
                                  lift_off)
    return vc


def c_state(x) -> State:
    return State(D18(*x))


def c_bumps(bumps):
    return (Bump * 4)(*(Bump(*b) for b in bumps))


def c_stage_roads(stage_roads) -> StageRoads:
    return StageRoads((D4 * 3)(*(D4(*r) for r in stage_roads)))


def c_stage_forces(stage_forces):
    if stage_forces is None:
        return None
    sf = StageForces()
    for i, f in enumerate(stage_forces):
        if f is not None:
            sf.has[i] = True
            sf.f[i][0], sf.f[i][1] = f
    return sf


class Car:
    """One random car: its Python constants, the C's, and both models' calls."""

    def __init__(self, lib, vp, passive, lift_off):
        self.lib, self.vp, self.passive, self.lift_off = lib, vp, passive, lift_off
        self.py = vh.VehicleConstants(vp, passive=passive, lift_off=lift_off)
        self.c = c_constants(lib, vp, passive, lift_off)
        self.cref = ctypes.byref(self.c)

    def corner_c(self, i):
        return ctypes.byref(self.c.corners[i])


# ---- random cases ----------------------------------------------------------------------

def loguniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def random_params(rng, bars=None) -> vh.VehicleParameters:
    """A car about the default one, each parameter moved (so no constant is a round one);
    ``bars``: 'none', 'front', 'rear', 'both' (random when None); the corner's beta
    sometimes so large that a step's room beta h exceeds STIFF_LIMIT (_soft_band's inf)."""
    bars = bars or rng.choice(["none", "front", "rear", "both"])
    d = vh.VehicleParameters()
    scale = lambda v: float(v * rng.uniform(0.8, 1.25))  # noqa: E731
    beta = scale(1.0) if rng.random() < 0.85 else loguniform(rng, 3e3, 3e5)
    corner = PlantParameters().replace(
        Mw=scale(59.0), Ka=scale(16812.0), Ca=scale(1000.0), Kt=scale(190000.0),
        z1_max=scale(0.08), alpha=scale(4.515e13), beta=beta, gamma=scale(1.545e9),
        Ps=scale(10342500.0), A_p=scale(3.35e-4), stop_stiffness=scale(5e6),
        stop_damping=scale(5e3))
    return d.replace(
        mass=scale(d.mass), Ixx=scale(d.Ixx), Iyy=scale(d.Iyy), a=scale(d.a), b=scale(d.b),
        track_front=scale(d.track_front), track_rear=scale(d.track_rear),
        seat_x=float(rng.uniform(-0.5, 0.5)), seat_y=float(rng.uniform(-0.4, 0.4)),
        anti_roll_front=scale(2e4) if bars in ("front", "both") else 0.0,
        anti_roll_rear=scale(1.5e4) if bars in ("rear", "both") else 0.0, corner=corner)


def random_inputs(rng, n_zero=None):
    """Four valve inputs: some 0, the others of either sign over six decades."""
    us = [(-1.0 if rng.random() < 0.5 else 1.0) * loguniform(rng, 1e-6, 0.5)
          for _ in range(4)]
    for i in range(4):
        if rng.random() < 0.15:
            us[i] = 0.0
    return us


def random_state(rng, car, us, h, near=()):
    """A state of wide range (travels beyond the stop on both sides, wheels off the
    ground, forces beyond the supply limit); the corners ``near`` with their force by the
    valve's supply limit (within a few soft bands, sometimes on it) and, often, a small
    travel rate (so that RK4 does not carry them far over the step)."""
    x = [rng.uniform(-0.1, 0.1), rng.uniform(-1.5, 1.5), rng.uniform(-0.06, 0.06),
         rng.uniform(-1.0, 1.0), rng.uniform(-0.06, 0.06), rng.uniform(-1.0, 1.0)]
    for _ in range(4):
        x += [rng.uniform(-0.12, 0.12), rng.uniform(-3.0, 3.0), rng.uniform(-4500.0, 4500.0)]
    x = [float(v) if rng.random() < 0.97 else -0.0 for v in x]  # signed zeros now and then
    for i in range(4):  # sometimes a travel just beyond the stop (the stop force clipped)
        if rng.random() < 0.1:
            j, zmax = vh.CORNER_OFFSET[i], car.py.corners[i].zmax
            z1 = (-1.0 if rng.random() < 0.5 else 1.0) * zmax * (1.0 + loguniform(rng, 1e-6, 1e-2))
            x[j] = x[0] + car.py.x[i] * x[2] + car.py.y[i] * x[4] - z1
    for i in near:
        c, j, u = car.py.corners[i], vh.CORNER_OFFSET[i], us[i]
        sigma = 1.0 if u > 0.0 else -1.0
        band = vh._soft_band(u, h, c)
        if not math.isfinite(band):
            band = 1.0
        r = rng.random()
        if r < 0.1:
            off = 0.0
        elif r < 0.55:
            off = band * float(rng.uniform(-4.0, 4.0))
        else:
            off = (-1.0 if rng.random() < 0.5 else 1.0) * loguniform(rng, 1e-3, 3e2)
        x[j + 2] = sigma * c.F_supply + off
        if rng.random() < 0.7:  # a small travel rate: z4 from the body's rate at i
            z2 = (x[1] + car.py.x[i] * x[3] + car.py.y[i] * x[5])
            x[j + 1] = z2 - (-1.0 if rng.random() < 0.5 else 1.0) * loguniform(rng, 1e-7, 1e-1)
    return tuple(x)


def random_roads(rng):
    """Four road inputs: some 0.0 or -0.0 (which the Python's ``extra + 0.0`` turns into
    0.0), the others within 5 cm."""
    return [float(rng.uniform(-0.05, 0.05)) if r < 0.6 else (0.0 if r < 0.8 else -0.0)
            for r in rng.random(4)]


def random_bumps(rng, vp):
    pattern = PATTERNS[int(rng.integers(4))]
    return pattern, vh.corner_bumps(float(rng.uniform(0.02, 0.12)), pattern,
                                    float(rng.uniform(5.0, 30.0)), vp,
                                    float(rng.uniform(0.3, 0.6)), float(rng.uniform(0.1, 0.3)))


def random_case(rng, lib, cars):
    """(car, x, t, h, us, roads, bumps, pattern): a random step's arguments."""
    car = cars[int(rng.integers(len(cars)))]
    h = float(rng.choice([5e-5, 1e-4, 2.5e-4, 5e-4]))
    us = random_inputs(rng) if rng.random() < 0.95 else [0.0] * 4
    near = [i for i in range(4) if us[i] != 0.0 and rng.random() < 0.6]
    x = random_state(rng, car, us, h, near)
    pattern, bumps = random_bumps(rng, car.vp)
    t = float(rng.uniform(0.0, 1.5))
    return car, x, t, h, us, random_roads(rng), bumps, pattern


@pytest.fixture(scope="module")
def cars(lib):
    """Forty random cars: with and without bars, passive, lift-off on and off."""
    rng = np.random.default_rng(20260511)
    out = []
    for k in range(40):
        bars = ("none", "front", "rear", "both")[k % 4]
        out.append(Car(lib, random_params(rng, bars), passive=(k % 10 == 9),
                       lift_off=(k % 3 == 0)))
    out.append(Car(lib, vh.VehicleParameters(), passive=False, lift_off=True))  # defaults
    return out


# ---- the C's answers -------------------------------------------------------------------

def c_derivatives(lib, car, x, us, roads, fn="fr_vehicle_derivatives"):
    out = D18()
    getattr(lib, fn)(ctypes.byref(c_state(x)), D4(*us), D4(*roads), car.cref, out)
    return list(out)


def c_step(lib, car, x, t, h, us, roads, bumps):
    return list(lib.fr_vehicle_step(ctypes.byref(c_state(x)), t, h, D4(*us), D4(*roads),
                                    c_bumps(bumps), car.cref).v)


# ---- the tests -------------------------------------------------------------------------

def test_constants_and_geometry(lib, cars):
    """VehicleConstants, the corners' sprung shares, static tire loads, positions."""
    for car in cars:
        py, c = car.py, car.c
        for k, pc in enumerate(py.corners):
            for name, _ in PlantConstants._fields_:
                assert hexes([getattr(c.corners[k], name)]) == hexes([getattr(pc, name)]), name
        assert_bits(list(c.x) + list(c.y), py.x + py.y, "positions")
        assert_bits([c.inv_m, c.inv_Iyy, c.inv_Ixx, *c.arb, c.seat_x, c.seat_y, c.zmax],
                    [py.inv_m, py.inv_Iyy, py.inv_Ixx, *py.arb, py.seat_x, py.seat_y,
                     py.zmax], "constants")
        assert (c.has_bars, c.passive) == (py.has_bars, py.passive)
        vp = ctypes.byref(c_params(car.vp))
        out = D4()
        lib.fr_vehicle_corner_sprung_masses(vp, out)
        assert_bits(out, vh.corner_sprung_masses(car.vp), "sprung masses")
        lib.fr_vehicle_static_tire_loads(vp, out)
        assert_bits(out, vh.static_tire_loads(car.vp), "static tire loads")
        xs, ys = D4(), D4()
        lib.fr_vehicle_positions(vp, xs, ys)
        pos = car.vp.positions()
        assert_bits(list(xs) + list(ys), [p[0] for p in pos] + [p[1] for p in pos],
                    "positions()")
        assert hexes([lib.fr_vehicle_wheelbase(vp)]) == hexes([car.vp.wheelbase])
    assert [lib.fr_vehicle_corner_offset(i) for i in range(4)] == list(vh.CORNER_OFFSET)
    assert any(c.py.has_bars for c in cars) and not all(c.py.has_bars for c in cars)


def test_corner_bumps_and_roads(lib, cars):
    """corner_bumps for every pattern (and its refusals), corner_roads and _roads_at on
    and off the bumps (the all-off short-cut and the per-corner path)."""
    rng = np.random.default_rng(1)
    paths = {"all off": 0, "some on": 0, "front on": 0, "rear on": 0}
    for car in cars:
        vp = ctypes.byref(c_params(car.vp))
        for code, pattern in enumerate(PATTERNS):
            args = (float(rng.uniform(0.01, 0.1)), float(rng.uniform(1.0, 40.0)))
            start, duration = float(rng.uniform(0.1, 1.0)), float(rng.uniform(0.05, 0.4))
            out = (Bump * 4)()
            assert lib.fr_vehicle_corner_bumps(args[0], code, args[1], vp, start, duration,
                                               out) == 0
            bumps = vh.corner_bumps(args[0], pattern, args[1], car.vp, start, duration)
            assert_bits([v for b in out for v in (b.a, b.t0, b.T)],
                        [v for b in bumps for v in b], pattern)
            for _ in range(12):
                t = float(rng.uniform(start - 0.1, start + duration + 0.4))
                h = float(rng.choice([5e-5, 5e-4, 0.05]))
                roads = random_roads(rng)
                sr = StageRoads()
                lib.fr_vehicle_roads_at(t, h, D4(*roads), c_bumps(bumps), ctypes.byref(sr))
                py = vh._roads_at(t, h, roads, bumps)
                assert_bits([v for r in sr.r for v in r], [v for r in py for v in r],
                            "_roads_at")
                now = D4()
                lib.fr_vehicle_corner_roads(t, D4(*roads), c_bumps(bumps), now)
                assert_bits(now, vh.corner_roads(t, roads, bumps), "corner_roads")
                on = [not (a == 0.0 or t - t0 > T or (t + h) - t0 < 0.0)
                      for a, t0, T in bumps]
                paths["some on" if any(on) else "all off"] += 1
                paths["front on"] += on[0] or on[1]
                paths["rear on"] += on[2] or on[3]
    print(paths)
    assert min(paths.values()) > 0, paths
    vp = ctypes.byref(c_params(cars[0].vp))
    out = (Bump * 4)()
    for code, speed in ((4, 10.0), (-1, 10.0), (0, 0.0), (1, -3.0), (2, math.inf),
                        (3, math.nan)):
        expected = 1 if code not in range(4) else 2
        assert lib.fr_vehicle_corner_bumps(0.1, code, speed, vp, 0.5, 0.25, out) == expected
        if code in range(4):
            with pytest.raises(ValueError):
                vh.corner_bumps(0.1, PATTERNS[code], speed, cars[0].vp)


def test_derivatives_with_and_without_bars(lib, cars):
    """derivatives (both paths), _rates at x + hk k, _derivatives_with_bars, travels, bar
    and corner forces, on states beyond the stop on both sides and wheels off the ground
    (lift-off on and off): the counts show the branches reached."""
    rng = np.random.default_rng(2)
    seen = {"bars": 0, "no bars": 0, "stop above": 0, "stop above, clipped": 0,
            "stop below": 0, "stop below, clipped": 0, "lifted off": 0,
            "off ground, linear tire": 0, "u = 0": 0, "passive": 0, "|F| > supply": 0}
    for _ in range(500):
        car = cars[int(rng.integers(len(cars)))]
        us = random_inputs(rng)
        x = random_state(rng, car, us, 5e-4, [i for i in range(4) if rng.random() < 0.2])
        roads = random_roads(rng)
        py = vh.derivatives(x, us, roads, car.py)
        assert_bits(c_derivatives(lib, car, x, us, roads), py, "derivatives")
        assert_bits(c_derivatives(lib, car, x, us, roads, "fr_vehicle_derivatives_with_bars"),
                    vh._derivatives_with_bars(x, us, roads, car.py), "_derivatives_with_bars")
        k = [float(v) for v in rng.normal(size=18) * np.abs(x) * 50.0]
        hk = float(rng.choice([0.0, 2.5e-5, 2.5e-4]))
        out = D18()
        lib.fr_vehicle_rates(ctypes.byref(c_state(x)), D18(*k), hk, D4(*us), D4(*roads),
                             car.cref, out)
        assert_bits(out, vh._rates(x, k, hk, us, roads, car.py), "_rates")
        tr = D2x4()
        lib.fr_vehicle_travels(ctypes.byref(c_state(x)), car.cref, tr)
        py_tr = vh._travels(x, car.py)
        assert_bits([v for p in tr for v in p], [v for p in py_tr for v in p], "_travels")
        bars = D4()
        lib.fr_vehicle_bar_forces(tr, car.cref, bars)
        assert_bits(bars, vh._bar_forces(py_tr, car.py), "_bar_forces")
        forces = D2x4()
        lib.fr_vehicle_corner_forces(ctypes.byref(c_state(x)), car.cref, None, None, forces)
        py_f = vh.corner_forces(x, car.py)
        assert_bits([v for p in forces for v in p], [v for p in py_f for v in p],
                    "corner_forces")
        seen["bars" if car.py.has_bars else "no bars"] += 1
        seen["passive"] += car.passive
        for i, ((z1, _), (_, s)) in enumerate(zip(py_tr, py_f, strict=True)):
            c, j = car.py.corners[i], vh.CORNER_OFFSET[i]
            if z1 > c.zmax:
                seen["stop above" if s > 0.0 else "stop above, clipped"] += 1
            elif z1 < -c.zmax:
                seen["stop below" if s < 0.0 else "stop below, clipped"] += 1
            if c.Kt * (roads[i] - x[j]) < -c.static_load:
                seen["lifted off" if car.lift_off else "off ground, linear tire"] += 1
            seen["u = 0"] += us[i] == 0.0
            seen["|F| > supply"] += abs(x[j + 2]) > c.F_supply
    print(seen)
    assert min(seen.values()) > 0, seen


def test_stage_rk4_and_the_helpers(lib, cars):
    """_stage (with and without stage forces), _rk4 on both of its paths (k1 given or
    not), _stiff, _soft_band (inf included), _surely_holds (band None too), _rk4_fails."""
    rng = np.random.default_rng(3)
    seen = {"stiff": 0, "not stiff": 0, "band inf": 0, "holds": 0, "unsure": 0,
            "fails": 0, "passes": 0}
    for _ in range(300):
        car, x, t, h, us, roads, bumps, _ = random_case(rng, lib, cars)
        k = vh.derivatives(x, us, roads, car.py)
        sf = [None if rng.random() < 0.5 else (float(rng.uniform(-4e3, 4e3)),
                                               float(rng.uniform(-4e3, 4e3)))
              for _ in range(4)]
        stage_forces = None if rng.random() < 0.3 else sf
        which = int(rng.integers(2))
        xs = lib.fr_vehicle_stage(ctypes.byref(c_state(x)), D18(*k), h,
                                  c_stage_forces(stage_forces), which)
        assert_bits(xs.v, vh._stage(x, k, h, stage_forces, which), "_stage")
        stage_roads = vh._roads_at(t, h, roads, bumps)
        give_k1 = rng.random() < 0.5
        k1_out = D18()
        y = lib.fr_vehicle_rk4(ctypes.byref(c_state(x)), h, D4(*us),
                               ctypes.byref(c_stage_roads(stage_roads)), car.cref,
                               D18(*k) if give_k1 else None, c_stage_forces(stage_forces),
                               k1_out)
        py_y, py_k1 = vh._rk4(x, h, us, stage_roads, car.py, k if give_k1 else None,
                              stage_forces)
        assert_bits(y.v, py_y, "_rk4")
        assert_bits(k1_out, py_k1, "_rk4's k1")
        for i in range(4):
            c, cc, j = car.py.corners[i], car.corner_c(i), vh.CORNER_OFFSET[i] + 2
            u, F0, F1 = us[i], x[j], py_y[j]
            stiff = vh._stiff(F0, u, h, c)
            assert lib.fr_vehicle_stiff(F0, u, h, cc) == stiff
            seen["stiff" if stiff else "not stiff"] += 1
            band = vh._soft_band(u, h, c)
            assert hexes([lib.fr_vehicle_soft_band(u, h, cc)]) == hexes([band])
            seen["band inf"] += band == math.inf
            for b in (band, None):
                holds = vh._surely_holds(x, py_y, i, u, b, car.py)
                assert lib.fr_vehicle_surely_holds(
                    ctypes.byref(c_state(x)), ctypes.byref(State(D18(*py_y))), i, u,
                    b is not None, b if b is not None else 0.0, car.cref) == holds
                seen["holds" if holds else "unsure"] += 1
            fails = vh._rk4_fails(F0, F1, u, h, c)
            assert lib.fr_vehicle_rk4_fails(F0, F1, u, h, cc) == fails
            seen["fails" if fails else "passes"] += 1
    print(seen)
    assert min(seen.values()) > 0, seen


def test_stiff_step(lib, cars):
    """stiff_step for every subset of stiff corners (none to all four), stage roads and k1
    given or computed."""
    rng = np.random.default_rng(4)
    for n in range(200):
        car, x, t, h, us, roads, bumps, _ = random_case(rng, lib, cars)
        stiff = [i for i in range(4) if (n >> i) & 1 and (n % 16 != 0)]
        if rng.random() < 0.3:
            stiff = stiff[::-1]
        stage_roads = vh._roads_at(t, h, roads, bumps) if rng.random() < 0.5 else None
        k1 = (vh.derivatives(x, us, (stage_roads or vh._roads_at(t, h, roads, bumps))[0],
                             car.py) if rng.random() < 0.5 else None)
        y = lib.fr_vehicle_stiff_step(
            ctypes.byref(c_state(x)), t, h, D4(*us), D4(*roads), c_bumps(bumps), car.cref,
            (c_int * 4)(*stiff), len(stiff),
            ctypes.byref(c_stage_roads(stage_roads)) if stage_roads else None,
            D18(*k1) if k1 else None)
        assert_bits(y.v, vh.stiff_step(x, t, h, us, roads, bumps, car.py, stiff, stage_roads,
                                       k1), f"stiff_step {stiff}")


def test_step_every_path(lib, cars, monkeypatch):
    """step on random cases, with the Python's path recorded (its stiff_step and
    _surely_holds wrapped): passive, no active corner, RK4 accepted (some corners surely
    holding), stiff at the start, stiff after RK4, the while loop adding corners, and
    stiff_step finally taken for one, two, three and four corners; on and off the bumps
    of every pattern."""
    calls = []
    holds = []
    stiff_step, surely_holds = vh.stiff_step, vh._surely_holds

    def recording_stiff_step(*args):
        calls.append(list(args[7]))
        return stiff_step(*args)

    def recording_surely_holds(*args):
        holds.append(surely_holds(*args))
        return holds[-1]

    monkeypatch.setattr(vh, "stiff_step", recording_stiff_step)
    monkeypatch.setattr(vh, "_surely_holds", recording_surely_holds)
    seen = {"passive": 0, "no active corner": 0, "rk4 accepted": 0, "surely holds": 0,
            "stiff at start": 0, "stiff after rk4": 0, "loop added corners": 0,
            "stiff 1": 0, "stiff 2": 0, "stiff 3": 0, "stiff 4": 0, "band inf": 0}
    seen.update({f"{p} on bump": 0 for p in PATTERNS})
    seen.update({f"{p} off bump": 0 for p in PATTERNS})
    rng = np.random.default_rng(5)
    for _ in range(1500):
        car, x, t, h, us, roads, bumps, pattern = random_case(rng, lib, cars)
        if rng.random() < 0.5:  # half of the steps on a bump
            t = float(bumps[int(rng.integers(4))][1] + rng.uniform(-h, 0.3))
        calls.clear()
        holds.clear()
        py = vh.step(x, t, h, us, roads, bumps, car.py)
        assert_bits(c_step(lib, car, x, t, h, us, roads, bumps), py, "step")
        on = any(not (a == 0.0 or t - t0 > T or (t + h) - t0 < 0.0) for a, t0, T in bumps)
        seen[f"{pattern} {'on' if on else 'off'} bump"] += 1
        if car.passive:
            seen["passive"] += 1
            continue
        stiff0 = [i for i in range(4) if us[i] != 0.0 and not abs(
            (x[vh.CORNER_OFFSET[i] + 2] if us[i] > 0.0 else -x[vh.CORNER_OFFSET[i] + 2])
            - car.py.corners[i].F_supply) > vh._soft_band(us[i], h, car.py.corners[i])
            and vh._stiff(x[vh.CORNER_OFFSET[i] + 2], us[i], h, car.py.corners[i])]
        seen["band inf"] += any(u != 0.0 and vh._soft_band(u, h, c) == math.inf
                                for u, c in zip(us, car.py.corners, strict=True))
        seen["surely holds"] += any(holds)
        if all(u == 0.0 for u in us):
            seen["no active corner"] += 1
        if not calls:
            seen["rk4 accepted"] += any(u != 0.0 for u in us)
            continue
        seen["stiff at start" if stiff0 else "stiff after rk4"] += 1
        seen["loop added corners"] += len(calls) > 1
        seen[f"stiff {len(calls[-1])}"] += 1
    print(seen)
    assert min(seen.values()) > 0, seen


def test_integrate_substeps_and_trajectory(lib, cars, monkeypatch):
    """integrate over communication steps of 1 to 12 substeps; then whole runs over a bump
    (axle, diagonal, left), the valve inputs changing every step, state fed back: the C's
    trajectory is the Python's to the last bit at every step, through stop contacts and
    stiff steps."""
    stiff_calls = []
    stiff_step = vh.stiff_step

    def recording_stiff_step(*args):
        stiff_calls.append(len(args[7]))
        return stiff_step(*args)

    monkeypatch.setattr(vh, "stiff_step", recording_stiff_step)
    rng = np.random.default_rng(6)
    for _ in range(60):
        car, x, t, h, us, roads, bumps, _ = random_case(rng, lib, cars)
        h = float(rng.uniform(1e-4, 6e-3))
        max_substep = float(rng.choice([5e-4, qc.MAX_SUBSTEP, 2.5e-4]))
        assert qc.substeps(h, max_substep) >= 1
        y = lib.fr_vehicle_integrate(ctypes.byref(c_state(x)), t, h, D4(*us), D4(*roads),
                                     c_bumps(bumps), car.cref, max_substep)
        assert_bits(y.v, vh.integrate(x, t, h, us, roads, bumps, car.py, max_substep),
                    "integrate")
    stiff_calls.clear()
    stops = 0
    for car, pattern in ((cars[0], "axle"), (cars[-1], "diagonal"), (cars[5], "left")):
        bumps = vh.corner_bumps(0.11, pattern, 12.0, car.vp, start=0.01, duration=0.1)
        x = cx = vh.rest_state()
        roads = [0.0] * 4
        for k in range(150):
            stops += any(vh.stop_engaged(x, car.py))
            us = [0.0 if car.passive else float(0.3 * math.sin(0.11 * k + i)) for i in range(4)]
            t = k * 1e-3
            x = vh.integrate(x, t, 1e-3, us, roads, bumps, car.py)
            cx = list(lib.fr_vehicle_integrate(ctypes.byref(c_state(cx)), t, 1e-3, D4(*us),
                                               D4(*roads), c_bumps(bumps), car.cref,
                                               qc.MAX_SUBSTEP).v)
            assert_bits(cx, x, f"trajectory {pattern}, step {k}")
    print(f"trajectories: {stops} steps from a stop contact, {len(stiff_calls)} stiff steps")
    assert stops > 0 and stiff_calls


def test_outputs(lib, cars):
    """measure_vector (every output, OUTPUT_NAMES order), measure at a time on a bump,
    corner_states, stop_engaged, body_accelerations, seat and point accelerations,
    tire_forces, check_state, rest_state."""
    rng = np.random.default_rng(7)
    engaged = [0, 0]
    for _ in range(300):
        car, x, t, h, us, roads, bumps, _ = random_case(rng, lib, cars)
        sx = ctypes.byref(c_state(x))
        road_now = vh.corner_roads(t, roads, bumps)
        out = (c_double * N_OUT)()
        lib.fr_vehicle_measure_vector(sx, D4(*road_now), car.cref, out)
        assert_bits(out, vh.measure_vector(x, road_now, car.py), "measure_vector")
        lib.fr_vehicle_measure(sx, t, D4(*roads), c_bumps(bumps), car.cref, out)
        assert_bits(out, list(vh.measure(x, t, roads, bumps, car.py).values()), "measure")
        cs = D5x4()
        lib.fr_vehicle_corner_states(sx, car.cref, cs)
        assert_bits([v for s in cs for v in s],
                    [v for s in vh.corner_states(x, car.py) for v in s], "corner_states")
        st = B4()
        lib.fr_vehicle_stop_engaged(sx, car.cref, st)
        assert list(st) == list(vh.stop_engaged(x, car.py))
        engaged[0] += sum(st)
        engaged[1] += 4 - sum(st)
        acc = D4()
        lib.fr_vehicle_body_accelerations(sx, car.cref, None, acc)
        py_acc = vh.body_accelerations(x, car.py)
        assert_bits(list(acc)[:3], py_acc, "body_accelerations")
        px, py = float(rng.uniform(-2, 2)), float(rng.uniform(-1, 1))
        assert hexes([lib.fr_vehicle_point_acceleration(acc, px, py)]) == hexes(
            [vh.point_acceleration(py_acc, px, py)])
        assert hexes([lib.fr_vehicle_seat_acceleration(sx, car.cref)]) == hexes(
            [vh.seat_acceleration(x, car.py)])
        ft = D4()
        lib.fr_vehicle_tire_forces(sx, D4(*road_now), car.cref, ft)
        assert_bits(ft, vh.tire_forces(x, road_now, car.py), "tire_forces")
        assert lib.fr_vehicle_check_state(sx) == vh.check_state(x)
    print("stop engaged, not engaged:", engaged)
    assert min(engaged) > 0, engaged
    for bad in (math.nan, math.inf, -math.inf):
        x = list(vh.rest_state())
        x[int(rng.integers(18))] = bad
        assert lib.fr_vehicle_check_state(ctypes.byref(c_state(x))) is vh.check_state(x) is False
    assert hexes(lib.fr_vehicle_rest_state().v) == hexes(vh.rest_state())


def test_the_comparison_can_fail(lib, cars):
    """The comparison sees one ulp: against a Python car with one constant (a corner's
    tire stiffness Kt, then the body's 1 / mass) moved by 1 ulp, derivatives and step
    differ in many cases (measured about 40 and 10 of 100 for Kt, 75 and 25 for 1 / mass;
    in the others the change is lost to rounding); unperturbed they agree in all."""
    rng = np.random.default_rng(8)
    car = Car(lib, random_params(rng, "none"), passive=False, lift_off=False)
    moved = vh.VehicleConstants(car.vp)
    moved.corners[2].Kt = math.nextafter(moved.corners[2].Kt, math.inf)
    moved_m = vh.VehicleConstants(car.vp)
    moved_m.inv_m = math.nextafter(moved_m.inv_m, 0.0)
    differ = {"Kt derivatives": 0, "Kt step": 0, "inv_m derivatives": 0, "inv_m step": 0}
    n = 100
    for _ in range(n):
        us = random_inputs(rng)
        x = random_state(rng, car, us, 5e-4)
        roads = random_roads(rng)
        c_d = c_derivatives(lib, car, x, us, roads)
        assert hexes(c_d) == hexes(vh.derivatives(x, us, roads, car.py))
        differ["Kt derivatives"] += hexes(c_d) != hexes(vh.derivatives(x, us, roads, moved))
        differ["inv_m derivatives"] += hexes(c_d) != hexes(
            vh.derivatives(x, us, roads, moved_m))
        bumps = vh.corner_bumps(0.0, "axle", 10.0, car.vp)
        c_y = c_step(lib, car, x, 0.0, 5e-4, us, roads, bumps)
        assert hexes(c_y) == hexes(vh.step(x, 0.0, 5e-4, us, roads, bumps, car.py))
        differ["Kt step"] += hexes(c_y) != hexes(vh.step(x, 0.0, 5e-4, us, roads, bumps, moved))
        differ["inv_m step"] += hexes(c_y) != hexes(
            vh.step(x, 0.0, 5e-4, us, roads, bumps, moved_m))
    print("one ulp off:", differ)
    assert min(differ.values()) >= 0.05 * n, differ
    with pytest.raises(AssertionError, match="ulps"):
        assert_bits(c_d, vh.derivatives(x, us, roads, moved_m), "perturbed")
