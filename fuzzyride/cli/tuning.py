"""``tune``: GA tuning of a design (SPEC §8).

    fuzzyride tune --rules M [--population N] [--generations G] [--seed S]
                   [--workers W | --scheduler ADDRESS] [--checkpoint F] [--resume] --out D

Every flag is a keyword of :class:`fuzzyride.tuning.evaluation.TuningSettings` (what is
tuned and on what) or of :func:`fuzzyride.tuning.driver.tune` (how the run goes).
"""

from __future__ import annotations

import json

from fuzzyride.files import folder_lock
from fuzzyride.fmus.parameters import MAX_RULES
from fuzzyride.tuning.space import DEFAULT_RHO_RANGE

from .options import (
    CLIError,
    add_early_stop,
    add_executor_options,
    add_run_options,
    fmus_of,
    int_at_least,
    output_dir,
    output_file,
    positive,
    progress_bar,
    small_bumps,
)


def cmd_tune(args) -> int:
    from fuzzyride.synthesis.design import load_design
    from fuzzyride.tuning.driver import tune
    from fuzzyride.tuning.evaluation import TuningSettings
    from fuzzyride.tuning.fitness import PaperFitness
    from fuzzyride.tuning.outputs import save_tuning
    from fuzzyride.tuning.space import SearchSpace

    if args.rho_min >= args.rho_max:
        raise CLIError(f"--rho-min {args.rho_min} must be below --rho-max {args.rho_max}")
    base = load_design(args.base) if args.base else None
    initial = [load_design(ref.strip()) for ref in args.initial.split(",")] if args.initial else []
    checkpoint = args.checkpoint or args.out / "checkpoint.pkl"
    settings = TuningSettings(
        space=SearchSpace(args.rules, rho_min=args.rho_min, rho_max=args.rho_max),
        base=base, step=args.step, stop_time=args.stop_time, early_stop=args.early_stop,
        fitness=PaperFitness.with_small_bumps(args.small_bumps))
    fmus = fmus_of(args)
    state = {"gen": 0, "best": None, "evals": 0, "bar": None}

    def on_start(history):  # a resumed run: the bar starts where the run stopped
        if history:
            last = history[-1]
            state.update(gen=last.generation, evals=last.evaluations, best=last.best_J)

    def bar():
        if state["bar"] is None and not args.quiet:
            state["bar"] = progress_bar(total=args.population * args.generations,
                                        initial=state["evals"], unit="eval", desc="tune",
                                        dynamic_ncols=True)
        return state["bar"]

    def postfix(b, gen):
        if b is not None and state["best"] is not None:
            b.set_postfix_str(f"gen {gen}/{args.generations} best J {state['best']:.4g}")

    def on_evaluation(done, total, ev):
        if state["best"] is None or ev.J > state["best"]:
            state["best"] = ev.J
        b = bar()
        if b is not None:
            b.update(1)
            postfix(b, state["gen"] + 1)

    def on_generation(rec):
        state.update(gen=rec.generation, best=rec.best_J)
        b = bar()
        if b is not None:
            b.n = rec.evaluations
            postfix(b, rec.generation)
            b.refresh()

    with folder_lock(args.out):  # a second run into the same folder is refused
        try:
            result = tune(
                settings, population=args.population, generations=args.generations,
                seed=args.seed, workers=args.workers, scheduler=args.scheduler,
                scheduler_timeout=args.scheduler_timeout, checkpoint=checkpoint,
                resume=args.resume, initial=initial, fmus=fmus, on_start=on_start,
                on_evaluation=on_evaluation, on_generation=on_generation)
        finally:
            if state["bar"] is not None:
                state["bar"].close()
        files = save_tuning(result, args.out)
    metrics = result.metrics()
    if args.json:
        print(json.dumps({**metrics, "files": {k: str(v) for k, v in vars(files).items()},
                          "checkpoint": str(checkpoint)}))
        return 0
    b = result.best

    def num(v, fmt):
        return "n/a" if v is None else format(v, fmt)

    print(f"design        {result.design.name} ({result.design.rules} rules, seed "
          f"{result.seed}, {result.evaluations} evaluations, {result.wall_seconds:.1f} s)")
    note = "" if b.ok else f", {b.status}: {b.message}"
    print(f"J             {b.J:.6g}   (J1 + J2 + J3 = {b.cost:.6g}){note}")
    print(f"X(5 cm)       {num(metrics['X_5cm'], '.4f')}")
    print(f"X(11 cm)      {num(metrics['X_11cm'], '.4f')}")
    hit = "  limit hit" if metrics["limit_hit_11cm"] else ""
    print(f"Z1 (11 cm)    {num(metrics['Z1_11cm'], '.5f')} m{hit}")
    print(f"c [cm]        {', '.join(f'{100 * v:.4f}' for v in result.design.c)}")
    print(f"d [cm]        {', '.join(f'{100 * v:.4f}' for v in result.design.d)}")
    print(f"lam           {', '.join(f'{v:.4f}' for v in result.design.lam)}")
    print(f"rho           {', '.join(f'{v:.4f}' for v in result.design.rho)}")
    print(f"wrote         {files.design}, {files.metrics.name}, {files.history.name}, "
          f"{files.plot.name}")
    return 0


def add_commands(sub) -> None:
    """Register ``tune``."""
    p = sub.add_parser("tune", help="GA tuning of a design's abscissas, lambda and rho (SPEC §8)")
    p.add_argument("--rules", type=int_at_least("rules", 2, MAX_RULES), required=True,
                   help=f"number m of rules (2 to {MAX_RULES})")
    p.add_argument("--population", type=int_at_least("population", 2), default=20,
                   help="GA population size (default 20)")
    p.add_argument("--generations", type=int_at_least("generations", 1), default=10,
                   help="generations, the initial population counting as the first "
                   "(default 10)")
    p.add_argument("--seed", type=int_at_least("seed", 0), default=None,
                   help="seed of the GA (default: a fresh one, recorded in the results)")
    add_executor_options(p, "the evaluations")
    p.add_argument("--scheduler-timeout", type=float, default=30.0, metavar="S",
                   help="seconds to wait for the Dask scheduler before giving up (default 30)")
    p.add_argument("--checkpoint", type=output_file, default=None, metavar="F",
                   help="checkpoint written after every generation (default OUT/checkpoint.pkl)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run of the checkpoint (same options)")
    p.add_argument("--out", type=output_dir, required=True, metavar="D",
                   help="output folder: best.toml, best.metrics.json, history.json, "
                   "convergence.png")
    p.add_argument("--base", metavar="DESIGN", default=None,
                   help="keep this design's readings (inner loop, scheduling, GH2 synthesis) "
                   "for every candidate (default: the defaults)")
    p.add_argument("--rho-min", type=positive("rho"), default=DEFAULT_RHO_RANGE[0],
                   help=f"lower end of the rho search range (default {DEFAULT_RHO_RANGE[0]})")
    p.add_argument("--rho-max", type=positive("rho"), default=DEFAULT_RHO_RANGE[1],
                   help=f"upper end of the rho search range (default {DEFAULT_RHO_RANGE[1]})")
    p.add_argument("--initial", metavar="D[,D...]", default=None,
                   help="designs (files or shipped names, with lam and rho; this many rules or "
                   "fewer, embedded exactly) put in the first generation: a warm start")
    p.add_argument("--small-bumps", type=small_bumps, default=(), metavar="A[,A...]",
                   help="also simulate these bump amplitudes [m]; J1 takes the largest X over "
                   "them and 5 cm, closer to X(0,5) (default: none, the paper's J)")
    add_run_options(p)
    add_early_stop(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(execute=cmd_tune)
