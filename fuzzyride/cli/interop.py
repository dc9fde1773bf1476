"""``export`` and ``refs``: FMUs for other tools, reference results."""

from __future__ import annotations

import argparse
import json

from .options import (
    VEHICLES,
    CLIError,
    add_fmu_kind,
    add_link_python,
    add_vehicle_options,
    amplitude,
    built_fmus,
    output_dir,
    vehicle_of,
)


def cmd_export(args) -> int:
    from fuzzyride.interop.export import export_design

    vehicle = vehicle_of(args)  # CLIError for a car option without --vehicle full
    if args.bump_amplitude is not None and not (args.ssp or args.single_fmu):
        raise CLIError("--bump-amplitude sets the bump of closed_loop.ssp or closed_loop.fmu:"
                       " it needs --ssp or --single-fmu")
    closed = args.ssp or args.single_fmu
    if vehicle is not None and not closed and args.vehicle_param:
        raise CLIError("--vehicle-param sets the plant's values in closed_loop_car.ssp or "
                       "closed_loop_car.fmu: it needs --ssp or --single-fmu")
    if vehicle is not None and not closed and (args.bump_pattern or args.speed):
        raise CLIError("--bump-pattern and --speed set the bump of closed_loop_car.ssp or "
                       "closed_loop_car.fmu: they need --ssp or --single-fmu")
    if args.link_python and args.fmus == "native":
        raise CLIError("--link-python is for the python FMUs: the native ones embed no "
                       "Python")
    amplitude = 0.05 if args.bump_amplitude is None else args.bump_amplitude
    car = {} if vehicle is None else {
        "vehicle": vehicle, "rear_design": args.rear_design,
        "bump_pattern": args.bump_pattern or "axle", "speed": args.speed}
    result = export_design(args.design, args.out, fmus=built_fmus(args),
                           ssp=args.ssp, bump_amplitude=amplitude,
                           link_python=args.link_python, single_fmu=args.single_fmu,
                           kind=args.fmus, **car)
    if args.json:
        print(json.dumps({"controller": str(result.controller), "plant": str(result.plant),
                          "design": str(result.design_file),
                          "ssp": str(result.ssp) if result.ssp else None,
                          "container": str(result.container) if result.container else None,
                          "rear_design": (str(result.rear_design_file)
                                          if result.rear_design_file else None),
                          "start_values": result.start_values}))
        return 0
    print(result.controller)
    print(result.plant)
    print(result.design_file)
    for extra in (result.rear_design_file, result.ssp, result.container):
        if extra:
            print(extra)
    return 0


#: The car's options that set what the FMUs are started with: a reference runs every
#: start value at its default, so refs refuses them.
REFS_REFUSED = ("--vehicle-param", "--rear-design", "--speed", "--bump-pattern")


def cmd_refs(args) -> int:
    from fuzzyride.interop.refs import generate_refs

    for flag in REFS_REFUSED:
        if getattr(args, flag[2:].replace("-", "_")) is not None:
            raise CLIError(f"{flag} has no meaning for refs: the references run the FMUs "
                           "with every start value at its default (--vehicle full: the "
                           "nominal car)")
    for path in generate_refs(args.out, fmus=built_fmus(args), vehicle=args.vehicle == "full"):
        print(path)
    return 0


def add_commands(sub) -> None:
    """Register ``export`` and ``refs``."""
    p = sub.add_parser("refs", help="reference runs of both FMUs in the FMI cross-check "
                       "layout (<model>_in.csv, _ref.csv, _ref.opt); --vehicle full also "
                       "the vehicle plant's")
    p.add_argument("--out", type=output_dir, default="refs",
                   help="output folder, one subfolder per FMU (default ./refs)")
    p.add_argument("--fmu-dir", type=output_dir, default=None,
                   help="folder of the library's FMUs, built there when missing or stale")
    add_fmu_kind(p)
    p.add_argument("--vehicle", choices=VEHICLES, default="quarter",
                   help="quarter: the quarter car's two FMUs (default); full: also the "
                   "vehicle plant's reference (VehiclePlant/: valve pulses on two corners, a "
                   "dip on the left track)")
    for flag in REFS_REFUSED:  # the car's settings: refused in one line (cmd_refs)
        p.add_argument(flag, default=None, help=argparse.SUPPRESS)
    p.set_defaults(execute=cmd_refs)

    p = sub.add_parser("export", help="controller FMU with a design's start values, plus the "
                       "plant FMU, for another tool")
    p.add_argument("design", help="a design file, a shipped design or a `tune` output folder")
    p.add_argument("--out", type=output_dir, required=True, metavar="DIR",
                   help="output folder")
    p.add_argument("--fmu-dir", type=output_dir, default=None,
                   help="folder of the library's FMUs (the plant is copied from there)")
    add_fmu_kind(p)
    p.add_argument("--ssp", action="store_true",
                   help="also write closed_loop.ssp (SSP 1.0: both FMUs, connections, "
                   "parameter sets, default experiment); with --vehicle full "
                   "closed_loop_car.ssp (the vehicle plant, four controller instances)")
    p.add_argument("--bump-amplitude", type=amplitude, default=None, metavar="A",
                   help="bump height [m] in the SSP's plant parameter set and the container's "
                   "start value (default 0.05)")
    p.add_argument("--single-fmu", action="store_true",
                   help="also write closed_loop.fmu: plant and controller in one container "
                   "FMU (fmu-manipulation-toolbox), for tools that take one block")
    add_link_python(p)
    add_vehicle_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(execute=cmd_export)
