"""The GA driver of the tuning (SPEC §8): pymoo's GA asked and told, an executor for the
evaluations, a checkpoint after every generation.

The GA is pymoo's ``GA`` (real-coded: random initial population, binary tournament,
SBX crossover, polynomial mutation, elitist survival) driven through its ask-and-tell
interface: the driver asks for a population, evaluates it with an executor
(:mod:`fuzzyride.tuning.executors`, running :class:`~.evaluation.EvaluateCandidate`),
tells the costs back and writes a checkpoint. The algorithm object never holds the
executor, so a checkpoint is the pickled algorithm (with its ``numpy.random.Generator``)
plus the run's records; after unpickling the driver attaches the executor again and
continues where the run stopped, to the same result.

A fitness with several objectives (``RobustFitness(objectives=...)``, ``tune --pareto``)
runs pymoo's NSGA-II the same way, with the objectives and constraints of each evaluation;
the result then carries the feasible non-dominated evaluations of the whole run
(:func:`pareto_front`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fuzzyride.checks import check_int
from fuzzyride.errors import TuningError
from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.synthesis.design import Design

from .checkpoint import check_same_run, load_checkpoint, save_checkpoint
from .evaluation import PENALTY_COST, EvaluateCandidate, Evaluation, TuningSettings
from .executors import Executor, make_executor
from .fitness import PaperFitness
from .space import AxleSpace, SearchSpace, embed_design


# ------------------------------------------------------------------------- records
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
    #: a multi-objective run's feasible non-dominated evaluations (pareto_front); the
    #: best design is then the front member of lowest cost
    front: tuple[Evaluation, ...] = ()
    #: every feasible evaluation of a multi-objective run (the front's among them)
    feasible: tuple[Evaluation, ...] = ()
    #: the full car per axle: the rear axle's design (``design`` is the front axle's)
    rear_design: Design | None = None

    def metrics(self) -> dict:
        """The best design's metrics and the run's settings (JSON-able). Besides the
        metrics by scenario, the paper's figures under their usual names."""
        b = self.best
        sc = b.scenarios
        five, eleven = self.settings.scenarios[:2]

        def get(name, key):
            return getattr(sc[name], key) if name in sc else None

        small = self.settings.scenarios[2:] if isinstance(self.settings.fitness,
                                                          PaperFitness) else ()
        return {
            "design": self.design.name,
            "rules": self.design.rules,
            "J": b.J,
            "cost": b.cost,
            "J1_J2_J3": list(b.terms) if b.terms else None,
            "X_5cm": get(five, "X"),
            **({"X_small_bumps": {n.partition(":")[2]: get(n, "X") for n in small}}
               if small and sc else {}),
            "X_11cm": get(eleven, "X"),
            "Z1_11cm": get(eleven, "peak_travel"),
            "limit_hit_11cm": bool(get(eleven, "limit_hit")),
            "peak_body_acc_5cm": get(five, "peak_body_acc"),
            "peak_body_acc_11cm": get(eleven, "peak_body_acc"),
            "peak_travel_5cm": get(five, "peak_travel"),
            "scenarios": {n: s.as_dict() for n, s in sc.items()},
            **({"objectives": dict(zip(self.settings.fitness.objectives, b.objectives,
                                       strict=True)),
                "constraints": list(b.constraints), "front_size": len(self.front)}
               if b.objectives is not None else {}),
            **({"worst_corner": {n: s.worst_corner for n, s in sc.items()
                                 if getattr(s, "worst_corner", "")}}
               if self.settings.car is not None else {}),
            **({"designs": {"front": self.design.name, "rear": self.rear_design.name}}
               if self.rear_design is not None else {}),
            "status": b.status,
            "x": list(b.x),
            "x_names": list(self.settings.genes.names),
            "seed": self.seed,
            "population": self.population,
            "generations": self.generations,
            "evaluations": self.evaluations,
            "wall_seconds": self.wall_seconds,
            "resumed_from_generation": self.resumed_from,
            "settings": self.settings.describe(),
            "units": {"X": "1", "Z1": "m", "peak_body_acc": "m/s2", "peak_travel": "m",
                      "peak_force": "N"},
        }


@dataclass
class RunState:
    """What a run has done so far (the part of a checkpoint that moves)."""

    algorithm: Any
    history: list[GenerationRecord] = field(default_factory=list)
    best: Evaluation | None = None
    cache: dict[bytes, Evaluation] = field(default_factory=dict)
    evaluations: int = 0
    wall_seconds: float = 0.0

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


# ---------------------------------------------------------------------- the algorithm
def make_problem(space: SearchSpace | AxleSpace, n_obj: int = 1, n_constr: int = 0):
    """The pymoo problem of ``space``: bounds only. Evaluation happens in the driver, so
    the problem (and with it the pickled algorithm) holds no executor and no FMU."""
    from pymoo.core.problem import Problem

    return Problem(n_var=space.n_var, n_obj=n_obj, n_ieq_constr=n_constr, xl=space.xl,
                   xu=space.xu)


def objective_shape(settings: TuningSettings) -> tuple[int, int]:
    """(objectives, constraints) of the run: (1, 0) for a fitness J, else those of the
    settings' multi-objective fitness (NSGA-II)."""
    n_obj = int(getattr(settings.fitness, "n_obj", 0) or 0)
    if n_obj <= 1:
        return 1, 0
    return n_obj, 1 + len(settings.fitness.limits)


def tournament_compare(pop, P, random_state=None, **kwargs):
    """pymoo's binary tournament of the GA (lower cost wins, ties at random with the
    algorithm's Generator). A module-level function, so the algorithm pickles: pymoo's own
    ``comp_by_cv_and_fitness`` is a decorator's local function, which pickle cannot find."""
    from pymoo.algorithms.soo.nonconvex.ga import comp_by_cv_and_fitness

    if random_state is None:
        raise ValueError("the tournament needs the algorithm's random_state")
    return comp_by_cv_and_fitness(pop, P, random_state=random_state, **kwargs)


def make_algorithm(space: SearchSpace | AxleSpace, population: int, seed: int, initial=(),
                   shape: tuple[int, int] = (1, 0)):
    """pymoo GA (random sampling, binary tournament, SBX, polynomial mutation), set up on
    the problem of ``space`` with its own seeded Generator; termination is the driver's.
    ``initial``: individuals (rows of x) that replace the first random ones of the first
    generation. ``shape`` (objectives, constraints) other than (1, 0): NSGA-II with the
    same sampling and variation (its own binary tournament on rank and crowding)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.config import Config
    from pymoo.core.termination import NoTermination
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from pymoo.operators.selection.tournament import TournamentSelection

    Config.warnings["not_compiled"] = False
    common = dict(pop_size=population,
                  sampling=FloatRandomSampling() if not len(initial) else _seeded(initial),
                  crossover=SBX(prob=0.9, eta=15), mutation=PM(eta=20),
                  eliminate_duplicates=True, seed=seed)
    if shape == (1, 0):
        algorithm = GA(selection=TournamentSelection(func_comp=tournament_compare), **common)
    else:
        algorithm = NSGA2(**common)
    # the driver counts generations itself (so a resumed run may extend ``generations``)
    algorithm.setup(make_problem(space, *shape), termination=NoTermination(), verbose=False)
    return algorithm


def _seeded(initial):
    from .sampling import SeededSampling

    return SeededSampling(initial)


def new_seed() -> int:
    """A fresh seed from the OS entropy (recorded in the results so the run can be
    repeated)."""
    return int(np.random.SeedSequence().entropy % (2**32))


def _run_config(settings: TuningSettings, population: int, seed: int, initial=()) -> dict:
    cfg = {"settings": settings.describe(), "population": population, "seed": seed}
    if len(initial):  # only when given
        cfg["initial"] = {str(i): list(map(float, x)) for i, x in enumerate(initial)}
    return cfg


def _start(settings: TuningSettings, seed: int | None, ckpt: Path | None, resume: bool,
           fmus: FMUPaths) -> tuple[TuningSettings, int, dict | None]:
    """The run's settings (named, with the open-loop peaks), its seed and the checkpoint
    to resume (None: a new run)."""
    saved = load_checkpoint(ckpt) if resume else None
    if saved is None and ckpt is not None and ckpt.exists():
        raise TuningError(f"{ckpt}: a checkpoint exists already; resume it or remove it")
    if saved is not None:
        if seed is not None and seed != saved["seed"]:
            raise TuningError(f"{ckpt}: the checkpoint is of another run: seed is "
                              f"{saved['seed']} there, {seed} here")
        seed = saved["seed"]
        was, now = saved["settings"].formulation.describe(), settings.formulation.describe()
        if was != now:  # the family (SPEC §13) first: the config check would name a key
            raise TuningError(f"{ckpt}: the checkpoint is of another design family: {was} "
                              f"there, {now} here")
    elif seed is None:
        seed = new_seed()
    settings = settings if settings.name else dataclasses.replace(
        settings, name=f"ga-m{settings.space.rules}-seed{seed}")
    old = saved["settings"] if saved is not None else None
    if old is not None and old.scenarios == settings.scenarios and old.open_loop:
        settings = dataclasses.replace(settings, open_loop=old.open_loop)  # the checkpoint's
    elif not settings.open_loop:  # another run's checkpoint is refused by the config check
        settings = settings.with_open_loop(fmus)
    return settings, seed, saved


def _generation(run: RunState, executor: Executor, gen: int,
                on_evaluation: Callable[[int, int, Evaluation], None] | None
                ) -> GenerationRecord:
    """Ask for a population, evaluate what the cache does not hold, tell the costs."""
    from pymoo.problems.static import StaticProblem

    t_gen = time.perf_counter()
    pop = run.algorithm.ask()
    X = np.asarray(pop.get("X"), dtype=float)
    keys = [x.tobytes() for x in X]
    todo = [i for i, k in enumerate(keys) if k not in run.cache]
    results = {i: run.cache[k] for i, k in enumerate(keys) if k in run.cache}
    count = len(results)

    def tick(_j: int, ev: Evaluation) -> None:
        nonlocal count
        count += 1
        if on_evaluation is not None:
            on_evaluation(count, len(X), ev)

    for i, ev in zip(todo, executor.map([X[i] for i in todo], on_result=tick), strict=True):
        results[i] = run.cache[keys[i]] = ev
    evs = [results[i] for i in range(len(X))]
    problem = run.algorithm.problem
    if problem.n_obj == 1:
        F = np.array([[ev.cost] for ev in evs])
        static = StaticProblem(problem, F=F)
    else:
        F, G = objective_rows(evs, problem.n_obj, problem.n_ieq_constr)
        static = StaticProblem(problem, F=F, G=G)
    run.algorithm.evaluator.eval(static, pop)
    run.algorithm.tell(infills=pop)
    run.evaluations += len(evs)
    for ev in evs:  # ties: the first found stays
        if run.best is None or ev.cost < run.best.cost:
            run.best = ev
    rec = GenerationRecord(
        generation=gen, evaluations=run.evaluations, best_cost=run.best.cost,
        best_J=run.best.J, generation_best_cost=min(ev.cost for ev in evs),
        generation_median_cost=float(np.median([ev.cost for ev in evs])),
        penalised=sum(not e.ok for e in evs),
        seconds=time.perf_counter() - t_gen)
    run.history.append(rec)
    return rec


def objective_rows(evs: Sequence[Evaluation], n_obj: int, n_constr: int
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(F, G) of evaluations for NSGA-II: a candidate without objectives (penalised) gets
    PENALTY_COST in every objective and constraint."""
    F = np.array([ev.objectives if ev.objectives is not None else (PENALTY_COST,) * n_obj
                  for ev in evs], dtype=float)
    G = np.array([ev.constraints if ev.constraints is not None else (PENALTY_COST,) * n_constr
                  for ev in evs], dtype=float)
    return F, G


def feasible_evaluations(evaluations) -> list[Evaluation]:
    """The evaluated candidates with objectives and every constraint <= 0, each x once."""
    seen, out = set(), []
    for ev in evaluations:
        if (ev.ok and ev.objectives is not None and all(g <= 0.0 for g in ev.constraints)
                and ev.x not in seen):
            seen.add(ev.x)
            out.append(ev)
    return out


def pareto_front(evaluations: Sequence[Evaluation]) -> list[Evaluation]:
    """The feasible non-dominated evaluations (every constraint <= 0), in the order of
    their objectives; of candidates with equal objectives the one of lowest cost."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    feasible = feasible_evaluations(evaluations)
    if not feasible:
        return []
    F = np.array([ev.objectives for ev in feasible])
    idx = NonDominatedSorting().do(F, only_non_dominated_front=True)
    # candidates with the same objectives (rules a design does not reach, say): the one
    # of lowest cost stands for them
    by_objectives: dict[tuple[float, ...], Evaluation] = {}
    for ev in sorted((feasible[i] for i in idx), key=lambda ev: (ev.cost, ev.x)):
        by_objectives.setdefault(ev.objectives, ev)
    return sorted(by_objectives.values(), key=lambda ev: (ev.objectives, ev.x))


def tune(
    settings: TuningSettings,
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
    initial: Sequence[Design] = (),
    fmus: FMUPaths | None = None,
    on_start: Callable[[tuple[GenerationRecord, ...]], None] | None = None,
    on_evaluation: Callable[[int, int, Evaluation], None] | None = None,
    on_generation: Callable[[GenerationRecord], None] | None = None,
) -> TuningResult:
    """GA tuning of a design over ``settings`` (search space, scenarios, fitness, plant,
    simulation options: :class:`TuningSettings`); returns the best design with its gains.

    Args:
        population: GA population size (also offspring per generation)
        generations: number of generations, the initial population counting as the first
        seed: seed of the GA's Generator (None: a fresh one, recorded in the result)
        workers: local worker processes (0: this process); ignored when ``scheduler`` or
            ``executor`` is given
        scheduler: address of a Dask scheduler to evaluate on instead
        scheduler_timeout: seconds to wait for the scheduler
        executor: an executor (:mod:`fuzzyride.tuning.executors`) to use as is; the caller
            closes it
        checkpoint: file written atomically after every generation (None: no checkpoint)
        resume: continue the run of ``checkpoint`` (which must exist and be of the same
            run: population, seed, settings, initial designs)
        initial: designs (with lam and rho, m rules or fewer: see embed_design) put in the
            first generation in place of random candidates (a warm start)
        fmus: the FMUs (default: built into the library's FMU folder)
        on_start: called once before the first evaluation with the records of the
            generations already done (a resumed run's; () for a new run)
        on_evaluation: called as (done, total, evaluation) after each evaluation, done and
            total counted within the generation
        on_generation: called with the GenerationRecord after each generation

    A settings name "" gives the best design the name ``ga-m<rules>-seed<seed>``. Raises
    TuningError (a ValueError) on a checkpoint that does not fit, ValueError on bad
    arguments. Candidates that fail are penalised, never raised.
    """
    check_int("population", population, 2)
    check_int("generations", generations, 1)
    if seed is not None:
        check_int("seed", seed, 0)
    if resume and checkpoint is None:
        raise ValueError("resume needs the checkpoint to resume from")
    ckpt = Path(checkpoint) if checkpoint is not None else None
    fmus = fmus or ensure_fmus()
    settings, seed, saved = _start(settings, seed, ckpt, resume, fmus)
    initial_x = [embed_design(d, settings.genes) for d in initial]
    if len(initial_x) > population:
        raise TuningError(f"{len(initial_x)} initial designs for a population of {population}")
    config = _run_config(settings, population, seed, initial_x)
    if saved is not None:
        check_same_run(saved["config"], config, ckpt)
        run = RunState(**{k: saved[k] for k in ("algorithm", "history", "best", "cache",
                                                "evaluations", "wall_seconds")})
        if generations < len(run.history):
            raise TuningError(f"{ckpt}: {len(run.history)} generations are done already, "
                              f"more than the {generations} asked for")
    else:
        run = RunState(algorithm=make_algorithm(settings.genes, population, seed, initial_x,
                                                shape=objective_shape(settings)))
    done, elapsed = len(run.history), run.wall_seconds
    if on_start is not None:
        on_start(tuple(run.history))
    own = executor is None and done < generations
    if own:
        executor = make_executor(workers=workers, scheduler=scheduler,
                                 timeout=scheduler_timeout)
    t_start = time.perf_counter()
    try:
        if done < generations:
            executor.start(EvaluateCandidate(settings, fmus))
        for gen in range(done + 1, generations + 1):
            rec = _generation(run, executor, gen, on_evaluation)
            run.wall_seconds = elapsed + time.perf_counter() - t_start
            if ckpt is not None:
                save_checkpoint(ckpt, {"config": config, "settings": settings, "seed": seed,
                                       **run.as_dict()})
            if on_generation is not None:
                on_generation(rec)
    finally:
        if own:
            executor.close()
    front = feasible = ()
    if objective_shape(settings)[0] > 1:
        feasible = tuple(feasible_evaluations(run.cache.values()))
        front = tuple(pareto_front(feasible))
    best = min(front, key=lambda ev: ev.cost) if front else run.best
    return TuningResult(design=settings.design(best.x, gains=best.gains), best=best,
                        history=tuple(run.history), settings=settings, seed=seed,
                        population=population, generations=generations,
                        evaluations=run.evaluations,
                        wall_seconds=elapsed + time.perf_counter() - t_start,
                        resumed_from=done, front=front, feasible=feasible,
                        rear_design=settings.rear_design(best.x, gains=best.gains))
