"""``robust``: a design over sampled plant variants (fuzzyride/tuning/robust.py).

    fuzzyride robust --design D --vary Mb=250:350 [--vary Kt=-10%:+10%]
                     (--samples N [--seed S] | --grid K) [--road SPEC] [--workers W |
                     --scheduler ADDRESS] [--resume] --out DIR [--json] [--plot FILE]
"""

from __future__ import annotations

import json

from fuzzyride.files import atomic_write, folder_lock

from .options import (
    STEP_HELP,
    CLIError,
    add_executor_options,
    add_fmu_options,
    add_vehicle_options,
    fmus_of,
    int_at_least,
    name_value,
    output_dir,
    output_file,
    positive,
    progress_bar,
    progress_callback,
    road_settings,
    step_setting,
    vehicle_of,
)

_vary = name_value("--vary", "NAME=LO:HI, e.g. Mb=250:350 or Kt=-10%:+10%")


def cmd_robust(args) -> int:
    from fuzzyride.synthesis.design import resolve_design
    from fuzzyride.tuning.executors import make_executor
    from fuzzyride.tuning.robust import RobustSettings, parse_range, run_study, study_vehicle

    if args.samples is None and args.grid is None:
        raise CLIError("robust needs --samples N (random variants) or --grid K")
    from fuzzyride.cosim.scenarios import parse_amplitudes

    parse_amplitudes(args.amplitudes)  # ValueError (one line) before any run
    design = resolve_design(args.design)  # refused here, before any run, if it is not one
    road_settings(args, {"speed": 20.0, "length": 200.0, "road_seed": 1}, road=bool(args.road),
                  used=("speed",) if args.vehicle == "full" else ())
    body = vehicle_of(args)
    car = body is not None
    if args.bump_pattern and not car:
        raise CLIError("--bump-pattern is for the car: add --vehicle full")
    car_settings = {}
    if car:
        from fuzzyride.cosim.vehicles import body_changes

        car_settings = dict(vehicle="full", pattern=args.bump_pattern or "axle",
                            body=body_changes(body))
    base = study_vehicle(car_settings.get("vehicle", "quarter"), car_settings.get("body"),
                         args.speed)
    vary = {}
    for name, text in args.vary:
        if name in vary:
            raise CLIError(f"--vary {name} given twice")
        vary[name] = parse_range(name, text, base)
    settings = RobustSettings(
        design=str(args.design), vary=vary, samples=args.samples or 0, seed=args.seed,
        grid=args.grid or 0, road=args.road, speed=args.speed, length=args.length,
        road_seed=args.road_seed, step=args.step, amplitudes=args.amplitudes,
        **car_settings)
    if args.road:  # a bad or too large road refused before any work
        from fuzzyride.cosim.tracks import road_for

        road_for(base, args.road, speed=args.speed, length=args.length, step=args.step,
                 seed=args.road_seed)
    fmus = fmus_of(args, car=car)
    bar = progress_bar(total=None, unit="variant", desc=f"robust {design.name}",
                       disable=args.json and not args.progress)
    progress = progress_callback(bar)

    with folder_lock(args.out), make_executor(args.workers, args.scheduler) as executor:
        try:
            study = run_study(settings, executor, fmus, args.out, resume=args.resume,
                              progress=progress)
        finally:
            bar.close()
    atomic_write(args.out / "study.json", json.dumps(study, indent=1) + "\n")
    if args.plot:
        from fuzzyride.plots import plot_robust

        plot_robust(study, args.plot, title=f"{design.name} over plant variants")
    if args.json:
        print(json.dumps(study))
        return 0
    s = study["summary"]
    print(f"design   {design.name}: {s['samples']} plant variants "
          + ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in vary.items())
          + (f", {s['failed']} failed" if s["failed"] else ""))
    print(f"{'':22s} {'min':>9s} {'median':>9s} {'max':>9s}   worst at")
    for key in [k for k in s if isinstance(s[k], dict)]:
        row = s[key]
        worst = ", ".join(f"{k} = {v:.4g}" for k, v in row["worst_plant"].items())
        print(f"{key:22s} {row['min']:9.4g} {row['median']:9.4g} {row['max']:9.4g}   {worst}")
    if "stop_hit_fraction_11cm" in s:
        print(f"hit the stop at 11 cm in {100 * s['stop_hit_fraction_11cm']:.0f} % of the "
              "variants")
    print(f"samples  {args.out / 'samples.jsonl'}; study {args.out / 'study.json'}")
    return 0


def add_commands(sub) -> None:
    """Register ``robust``."""
    from fuzzyride.cosim.master import DEFAULT_STEP
    from fuzzyride.fmus.vehicle import BUMP_PATTERNS
    from fuzzyride.tuning.robust import GRID

    p = sub.add_parser("robust", help="a design over sampled plant variants: X(0,5), the "
                       "largest X over 5 cm..passive a*, a*, the stop at 11 cm, ride")
    p.add_argument("--design", required=True, metavar="D",
                   help="a design file or the name of a shipped design")
    p.add_argument("--vary", type=_vary, action="append", required=True,
                   metavar="NAME=LO:HI", help="a plant parameter's range in SI units or "
                   "as -P%%:+P%% of its nominal value; repeatable")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--samples", type=int_at_least("samples", 1), default=None,
                   help="random variants, uniform over the ranges")
    g.add_argument("--grid", type=int_at_least("grid", 1), default=None,
                   help="K points per varied parameter, every combination")
    p.add_argument("--seed", type=int_at_least("seed", 0), default=1,
                   help="seed of the random variants (default 1)")
    p.add_argument("--road", default=None, metavar="SPEC",
                   help="also the ride metrics on this road (docs/ride.md), e.g. iso8608:C")
    p.add_argument("--speed", type=positive("speed"), default=None,
                   help="[m/s] of the road, and of the car's bump (default 20)")
    p.add_argument("--length", type=positive("length"), default=None,
                   help="[m] of a random road (default 200)")
    p.add_argument("--road-seed", type=int_at_least("road seed", 0), default=None,
                   help="seed of a random road (default 1)")
    p.add_argument("--amplitudes", default=GRID, metavar="START:STOP:STEP",
                   help=f"each variant's bump grid in metres, a* then bisected (default "
                   f"{GRID})")
    p.add_argument("--step", type=step_setting, default=DEFAULT_STEP, help=STEP_HELP)
    add_vehicle_options(p, rear_design=False, bumps=False)
    p.add_argument("--bump-pattern", choices=tuple(BUMP_PATTERNS), default=None,
                   help="the car's bump: axle (default), left, right, diagonal; --vehicle "
                   "full (its speed is --speed)")
    add_executor_options(p, "the variants")
    p.add_argument("--out", type=output_dir, required=True, metavar="DIR",
                   help="study folder: samples.jsonl (as it goes), study.json")
    p.add_argument("--resume", action="store_true",
                   help="run only the variants samples.jsonl does not hold (same options)")
    add_fmu_options(p)
    p.add_argument("--plot", type=output_file, help="scatter and distributions to this PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--progress", action="store_true", help="progress bar even with --json")
    p.set_defaults(execute=cmd_robust)
