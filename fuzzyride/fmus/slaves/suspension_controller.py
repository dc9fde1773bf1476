"""SuspensionController: FMI 2.0 co-simulation slave of the fuzzy PDC and the inner loop.

A thin adapter over ``fuzzyride.fmus.control_law``. Its outputs depend directly on its
inputs (sampled controller, no delay under a Gauss-Seidel master); its state (z_c, the
last F_cmd, the envelope of |z1|) moves in doStep. Asked for its outputs after a step
and before a host has set new inputs (a Jacobi master), it answers for its inputs
(z1..z4) extrapolated to the output time (``held_inputs``, fuzzyride/fmus/parameters.py);
the step itself always takes the inputs it was given.
"""

from __future__ import annotations

import importlib
import json
import math
from pathlib import Path

from pythonfmu import Fmi2Variability, Integer

# The shared modules, from this FMU's own copy (fmi_support.core_importer: the build
# writes its package's name here); fmi_support also refuses a Python older than 3.8.
_support = importlib.import_module("fuzzyride.fmus.fmi_support")
_params, _law, _mf, _iface = map(_support.core_importer(Path(__file__).parent),
                                 ("parameters", "control_law", "membership", "interface"))

# The pythonfmu loader finds the slave class by the text "class X(Fmi2Slave):".
Fmi2Slave = _support.SlaveBase
PAR, INP, OUT = _support.PAR, _support.INP, _support.OUT

M = _params.MAX_RULES
INPUTS = _iface.STATE_SIGNALS
#: The Real outputs, in the order the slave keeps them (eta[i] of unused rules stay 0).
OUTPUTS = (*(s.name for s in _iface.CONTROLLER_OUTPUTS),
           *(_iface.eta_name(i + 1) for i in range(M)))
_INF = math.inf
#: Start values replacing the defaults below, if the FMU carries this resource (an exported
#: design, fuzzyride.fmus.build.build_controller_fmu).
DEFAULTS_FILE = "controller_defaults.json"


class SuspensionController(Fmi2Slave):
    interface_model = _iface.CONTROLLER_MODEL
    description = (
        f"Fuzzy parallel distributed compensator of up to {M} locally optimal state-feedback "
        "gains plus feedback-linearising force-tracking inner loop (D'Amato & Viassolo 2000)"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        plant = _params.PlantParameters()
        inner = _params.InnerLoopParameters()
        self.n_rules = 1
        self.c = [0.0] * (M - 1)
        self.d = [0.0] * (M - 1)
        self.K = [[0.0] * 4 for _ in range(M)]
        self.lam_t, self.lam_c, self.k_c, self.F1 = inner.lam_t, inner.lam_c, inner.k_c, inner.F1
        self.alpha, self.beta, self.gamma = plant.alpha, plant.beta, plant.gamma
        self.Ps, self.A_p = plant.Ps, plant.A_p
        self.z1_max = plant.z1_max
        self.envelope_tau = 0.0
        self.fcmd_derivative = _params.DEFAULT_FCMD_DERIVATIVE
        self.hold_compensation = _params.DEFAULT_HOLD_COMPENSATION
        self.held_inputs = _params.DEFAULT_HELD_INPUTS
        self.z3_source = 0
        self.inputs = [0.0] * 5
        # which inputs the host has set since the last step; the inputs of the last two
        # steps and their lengths (the extrapolation of held inputs)
        self._fresh = [True] * 5
        self._stepped: list[float] | None = None
        self._before: list[float] | None = None
        self._steps = (0.0, 0.0)
        self._extrapolated = False
        self.core = None
        self._dirty = True
        # the outputs, in OUTPUTS order, refreshed when the inputs or the state have changed
        self._vector = [0.0] * len(OUTPUTS)

        self.register_variable(
            Integer(
                "n_rules", causality=PAR, variability=Fmi2Variability.fixed,
                description=f"Number m of fuzzy rules, 1 (a linear controller) to {M}",
            )
        )
        for i in range(M - 1):
            for name, lst, what in (("c", self.c, "starts"), ("d", self.d, "ends")):
                self.real(
                    _iface.abscissa_name(name, i + 1), PAR,
                    f"Abscissa at which the transition from rule {i + 1} to {i + 2} {what}", "m",
                    getter=lambda i=i, lst=lst: lst[i],
                    setter=lambda v, i=i, lst=lst: lst.__setitem__(i, v),
                )
        for i in range(M):
            for j in range(4):
                self.real(
                    _iface.gain_name(i + 1, j + 1), PAR,
                    f"Gain of rule {i + 1} on z{j + 1}", _iface.GAIN_UNITS[j],
                    getter=lambda i=i, j=j: self.K[i][j],
                    setter=lambda v, i=i, j=j: self.K[i].__setitem__(j, v),
                )
        self.real("lam_t", PAR, "Force-tracking pole lambda_t of the inner loop", "1/s")
        self.real("lam_c", PAR, "Pole lambda_c of the anti-saturation state z_c", "1/s")
        self.real("k_c", PAR, "Gain k_c of the anti-saturation state z_c", "1")
        self.real("F1", PAR, "Saturation level of sat_F1 (slightly below Ps*A_p)", "N")
        self.real("alpha", PAR, "Actuator coefficient alpha", "N/m5")
        self.real("beta", PAR, "Actuator leakage coefficient beta", "1/s")
        self.real("gamma", PAR, "Servo-valve coefficient gamma", "N/(m5/2.kg1/2)")
        self.real("Ps", PAR, "Supply pressure", "Pa")
        self.real("A_p", PAR, "Piston area", "m2")
        self.real("z1_max", PAR, "Rattle-space limit: upper end of the universe of h", "m")
        self.real(
            "envelope_tau", PAR,
            "0: schedule on h = |z1|; > 0: on a peak-hold envelope of |z1| decaying with this "
            "time constant", "s",
        )
        for name, description in (  # the controller's named options (docs/options.md)
            ("fcmd_derivative", "How dF_cmd/dt is formed: 0 backward difference over the "
             "last communication step, 1 taken as zero"),
            ("hold_compensation", "How the held step is compensated: 0 the law at the "
             "sample, 1 the valve's velocity term with z2 predicted at the step's midpoint, "
             "2 also the valve's pressure drop at the force predicted so"),
            ("held_inputs", "Outputs asked for after a step, before new inputs are set: 0 "
             "for z1..z4 extrapolated from their last two steps (F as held), 1 for the "
             "inputs as held"),
            ("z3_source", "What the input z3 is connected to: 0 the wheel's displacement "
             "(the plant's z3), 1 the tire deflection z3 - r (the plant's tire_deflection, "
             "road-velocity designs); the law is the same, the master wires it"),
        ):
            self.register_variable(Integer(name, causality=PAR,
                                           variability=Fmi2Variability.fixed,
                                           description=description))
        for k, s in enumerate(_iface.CONTROLLER_INPUTS):
            self.real(
                s.name, INP, s.description, s.unit,
                getter=lambda k=k: self.inputs[k],
                setter=lambda v, k=k: self._set_input(k, v),
            )
        for s in _iface.CONTROLLER_OUTPUTS:
            self.real(s.name, OUT, s.description, s.unit, getter=self._output(s.name))
        for i in range(M):
            self.real(
                _iface.eta_name(i + 1), OUT,
                f"Normalised membership of rule {i + 1} (0 if unused)", "1",
                getter=self._output(_iface.eta_name(i + 1)),
            )
        by_name = {v.name: vr for vr, v in self.vars.items()}
        self._vector_index = {by_name[name]: i for i, name in enumerate(OUTPUTS)}
        self._input_index = {by_name[name]: k for k, name in enumerate(INPUTS)}
        self._apply_defaults()

    def _apply_defaults(self) -> None:
        path = Path(self.resources) / DEFAULTS_FILE if self.resources else None
        if path is None or not path.is_file():
            return
        by_name = {v.name: v for v in self.vars.values() if v.causality == PAR}
        for name, value in json.loads(path.read_text()).items():
            var = by_name.get(name)
            if var is None:
                raise ValueError(f"{DEFAULTS_FILE}: {name!r} is not a parameter")
            var.setter(int(value) if isinstance(var, Integer) else float(value))

    # -- inputs and outputs -------------------------------------------------------------
    def _set_input(self, k: int, value: float) -> None:
        self.inputs[k] = value
        self._fresh[k] = True
        self._dirty = True

    def _make_writer(self, key):
        index = self._input_index
        if not all(vr in index for vr in key):
            return super()._make_writer(key)
        positions, inputs, fresh = tuple(index[vr] for vr in key), self.inputs, self._fresh

        def write(values):
            for k, v in zip(positions, values):
                inputs[k] = v
                fresh[k] = True
            self._dirty = True

        return write

    def get_real(self, vrs):
        if self._dirty:
            self._evaluate()
        return super().get_real(vrs)

    def _held(self) -> list[float]:
        """The inputs at the output time: each of z1..z4 the host has not set since the last
        step extrapolated linearly from its values at the last two steps; the force F as
        held (extrapolated, it would feed the inner loop's high-gain tracking of F_cmd a
        one-step prediction of the actuator's own state: at the supply limit that drove
        the 11 cm force peak 7.5 % off, docs/elsewhere.md)."""
        (h0, h1), fresh, x, x0 = self._steps, self._fresh, self.inputs, self._before
        r = h1 / h0
        self._extrapolated = True
        return [x[0] if fresh[0] else x[0] + r * (x[0] - x0[0]),
                x[1] if fresh[1] else x[1] + r * (x[1] - x0[1]),
                x[2] if fresh[2] else x[2] + r * (x[2] - x0[2]),
                x[3] if fresh[3] else x[3] + r * (x[3] - x0[3]),
                x[4]]

    def _evaluate(self, exact: bool = False) -> None:
        """If the inputs or the state have changed since the last call: evaluate the control
        law for the present inputs (not after an error, nor for inputs that are not finite)
        and refresh the outputs from it. Inputs the host has not set since the last step
        are extrapolated to the output time (``held_inputs`` 0), unless ``exact``."""
        core = self.core
        if self._dirty and core is not None:
            v, fresh = self.inputs, self._fresh
            self._extrapolated = False
            if not (exact or fresh[0] and fresh[1] and fresh[2] and fresh[3] and fresh[4]
                    or self.held_inputs or self._before is None):
                v = self._held()
            if not self._error and (math.isfinite(v[0] + v[1] + v[2] + v[3] + v[4])
                                    or all(math.isfinite(x) for x in v)):
                core.evaluate(*v)
            self._dirty = False
            out = self._vector
            out[0], out[1], out[2], out[3], out[4], out[5] = (
                core.u, core.F_cmd, core.dF_cmd, core.h, core.zc, core.step_limit)
            out[6 : 6 + len(core.eta)] = core.eta

    def _output(self, name: str):
        i = OUTPUTS.index(name)

        def get() -> float:
            self._evaluate()
            return self._vector[i]

        return get

    # -- life cycle ---------------------------------------------------------------------
    def _validate(self) -> str | None:
        m = self.n_rules
        if not 1 <= m <= M:
            return f"n_rules = {m} must be between 1 and {M}"
        check = _support
        for name, unit in (("lam_t", "1/s"), ("lam_c", "1/s"), ("alpha", "N/m5"),
                           ("gamma", ""), ("Ps", "Pa"), ("A_p", "m2"), ("z1_max", "m"),
                           ("F1", "N")):
            reason = check.check_positive(name, getattr(self, name), unit)
            if reason:
                return reason
        for name, unit in (("k_c", ""), ("beta", "1/s"), ("envelope_tau", "s")):
            reason = check.check_nonnegative(name, getattr(self, name), unit)
            if reason:
                return reason
        if not self.F1 < self.Ps * self.A_p:
            return f"F1 = {self.F1!r} N must be < Ps*A_p = {self.Ps * self.A_p:.6g} N"
        if self.fcmd_derivative not in _params.FCMD_DERIVATIVE_OPTIONS:
            return (f"fcmd_derivative = {self.fcmd_derivative} must be one of "
                    f"{sorted(_params.FCMD_DERIVATIVE_OPTIONS)}")
        reason = _iface.z3_source_refusal(self.z3_source)
        if reason:
            return reason
        if self.held_inputs not in _params.HELD_INPUTS_OPTIONS:
            return (f"held_inputs = {self.held_inputs} must be one of "
                    f"{sorted(_params.HELD_INPUTS_OPTIONS)}")
        if self.hold_compensation not in _params.HOLD_COMPENSATION_OPTIONS:
            return (f"hold_compensation = {self.hold_compensation} must be one of "
                    f"{sorted(_params.HOLD_COMPENSATION_OPTIONS)}")
        reason = _mf.check_abscissas(self.c[: m - 1], self.d[: m - 1], self.z1_max)
        if reason:
            return reason
        for i in range(m):
            for j in range(4):
                if not math.isfinite(self.K[i][j]):
                    return f"{_iface.gain_name(i + 1, j + 1)} = {self.K[i][j]!r} is not finite"
        for k, name in enumerate(INPUTS):
            if not math.isfinite(self.inputs[k]):
                return f"input {name} = {self.inputs[k]!r} is not finite"
        return None

    def _exit_initialization_mode(self):
        reason = self._validate()
        if reason:
            self.refuse_initialisation(f"SuspensionController refuses its parameters: {reason}")
            return
        m = self.n_rules
        plant = _params.PlantParameters(
            alpha=self.alpha, beta=self.beta, gamma=self.gamma, Ps=self.Ps, A_p=self.A_p,
            z1_max=self.z1_max,
        )
        inner = _params.InnerLoopParameters(
            lam_t=self.lam_t, lam_c=self.lam_c, k_c=self.k_c, F1=self.F1
        )
        cfg = _law.ControllerConfig(
            gains=[list(row) for row in self.K[:m]], c=self.c[: m - 1], d=self.d[: m - 1],
            inner=inner, plant=plant, envelope_tau=self.envelope_tau,
            fcmd_derivative=self.fcmd_derivative, hold_compensation=self.hold_compensation,
        )
        self.core = _law.ControllerCore(cfg)
        self._dirty = True

    def do_step(self, current_time, step_size):
        try:
            # one test for the usual case (a sum of finite numbers is NaN or inf only if
            # one is, or it overflows); the full checks, with their reasons, otherwise
            v, core = self.inputs, self.core
            if not (core is not None and not self._error and 0.0 < step_size < _INF
                    and math.isfinite(v[0] + v[1] + v[2] + v[3] + v[4])):
                reason = self.step_refusal(current_time, step_size, core is not None,
                                           dict(zip(INPUTS, v)))
                if reason:
                    return self.fail_step(reason)
            if self._dirty or self._extrapolated:  # the step takes the inputs it was given
                self._dirty = True
                self._evaluate(exact=True)
            if not math.isfinite(core.u):
                return self.fail_step(f"u = {core.u!r} at t={current_time} s")
            core.advance(step_size)
            self._dirty = True
            self._before, self._stepped = self._stepped, v.copy()
            self._steps = (self._steps[1], step_size)
            fresh = self._fresh
            fresh[0] = fresh[1] = fresh[2] = fresh[3] = fresh[4] = False
            return True
        except Exception as exc:  # a slave must never raise into the host
            return self.fail_step(f"doStep at t={current_time} s: {type(exc).__name__}: {exc}")
