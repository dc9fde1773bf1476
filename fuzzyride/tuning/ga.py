"""GA tuning of a fuzzy design (SPEC §8): search space, fitness, evaluation, GA driver,
checkpoints and the files a run leaves.

The hot path of one evaluation (one candidate x)::

    x -> abscissas c, d, lam_2..lam_(m-1), rho_1..rho_m     (SearchSpace.decode)
      -> GH2 gains of the m rules                          (GH2Synthesizer, one per process)
      -> start values of the controller FMU                (Design.controller_start_values)
      -> co-simulation of the 5 cm and 11 cm bumps         (BumpRunner, one per process)
      -> X(5 cm), X(11 cm), Z1 -> J                        (fitness)

Candidates whose abscissas break the ordering, whose LMI is infeasible or whose
simulation fails get the cost :data:`PENALTY_COST`; nothing of that stops a run.

The GA is pymoo's ``GA`` (real-coded: random initial population, binary tournament,
SBX crossover, polynomial mutation, elitist survival) driven through its ask-and-tell
interface: the driver asks for a population, evaluates it with an executor
(:mod:`fuzzyride.tuning.executors`), tells the costs back and writes a checkpoint. The
algorithm object never holds the executor, so a checkpoint is the pickled algorithm
(with its ``numpy.random.Generator``) plus the run's records; after unpickling the driver
attaches the executor again and continues where the run stopped, to the same result.

Encoding (all variables in [0, 1] except log10 rho):

* the 2(m-1) abscissas p_1..p_n = c_1, d_1, c_2, ..., d_(m-1) are decoded in order:
  p_k = p_(k-1) + f_k (z1_max - p_(k-1)), p_0 = 0, with f_k = 1 - (1 - u_k)^(1/(n-k+1)).
  Every u in [0, 1]^n gives 0 <= p_1 <= ... <= p_n <= z1_max, and u uniform gives the
  abscissas the distribution of n sorted uniform samples on [0, z1_max] (no crowding).
  Only the strict c_i < d_i can fail (u = 0 at a d): that candidate is penalised;
* lam_2..lam_(m-1) directly in [0, 1] (lam_1 = 1, lam_m = 0);
* log10 rho_i in [log10 rho_min, log10 rho_max] for i = 1..m.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pickle
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyride.cosim.master import DEFAULT_STEP, DEFAULT_STOP_TIME
from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.errors import FMUError, FuzzyrideError, SynthesisError
from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.fmus.membership import check_abscissas
from fuzzyride.fmus.parameters import MAX_RULES, PlantParameters
from fuzzyride.synthesis.design import Design

if TYPE_CHECKING:  # pragma: no cover
    from fuzzyride.tuning.executors import Executor

#: Bump amplitudes of the fitness (SPEC §8) [m].
SMALL_BUMP = 0.05
LARGE_BUMP = 0.11
#: Cost (J1 + J2 + J3, minimised) of a candidate that could not be evaluated: above any
#: evaluated design's (a design that hits the stop costs 1e6 plus J1 + J2).
PENALTY_COST = 1e9
#: Default search range of rho_i (log scale); the paper's values are 28-96.
DEFAULT_RHO_RANGE = (1.0, 1000.0)
CHECKPOINT_FORMAT = "fuzzyride-tuning-checkpoint"
CHECKPOINT_VERSION = 1

STATUSES = ("ok", "ordering", "infeasible", "failed")


class TuningError(FuzzyrideError, ValueError):
    """Bad tuning input: a checkpoint that does not fit the run, a missing checkpoint."""


# ---------------------------------------------------------------------------- fitness
def fitness_terms(X5: float, X11: float, Z1: float, z1_max: float) -> tuple[float, float, float]:
    """(J1, J2, J3) of SPEC §8 for X(5 cm), X(11 cm) (closed/open-loop peak |x_b''|
    ratios, 1) and the peak travel Z1 [m] at 11 cm, with rattle-space limit z1_max [m]."""
    for name, v in (("X5", X5), ("X11", X11), ("Z1", Z1)):
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"{name} = {v!r} must be a finite number >= 0")
    if not (math.isfinite(z1_max) and z1_max > 0.0):
        raise ValueError(f"z1_max = {z1_max!r} m must be a finite number > 0")
    J1 = 1500.0 * X5 if X5 < 1.0 / 3.0 else (1500.0 / 3.0) * (3.0 * X5) ** 4
    J2 = 0.0 if X11 <= 2.0 / 3.0 else 100.0 * (1.5 * X11 - 1.0)
    J3 = 1e6 if z1_max - Z1 < 1e-4 * z1_max else 0.0
    return J1, J2, J3


def fitness(X5: float, X11: float, Z1: float, z1_max: float) -> float:
    """The paper's fitness J = 1 / (J1 + J2 + J3) (SPEC §8), to be maximised.

    The exact forms of J1 and J2 are read from a garbled PDF; this reading makes both
    continuous (J1 = 500 and J2 = 0 at the thresholds X = 1/3 and X = 2/3). Any
    module-level function with this signature can replace it (``tune(fitness_function=)``).
    """
    total = math.fsum(fitness_terms(X5, X11, Z1, z1_max))
    return math.inf if total == 0.0 else 1.0 / total


# ---------------------------------------------------------------------- search space
@dataclass(frozen=True)
class SearchSpace:
    """The GA's variables for a design of ``rules`` rules (see the module docstring).

    Attributes:
        rules: number m of rules, 2 to MAX_RULES
        z1_max: upper end of the abscissas [m]
        rho_min, rho_max: search range of every rho_i (searched as log10 rho)
    """

    rules: int
    z1_max: float = PlantParameters().z1_max
    rho_min: float = DEFAULT_RHO_RANGE[0]
    rho_max: float = DEFAULT_RHO_RANGE[1]

    def __post_init__(self):
        m = self.rules
        if isinstance(m, bool) or not isinstance(m, int) or not 2 <= m <= MAX_RULES:
            raise ValueError(f"rules = {m!r} must be an integer from 2 to {MAX_RULES}")
        if not (math.isfinite(self.z1_max) and self.z1_max > 0):
            raise ValueError(f"z1_max = {self.z1_max!r} m must be a finite number > 0")
        if not (math.isfinite(self.rho_min) and math.isfinite(self.rho_max)
                and 0 < self.rho_min < self.rho_max):
            raise ValueError(f"rho range ({self.rho_min!r}, {self.rho_max!r}) must satisfy "
                             "0 < rho_min < rho_max, both finite")

    @property
    def n_abscissas(self) -> int:
        return 2 * (self.rules - 1)

    @property
    def n_var(self) -> int:
        return self.n_abscissas + (self.rules - 2) + self.rules

    @property
    def names(self) -> tuple[str, ...]:
        m = self.rules
        ab = [f"u_{k}{i}" for i in range(1, m) for k in ("c", "d")]
        return (*ab, *(f"lam{i}" for i in range(2, m)),
                *(f"log10_rho{i}" for i in range(1, m + 1)))

    @property
    def xl(self) -> np.ndarray:
        return np.array([0.0] * (self.n_abscissas + self.rules - 2)
                        + [math.log10(self.rho_min)] * self.rules)

    @property
    def xu(self) -> np.ndarray:
        return np.array([1.0] * (self.n_abscissas + self.rules - 2)
                        + [math.log10(self.rho_max)] * self.rules)

    def decode(self, x: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...],
                                                 tuple[float, ...], tuple[float, ...]]:
        """(c, d, lam, rho) of a variable vector; abscissas in metres. Does not check the
        strict c_i < d_i (see :func:`check_abscissas`)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_var,) or not np.all(np.isfinite(x)):
            raise ValueError(f"x must be {self.n_var} finite numbers, got {x!r}")
        n, m = self.n_abscissas, self.rules
        u = np.clip(x[:n], 0.0, 1.0)
        p, prev = [], 0.0
        for k in range(n):
            f = 1.0 - (1.0 - u[k]) ** (1.0 / (n - k))
            prev = min(prev + f * (self.z1_max - prev), self.z1_max)
            p.append(float(prev))
        lam = (1.0, *(float(v) for v in np.clip(x[n:n + m - 2], 0.0, 1.0)), 0.0)
        rho = tuple(float(10.0 ** v) for v in x[n + m - 2:])
        return tuple(p[0::2]), tuple(p[1::2]), lam, rho

    def encode(self, c: Sequence[float], d: Sequence[float], lam: Sequence[float],
               rho: Sequence[float]) -> np.ndarray:
        """The inverse of :meth:`decode` (for ordered abscissas in [0, z1_max])."""
        m, n = self.rules, self.n_abscissas
        if not (len(c) == len(d) == m - 1 and len(lam) == len(rho) == m):
            raise ValueError(f"need {m - 1} c, {m - 1} d, {m} lam and {m} rho values")
        p = [v for pair in zip(c, d, strict=True) for v in pair]
        u, prev = [], 0.0
        for k, pk in enumerate(p):
            room = self.z1_max - prev
            f = 0.0 if room <= 0 else min(max((pk - prev) / room, 0.0), 1.0)
            u.append(1.0 - (1.0 - f) ** (n - k))
            prev = pk
        return np.array([*u, *lam[1:-1], *(math.log10(r) for r in rho)], dtype=float)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def check_small_bumps(bumps: Sequence[float]) -> None:
    """Raise ValueError unless every small bump is a finite amplitude in (0, 11 cm) [m]."""
    for a in bumps:
        if not (math.isfinite(a) and 0.0 < a < LARGE_BUMP):
            raise ValueError(f"small bump {a!r} m must be > 0 and < {LARGE_BUMP} m")


# --------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class TuningSettings:
    """Everything an evaluation needs besides the FMUs; small, hashable and picklable, so
    executors ship it to their workers.

    Attributes:
        space: the search space
        base: design whose readings (inner loop, scheduling, GH2 readings) every candidate
            keeps; its rules, abscissas, lam, rho and gains are ignored. None: defaults
        name: name of the candidate designs
        step, stop_time: communication step and horizon of the bump runs [s]
        open_loop: passive peak |x_b''| at 5 cm and 11 cm [m/s^2] (same step and horizon)
        plant: plant parameters
        fitness_function: J(X5, X11, Z1, z1_max), a module-level function (picklable)
        early_stop: end each bump run once the response has died out (master.EarlyStop)
        small_bumps: extra bump amplitudes [m]; J1 then takes the largest X over them and
            5 cm instead of X(5 cm) alone (closer to X(0,5)); () is the paper's J
        open_loop_small: passive peak |x_b''| at each small bump [m/s^2]
    """

    space: SearchSpace
    open_loop: tuple[float, float]
    base: Design | None = None
    name: str = "ga"
    step: float = DEFAULT_STEP
    stop_time: float = DEFAULT_STOP_TIME
    plant: PlantParameters = field(default_factory=PlantParameters)
    fitness_function: Callable[[float, float, float, float], float] = fitness
    early_stop: bool = False
    small_bumps: tuple[float, ...] = ()
    open_loop_small: tuple[float, ...] = ()

    def __post_init__(self):
        if len(self.open_loop_small) != len(self.small_bumps):
            raise ValueError("open_loop_small needs one passive peak per small bump")
        check_small_bumps(self.small_bumps)

    @property
    def amplitudes(self) -> tuple[float, float]:
        return (SMALL_BUMP, LARGE_BUMP)

    def design(self, x: Sequence[float], gains=None) -> Design:
        """The candidate design of x (no gains unless given); abscissas not checked."""
        c, d, lam, rho = self.space.decode(x)
        desc = "GA-tuned (fuzzyride tune)"
        if self.base is None:
            design = Design(name=self.name, c=c, d=d, lam=lam, rho=rho, description=desc)
        else:
            design = dataclasses.replace(self.base, name=self.name, c=c, d=d, lam=lam,
                                         rho=rho, gains=None, description=desc)
        return design if gains is None else design.with_gains(gains)

    def describe(self) -> dict:
        """JSON-able summary (written into the metrics file and the checkpoint check)."""
        f = self.fitness_function
        return {
            "space": self.space.to_dict(),
            "base_readings": _readings(self.base),
            "name": self.name,
            "step": self.step,
            "stop_time": self.stop_time,
            "open_loop_peak_body_acc": list(self.open_loop),
            "plant": self.plant.as_dict(),
            "fitness_function": f"{f.__module__}.{f.__qualname__}",
            # only when on, so checkpoints of runs without it stay readable
            **({"early_stop": True} if self.early_stop else {}),
            **({"small_bumps": list(self.small_bumps)} if self.small_bumps else {}),
        }


def _readings(base: Design | None) -> dict:
    d = (base or Design(name="defaults", c=(0.01,), d=(0.02,), lam=(1.0, 0.0),
                        rho=(1.0, 1.0))).to_dict()
    return {k: d[k] for k in ("inner_loop", "scheduling", "synthesis")}


def open_loop_peaks(
    fmus: FMUPaths | None = None,
    *,
    step: float = DEFAULT_STEP,
    stop_time: float = DEFAULT_STOP_TIME,
    plant: PlantParameters | None = None,
    amplitudes: Sequence[float] = (SMALL_BUMP, LARGE_BUMP),
) -> tuple[float, ...]:
    """Passive peak |x_b''| [m/s^2] at the bumps (default 5 cm and 11 cm; computed once
    per run)."""
    with BumpRunner(None, fmus=fmus, plant=plant, step=step, stop_time=stop_time) as r:
        return tuple(r.run(a).peak_body_acc for a in amplitudes)


# ------------------------------------------------------------------------- evaluation
@dataclass(frozen=True)
class Evaluation:
    """Result of one candidate. ``cost`` = J1 + J2 + J3 (minimised; PENALTY_COST when the
    candidate could not be evaluated), ``J`` = 1 / cost. Peaks in m/s^2 and m."""

    x: tuple[float, ...]
    status: str
    cost: float
    J: float
    X5: float | None = None  # None: not simulated
    X11: float | None = None
    Z1: float | None = None
    peak_body_acc_5: float | None = None
    peak_body_acc_11: float | None = None
    peak_travel_5: float | None = None
    limit_hit_11: bool = False
    terms: tuple[float, float, float] | None = None
    gains: tuple[tuple[float, ...], ...] | None = None
    X_small: tuple[float, ...] = ()  # X at the settings' small_bumps
    message: str = ""
    seconds: float = field(default=0.0, compare=False)  # wall time, not part of the result

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out["x"] = list(self.x)
        out["terms"] = list(self.terms) if self.terms else None
        out["gains"] = [list(g) for g in self.gains] if self.gains else None
        return out


def penalty(x: Sequence[float], status: str, message: str, seconds: float = 0.0) -> Evaluation:
    """The evaluation of a candidate that could not be evaluated."""
    return Evaluation(x=tuple(float(v) for v in x), status=status, cost=PENALTY_COST,
                      J=1.0 / PENALTY_COST, message=message[:2000], seconds=seconds)


class CandidateEvaluator:
    """Evaluates candidates in this process: one GH2Synthesizer and one BumpRunner (one
    pair of FMU instances), created on first use and reused for every candidate - a
    candidate only changes the controller's start values. Not thread-safe (executors
    serialise the calls of one process)."""

    def __init__(self, settings: TuningSettings, fmus: FMUPaths):
        self.settings = settings
        self.fmus = fmus
        self._synth = None
        self._runner: BumpRunner | None = None
        self._gain_cache: dict[tuple[float, float], tuple[float, ...]] = {}
        self.lock = threading.Lock()

    def _gains(self, design: Design) -> list[tuple[float, ...]]:
        if design.common_q:  # one problem over all rules: not cached
            from fuzzyride.synthesis.design import synthesize_rule_gains

            return [tuple(float(k) for k in r.K)
                    for r in synthesize_rule_gains(design, self.settings.plant)]
        if self._synth is None:
            from fuzzyride.synthesis.gh2 import GH2Synthesizer

            self._synth = GH2Synthesizer(self.settings.plant, road_scale=design.road_scale,
                                         rho_bounds=design.rho_bounds)
        out = []
        for lam, rho in zip(design.lam, design.rho, strict=True):
            key = (lam, rho)
            if key not in self._gain_cache:
                if len(self._gain_cache) > 4096:
                    self._gain_cache.clear()
                self._gain_cache[key] = tuple(float(k) for k in self._synth.solve(lam, rho).K)
            out.append(self._gain_cache[key])
        return out

    def _bump_runner(self, design: Design) -> BumpRunner:
        s = self.settings
        if self._runner is None:
            self._runner = BumpRunner(design, fmus=self.fmus, plant=s.plant, step=s.step,
                                      stop_time=s.stop_time, early_stop=s.early_stop)
        else:  # same FMU instances (reset between runs), the candidate's start values
            self._runner.design = design
            self._runner.controller_values = design.controller_start_values()
        return self._runner

    def evaluate(self, x: Sequence[float]) -> Evaluation:
        """Evaluate one candidate; never raises for a bad candidate (penalty instead)."""
        t0 = time.perf_counter()
        s = self.settings
        x = tuple(float(v) for v in x)
        try:
            design = s.design(x)
        except ValueError as exc:
            return penalty(x, "failed", f"cannot decode x: {exc}", time.perf_counter() - t0)
        reason = check_abscissas(design.c, design.d, s.plant.z1_max)
        if reason:
            return penalty(x, "ordering", reason, time.perf_counter() - t0)
        try:
            gains = self._gains(design)
        except (SynthesisError, ValueError, ArithmeticError) as exc:
            return penalty(x, "infeasible", str(exc), time.perf_counter() - t0)
        design = design.with_gains(gains)
        try:
            runner = self._bump_runner(design)
            r5, r11 = (runner.run(a) for a in s.amplitudes)
            X_small = tuple(runner.run(a).peak_body_acc / o
                            for a, o in zip(s.small_bumps, s.open_loop_small, strict=True))
        except FMUError as exc:
            self.close()  # instances in an error state: fresh ones next time
            return penalty(x, "failed", str(exc), time.perf_counter() - t0)
        X5 = r5.peak_body_acc / s.open_loop[0]
        X11 = r11.peak_body_acc / s.open_loop[1]
        Z1 = r11.peak_travel
        X_j1 = max((X5, *X_small))  # X5 alone unless small bumps are asked for
        common = dict(X5=X5, X11=X11, Z1=Z1, peak_body_acc_5=r5.peak_body_acc,
                      peak_body_acc_11=r11.peak_body_acc, peak_travel_5=r5.peak_travel,
                      limit_hit_11=r11.limit_hit, gains=tuple(gains), X_small=X_small)
        try:
            J = float(s.fitness_function(X_j1, X11, Z1, s.plant.z1_max))
            terms = fitness_terms(X_j1, X11, Z1, s.plant.z1_max)
        except (ValueError, ArithmeticError) as exc:
            return dataclasses.replace(penalty(x, "failed", f"fitness: {exc}"), **common,
                                       seconds=time.perf_counter() - t0)
        if not (J > 0.0) or math.isnan(J):
            return dataclasses.replace(penalty(x, "failed", f"fitness J = {J!r} is not > 0"),
                                       **common, seconds=time.perf_counter() - t0)
        return Evaluation(x=x, status="ok", cost=1.0 / J, J=J, terms=terms, **common,
                          seconds=time.perf_counter() - t0)

    def close(self) -> None:
        """Free the FMU instances (new ones are made on the next evaluation)."""
        if self._runner is not None:
            runner, self._runner = self._runner, None
            try:
                runner.close()
            except FMUError:
                pass


_evaluators: dict[tuple[TuningSettings, FMUPaths], CandidateEvaluator] = {}
_evaluators_lock = threading.Lock()


def process_evaluator(settings: TuningSettings, fmus: FMUPaths) -> CandidateEvaluator:
    """The evaluator of this process for (settings, fmus), created once and kept: workers
    call this for every task, so FMUs are extracted and the LMI compiled once per process."""
    key = (settings, fmus)
    with _evaluators_lock:
        ev = _evaluators.get(key)
        if ev is None:
            if len(_evaluators) >= 4:  # an old run's evaluator: free its FMU instances
                for old in _evaluators.values():
                    old.close()
                _evaluators.clear()
            ev = _evaluators[key] = CandidateEvaluator(settings, fmus)
    return ev


def evaluate_in_process(settings: TuningSettings, fmus: FMUPaths, x: Sequence[float]
                        ) -> Evaluation:
    """Evaluate x with this process's evaluator (thread-safe: one call at a time)."""
    ev = process_evaluator(settings, fmus)
    with ev.lock:
        try:
            return ev.evaluate(x)
        except Exception as exc:  # noqa: BLE001 - a candidate must never crash a worker
            ev.close()
            return penalty(x, "failed", f"{type(exc).__name__}: {exc}")


# ------------------------------------------------------------------------- GA driver
@dataclass(frozen=True)
class GenerationRecord:
    """Summary of one generation (costs are J1 + J2 + J3; J = 1 / cost)."""

    generation: int
    evaluations: int  # cumulative, including cache hits
    best_cost: float  # best so far
    best_J: float
    generation_best_cost: float
    generation_median_cost: float
    penalised: int  # candidates of this generation with a penalty
    seconds: float = field(compare=False)  # wall time of this generation's evaluations

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class TuningResult:
    """Outcome of a tuning run: the best design (with gains), its evaluation, the history."""

    design: Design
    best: Evaluation
    history: tuple[GenerationRecord, ...]
    settings: TuningSettings
    seed: int
    population: int
    generations: int
    evaluations: int
    wall_seconds: float
    resumed_from: int = 0  # generations already done when the run was resumed

    def metrics(self) -> dict:
        b = self.best
        return {
            "design": self.design.name,
            "rules": self.design.rules,
            "J": b.J,
            "cost": b.cost,
            "J1_J2_J3": list(b.terms) if b.terms else None,
            "X_5cm": b.X5,
            **({"X_small_bumps": dict(zip(map(str, self.settings.small_bumps),
                                          b.X_small, strict=True))}
               if self.settings.small_bumps and b.X_small else {}),
            "X_11cm": b.X11,
            "Z1_11cm": b.Z1,
            "limit_hit_11cm": b.limit_hit_11,
            "peak_body_acc_5cm": b.peak_body_acc_5,
            "peak_body_acc_11cm": b.peak_body_acc_11,
            "peak_travel_5cm": b.peak_travel_5,
            "status": b.status,
            "x": list(b.x),
            "x_names": list(self.settings.space.names),
            "seed": self.seed,
            "population": self.population,
            "generations": self.generations,
            "evaluations": self.evaluations,
            "wall_seconds": self.wall_seconds,
            "resumed_from_generation": self.resumed_from,
            "settings": self.settings.describe(),
            "units": {"X": "1", "Z1": "m", "peak_body_acc": "m/s2", "peak_travel": "m"},
        }


def make_problem(space: SearchSpace):
    """The pymoo problem of ``space``: bounds only. Evaluation happens in the driver, so
    the problem (and with it the pickled algorithm) holds no executor and no FMU."""
    from pymoo.core.problem import Problem

    return Problem(n_var=space.n_var, n_obj=1, xl=space.xl, xu=space.xu)


def tournament_compare(pop, P, random_state=None, **kwargs):
    """pymoo's binary tournament of the GA (lower cost wins, ties at random with the
    algorithm's Generator). A module-level function, so the algorithm pickles: pymoo's own
    ``comp_by_cv_and_fitness`` is a decorator's local function, which pickle cannot find."""
    from pymoo.algorithms.soo.nonconvex.ga import comp_by_cv_and_fitness

    if random_state is None:
        raise ValueError("the tournament needs the algorithm's random_state")
    return comp_by_cv_and_fitness(pop, P, random_state=random_state, **kwargs)


def make_algorithm(space: SearchSpace, population: int, seed: int, initial=()):
    """pymoo GA (random sampling, binary tournament, SBX, polynomial mutation), set up on
    the problem of ``space`` with its own seeded Generator; termination is the driver's.
    ``initial``: individuals (rows of x) that replace the first random ones of the first
    generation."""
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.config import Config
    from pymoo.core.termination import NoTermination
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from pymoo.operators.selection.tournament import TournamentSelection

    Config.warnings["not_compiled"] = False
    algorithm = GA(
        pop_size=population,
        sampling=FloatRandomSampling() if not len(initial) else _seeded(initial),
        selection=TournamentSelection(func_comp=tournament_compare),
        crossover=SBX(prob=0.9, eta=15),
        mutation=PM(eta=20),
        eliminate_duplicates=True,
        seed=seed,
    )
    # the driver counts generations itself (so a resumed run may extend ``generations``)
    algorithm.setup(make_problem(space), termination=NoTermination(), verbose=False)
    return algorithm


def _seeded(initial):
    from fuzzyride.tuning.sampling import SeededSampling

    return SeededSampling(initial)


def embed_design(design: Design, space: SearchSpace) -> np.ndarray:
    """x of ``design`` in the m-rule ``space`` (m >= the design's rules). A design with
    fewer rules is embedded exactly: its last rule is repeated, and the transitions between
    the copies (which blend identical gains, so change nothing) are spread evenly between
    its last abscissa and z1_max."""
    m, k = space.rules, design.rules
    if design.lam is None or design.rho is None:
        raise ValueError(f"{design.name}: an initial design needs lam and rho")
    if k > m:
        raise ValueError(f"{design.name} has {k} rules, more than the {m} searched")
    lo, hi = space.rho_min, space.rho_max
    if not all(lo <= r <= hi for r in design.rho):
        raise ValueError(f"{design.name}: rho {list(design.rho)} outside the search range "
                         f"[{lo}, {hi}]")
    c, d = list(design.c), list(design.d)
    lam, rho = list(design.lam), list(design.rho)
    extra = m - k
    if extra:
        start = d[-1] if d else 0.0
        pts = [start + (space.z1_max - start) * j / (2 * extra + 1)
               for j in range(1, 2 * extra + 1)]
        c += pts[0::2]
        d += pts[1::2]
        lam += [lam[-1]] * extra
        rho += [rho[-1]] * extra
    return space.encode(c, d, lam, rho)


def _atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a crash leaves either the old or the new file:
    temp file in the same folder, flush, fsync, rename, fsync of the folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    try:
        fd = os.open(path.parent, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _run_config(settings: TuningSettings, population: int, seed: int, initial=()) -> dict:
    cfg = {"settings": settings.describe(), "population": population, "seed": seed}
    if len(initial):  # only when given, so checkpoints of runs without stay readable
        cfg["initial"] = {str(i): list(map(float, x)) for i, x in enumerate(initial)}
    return cfg


def save_checkpoint(path: str | Path, state: dict) -> None:
    """Pickle the run state (algorithm, records) to ``path`` atomically."""
    payload = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, **state}
    _atomic_write(Path(path), pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL))


def load_checkpoint(path: str | Path) -> dict:
    """Read a checkpoint written by :func:`save_checkpoint`. A checkpoint is a pickle:
    load only checkpoints you wrote yourself."""
    path = Path(path)
    if not path.is_file():
        raise TuningError(f"{path}: no checkpoint to resume from")
    try:
        with open(path, "rb") as f:
            state = pickle.load(f)
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, TypeError) as exc:
        raise TuningError(f"{path}: unreadable checkpoint ({exc})") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise TuningError(f"{path}: not a fuzzyride tuning checkpoint")
    if state.get("version") != CHECKPOINT_VERSION:
        raise TuningError(f"{path}: checkpoint version {state.get('version')}, "
                          f"this fuzzyride reads version {CHECKPOINT_VERSION}")
    return state


def _check_same_run(saved: dict, wanted: dict, path: Path) -> None:
    def flat(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flat(v, f"{prefix}{k}.")
            else:
                yield f"{prefix}{k}", v

    a, b = dict(flat(saved)), dict(flat(wanted))
    for k in sorted(set(a) | set(b)):
        if k == "settings.open_loop_peak_body_acc":
            continue  # recomputed from the same FMUs; the checkpoint's values are used
        if a.get(k) != b.get(k):
            raise TuningError(f"{path}: the checkpoint is of another run: {k} is "
                              f"{a.get(k)!r} there, {b.get(k)!r} here")


def new_seed() -> int:
    """A fresh seed from the OS entropy (recorded in the results so the run can be
    repeated)."""
    return int(np.random.SeedSequence().entropy % (2**32))


def tune(
    rules: int,
    *,
    population: int = 20,
    generations: int = 10,
    seed: int | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    scheduler_timeout: float = 30.0,
    executor: Executor | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    base: Design | None = None,
    rho_range: tuple[float, float] = DEFAULT_RHO_RANGE,
    step: float = DEFAULT_STEP,
    stop_time: float = DEFAULT_STOP_TIME,
    fmus: FMUPaths | None = None,
    plant: PlantParameters | None = None,
    fitness_function: Callable[[float, float, float, float], float] = fitness,
    name: str | None = None,
    on_evaluation: Callable[[int, int, Evaluation], None] | None = None,
    on_generation: Callable[[GenerationRecord], None] | None = None,
    early_stop: bool = False,
    small_bumps: Sequence[float] = (),
    initial: Sequence[Design] = (),
) -> TuningResult:
    """GA tuning of an m-rule design (SPEC §8); returns the best design with its gains.

    Args:
        rules: number m of rules (2 to MAX_RULES)
        population: GA population size (also offspring per generation)
        generations: number of generations, the initial population counting as the first
        seed: seed of the GA's Generator (None: a fresh one, recorded in the result)
        workers: local worker processes (0: evaluate in this process); ignored when
            ``scheduler`` or ``executor`` is given
        scheduler: address of a Dask scheduler to evaluate on instead
        executor: an executor (:mod:`fuzzyride.tuning.executors`) to use as is; the caller
            closes it
        checkpoint: file written atomically after every generation (None: no checkpoint)
        resume: continue the run of ``checkpoint`` (which must exist and be of the same
            run: rules, population, seed, search space, readings and simulation options)
        base: design whose readings every candidate keeps (None: the defaults)
        rho_range: search range (rho_min, rho_max) of the rho_i, log scale
        step, stop_time: communication step and horizon of the bump runs [s]
        early_stop: end each bump run once the response has died out (master.EarlyStop)
        small_bumps: extra bump amplitudes [m] whose X joins X(5 cm) in J1 (the largest
            counts); () is the paper's J
        initial: designs (with lam and rho, m rules or fewer: see embed_design) put in the
            first generation in place of random candidates (a warm start)
        fmus: the FMUs (default: built into the library's FMU folder)
        plant: plant parameters (default: the paper's)
        fitness_function: J(X5, X11, Z1, z1_max), a module-level function
        name: name of the best design (default ``ga-m<rules>-seed<seed>``)
        on_evaluation: called as (done, total, evaluation) after each evaluation, done and
            total counted within the generation
        on_generation: called with the GenerationRecord after each generation

    Raises TuningError (a ValueError) on a checkpoint that does not fit, ValueError on bad
    arguments. Candidates that fail are penalised, never raised.
    """
    from fuzzyride.tuning.executors import make_executor

    if isinstance(population, bool) or not isinstance(population, int) or population < 2:
        raise ValueError(f"population = {population!r} must be an integer >= 2")
    if isinstance(generations, bool) or not isinstance(generations, int) or generations < 1:
        raise ValueError(f"generations = {generations!r} must be an integer >= 1")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ValueError(f"seed = {seed!r} must be an integer >= 0")
    if not (math.isfinite(step) and step > 0 and math.isfinite(stop_time) and stop_time > 0.75):
        raise ValueError(f"step = {step!r} s must be > 0 and stop_time = {stop_time!r} s must "
                         "be after the end of the bump (0.75 s)")
    if resume and checkpoint is None:
        raise ValueError("resume needs the checkpoint to resume from")
    plant = plant or PlantParameters()
    space = SearchSpace(rules, z1_max=plant.z1_max, rho_min=float(rho_range[0]),
                        rho_max=float(rho_range[1]))
    ckpt = Path(checkpoint) if checkpoint is not None else None
    state = load_checkpoint(ckpt) if resume else None
    if state is None and ckpt is not None and ckpt.exists():
        raise TuningError(f"{ckpt}: a checkpoint exists already; resume it or remove it")
    if state is not None:
        if seed is not None and seed != state["seed"]:
            raise TuningError(f"{ckpt}: the checkpoint is of another run: seed is "
                              f"{state['seed']} there, {seed} here")
        seed = state["seed"]
    elif seed is None:
        seed = new_seed()
    name = name or f"ga-m{rules}-seed{seed}"
    fmus = fmus or ensure_fmus()

    small_bumps = tuple(float(a) for a in small_bumps)
    check_small_bumps(small_bumps)  # before any simulation
    saved = state["settings"] if state is not None else None
    if saved is not None and tuple(getattr(saved, "small_bumps", ())) == small_bumps:
        peaks = tuple(saved.open_loop)  # the checkpoint's values are used
        small_peaks = tuple(getattr(saved, "open_loop_small", ()))
    else:  # one passive runner for the 5 cm, 11 cm and small bumps (another run's
        # checkpoint is refused below, by the run-config check)
        all_peaks = open_loop_peaks(fmus, step=step, stop_time=stop_time, plant=plant,
                                    amplitudes=(SMALL_BUMP, LARGE_BUMP, *small_bumps))
        peaks, small_peaks = all_peaks[:2], all_peaks[2:]
    settings = TuningSettings(space=space, open_loop=peaks, base=base, name=name, step=step,
                              stop_time=stop_time, plant=plant,
                              fitness_function=fitness_function, early_stop=early_stop,
                              small_bumps=small_bumps, open_loop_small=small_peaks)
    initial_x = [embed_design(d, space) for d in initial]
    if len(initial_x) > population:
        raise TuningError(f"{len(initial_x)} initial designs for a population of {population}")
    config = _run_config(settings, population, seed, initial_x)
    if state is not None:
        _check_same_run(state["config"], config, ckpt)
        done = len(state["history"])
        if generations < done:
            raise TuningError(f"{ckpt}: {done} generations are done already, more than the "
                              f"{generations} asked for")
        algorithm = state["algorithm"]
        history: list[GenerationRecord] = list(state["history"])
        best: Evaluation | None = state["best"]
        cache: dict[bytes, Evaluation] = state["cache"]
        n_evals: int = state["evaluations"]
        elapsed: float = state["wall_seconds"]
    else:
        done = 0
        algorithm = make_algorithm(space, population, seed, initial_x)
        history, best, cache, n_evals, elapsed = [], None, {}, 0, 0.0

    own = executor is None and done < generations
    if own:
        executor = make_executor(workers=workers, scheduler=scheduler,
                                 timeout=scheduler_timeout)
    t_start = time.perf_counter()
    try:
        if done < generations:
            executor.start(settings, fmus)
        from pymoo.problems.static import StaticProblem

        for gen in range(done + 1, generations + 1):
            t_gen = time.perf_counter()
            pop = algorithm.ask()
            X = np.asarray(pop.get("X"), dtype=float)
            keys = [x.tobytes() for x in X]
            todo = [i for i, k in enumerate(keys) if k not in cache]
            results: dict[int, Evaluation] = {i: cache[k] for i, k in enumerate(keys)
                                              if k in cache}
            count = len(results)

            def tick(j: int, ev: Evaluation, _n: int = X.shape[0]) -> None:
                nonlocal count
                count += 1
                if on_evaluation is not None:
                    on_evaluation(count, _n, ev)

            for i, ev in zip(todo, executor.map([X[i] for i in todo], on_result=tick),
                             strict=True):
                results[i] = ev
                cache[keys[i]] = ev
            evs = [results[i] for i in range(len(X))]
            F = np.array([[ev.cost] for ev in evs])
            algorithm.evaluator.eval(StaticProblem(algorithm.problem, F=F), pop)
            algorithm.tell(infills=pop)
            n_evals += len(evs)
            for ev in evs:  # ties: the first found stays
                if best is None or ev.cost < best.cost:
                    best = ev
            costs = F[:, 0]
            rec = GenerationRecord(
                generation=gen, evaluations=n_evals, best_cost=best.cost, best_J=best.J,
                generation_best_cost=float(costs.min()),
                generation_median_cost=float(np.median(costs)),
                penalised=sum(not ev.ok for ev in evs), seconds=time.perf_counter() - t_gen)
            history.append(rec)
            if ckpt is not None:
                save_checkpoint(ckpt, {
                    "config": config, "settings": settings, "seed": seed,
                    "algorithm": algorithm, "history": history, "best": best, "cache": cache,
                    "evaluations": n_evals,
                    "wall_seconds": elapsed + time.perf_counter() - t_start,
                })
            if on_generation is not None:
                on_generation(rec)
    finally:
        if own:
            executor.close()
    wall = elapsed + time.perf_counter() - t_start
    design = settings.design(best.x, gains=best.gains) if best.gains else settings.design(best.x)
    return TuningResult(design=design, best=best, history=tuple(history), settings=settings,
                        seed=seed, population=population, generations=generations,
                        evaluations=n_evals, wall_seconds=wall, resumed_from=done)


# --------------------------------------------------------------------------- outputs
def plot_convergence(history: Sequence[GenerationRecord], path: str | Path,
                     title: str = "") -> Path:
    """Best-so-far and per-generation costs (J1 + J2 + J3 = 1/J, log scale) per generation."""
    from fuzzyride.plots import plt

    gens = [r.generation for r in history]
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    ax.semilogy(gens, [r.best_cost for r in history], "-o", label="best so far")
    ax.semilogy(gens, [r.generation_best_cost for r in history], "s", ms=4, alpha=0.7,
                label="best of generation")
    ax.semilogy(gens, [r.generation_median_cost for r in history], ":", color="0.4",
                label="median of generation")
    ax.set_xlabel("generation")
    ax.set_ylabel("J1 + J2 + J3 = 1/J")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if history:
        ax.set_title(title or f"GA convergence, best J = {history[-1].best_J:.4g}")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


@dataclass(frozen=True)
class TuningFiles:
    design: Path
    metrics: Path
    history: Path
    plot: Path


def save_tuning(result: TuningResult, out_dir: str | Path) -> TuningFiles:
    """Write what a run leaves into ``out_dir``: ``best.toml`` (the design with its gains,
    :meth:`Design.save`), ``best.metrics.json`` (its metrics and the run's settings),
    ``history.json`` (per generation) and ``convergence.png``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    design = result.design.save(out / "best.toml")
    metrics = out / "best.metrics.json"
    metrics.write_text(json.dumps(_jsonable(result.metrics()), indent=2) + "\n")
    history = out / "history.json"
    history.write_text(json.dumps([r.to_dict() for r in result.history], indent=2) + "\n")
    plot = plot_convergence(result.history, out / "convergence.png")
    return TuningFiles(design=design, metrics=metrics, history=history, plot=plot)


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
