"""``report``: a design report to send (fuzzyride/report.py)."""

from __future__ import annotations

from .options import (
    STEP_HELP,
    add_fmu_options,
    add_vehicle_options,
    built_fmus,
    fmus_of,
    output_dir,
    step_setting,
    vehicle_of,
)


def cmd_report(args) -> int:
    import dataclasses
    import sys

    from fuzzyride.files import folder_lock
    from fuzzyride.report import build_report
    from fuzzyride.synthesis.design import resolve_design

    resolve_design(args.design)  # a bad design is refused before any run
    vehicle = vehicle_of(args)
    if args.rear_design:
        resolve_design(args.rear_design)
    fmus = fmus_of(args, car=vehicle is not None)  # each file checked before any run
    if vehicle is not None:
        # --plant-fmu is the car's vehicle plant; the quarter car's sections run the
        # built quarter-car plant beside it
        fmus = dataclasses.replace(fmus, plant=built_fmus(args).plant)

    def say(part: str) -> None:
        if not args.quiet:
            print(f"report: {part}", file=sys.stderr, flush=True)

    with folder_lock(args.out):
        path = build_report(args.design, args.out, fmus=fmus, step=args.step,
                            quick=args.quick, progress=say, vehicle=vehicle,
                            rear_design=args.rear_design)
    print(path)
    print(path.with_suffix(".html"))
    return 0


def add_commands(sub) -> None:
    """Register ``report``."""
    from fuzzyride.cosim.master import DEFAULT_STEP

    p = sub.add_parser("report", help="one Markdown and HTML page of a design: rules, "
                       "gains, bounds, memberships, X(a), traces, random roads, payload; "
                       "with --vehicle full the car's bumps, ride and figures too")
    p.add_argument("design", help="a design file or the name of a shipped design")
    p.add_argument("--out", type=output_dir, required=True, metavar="DIR",
                   help="folder: report.md, report.html, report.json and the figures")
    p.add_argument("--step", type=step_setting, default=DEFAULT_STEP, help=STEP_HELP)
    p.add_argument("--quick", action="store_true",
                   help="coarse bump grid (2 cm), class C only over 40 m, Mb 250 and 350 kg")
    add_fmu_options(p)
    add_vehicle_options(p, bumps=False)
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(execute=cmd_report)
