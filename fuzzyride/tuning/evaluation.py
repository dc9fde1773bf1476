"""Evaluation of one candidate over named scenarios (the hot path of the GA).

    x -> abscissas c, d, lam_2..lam_(m-1), rho_1..rho_m     (SearchSpace.decode)
         [the road-velocity family: mu_1..mu_m]             (SearchSpace.decode_mu)
      -> GH2 gains of the m rules                          (GH2Synthesizer, one per process,
                                                            in the base design's formulation)
      -> start values of the controller FMU                (Design.controller_start_values)
      -> co-simulation of each scenario of the fitness     (BumpRunner and the ride's
                                                            ClosedLoop, one per process and
                                                            plant variant, either vehicle)
      -> metrics per scenario -> J                         (scores.py; the settings'
                                                            fitness)

Candidates whose abscissas break the ordering, whose LMI is infeasible or whose
simulation fails get the cost :data:`PENALTY_COST`; nothing of that stops a run.
:class:`EvaluateCandidate` is the task the executors run (they know nothing of tuning).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from fuzzyride.cosim.master import DEFAULT_STEP, DEFAULT_STOP_TIME, FIXED_STEP, ClosedLoop
from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.scenarios import BumpRunner, PassiveResults, check_step
from fuzzyride.cosim.stepping import fixed_step, step_control
from fuzzyride.cosim.tracks import road_for
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.errors import FMUError, FMUFileError, StepAccuracyWarning, SynthesisError
from fuzzyride.fmus.build import FMUPaths
from fuzzyride.fmus.membership import check_abscissas
from fuzzyride.fmus.parameters import InnerLoopParameters, PlantParameters
from fuzzyride.fmus.vehicle import CORNERS, VEHICLE_UNITS
from fuzzyride.synthesis.design import Design
from fuzzyride.synthesis.disturbance import Formulation

from .car import CarTuning
from .executors import ShipsFMUs
from .family import base_formulation, check_family
from .fitness import Fitness, PaperFitness
from .scenario_set import Scenario, parse_scenario
from .scores import BumpScore, RideScore
from .space import AxleSpace, SearchSpace

#: Cost (J1 + J2 + J3, minimised) of a candidate that could not be evaluated: above any
#: evaluated design's (a design that hits the stop costs 1e6 plus J1 + J2).
PENALTY_COST = 1e9
STATUSES = ("ok", "ordering", "infeasible", "failed")


# --------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class TuningSettings:
    """Everything an evaluation needs besides the FMUs; small, hashable and picklable, so
    executors ship it to their workers.

    Attributes:
        space: the search space
        base: design whose readings (inner loop, scheduling, GH2 readings) every candidate
            keeps; its rules, abscissas, lam, rho, mu and gains are ignored. None: defaults.
            Its formulation is the family searched (fuzzyride/tuning/family.py): a
            road-velocity base (its named road fixed) needs a space with mu genes
        name: name of the candidate designs ("": ``ga-m<rules>-seed<seed>`` in a run)
        step, stop_time: communication step and horizon of the scenario runs [s]
        plant: plant parameters
        fitness: J over named scenarios (default the paper's J, :class:`PaperFitness`);
            its ``scenarios`` are what every candidate is simulated on
        early_stop: end each bump run once the response has died out (master.EarlyStop)
        open_loop: (scenario, passive peak |x_b''| [m/s^2]) for every scenario, same step
            and horizon (the full car: the four corners' peaks, CORNERS order); () until
            :meth:`with_open_loop` has simulated them
        car: None (default): the quarter car; a CarTuning: every bump scenario is the
            full car's axle bump, judged on its worst corner (fuzzyride/tuning/car.py),
            with one design or (``car.per_axle``) a front and a rear design
    """

    space: SearchSpace
    base: Design | None = None
    name: str = ""
    step: float = DEFAULT_STEP
    stop_time: float = DEFAULT_STOP_TIME
    plant: PlantParameters = field(default_factory=PlantParameters)
    fitness: Fitness = field(default_factory=PaperFitness)
    early_stop: bool = False
    open_loop: tuple[tuple[str, float | tuple[float, ...]], ...] = ()
    car: CarTuning | None = None

    def __post_init__(self):
        fixed = step_control(self.step) is None  # "auto": step control
        if not ((not fixed or (math.isfinite(self.step) and self.step > 0))
                and math.isfinite(self.stop_time) and self.stop_time > 0.75):
            raise ValueError(f"step = {self.step!r} s must be > 0 and stop_time = "
                             f"{self.stop_time!r} s must be after the end of the bump (0.75 s)")
        for name in self.scenarios:
            parse_scenario(name)  # ValueError for a name that is not a scenario
        self._check_vehicle()
        check_family(self.space, self.base)
        # refused or warned here, once; the workers' runners are quiet about it
        check_step(self.step, (self.base.inner if self.base else InnerLoopParameters()).lam_t)
        if self.open_loop and {n for n, _ in self.open_loop} != set(self.bump_scenarios):
            raise ValueError(f"open_loop needs one passive peak per bump scenario "
                             f"{list(self.bump_scenarios)}, has "
                             f"{[n for n, _ in self.open_loop]}")

    def _check_vehicle(self) -> None:
        """ValueError (one line) for a car run with what only the quarter car has."""
        model = "full" if self.car is not None else "quarter"
        judged = getattr(self.fitness, "vehicle", None)  # the paper's J judges either
        if judged is not None and judged != model:
            raise ValueError(f"the fitness judges the {judged} car, the settings run the "
                             f"{model} car")
        variants = {parse_scenario(n).variant for n in self.scenarios}
        if self.car is None:
            body = sorted({k for v in variants for k, _ in v if k in VEHICLE_UNITS})
            if body:
                raise ValueError(f"{body[0]} is the car's body: plant variants of it only "
                                 "with the full car")
            return
        if self.car.vehicle.corner != self.plant:
            raise ValueError("the car's corner (car.vehicle.corner) must be the settings' "
                             "plant")
        for v in variants:  # ValueError (one line) for Mb or a body the car refuses
            self.vehicle(v)

    @property
    def formulation(self) -> Formulation:
        """The family searched: the base design's formulation (no base: the paper's)."""
        return base_formulation(self.base)

    @property
    def genes(self) -> SearchSpace | AxleSpace:
        """The GA's variables: the design's space, or (the car, per axle) the front
        design's genes then the rear design's."""
        per_axle = self.car is not None and self.car.per_axle
        return AxleSpace(self.space) if per_axle else self.space

    @property
    def scenarios(self) -> tuple[str, ...]:
        """The named scenarios every candidate is simulated on (the fitness's)."""
        return tuple(self.fitness.scenarios)

    @property
    def bump_scenarios(self) -> tuple[str, ...]:
        """The bump scenarios (those whose X needs a passive peak)."""
        return tuple(n for n in self.scenarios if parse_scenario(n).kind == "bump")

    def with_open_loop(self, fmus: FMUPaths | None = None) -> TuningSettings:
        """These settings with the passive peak of every bump scenario, each on its own
        plant variant's passive car (simulated once here); the full car: each corner's
        peak on the passive car's axle bump."""
        by_variant: dict = {}
        for n in self.bump_scenarios:
            sc = parse_scenario(n)
            by_variant.setdefault(sc.variant, []).append((n, sc.amplitude))
        peaks = {}
        pattern = self.car.pattern if self.car is not None else None
        for variant, items in by_variant.items():
            values = open_loop_peaks(fmus, step=self.step, stop_time=self.stop_time,
                                     vehicle=self.vehicle(variant),
                                     amplitudes=[a for _, a in items], pattern=pattern,
                                     early_stop=self.early_stop)
            peaks.update(zip((n for n, _ in items), values, strict=True))
        return dataclasses.replace(self, open_loop=tuple((n, peaks[n])
                                                         for n in self.bump_scenarios))

    def vehicle(self, variant=(), speed: float | None = None) -> Vehicle:
        """The vehicle of a plant ``variant`` (name-value pairs): the quarter car of the
        settings' plant with its changes, or the car (its body and corners changed) at the
        car's speed (``speed``: another, a ride's)."""
        base = (Vehicle.quarter(self.plant) if self.car is None else
                Vehicle.car(self.car.vehicle, self.plant, speed or self.car.speed))
        return base.with_changes(dict(variant)) if variant else base

    def designs(self, x: Sequence[float], gains=None) -> tuple[Design, ...]:
        """The candidate designs of x (no gains unless given: the rules' gains, the front
        design's then the rear's); abscissas not checked. One design, or (the car, per
        axle) the front axle's and the rear axle's, named NAME-front and NAME-rear."""
        genes = self.genes
        if not isinstance(genes, AxleSpace):
            return (self._design(x, gains, ""),)
        m = self.space.rules
        xs = genes.split(x)
        gs = (None, None) if gains is None else (gains[:m], gains[m:])
        return tuple(self._design(xi, gi, axle)
                     for xi, gi, axle in zip(xs, gs, ("front", "rear"), strict=True))

    def design(self, x: Sequence[float], gains=None) -> Design:
        """The candidate design of x (per axle: the front axle's); see :meth:`designs`."""
        return self.designs(x, gains)[0]

    def rear_design(self, x: Sequence[float], gains=None) -> Design | None:
        """The rear axle's design of x (per axle), else None; see :meth:`designs`."""
        designs = self.designs(x, gains)
        return designs[1] if len(designs) > 1 else None

    def _design(self, x: Sequence[float], gains, axle: str) -> Design:
        c, d, lam, rho = self.space.decode(x)
        mu = self.space.decode_mu(x)  # None: the paper's family
        name = self.name or "ga"
        desc = "GA-tuned (fuzzyride tune)"
        if self.car is not None:
            desc = "GA-tuned on the full car's worst corner (fuzzyride tune --vehicle full)"
        if axle:
            other = "rear" if axle == "front" else "front"
            desc = (f"GA-tuned on the full car's worst corner (fuzzyride tune --vehicle full "
                    f"--per-axle): the {axle} axle's design; the {other} axle's is "
                    f"{name}-{other}")
            name = f"{name}-{axle}"
        if self.base is None:
            design = Design(name=name, c=c, d=d, lam=lam, rho=rho, description=desc)
        else:
            design = dataclasses.replace(self.base, name=name, c=c, d=d, lam=lam, rho=rho,
                                         gains=None, description=desc,
                                         **({"mu": mu} if mu is not None else {}))
        return design if gains is None else design.with_gains(gains)

    def describe(self) -> dict:
        """JSON-able summary (written into the metrics file and the checkpoint check)."""
        return {
            "space": self.space.to_dict(),
            "base_readings": _readings(self.base),
            "name": self.name,
            "step": self.step,
            "stop_time": self.stop_time,
            "plant": self.plant.as_dict(),
            "scenarios": list(self.scenarios),
            "open_loop_peak_body_acc": dict(self.open_loop),
            **self.fitness.describe(),
            **({"early_stop": True} if self.early_stop else {}),
            **({"vehicle": self.car.describe()} if self.car is not None else {}),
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
    amplitudes: Sequence[float] = (0.05, 0.11),
    vehicle: Vehicle | None = None,
    pattern: str | None = None,
    early_stop: bool = False,
) -> tuple[float | tuple[float, ...], ...]:
    """The passive vehicle's peak |x_b''| [m/s^2] at the bumps [m] (default 5 cm and
    11 cm; the car's in ``pattern``), one passive runner for all: on the quarter car (of
    ``plant``) one number per bump, on the car (``vehicle``) one per corner (CORNERS
    order); ValueError where a corner of the car does not move."""
    passive = PassiveResults(fmus=fmus, plant=plant, vehicle=vehicle, step=step,
                             stop_time=stop_time, early_stop=early_stop, pattern=pattern)
    passive.fill(amplitudes)
    if vehicle is None or not vehicle.is_car:
        return tuple(passive.peak(a) for a in amplitudes)
    out = []
    for a in amplitudes:
        peaks = tuple(passive[a].corners[k].peak_body_acc for k in CORNERS)
        if not all(p > 0 and math.isfinite(p) for p in peaks):
            raise ValueError(f"the passive car's corners do not all move on the {a!r} m "
                             f"{pattern or 'axle'} bump: peaks {peaks}")
        out.append(peaks)
    return tuple(out)


# ------------------------------------------------------------------------- evaluation
@dataclass(frozen=True)
class Evaluation:
    """Result of one candidate. ``cost`` = J1 + J2 + J3 (minimised; PENALTY_COST when the
    candidate could not be evaluated), ``J`` = 1 / cost; ``scenarios`` its metrics by
    scenario name (empty: not simulated)."""

    x: tuple[float, ...]
    status: str
    cost: float
    J: float
    scenarios: Mapping[str, BumpScore | RideScore] = field(default_factory=dict)
    terms: tuple[float, ...] | None = None
    #: multi-objective fitness (NSGA-II): objectives (minimised) and constraints (<= 0)
    objectives: tuple[float, ...] | None = None
    constraints: tuple[float, ...] | None = None
    gains: tuple[tuple[float, ...], ...] | None = None
    message: str = ""
    seconds: float = field(default=0.0, compare=False)  # wall time, not part of the result

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_dict(self) -> dict:
        return {
            "x": list(self.x), "status": self.status, "cost": self.cost, "J": self.J,
            "scenarios": {k: v.as_dict() for k, v in self.scenarios.items()},
            "terms": list(self.terms) if self.terms else None,
            **({"objectives": list(self.objectives), "constraints": list(self.constraints)}
               if self.objectives is not None else {}),
            "gains": [list(g) for g in self.gains] if self.gains else None,
            "message": self.message, "seconds": self.seconds,
        }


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
        if not settings.open_loop:
            raise ValueError("tuning settings without open-loop peaks: use "
                             "settings.with_open_loop(fmus) first")
        self.settings = settings
        self.fmus = fmus
        self._synth = None
        self._runners: dict = {}  # plant variant -> BumpRunner
        self._ride_loops: dict = {}  # plant variant -> ClosedLoop of the rides
        self._roads: dict = {}
        self._gain_cache: dict[tuple[float, float, float], tuple[float, ...]] = {}
        self.lock = threading.Lock()

    def _gains(self, design: Design) -> list[tuple[float, ...]]:
        if design.common_q:  # one problem over all rules: not cached
            from fuzzyride.synthesis.design import synthesize_rule_gains

            return [tuple(float(k) for k in r.K)
                    for r in synthesize_rule_gains(design, self.settings.plant)]
        if self._synth is None:
            from fuzzyride.synthesis.gh2 import GH2Synthesizer

            # the family's formulation: every candidate of a run shares the base's
            self._synth = GH2Synthesizer(self.settings.plant, road_scale=design.road_scale,
                                         rho_bounds=design.rho_bounds,
                                         formulation=design.formulation)
        out = []
        for key in zip(design.lam, design.rho, design.mu_values, strict=True):
            if key not in self._gain_cache:
                if len(self._gain_cache) > 4096:
                    self._gain_cache.clear()
                self._gain_cache[key] = tuple(float(k) for k in self._synth.solve(*key).K)
            out.append(self._gain_cache[key])
        return out

    def _bump_runner(self, designs: tuple[Design, ...], scenario: Scenario) -> BumpRunner:
        """The bump runner of the scenario's plant variant (made on first use), running
        ``designs`` (one, or the car's front and rear)."""
        s = self.settings
        front, rear = designs[0], (designs[1] if len(designs) > 1 else None)
        runner = self._runners.get(scenario.variant)
        if runner is None:
            with warnings.catch_warnings():  # the settings have warned once already
                warnings.simplefilter("ignore", StepAccuracyWarning)
                runner = self._runners[scenario.variant] = BumpRunner(
                    front, vehicle=s.vehicle(scenario.variant), rear_design=rear,
                    fmus=self.fmus, step=s.step, stop_time=s.stop_time,
                    early_stop=s.early_stop)
        else:
            runner.use(front, rear)  # the same FMU instances, the candidate's values
        return runner

    def _bump_score(self, designs: tuple[Design, ...], name: str) -> BumpScore:
        sc = parse_scenario(name)
        car = self.settings.car
        result = self._bump_runner(designs, sc).run(sc.amplitude,
                                                    car.pattern if car else None)
        return BumpScore.of(result, dict(self.settings.open_loop)[name])

    def _ride_score(self, designs: tuple[Design, ...], name: str) -> RideScore:
        """The ride scenario (ISO 8608 class, speed, length, road seed) at a fixed step
        (the settings' or the default), on a ClosedLoop of its plant variant."""
        s = self.settings
        sc = parse_scenario(name)
        vehicle = s.vehicle(sc.variant, speed=sc.speed)
        step = fixed_step(s.step, FIXED_STEP)  # a road run keeps its uniform grid
        road = self._roads.get(sc.name)
        if road is None:
            road = self._roads[sc.name] = road_for(
                vehicle, f"iso8608:{sc.road_class}", speed=sc.speed, length=sc.length,
                step=step, seed=sc.road_seed)
        loop = self._ride_loops.get(sc.variant)
        if loop is None:
            loop = self._ride_loops[sc.variant] = ClosedLoop(
                vehicle.plant_fmu(self.fmus), self.fmus.controller, wiring=vehicle.wiring)
        rear = designs[1] if len(designs) > 1 else None
        return RideScore.of(ride(designs[0], road, vehicle=vehicle, rear_design=rear,
                                 step=step, loop=loop, spectra=False))

    def evaluate(self, x: Sequence[float]) -> Evaluation:
        """Evaluate one candidate; never raises for a bad candidate (penalty instead)."""
        t0 = time.perf_counter()
        s = self.settings
        x = tuple(float(v) for v in x)
        try:
            designs = s.designs(x)
        except ValueError as exc:
            return penalty(x, "failed", f"cannot decode x: {exc}", time.perf_counter() - t0)
        axles = ("",) if len(designs) == 1 else ("front: ", "rear: ")
        for axle, design in zip(axles, designs, strict=True):
            reason = check_abscissas(design.c, design.d, s.plant.z1_max)
            if reason:
                return penalty(x, "ordering", axle + reason, time.perf_counter() - t0)
        gains, with_gains = [], []
        for axle, design in zip(axles, designs, strict=True):
            try:
                rules = self._gains(design)
            except (SynthesisError, ValueError, ArithmeticError) as exc:
                return penalty(x, "infeasible", axle + str(exc), time.perf_counter() - t0)
            gains += rules
            with_gains.append(design.with_gains(rules))
        designs = tuple(with_gains)
        try:
            rides = tuple(getattr(s.fitness, "rides", ()))
            scores = {n: self._bump_score(designs, n) for n in s.scenarios if n not in rides}
            if rides and s.fitness.bumps_feasible(scores, s.plant.z1_max):
                scores.update((n, self._ride_score(designs, n)) for n in rides)
        except (FMUError, FMUFileError) as exc:
            self.close()  # instances in an error state: fresh ones next time
            return penalty(x, "failed", str(exc), time.perf_counter() - t0)
        common = dict(scenarios=scores, gains=tuple(gains))
        try:
            J, terms = s.fitness(scores, s.plant.z1_max)
            if getattr(s.fitness, "n_obj", 0):
                F, G = s.fitness.objectives_of(scores, s.plant.z1_max)
                if not all(math.isfinite(v) for v in (*F, *G)):
                    raise ArithmeticError(f"objectives {F} / constraints {G} not finite")
                common.update(objectives=tuple(F), constraints=tuple(G))
        except (ValueError, ArithmeticError) as exc:
            return dataclasses.replace(penalty(x, "failed", f"fitness: {exc}"), **common,
                                       seconds=time.perf_counter() - t0)
        if not (J > 0.0) or math.isnan(J):
            return dataclasses.replace(penalty(x, "failed", f"fitness J = {J!r} is not > 0"),
                                       **common, seconds=time.perf_counter() - t0)
        return Evaluation(x=x, status="ok", cost=1.0 / J, J=J, terms=tuple(terms), **common,
                          seconds=time.perf_counter() - t0)

    def close(self) -> None:
        """Free the FMU instances (new ones are made on the next evaluation)."""
        loops = [*self._runners.values(), *self._ride_loops.values()]
        self._runners, self._ride_loops = {}, {}
        for loop in loops:
            try:
                loop.close()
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


@dataclass(frozen=True)
class EvaluateCandidate(ShipsFMUs):
    """The task the executors run: ``task(x)`` evaluates x in the calling process (its
    evaluator kept per process), ``task.failure(x, why)`` is the penalty of a candidate
    whose worker died or whose task raised. ``files``/``with_files`` let an executor ship
    the FMU files to remote workers as bytes and point the task at the copies there."""

    settings: TuningSettings
    fmus: FMUPaths

    @property
    def files(self) -> dict[str, str]:
        """The FMU files the workers need (the car's run: the vehicle plant's too)."""
        out = ShipsFMUs.files.fget(self)
        if self.settings.car is not None:
            out["vehicle"] = str(self.fmus.vehicle)
        return out

    def __call__(self, x: Sequence[float]) -> Evaluation:
        return evaluate_in_process(self.settings, self.fmus, x)

    def failure(self, x: Sequence[float], message: str) -> Evaluation:
        return penalty(x, "failed", message)
