"""QuarterCarPlant: FMI 2.0 co-simulation slave of the quarter car with hydraulic actuator.

A thin adapter: it maps FMI variables to the pure functions of
``fuzzyride.fmus.quarter_car`` and does no physics of its own.
"""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path

# The oldest Python whose interpreter runs the FMUs' code (a host's libpython: docs/
# elsewhere.md); an older one is told so in the FMU's log instead of failing on syntax.
if sys.version_info < (3, 8):  # noqa: UP036 - the check is for older hosts
    raise ImportError("fuzzyride FMUs need Python >= 3.8 in the host, this is "
                      + sys.version.split()[0])

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial

# Inside the FMU the shared modules live in a package whose name (with a content hash,
# so FMUs of different builds never share a stale copy in one process) is written next
# to this script; from a source checkout they are fuzzyride.fmus.
_here = Path(__file__).parent
_core_name = _here / "fuzzyride_core.txt"
_pkg = _core_name.read_text().strip() if _core_name.exists() else "fuzzyride.fmus"


def _core(module: str):
    """Import a shared module from this FMU's own copy. Another FMU of the same build may
    have imported the package first from a folder that is gone by now (fmpy's
    simulate_fmu deletes its extraction folder), so this FMU's folder goes first on the
    package's search path; the content hash in the name guarantees identical code."""
    pkg = sys.modules.get(_pkg)
    mine = str(_here / _pkg)
    if pkg is not None and _core_name.exists() and mine not in list(pkg.__path__):
        pkg.__path__.insert(0, mine)
    return importlib.import_module(f"{_pkg}.{module}")


_support = _core("fmi_support")
_params = _core("parameters")
_qc = _core("quarter_car")
_iface = _core("interface")


# The pythonfmu loader finds the slave class by the text "class X(Fmi2Slave):".
Fmi2Slave = _support.SlaveBase

PAR = Fmi2Causality.parameter
_INF = math.inf
#: The Real outputs, in the order the slave keeps them.
OUTPUTS = tuple(s.name for s in _iface.PLANT_OUTPUTS)
INP = Fmi2Causality.input
#: RK4 substeps of a communication step in which the bump stop engages or releases
#: (docs/cosim.md, "Step control": the contact's error then matches a step 32 times finer).
CONTACT_SUBSTEPS = 32
OUT = Fmi2Causality.output

_DESCRIPTIONS = {
    "Mb": "Body (sprung) mass",
    "Mw": "Wheel (unsprung) mass",
    "Ka": "Suspension spring stiffness",
    "Ca": "Suspension damper coefficient",
    "Kt": "Tyre stiffness",
    "z1_max": "Rattle-space limit on |z1| (bump stop engages beyond it)",
    "alpha": "Actuator coefficient alpha",
    "beta": "Actuator leakage coefficient beta",
    "gamma": "Servo-valve coefficient gamma",
    "Ps": "Supply pressure",
    "A_p": "Piston area (the paper's L)",
    "stop_stiffness": "Bump-stop stiffness beyond |z1| = z1_max",
    "stop_damping": "Bump-stop damping while compressed",
}


class QuarterCarPlant(Fmi2Slave):
    author = "fuzzyride"
    interface_model = _iface.PLANT_MODEL
    description = (
        "Quarter car with nonlinear hydraulic actuator, bump stop at the rattle-space limit "
        "and a built-in (1 - cos) road bump (D'Amato & Viassolo 2000)"
    )
    default_experiment = DefaultExperiment(start_time=_iface.DEFAULT_START_TIME,
                                           stop_time=_iface.DEFAULT_STOP_TIME,
                                           step_size=_iface.DEFAULT_STEP)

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
        self.real("bump_amplitude", PAR, "Height a of the built-in bump", "m")
        self.real("bump_start", PAR, "Start time of the built-in bump", "s")
        self.real("bump_duration", PAR, "Duration of the built-in bump", "s")
        self.register_variable(
            Boolean(
                "passive", causality=PAR, variability=Fmi2Variability.fixed,
                description="True: actuator removed, F = 0 (the paper's open loop)",
            )
        )
        self.register_variable(
            Boolean(
                "tire_lift_off", causality=PAR, variability=Fmi2Variability.fixed,
                description="True: the tire can leave the ground (its total load stays >= 0); "
                "False: the paper's linear tire, which also pulls",
            )
        )
        self.real(
            "max_substep", PAR, "Longest internal RK4 step; a communication step is split "
            "into equal substeps no longer than this", "s",
        )
        for s in _iface.PLANT_INPUTS:
            self.real(s.name, INP, s.description, s.unit)
        for s in _iface.PLANT_OUTPUTS:
            self.real(s.name, OUT, s.description, s.unit, getter=self._output(s.name))
        self.register_variable(
            Integer(
                "stop_contacts", causality=OUT, variability=Fmi2Variability.discrete,
                initial=Fmi2Initial.exact,
                description="Number of times the travel has reached the rattle-space limit",
            )
        )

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
            _support.check_finite("bump_amplitude", self.bump_amplitude, "m")
            or _support.check_finite("bump_start", self.bump_start, "s")
            or _support.check_positive("bump_duration", self.bump_duration, "s")
            or _support.check_positive("max_substep", self.max_substep, "s")
            or _support.check_finite("u", self.u, "")
            or _support.check_finite("road_in", self.road_in, "m")
        )

    def exit_initialization_mode(self):
        try:
            self._exit_initialization_mode()
        except Exception as exc:  # a slave must never raise into the host
            self.refuse_initialisation(f"{self.modelName}: {type(exc).__name__}: {exc}")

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

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = start_time

    def _update_outputs(self, t: float) -> None:
        c = self.c
        z1, z2, z3, z4, F = self.x
        fs = _qc.stop_force(z1, z2, c.zmax, c.ks, c.cs)
        r = self.road_in + _params.bump_road(t, *self._bump)
        ft = _qc.tire_force(z3, r, c)
        # stop_step_limit: half the time to the stop (gap > 0, moving out: rate > 0) or out
        # of it (gap < 0, moving back: rate < 0); 1 s when not approaching either
        gap = c.zmax - abs(z1)
        rate = z2 if z1 >= 0.0 else -z2
        hint = 0.5 * gap / rate if gap * rate > 0.0 else 1.0
        self._vector[:] = (
            z1, z2, z3, z4, F,
            _qc.body_acceleration(z1, z2, F, c, fs),
            r, fs, ft, c.static_load + ft, hint if hint < 1.0 else 1.0,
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
                                  self._bump, self.c, step_size / CONTACT_SUBSTEPS)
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
