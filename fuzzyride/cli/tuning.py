"""The ``tune`` and ``export`` commands of ``fuzzyride`` (registered by cli.build_parser).

    fuzzyride tune --rules M [--population N] [--generations G] [--seed S]
                   [--workers W | --scheduler ADDRESS] [--checkpoint F] [--resume] --out D
    fuzzyride export D --out DIR

Every flag is a keyword of :func:`fuzzyride.tuning.ga.tune` or
:func:`fuzzyride.interop.export.export_design`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fuzzyride.cli.main import (
    CLIError,
    _add_early_stop,
    _add_run_options,
    _amplitude,
    _fmus,
    _positive,
)


def _int_at_least(kind: str, low: int, high: int | None = None):
    def parse(text: str) -> int:
        try:
            x = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} {text!r} is not an integer") from None
        if x < low or (high is not None and x > high):
            span = f"from {low} to {high}" if high is not None else f">= {low}"
            raise argparse.ArgumentTypeError(f"{kind} {text!r} must be an integer {span}")
        return x

    return parse


def _small_bumps(text: str) -> tuple[float, ...]:
    """Comma-separated amplitudes [m]; their range is checked by the tuning itself."""
    return tuple(_amplitude(part.strip()) for part in text.split(","))


def cmd_tune(args) -> int:
    from fuzzyride.synthesis.design import load_design
    from fuzzyride.tuning.ga import load_checkpoint, save_tuning, tune

    if args.rho_min >= args.rho_max:
        raise CLIError(f"--rho-min {args.rho_min} must be below --rho-max {args.rho_max}")
    base = load_design(args.base) if args.base else None
    initial = [load_design(ref.strip()) for ref in args.initial.split(",")] if args.initial else []
    checkpoint = args.checkpoint or args.out / "checkpoint.pkl"
    fmus = _fmus(args)
    state = {"gen": 0, "best": None, "evals": 0, "bar": None}
    if args.resume:  # the bar starts where the run stopped
        saved = load_checkpoint(checkpoint)
        state.update(gen=len(saved["history"]), evals=saved["evaluations"],
                     best=saved["best"].J if saved["best"] is not None else None)

    def bar():
        if state["bar"] is None and not args.quiet:
            from tqdm import tqdm

            state["bar"] = tqdm(total=args.population * args.generations,
                                initial=state["evals"], unit="eval", desc="tune",
                                file=sys.stderr, dynamic_ncols=True)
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

    try:
        result = tune(
            args.rules, population=args.population, generations=args.generations,
            seed=args.seed, workers=args.workers, scheduler=args.scheduler,
            scheduler_timeout=args.scheduler_timeout,
            checkpoint=checkpoint, resume=args.resume, base=base,
            rho_range=(args.rho_min, args.rho_max), step=args.step, stop_time=args.stop_time,
            early_stop=args.early_stop, small_bumps=args.small_bumps, initial=initial,
            fmus=fmus, on_evaluation=on_evaluation, on_generation=on_generation)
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
    print(f"X(5 cm)       {num(b.X5, '.4f')}")
    print(f"X(11 cm)      {num(b.X11, '.4f')}")
    print(f"Z1 (11 cm)    {num(b.Z1, '.5f')} m{'  limit hit' if b.limit_hit_11 else ''}")
    print(f"c [cm]        {', '.join(f'{100 * v:.4f}' for v in result.design.c)}")
    print(f"d [cm]        {', '.join(f'{100 * v:.4f}' for v in result.design.d)}")
    print(f"lam           {', '.join(f'{v:.4f}' for v in result.design.lam)}")
    print(f"rho           {', '.join(f'{v:.4f}' for v in result.design.rho)}")
    print(f"wrote         {files.design}, {files.metrics.name}, {files.history.name}, "
          f"{files.plot.name}")
    return 0


def cmd_export(args) -> int:
    from fuzzyride.fmus.build import ensure_fmus
    from fuzzyride.interop.export import export_design

    if args.bump_amplitude is not None and not args.ssp:
        raise CLIError("--bump-amplitude sets the bump of closed_loop.ssp: it needs --ssp")
    amplitude = 0.05 if args.bump_amplitude is None else args.bump_amplitude
    result = export_design(args.design, args.out, fmus=ensure_fmus(args.fmu_dir),
                           ssp=args.ssp, bump_amplitude=amplitude)
    if args.json:
        print(json.dumps({"controller": str(result.controller), "plant": str(result.plant),
                          "design": str(result.design_file),
                          "ssp": str(result.ssp) if result.ssp else None,
                          "start_values": result.start_values}))
        return 0
    print(result.controller)
    print(result.plant)
    print(result.design_file)
    if result.ssp:
        print(result.ssp)
    return 0


def add_commands(sub) -> None:
    """Register ``tune`` and ``export`` on the subparsers of ``fuzzyride``."""
    from fuzzyride.fmus.parameters import MAX_RULES
    from fuzzyride.tuning.ga import DEFAULT_RHO_RANGE

    p = sub.add_parser("tune", help="GA tuning of a design's abscissas, lambda and rho (SPEC §8)")
    p.add_argument("--rules", type=_int_at_least("rules", 2, MAX_RULES), required=True,
                   help=f"number m of rules (2 to {MAX_RULES})")
    p.add_argument("--population", type=_int_at_least("population", 2), default=20,
                   help="GA population size (default 20)")
    p.add_argument("--generations", type=_int_at_least("generations", 1), default=10,
                   help="generations, the initial population counting as the first "
                   "(default 10)")
    p.add_argument("--seed", type=_int_at_least("seed", 0), default=None,
                   help="seed of the GA (default: a fresh one, recorded in the results)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=_int_at_least("workers", 0), default=1,
                   help="local worker processes; 0 evaluates in this process (default 1)")
    g.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="evaluate on the Dask cluster of this scheduler address instead")
    p.add_argument("--scheduler-timeout", type=float, default=30.0, metavar="S",
                   help="seconds to wait for the Dask scheduler before giving up (default 30)")
    p.add_argument("--checkpoint", type=Path, default=None, metavar="F",
                   help="checkpoint written after every generation (default OUT/checkpoint.pkl)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run of the checkpoint (same options)")
    p.add_argument("--out", type=Path, required=True, metavar="D",
                   help="output folder: best.toml, best.metrics.json, history.json, "
                   "convergence.png")
    p.add_argument("--base", metavar="DESIGN", default=None,
                   help="keep this design's readings (inner loop, scheduling, GH2 synthesis) "
                   "for every candidate (default: the defaults)")
    p.add_argument("--rho-min", type=_positive("rho"), default=DEFAULT_RHO_RANGE[0],
                   help=f"lower end of the rho search range (default {DEFAULT_RHO_RANGE[0]})")
    p.add_argument("--rho-max", type=_positive("rho"), default=DEFAULT_RHO_RANGE[1],
                   help=f"upper end of the rho search range (default {DEFAULT_RHO_RANGE[1]})")
    p.add_argument("--initial", metavar="D[,D...]", default=None,
                   help="designs (files or shipped names, with lam and rho; this many rules or "
                   "fewer, embedded exactly) put in the first generation: a warm start")
    p.add_argument("--small-bumps", type=_small_bumps, default=(), metavar="A[,A...]",
                   help="also simulate these bump amplitudes [m]; J1 takes the largest X over "
                   "them and 5 cm, closer to X(0,5) (default: none, the paper's J)")
    _add_run_options(p)
    _add_early_stop(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(execute=cmd_tune)

    p = sub.add_parser("export", help="controller FMU with a design's start values, plus the "
                       "plant FMU, for another tool")
    p.add_argument("design", help="a design file, a shipped design or a `tune` output folder")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="folder of the library's FMUs (the plant is copied from there)")
    p.add_argument("--ssp", action="store_true",
                   help="also write closed_loop.ssp (SSP 1.0: both FMUs, connections, "
                   "parameter sets, default experiment)")
    p.add_argument("--bump-amplitude", type=_amplitude, default=None, metavar="A",
                   help="bump height [m] in the SSP's plant parameter set (default 0.05)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(execute=cmd_export)
