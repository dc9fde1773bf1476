"""QuarterCarPlant: FMI 2.0 co-simulation slave of the quarter car with hydraulic actuator.

A thin adapter: it maps FMI variables to the pure functions of
``fuzzyride.fmus.quarter_car`` and does no physics of its own.
"""

from __future__ import annotations

import importlib
import math
from pathlib import Path

# The shared modules, from this FMU's own copy (fmi_support.core_importer: the build
# writes its package's name here); fmi_support also refuses a Python older than 3.8.
_support = importlib.import_module("fuzzyride.fmus.fmi_support")
_params, _qc, _iface = map(_support.core_importer(Path(__file__).parent),
                           ("parameters", "quarter_car", "interface"))

# The pythonfmu loader finds the slave class by the text "class X(Fmi2Slave):".
Fmi2Slave = _support.SlaveBase
PAR, INP, OUT = _support.PAR, _support.INP, _support.OUT

_INF = math.inf
#: The Real outputs, in the order the slave keeps them.
OUTPUTS = tuple(s.name for s in _iface.PLANT_OUTPUTS)

_DESCRIPTIONS = _iface.PLANT_PARAMETER_DESCRIPTIONS


class QuarterCarPlant(Fmi2Slave):
    interface_model = _iface.PLANT_MODEL
    description = (
        "Quarter car with nonlinear hydraulic actuator, bump stop at the rattle-space limit "
        "and a built-in (1 - cos) road bump (D'Amato & Viassolo 2000)"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = _params.PlantParameters()
        self.par = defaults.as_dict()
        self.bump_amplitude = 0.0
        self.bump_start = _params.RoadBump().start
        self.bump_duration = _params.RoadBump().duration
        self.passive = False
        self.tire_lift_off = False
        self.max_substep = _qc.MAX_SUBSTEP
        self.u = 0.0
        self.road_in = 0.0
        self.x = (0.0, 0.0, 0.0, 0.0, 0.0)
        # the outputs, in OUTPUTS order, refreshed once per step (_update_outputs)
        self._vector = [0.0] * len(OUTPUTS)
        self._substeps = (None, 1)  # (communication step, its number of RK4 substeps)
        self.stop_contacts = 0
        self.in_contact = False
        self.c = None

        for name in _params.plant_field_names():
            self.real(
                name, PAR, _DESCRIPTIONS[name], _params.PLANT_UNITS[name],
                getter=lambda n=name: self.par[n],
                setter=lambda v, n=name: self.par.__setitem__(n, v),
            )
        self.register_plant_options()
        for s in _iface.PLANT_INPUTS:
            self.real(s.name, INP, s.description, s.unit)
        for s in _iface.PLANT_OUTPUTS:
            self.real(s.name, OUT, s.description, s.unit, getter=self._output(s.name))
        self.integer("stop_contacts", OUT,
                     "Number of times the travel has reached the rattle-space limit")

        by_name = {v.name: vr for vr, v in self.vars.items()}
        self._vector_index = {by_name[name]: i for i, name in enumerate(OUTPUTS)}

    def _output(self, name: str):
        i = OUTPUTS.index(name)
        return lambda: self._vector[i]

    # -- life cycle ---------------------------------------------------------------------
    def _validate(self) -> str | None:
        for name in _params.plant_field_names():
            reason = _params.plant_parameter_refusal(name, self.par[name])
            if reason:
                return reason
        return (
            self.plant_option_refusal()
            or _support.check_finite("u", self.u, "")
            or _support.check_finite("road_in", self.road_in, "m")
        )

    def _exit_initialization_mode(self):
        reason = self._validate()
        if reason:
            self.refuse_initialisation(f"QuarterCarPlant refuses its parameters: {reason}")
            return
        p = _params.PlantParameters(**self.par)
        self.c = _qc.PlantConstants(p, bool(self.passive), bool(self.tire_lift_off))
        self._bump = (self.bump_amplitude, self.bump_start, self.bump_duration)
        self._substeps = (None, 1)
        self._t = getattr(self, "_start_time", 0.0)
        self._update_outputs(self._t)

    def _update_outputs(self, t: float) -> None:
        c = self.c
        z1, z2, z3, z4, F = self.x
        fs = _qc.stop_force(z1, z2, c.zmax, c.ks, c.cs)
        r = self.road_in + _params.bump_road(t, *self._bump)
        ft = _qc.tire_force(z3, r, c)
        self._vector[:] = (
            z1, z2, z3, z4, F,
            _qc.body_acceleration(z1, z2, F, c, fs),
            r, fs, ft, c.static_load + ft, z3 - r, _support.stop_step_hint(z1, z2, c.zmax),
        )
        contact = abs(z1) >= c.zmax
        if contact and not self.in_contact:
            self.stop_contacts += 1
        self.in_contact = contact

    def do_step(self, current_time, step_size):
        try:
            # one test for the usual case (a sum of finite numbers is NaN or inf only if
            # one is, or it overflows); the full checks, with their reasons, otherwise
            if not (self.c is not None and not self._error and 0.0 < step_size < _INF
                    and math.isfinite(self.u + self.road_in)):
                reason = self.step_refusal(current_time, step_size, self.c is not None,
                                           {"u": self.u, "road_in": self.road_in})
                if reason:
                    return self.fail_step(reason)
            if step_size != self._substeps[0]:
                self._substeps = (step_size, _qc.substeps(step_size, self.max_substep))
            if self._substeps[1] == 1:  # the usual case: one step per communication step
                x = _qc.step(self.x, current_time, step_size, self.u, self.road_in,
                                 self._bump, self.c)
            else:
                x = _qc.integrate(self.x, current_time, step_size, self.u, self.road_in,
                                  self._bump, self.c, self.max_substep)
            zmax = self.c.zmax
            if (abs(x[0]) > zmax) != (abs(self.x[0]) > zmax):
                # the bump stop engages or releases within the step: its force starts with a
                # jump (the damping term), which RK4 over the whole step smears into a
                # first-order error that persists; the step is taken again in fine substeps
                x = _qc.integrate(self.x, current_time, step_size, self.u, self.road_in,
                                  self._bump, self.c, step_size / _support.CONTACT_SUBSTEPS)
            t_end = current_time + step_size
            if not (math.isfinite(x[0] + x[1] + x[2] + x[3] + x[4]) or _qc.check_state(x)):
                return self.fail_step(
                    f"state diverged to {x} at t={t_end} s (u = {self.u!r})"
                )
            self.x = x
            self._update_outputs(t_end)
            return True
        except Exception as exc:  # a slave must never raise into the host
            return self.fail_step(
                f"doStep at t={current_time} s: {type(exc).__name__}: {exc}"
            )
