"""ctypes bindings of the native physics library (fuzzyride/fmus/native: corner.c,
control.c), for the function-level tests against the Python model."""

from __future__ import annotations

import ctypes
from ctypes import POINTER, Structure, c_bool, c_double, c_int

from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus.parameters import PlantParameters

D = c_double
MAX_RULES = 8


class PlantParams(Structure):
    _fields_ = [(n, D) for n in PlantParameters.__dataclass_fields__]


class PlantConstants(Structure):
    _fields_ = [(n, D) for n in ("Ka", "Ca", "Kt", "inv_Mb", "inv_Mw", "zmax", "ks", "cs",
                                 "alpha_Ap2", "beta", "gamma_Ap", "Ps", "inv_Ap",
                                 "static_load", "ft_min", "A_p", "F_supply", "stiff_rate")]
    _fields_ += [("passive", c_bool)]


class Bump(Structure):
    _fields_ = [("a", D), ("t0", D), ("T", D)]


class CornerState(Structure):
    _fields_ = [("v", D * 5)]


class ControllerConfig(Structure):
    _fields_ = [("m", c_int), ("K", (D * 4) * MAX_RULES), ("c", D * (MAX_RULES - 1)),
                ("d", D * (MAX_RULES - 1)), *((n, D) for n in (
                    "lam_t", "lam_c", "k_c", "F1", "alpha", "beta", "gamma", "Ps", "A_p",
                    "envelope_tau")),
                ("fcmd_derivative", c_int), ("hold_compensation", c_int)]


class Controller(Structure):
    _fields_ = [("m", c_int), ("K", (D * 4) * MAX_RULES), ("c", D * (MAX_RULES - 1)),
                ("d", D * (MAX_RULES - 1)), ("first_c", D), ("last_d", D),
                *((n, D) for n in ("lam_t", "lam_c", "k_c", "F1", "alpha_Ap2", "beta",
                                   "gamma_Ap", "Ps", "inv_Ap", "envelope_tau")),
                ("fcmd_derivative", c_int), ("hold_compensation", c_int),
                *((n, D) for n in ("zc", "prev_F_cmd", "prev_z2", "prev_F", "last_step",
                                   "envelope")),
                ("has_prev_F_cmd", c_bool), ("has_prev_z2", c_bool),
                ("h", D), ("eta", D * MAX_RULES),
                *((n, D) for n in ("F_cmd", "dF_cmd", "u", "F_", "z2_", "saturating",
                                   "supply", "tracking_hint", "saturation_hint",
                                   "pumped_hint", "step_limit"))]


_SIGNATURES = {
    "fr_plant_constants_init": (None, [POINTER(PlantConstants), POINTER(PlantParams), c_bool,
                                       c_bool]),
    "fr_bump_road": (D, [D, D, D, D]),
    "fr_stop_force": (D, [D, D, D, D, D]),
    "fr_valve_flow": (D, [D, D, D, D]),
    "fr_tire_force": (D, [D, D, POINTER(PlantConstants)]),
    "fr_body_acceleration": (D, [D, D, D, POINTER(PlantConstants), D]),
    "fr_derivatives": (None, [D, D, D, D, D, D, D, POINTER(PlantConstants), POINTER(D)]),
    "fr_rk4_step": (CornerState, [POINTER(CornerState), D, D, D, D, POINTER(Bump),
                                  POINTER(PlantConstants), POINTER(D)]),
    "fr_force_stiffness": (D, [D, D, POINTER(PlantConstants)]),
    "fr_implicit_force": (D, [D, D, D, D, POINTER(PlantConstants)]),
    "fr_transient_moments": (None, [D, POINTER(D), POINTER(D)]),
    "fr_stiff_step": (CornerState, [POINTER(CornerState), D, D, D, D, POINTER(Bump),
                                    POINTER(PlantConstants)]),
    "fr_step": (CornerState, [POINTER(CornerState), D, D, D, D, POINTER(Bump),
                              POINTER(PlantConstants)]),
    "fr_substeps": (c_int, [D, D]),
    "fr_integrate": (CornerState, [POINTER(CornerState), D, D, D, D, POINTER(Bump),
                                   POINTER(PlantConstants), D]),
    "fr_stop_step_hint": (D, [D, D, D]),
    "fr_smoothstep7": (D, [D, D, D]),
    "fr_memberships": (None, [D, POINTER(D), POINTER(D), c_int, POINTER(D)]),
    "fr_normalized_memberships": (None, [D, POINTER(D), POINTER(D), c_int, POINTER(D)]),
    "fr_fsum": (D, [POINTER(D), c_int]),
    "fr_sat": (D, [D, D]),
    "fr_zc_rate": (D, [D, D, D, D, D]),
    "fr_inner_loop_input": (D, [D] * 13 + [c_bool, D]),
    "fr_controller_init": (None, [POINTER(Controller), POINTER(ControllerConfig)]),
    "fr_controller_evaluate": (D, [POINTER(Controller), D, D, D, D, D]),
    "fr_controller_advance": (None, [POINTER(Controller), D]),
}


class Physics:
    """The library's functions with the Python model's signatures (tuples in, tuples
    out), so that a test calls the two copies the same way."""

    def __init__(self, path):
        self.lib = lib = ctypes.CDLL(str(path))
        for name, (res, args) in _SIGNATURES.items():
            f = getattr(lib, name)
            f.restype, f.argtypes = res, args

    def constants(self, p: PlantParameters, passive=False, lift_off=False) -> PlantConstants:
        c = PlantConstants()
        self.lib.fr_plant_constants_init(ctypes.byref(c), ctypes.byref(
            PlantParams(*p.as_dict().values())), passive, lift_off)
        return c

    def derivatives(self, z1, z2, z3, z4, F, u, r, c):
        out = (D * 5)()
        self.lib.fr_derivatives(z1, z2, z3, z4, F, u, r, ctypes.byref(c), out)
        return tuple(out)

    def _state_call(self, name, x, *args, extra=()):
        y = getattr(self.lib, name)(ctypes.byref(CornerState((D * 5)(*x))), *args, *extra)
        return tuple(y.v)

    def rk4_step(self, x, t, h, u, road, bump, c, stage_forces=None):
        sf = (D * 2)(*stage_forces) if stage_forces is not None else None
        return self._state_call("fr_rk4_step", x, t, h, u, road, ctypes.byref(Bump(*bump)),
                                ctypes.byref(c), sf)

    def stiff_step(self, x, t, h, u, road, bump, c):
        return self._state_call("fr_stiff_step", x, t, h, u, road, ctypes.byref(Bump(*bump)),
                                ctypes.byref(c))

    def step(self, x, t, h, u, road, bump, c):
        return self._state_call("fr_step", x, t, h, u, road, ctypes.byref(Bump(*bump)),
                                ctypes.byref(c))

    def integrate(self, x, t, h, u, road, bump, c, max_substep):
        return self._state_call("fr_integrate", x, t, h, u, road, ctypes.byref(Bump(*bump)),
                                ctypes.byref(c), max_substep)

    def transient_moments(self, s0):
        a, b = D(), D()
        self.lib.fr_transient_moments(s0, ctypes.byref(a), ctypes.byref(b))
        return a.value, b.value

    def memberships(self, h, c, d, normalized=False):
        n = len(c)
        out = (D * (n + 1))()
        f = self.lib.fr_normalized_memberships if normalized else self.lib.fr_memberships
        f(h, (D * max(n, 1))(*c), (D * max(n, 1))(*d), n, out)
        return list(out)

    def controller(self, gains, c, d, inner, plant, envelope_tau=0.0, fcmd_derivative=0,
                   hold_compensation=0) -> Controller:
        cfg = ControllerConfig()
        cfg.m = len(gains)
        for i, row in enumerate(gains):
            for j, k in enumerate(row):
                cfg.K[i][j] = k
        for i, (ci, di) in enumerate(zip(c, d, strict=True)):
            cfg.c[i], cfg.d[i] = ci, di
        cfg.lam_t, cfg.lam_c, cfg.k_c, cfg.F1 = inner.lam_t, inner.lam_c, inner.k_c, inner.F1
        cfg.alpha, cfg.beta, cfg.gamma = plant.alpha, plant.beta, plant.gamma
        cfg.Ps, cfg.A_p, cfg.envelope_tau = plant.Ps, plant.A_p, envelope_tau
        cfg.fcmd_derivative, cfg.hold_compensation = fcmd_derivative, hold_compensation
        core = Controller()
        self.lib.fr_controller_init(ctypes.byref(core), ctypes.byref(cfg))
        return core


def python_constants(p: PlantParameters, passive=False, lift_off=False):
    return qc.PlantConstants(p, passive, lift_off)
