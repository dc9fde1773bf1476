"""``build``, ``simulate`` and ``sweep``: the FMUs, one bump, an amplitude sweep."""

from __future__ import annotations

import json

from fuzzyride.cosim.scenarios import DEFAULT_AMPLITUDES
from fuzzyride.errors import Interrupted

from .options import (
    CLIError,
    add_controller_choice,
    add_csv_options,
    add_early_stop,
    add_executor_options,
    add_fmu_kind,
    add_link_python,
    add_plant_option,
    add_run_options,
    add_vehicle_options,
    amplitude,
    check_csv,
    design_of,
    fmus_of,
    output_dir,
    output_file,
    progress_callback,
    run_bar,
    vehicle_model,
)


def cmd_build(args) -> int:
    from fuzzyride.fmus.build import build_fmus

    if args.link_python and args.fmus == "native":
        raise CLIError("--link-python is for the python FMUs: the native ones embed no "
                       "Python")
    paths = build_fmus(args.out, kind=args.fmus)
    if args.link_python:
        from fuzzyride.fmus.linking import link_fmus

        link_fmus(paths)
    print(paths.plant)
    print(paths.controller)
    print(paths.vehicle)
    return 0


def cmd_simulate(args) -> int:
    """``simulate``: one bump on the quarter car or the car (per corner and for the
    body), its peaks, and its trace as CSV, figure or (the car) animation."""
    from fuzzyride.cosim.plants import plant_changes
    from fuzzyride.cosim.scenarios import BumpRunner, warn_coarse
    from fuzzyride.cosim.vehicles import vehicle_values
    from fuzzyride.synthesis.design import resolve_design

    check_csv(args)
    vehicle = vehicle_model(args)
    car = vehicle.is_car
    if args.animate and not car:
        raise CLIError("--animate is for the car: add --vehicle full")
    design = design_of(args)
    rear = resolve_design(args.rear_design) if getattr(args, "rear_design", None) else None
    if rear is not None and design is None:
        raise CLIError("--rear-design needs --design on the front axle, not --passive")
    pattern = (args.bump_pattern or "axle") if car else None
    fmus = fmus_of(args, car=car)
    opts = dict(vehicle=vehicle, fmus=fmus, step=args.step, stop_time=args.stop_time)
    with BumpRunner(design, rear_design=rear, **opts) as runner:
        trace = runner.trace(args.amplitude, pattern,
                             eta_signals=design.rules if design else 0)
        result = runner.metrics(trace, args.amplitude, pattern)
        coarse = runner.coarse(result)
    if coarse:
        warn_coarse([args.amplitude], [result], design, args.step)
    if args.csv:
        trace.to_csv(args.csv, interval=args.csv_interval)
    name = design.name if design else "passive"
    bump = f"bump a = {100 * args.amplitude:.2f} cm"
    if car:
        bump = f"{pattern} {bump} at {vehicle.speed:g} m/s"
    if args.animate:
        from fuzzyride.plots import animate_car

        animate_car(trace, vehicle.body, args.animate, title=f"{name} on the car, {bump}")
    if args.plot:
        passive = None
        if design is not None:
            with BumpRunner(None, **opts) as r:
                passive = r.trace(args.amplitude, pattern)
        _plot_bump(args.plot, vehicle, trace if design else None,
                   passive if design else trace, name + (f" / {rear.name}" if rear else "")
                   + (" on the car" if car else "") + f", {bump}")
    if car:
        out = {"design": name, "rear_design": rear.name if rear else name,
               "vehicle": vehicle_values(vehicle.body, vehicle.corner)}
    else:
        out = {"design": name, "plant": plant_changes(vehicle.corner)}
    out.update(result.to_dict())
    if args.json:
        print(json.dumps(out))
    elif car:
        _print_car_bump(out, result, args.amplitude, pattern, vehicle.speed)
    else:
        z1_max = vehicle.corner.z1_max
        print(f"design          {out['design']}")
        print(f"bump amplitude  {args.amplitude:.4f} m")
        print(f"peak |body_acc| {result.peak_body_acc:.4f} m/s^2")
        print(f"peak |z1|       {result.peak_travel:.5f} m (limit {z1_max} m)")
        print(f"peak |F|        {result.peak_force:.1f} N")
        print(f"limit hit       {'yes' if result.limit_hit else 'no'} "
              f"({result.stop_contacts} stop contacts)")
        print(f"cosim seconds   {result.cosim_seconds:.3f}")
    return 0


def _plot_bump(path, vehicle, closed, passive, title: str) -> None:
    """--plot of simulate: the closed loop (None: passive only) over the passive one, the
    car's per corner and for the body."""
    z1_max = vehicle.corner.z1_max
    if vehicle.is_car:
        from fuzzyride.plots import plot_car

        plot_car(closed, passive, path, title=title, z1_max=z1_max)
    else:
        from fuzzyride.plots import plot_bump

        plot_bump(closed, passive, path, title=title, z1_max=z1_max)


def _print_car_bump(out: dict, result, amplitude: float, pattern: str, speed: float) -> None:
    print(f"design          {out['design']} (rear {out['rear_design']})")
    print(f"bump            {amplitude:.4f} m, {pattern}, {speed:g} m/s")
    print("corner  peak |body_acc| m/s^2  peak |z1| m  peak |F| N  stop contacts")
    for k, r in result.corners.items():
        print(f"{k:6s}  {r.peak_body_acc:20.4f}  {r.peak_travel:11.5f}  {r.peak_force:10.1f}"
              f"  {r.stop_contacts}")
    body = result.body
    print(f"peak heave / pitch / roll acc.  {body['heave_acc']:.4f} m/s^2, "
          f"{body['pitch_acc']:.4f}, {body['roll_acc']:.4f} rad/s^2")
    print(f"peak seat acc.  {body['seat_acc']:.4f} m/s^2")
    print(f"limit hit       {'yes' if result.limit_hit else 'no'}")
    print(f"cosim seconds   {result.cosim_seconds:.3f}")


def cmd_sweep(args) -> int:
    """``sweep``: X(a), a* and X(0,5) of a design on the quarter car or the car (X per
    corner, a* on any corner's stop), in this process or on the executors."""
    from fuzzyride.cosim.scenarios import parse_amplitudes, sweep
    from fuzzyride.synthesis.design import resolve_design

    try:
        grid = parse_amplitudes(args.amplitudes)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if grid.size == 0:
        raise CLIError(f"amplitudes {args.amplitudes!r} give no amplitude > 0")
    vehicle = vehicle_model(args)
    car = vehicle.is_car
    design = design_of(args)
    rear = resolve_design(args.rear_design) if car and args.rear_design else None
    if rear is not None and design is None:
        raise CLIError("--rear-design needs --design on the front axle, not --passive")
    pattern = (args.bump_pattern or "axle") if car else None
    fmus = fmus_of(args, car=car)
    bar = run_bar(args, "car sweep" if car else "sweep")
    progress = progress_callback(bar)

    executor = None
    runs = None
    if args.workers > 1 or args.scheduler:
        from fuzzyride.tuning.executors import make_executor
        from fuzzyride.tuning.parallel import executor_runs

        executor = make_executor(args.workers, args.scheduler)
        runs = executor_runs(executor, design, fmus, vehicle=vehicle, rear_design=rear,
                             pattern=pattern, step=args.step, stop_time=args.stop_time,
                             early_stop=args.early_stop)
    try:
        result = sweep(design, grid, fmus=fmus, vehicle=vehicle, rear_design=rear,
                       pattern=pattern, step=args.step, stop_time=args.stop_time,
                       progress=progress, early_stop=args.early_stop, runs=runs)
    except Interrupted as stop:  # keep what was finished: printed before the exit code 130
        if bar is not None:
            bar.close()
            bar = None
        if args.json:
            print(json.dumps(stop.partial))
        else:
            print(f"{stop} (finished points below)")
            for row in stop.partial["curve"]:
                print(f"  {row['amplitude']:.4f}  X {row['X']}")
        raise
    finally:
        if bar is not None:
            bar.close()
        if executor is not None:
            executor.close()
    data = result.to_dict()
    if args.plot:
        from fuzzyride.plots import plot_sweeps

        plot_sweeps([result], args.plot)
    if args.json:
        print(json.dumps(data))
    elif car:
        _print_car_sweep(result)
    else:
        bound = "" if result.a_star_found else " (no hit found: lower bound)"
        print(f"design   {data['design']}")
        if data["plant"]:
            print("plant    " + ", ".join(f"{k} = {v:g}" for k, v in data["plant"].items()))
        print(f"a*       {result.a_star:.5f} m{bound}")
        print(f"X(0,5)   {result.X_0_5:.4f}")
        print(f"X max    {result.X_max_mid:.4f} over 5 cm < a <= 9 cm")
        print("   a [m]      X   peak|acc| [m/s^2]  peak|z1| [m]  hit")
        for row in data["curve"]:
            if row.get("error"):
                print(f"  {row['amplitude']:.4f}  failed: {row['error']}")
                continue
            print(f"  {row['amplitude']:.4f}  {row['X']:.4f}  {row['peak_body_acc']:14.4f}"
                  f"  {row['peak_travel']:12.5f}  {'yes' if row['limit_hit'] else 'no'}")
    return 0


def _print_car_sweep(result) -> None:
    bound = "" if result.a_star_found else " (no hit found: lower bound)"
    print(f"design   {result.design} (rear {result.rear_design}), {result.pattern} bump at "
          f"{result.speed:g} m/s")
    if result.plant:
        print("plant    " + ", ".join(f"{k} = {v:g}" for k, v in result.plant.items()))
    print(f"a*       {result.a_star:.5f} m{bound} (no corner on its stop)")
    X = result.X_corners
    print("X(0,5)   " + ", ".join(f"{k} {result.X_0_5_of(k):.4f}" for k in X))
    print("   a [m]  " + "  ".join(f"X {k:2s}  " for k in X))
    for i, a in enumerate(result.amplitudes):
        if result.closed[i].error:
            print(f"  {a:.4f}  failed: {result.closed[i].error}")
            continue
        print(f"  {a:.4f}  " + "  ".join(f"{X[k][i]:7.4f}" for k in X))


def add_commands(sub) -> None:
    """Register ``build``, ``simulate`` and ``sweep``."""
    p = sub.add_parser("build", help="build the plant and controller FMUs")
    p.add_argument("--out", type=output_dir, default=None,
                   help="destination folder (default the library's FMU folder; the native "
                   "FMUs its native/)")
    add_link_python(p)
    add_fmu_kind(p)
    p.set_defaults(execute=cmd_build)

    p = sub.add_parser("simulate", help="co-simulate one bump")
    p.add_argument("--amplitude", type=amplitude, required=True, help="bump height a [m]")
    add_controller_choice(p)
    add_run_options(p)
    add_plant_option(p)
    add_vehicle_options(p)
    add_csv_options(p, "write the time traces to this CSV file")
    p.add_argument("--plot", type=output_file,
                   help="write body acc., travel and force to this PNG")
    p.add_argument("--animate", type=output_file, metavar="FILE",
                   help="--vehicle full: a GIF of the car from the side and from behind")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(execute=cmd_simulate)

    p = sub.add_parser("sweep", help="bump-amplitude sweep: X(a), a* and X(0,5)")
    add_controller_choice(p)
    add_vehicle_options(p)
    p.add_argument("--amplitudes", default=DEFAULT_AMPLITUDES, metavar="START:STOP:STEP",
                   help=f"amplitude grid in metres, STOP included (default {DEFAULT_AMPLITUDES})")
    add_run_options(p)
    add_plant_option(p)
    add_early_stop(p)
    add_executor_options(p, "the grid's runs (the same results, bit for bit)", least=1)
    p.add_argument("--plot", type=output_file, help="write the X(a) curve to this PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--progress", action="store_true", help="progress bar even with --json")
    p.set_defaults(execute=cmd_sweep)
