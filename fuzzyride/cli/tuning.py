"""``tune``: GA tuning of a design (SPEC §8).

    fuzzyride tune --rules M [--population N] [--generations G] [--seed S]
                   [--workers W | --scheduler ADDRESS] [--checkpoint F] [--resume] --out D
                   [--vehicle full [--per-axle] [--speed V] [--vehicle-param NAME=VALUE]]
                   [--disturbance road-velocity [--road-class C] [--synthesis-speed V]]

Every flag is a keyword of :class:`fuzzyride.tuning.evaluation.TuningSettings` (what is
tuned and on what) or of :func:`fuzzyride.tuning.driver.tune` (how the run goes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json

from fuzzyride.files import folder_lock
from fuzzyride.fmus.parameters import MAX_RULES
from fuzzyride.tuning.space import DEFAULT_RHO_RANGE, MU_RANGE, ROAD_VELOCITY_RHO_RANGE

from .options import (
    CLIError,
    add_early_stop,
    add_executor_options,
    add_run_options,
    add_vehicle_options,
    fmus_of,
    int_at_least,
    output_dir,
    output_file,
    positive,
    progress_bar,
    small_bumps,
    vehicle_of,
)


def fitness_of(args, car: bool = False):
    """The fitness of the tune options: the paper's J (default), the robust worst case
    (--objective robust) or NSGA-II objectives (--pareto); ``car``: of the full car (its
    variants the body's and corners', default the payload); CLIError for options that do
    not go together."""
    from fuzzyride.tuning.fitness import (
        DEFAULT_CAR_VARIANTS,
        DEFAULT_RIDE,
        DEFAULT_VARIANTS,
        RIDE_OBJECTIVES,
        PaperFitness,
        RobustFitness,
    )

    robust = args.objective == "robust" or args.pareto
    extras = [f for f, given in (("--variant", args.variant), ("--ride", args.ride),
                                 ("--limit", args.limit), ("--on-variants", args.on_variants))
              if given]
    if not robust:
        if extras:
            raise CLIError(f"{', '.join(extras)}: only with --objective robust or --pareto")
        return PaperFitness.with_small_bumps(args.small_bumps)
    if args.small_bumps:
        raise CLIError("--small-bumps is the paper's J's; the robust objectives have their "
                       "own bump grid (docs/tuning.md)")
    variants = (((), *args.variant) if args.variant
                else DEFAULT_CAR_VARIANTS if car else DEFAULT_VARIANTS)
    names = tuple(args.pareto or ())
    limits = tuple((k, float(v)) for k, v in args.limit or ())
    ride = args.ride
    if ride is None and any(n in RIDE_OBJECTIVES for n in (*names, *(k for k, _ in limits))):
        ride = DEFAULT_RIDE
    try:
        return RobustFitness(variants=variants, ride=ride, objectives=names, limits=limits,
                             on_variants=args.on_variants or "large",
                             vehicle="full" if car else "quarter")
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def family_of(args):
    """The base design of the run (None: the defaults, the paper's family) and its search
    space: the family is --disturbance, else the --base design's; the road-velocity family
    searches mu_i too, and its rho over ROAD_VELOCITY_RHO_RANGE unless given. CLIError (one
    line) for options that do not go together."""
    from fuzzyride.synthesis.design import load_design
    from fuzzyride.tuning.family import family_base
    from fuzzyride.tuning.space import SearchSpace

    base = load_design(args.base) if args.base else None
    try:
        base = family_base(base, args.disturbance, args.road_class, args.synthesis_speed)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    road_velocity = base is not None and base.formulation.road_velocity
    lo, hi = ROAD_VELOCITY_RHO_RANGE if road_velocity else DEFAULT_RHO_RANGE
    rho_min = lo if args.rho_min is None else args.rho_min
    rho_max = hi if args.rho_max is None else args.rho_max
    if rho_min >= rho_max:
        raise CLIError(f"--rho-min {rho_min} must be below --rho-max {rho_max}")
    return base, SearchSpace(args.rules, rho_min=rho_min, rho_max=rho_max,
                             mu_range=MU_RANGE if road_velocity else None)


def cmd_tune(args) -> int:
    if args.rho_min is not None and args.rho_max is not None and args.rho_min >= args.rho_max:
        raise CLIError(f"--rho-min {args.rho_min} must be below --rho-max {args.rho_max}")
    # the fitness and the car's options first: bad ones are refused before the slow imports
    fitness = fitness_of(args, car=args.vehicle == "full")
    car = car_of(args)

    from fuzzyride.synthesis.design import load_design
    from fuzzyride.tuning.driver import tune
    from fuzzyride.tuning.evaluation import TuningSettings
    from fuzzyride.tuning.outputs import save_tuning

    base, space = family_of(args)
    initial = [load_design(ref.strip()) for ref in args.initial.split(",")] if args.initial else []
    checkpoint = args.checkpoint or args.out / "checkpoint.pkl"
    try:
        settings = TuningSettings(
            space=space,
            base=base, step=args.step, stop_time=args.stop_time, early_stop=args.early_stop,
            fitness=fitness, car=car,
            **({"plant": car.vehicle.corner} if car is not None else {}))
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    fmus = fmus_of(args, car=car is not None)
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
        references = reference_points(result, fmus) if result.front else None
        files = save_tuning(result, args.out, references=references)
    metrics = result.metrics()
    if args.json:
        print(json.dumps({**metrics, "files": {k: str(v) for k, v in vars(files).items()},
                          "checkpoint": str(checkpoint)}))
        return 0
    b = result.best

    def num(v, fmt):
        return "n/a" if v is None else format(v, fmt)

    axle = " (front axle)" if result.rear_design is not None else ""
    print(f"design        {result.design.name}{axle} ({result.design.rules} rules, seed "
          f"{result.seed}, {result.evaluations} evaluations, {result.wall_seconds:.1f} s)")
    note = "" if b.ok else f", {b.status}: {b.message}"
    terms = " + ".join(f"J{i + 1}" for i in range(len(b.terms or (0, 0, 0))))
    print(f"J             {b.J:.6g}   ({terms} = {b.cost:.6g}){note}")
    worst = metrics.get("worst_corner", {})

    def corner(name):  # the car: whose X it is
        scenario = result.settings.scenarios[0 if name == "X_5cm" else 1]
        return f"  worst corner {worst[scenario]}" if scenario in worst else ""

    print(f"X(5 cm)       {num(metrics['X_5cm'], '.4f')}{corner('X_5cm')}")
    print(f"X(11 cm)      {num(metrics['X_11cm'], '.4f')}{corner('X_11cm')}")
    hit = "  limit hit" if metrics["limit_hit_11cm"] else ""
    what = " (largest of the corners)" if worst else ""
    print(f"Z1 (11 cm)    {num(metrics['Z1_11cm'], '.5f')} m{what}{hit}")
    designs = [("", result.design)]
    if result.rear_design is not None:
        designs = [("front ", result.design), ("rear  ", result.rear_design)]
        print(f"rear design   {result.rear_design.name} (rear axle, {files.rear_design.name})")
    for axle, d in designs:
        rv = d.formulation.road_velocity  # its rho spans 1e-3 ... 1: 4 significant digits
        rows = [("c [cm]", [100 * v for v in d.c], ".4f", ""),
                ("d [cm]", [100 * v for v in d.d], ".4f", ""),
                ("lam", d.lam, ".4f", ""), ("rho", d.rho, ".4g" if rv else ".4f", "")]
        if rv:
            rows.append(("mu", d.mu_values, ".4f", f"   ({d.formulation.describe()})"))
        for label, values, fmt, note in rows:
            print(f"{axle}{label}".ljust(14) + ", ".join(format(v, fmt) for v in values)
                  + note)
    if result.front:
        names = result.settings.fitness.objectives
        print(f"front         {len(result.front)} designs of {len(result.feasible)} feasible "
              f"({', '.join(names)}); best.toml is the member of lowest robust cost")
        for ref, row in (references or {}).items():
            print(f"{ref:<14}{', '.join(f'{n} {v:.4g}' for n, v in zip(names, row, strict=True))}")
    rear = f", {files.rear_design.name}" if files.rear_design else ""
    print(f"wrote         {files.design}{rear}, {files.metrics.name}, {files.history.name}, "
          f"{files.plot.name}" + (f", {files.front.name} (.csv, .png)" if files.front else ""))
    return 0


def car_of(args):
    """The CarTuning of ``--vehicle full`` (None for the quarter car); CLIError (one line)
    for a car option without it or an option the car's tuning does not take."""
    vehicle = vehicle_of(args)
    if vehicle is None:
        if args.per_axle:
            raise CLIError("--per-axle is for the car: add --vehicle full")
        return None
    from fuzzyride.cosim.vehicles import DEFAULT_SPEED
    from fuzzyride.tuning.car import PATTERN, CarTuning

    try:
        return CarTuning(vehicle=vehicle, speed=args.speed or DEFAULT_SPEED,
                         per_axle=args.per_axle, pattern=args.bump_pattern or PATTERN)
    except ValueError as exc:
        raise CLIError(str(exc)) from None


#: Designs evaluated on a Pareto run's objectives for its plot and front.json.
REFERENCES = ("paper-C2fs",)


def reference_points(result, fmus) -> dict[str, list[float]]:
    """The objectives of the reference designs (when they fit the run's rule count)."""
    from fuzzyride.synthesis.design import load_design
    from fuzzyride.tuning.evaluation import evaluate_in_process
    from fuzzyride.tuning.space import embed_design

    out = {}
    for name in REFERENCES:
        settings, ref = result.settings, load_design(name)
        if ref.disturbance != settings.formulation.disturbance:
            # another family's reference (paper-C2fs in a road-velocity run): evaluated as
            # itself, its own readings and formulation, on the run's scenarios
            settings = dataclasses.replace(
                settings, base=ref, space=dataclasses.replace(
                    settings.space, rho_min=DEFAULT_RHO_RANGE[0],
                    rho_max=DEFAULT_RHO_RANGE[1], mu_range=None))
        try:  # skipped where it does not fit the search space (more rules, rho range)
            x = embed_design(ref, settings.genes)
        except ValueError:
            continue
        ev = evaluate_in_process(settings, fmus, x)
        if ev.objectives is not None:
            out[name] = list(ev.objectives)
    return out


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
    p.add_argument("--rho-min", type=positive("rho"), default=None,
                   help=f"lower end of the rho search range (default {DEFAULT_RHO_RANGE[0]}; "
                   f"the road-velocity family: {ROAD_VELOCITY_RHO_RANGE[0]})")
    p.add_argument("--rho-max", type=positive("rho"), default=None,
                   help=f"upper end of the rho search range (default {DEFAULT_RHO_RANGE[1]}; "
                   f"the road-velocity family: {ROAD_VELOCITY_RHO_RANGE[1]})")
    p.add_argument("--initial", metavar="D[,D...]", default=None,
                   help="designs (files or shipped names, with lam and rho; this many rules or "
                   "fewer, embedded exactly) put in the first generation: a warm start")
    p.add_argument("--small-bumps", type=small_bumps, default=(), metavar="A[,A...]",
                   help="also simulate these bump amplitudes [m]; J1 takes the largest X over "
                   "them and 5 cm, closer to X(0,5) (default: none, the paper's J)")
    o = p.add_argument_group("robust objectives (docs/tuning.md)")
    o.add_argument("--objective", choices=("paper", "robust"), default="paper",
                   help="paper: the paper's J (default); robust: the worst case over plant "
                   "variants of J1 + J2 + J3 over a bump grid, + 100 max(0, X_max_mid - 1), "
                   "+ 1000 a_w with --ride (--vehicle full: the seat's), + a large cost past each "
                   "--limit")
    o.add_argument("--pareto", type=objective_names, default=None, metavar="OBJ,OBJ[,OBJ]",
                   help="NSGA-II over these objectives, each the worst over the variants: "
                   "X_0_5, X_max_mid, X_11, aw, tire_load, lift_off (--vehicle full: the "
                   "worst corner's) and with --vehicle full aw_seat, av_total; constraints: "
                   "no stop "
                   "contact at 11 cm on any variant and the --limit bounds. Writes "
                   "front.json/.csv/.png; a member loads as a design with front.json#INDEX")
    o.add_argument("--variant", type=variant_setting, action="append", default=None,
                   metavar="NAME=VALUE[,NAME=VALUE]",
                   help="a plant variant besides the nominal car (repeatable; SI units or "
                   "+P%%/-P%%; default: Mb=250 and Mb=350; the car: its body's mass, Ixx, "
                   "Iyy, ... and its corners' parameters but Mb, default its payload: mass "
                   "and inertias times 250/290 and 350/290)")
    o.add_argument("--on-variants", choices=("large", "bumps", "all"), default=None,
                   help="what each variant runs: large: the 11 cm bump only, the rest on the "
                   "nominal car (default); bumps: every bump; all: the ride too")
    o.add_argument("--ride", type=ride_setting, default=None, metavar="CLASS,SPEED,LENGTH,SEED",
                   help="an ISO 8608 ride (m/s, m, road seed), e.g. C,20,50,1 (the default "
                   "when an objective or limit needs a ride)")
    o.add_argument("--limit", type=limit_setting, action="append", default=None,
                   metavar="NAME=VALUE", help="a bound on an objective's worst case, e.g. "
                   "tire_load=0.391 (repeatable)")
    c = p.add_argument_group("the full car (docs/tuning.md, \"The full car\")")
    add_vehicle_options(c, rear_design=False)
    c.add_argument("--per-axle", action="store_true",
                   help="--vehicle full: tune a front and a rear design (the genes twice; "
                   "best.toml the front axle's, best-rear.toml the rear's) instead of one "
                   "design on all four corners")
    f = p.add_argument_group("the design family (docs/road_velocity.md, \"Tuning the family\")")
    f.add_argument("--disturbance", choices=("road", "road-velocity"), default=None,
                   help="the family searched: road, the paper's (default, or the --base "
                   "design's); road-velocity (SPEC §13): mu_i of every rule searched too, over "
                   f"[{MU_RANGE[0]:g}, {MU_RANGE[1]:g}], the controller's z3 the tire deflection")
    f.add_argument("--road-class", default=None, metavar="CLASS",
                   help="road-velocity: the ISO 8608 class A-H of the synthesis's road "
                   "(default: the --base design's, else C)")
    f.add_argument("--synthesis-speed", type=positive("speed"), default=None, metavar="V",
                   help="road-velocity: the speed [m/s] of the synthesis's road (default: "
                   "the --base design's, else 20)")
    add_run_options(p)
    add_early_stop(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(execute=cmd_tune)


def objective_names(text: str) -> tuple[str, ...]:
    from fuzzyride.tuning.fitness import OBJECTIVES

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in OBJECTIVES]
    if bad or not 2 <= len(names) <= 4:
        raise argparse.ArgumentTypeError(
            f"{text!r}: need 2 to 4 of {', '.join(OBJECTIVES)}, comma-separated")
    return names


def variant_setting(text: str) -> dict[str, float]:
    """``NAME=VALUE[,NAME=VALUE]`` -> {name: value in SI units} (VALUE or +P%/-P%: of the
    nominal corner's, or of the default car's body for mass, Ixx, ...)."""
    from fuzzyride.cosim.plants import plant_value
    from fuzzyride.cosim.vehicles import Vehicle
    from fuzzyride.fmus.vehicle import VEHICLE_UNITS

    pairs = [p.partition("=") for p in text.split(",")]
    if any(not sep or not k.strip() for k, sep, _ in pairs):
        raise argparse.ArgumentTypeError(f"{text!r}: need NAME=VALUE[,NAME=VALUE], e.g. "
                                         "Mb=350 or Mb=350,Kt=-10%")
    try:
        return {k.strip(): (Vehicle.car().value(k.strip(), v.strip())
                            if k.strip() in VEHICLE_UNITS else plant_value(k.strip(), v.strip()))
                for k, _, v in pairs}
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def ride_setting(text: str) -> tuple[str, float, float, int]:
    from fuzzyride.tuning.scenario_set import parse_scenario

    try:
        sc = parse_scenario(f"ride:{text}")
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: need CLASS,SPEED,LENGTH,SEED (ISO 8608 "
                                         "class A-H, m/s, m, road seed), e.g. C,20,50,1"
                                         ) from None
    return sc.road_class, sc.speed, sc.length, sc.road_seed


def limit_setting(text: str) -> tuple[str, float]:
    from fuzzyride.tuning.fitness import OBJECTIVES

    k, sep, v = text.partition("=")
    try:
        value = float(v)
    except ValueError:
        value = float("nan")
    if not sep or k.strip() not in OBJECTIVES or value != value:
        raise argparse.ArgumentTypeError(f"{text!r}: need NAME=VALUE with NAME one of "
                                         f"{', '.join(OBJECTIVES)}, e.g. tire_load=0.391")
    return k.strip(), value
