"""The ``fuzzyride`` command: a thin layer over the library.

Every flag is a keyword of a library function; this module adds parsing, progress bars,
output formats and exit codes: 0 success, 1 a run failed (an FMU refused, a solver
failed), 2 bad input (arguments, design files, FMU files), 130 interrupted. Errors are
one line on stderr, without a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fuzzyride.errors import DesignError, FMUError, FMUFileError, FuzzyrideError, SynthesisError

EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


class CLIError(FuzzyrideError, ValueError):
    """Bad command-line input."""


def _positive(kind: str):
    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} {text!r} is not a number") from None
        if not (x > 0 and x < float("inf")):
            raise argparse.ArgumentTypeError(f"{kind} {text!r} must be a finite number > 0")
        return x

    return parse


def _amplitude(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"amplitude {text!r} is not a number") from None
    if not (x >= 0 and x < float("inf")):
        raise argparse.ArgumentTypeError(f"amplitude {text!r} must be a finite number >= 0 m")
    return x


def _fmus(args):
    from fuzzyride.cosim.fmu import load_fmu
    from fuzzyride.fmus.build import FMUPaths, ensure_fmus

    plant, ctrl = args.plant_fmu, args.controller_fmu
    if plant is None or ctrl is None:
        built = ensure_fmus(args.fmu_dir)
        plant, ctrl = plant or built.plant, ctrl or built.controller
    for path in (plant, ctrl):
        load_fmu(path)  # FMUFileError (one line) for a missing or corrupt file
    return FMUPaths(plant=Path(plant), controller=Path(ctrl))


def _design(args):
    if args.passive:
        return None
    from fuzzyride.synthesis.design import resolve_design

    return resolve_design(args.design)


# -- commands ----------------------------------------------------------------------------
def cmd_build(args) -> int:
    from fuzzyride.fmus.build import build_fmus

    paths = build_fmus(args.out)
    print(paths.plant)
    print(paths.controller)
    return 0


def cmd_simulate(args) -> int:
    from fuzzyride.cosim.scenarios import BumpRunner, bump_metrics
    from fuzzyride.fmus.parameters import PlantParameters

    design = _design(args)
    fmus = _fmus(args)
    z1_max = PlantParameters().z1_max
    eta = design.rules if design else 0
    with BumpRunner(design, fmus=fmus, step=args.step, stop_time=args.stop_time) as runner:
        trace = runner.trace(args.amplitude, eta_signals=eta)
    result = bump_metrics(trace, args.amplitude, z1_max)
    if args.csv:
        trace.to_csv(args.csv)
    if args.plot:
        from fuzzyride.plots import plot_bump

        open_trace = None
        if design is not None:
            with BumpRunner(None, fmus=fmus, step=args.step, stop_time=args.stop_time) as r:
                open_trace = r.trace(args.amplitude)
        name = design.name if design else "passive"
        plot_bump(trace if design else None, open_trace if design else trace, args.plot,
                  title=f"{name}, bump a = {100 * args.amplitude:.2f} cm", z1_max=z1_max)
    out = {"design": design.name if design else "passive", **result.to_dict()}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"design          {out['design']}")
        print(f"bump amplitude  {args.amplitude:.4f} m")
        print(f"peak |body_acc| {result.peak_body_acc:.4f} m/s^2")
        print(f"peak |z1|       {result.peak_travel:.5f} m (limit {z1_max} m)")
        print(f"peak |F|        {result.peak_force:.1f} N")
        print(f"limit hit       {'yes' if result.limit_hit else 'no'} "
              f"({result.stop_contacts} stop contacts)")
        print(f"cosim seconds   {result.cosim_seconds:.3f}")
    return 0


def cmd_sweep(args) -> int:
    from fuzzyride.cosim.scenarios import parse_amplitudes, sweep

    try:
        grid = parse_amplitudes(args.amplitudes)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if grid.size == 0:
        raise CLIError(f"amplitudes {args.amplitudes!r} give no amplitude > 0")
    design = _design(args)
    fmus = _fmus(args)
    bar = None
    if not args.json and not args.quiet or args.progress:
        from tqdm import tqdm

        bar = tqdm(total=None, unit="run", desc="sweep", file=sys.stderr, leave=False)

    def progress(done, total):
        if bar is not None:
            bar.total = total
            bar.update(done - bar.n)

    try:
        result = sweep(design, grid, fmus=fmus, step=args.step, stop_time=args.stop_time,
                       progress=progress, early_stop=args.early_stop)
    finally:
        if bar is not None:
            bar.close()
    data = result.to_dict()
    if args.plot:
        from fuzzyride.plots import plot_sweeps

        plot_sweeps([result], args.plot)
    if args.json:
        print(json.dumps(data))
    else:
        bound = "" if result.a_star_found else " (no hit found: lower bound)"
        print(f"design   {data['design']}")
        print(f"a*       {result.a_star:.5f} m{bound}")
        print(f"X(0,5)   {result.X_0_5:.4f}")
        print("   a [m]      X   peak|acc| [m/s^2]  peak|z1| [m]  hit")
        for row in data["curve"]:
            print(f"  {row['amplitude']:.4f}  {row['X']:.4f}  {row['peak_body_acc']:14.4f}"
                  f"  {row['peak_travel']:12.5f}  {'yes' if row['limit_hit'] else 'no'}")
    return 0


def cmd_synthesize(args) -> int:
    import dataclasses

    from fuzzyride.synthesis.design import load_design, synthesize_rule_gains
    from fuzzyride.synthesis.stability import common_lyapunov

    design = load_design(args.design)
    if args.common_q:
        design = dataclasses.replace(design, common_q=True)
    rules = synthesize_rule_gains(design)
    stab = common_lyapunov([r.K for r in rules])
    out = {
        "design": design.name,
        "gains": [[float(k) for k in r.K] for r in rules],
        "bounds": [
            {"lam": r.lam, "rho": r.rho, "rho_eff": r.rho_eff, "delta": r.delta,
             "h2_sq_e1": r.h2_sq_e1, "h2_sq_e2": r.h2_sq_e2, "h2_sq_eF": r.h2_sq_eF,
             "max_real_eigenvalue": float(max(e.real for e in r.eigenvalues))}
            for r in rules
        ],
        "quadratically_stable": bool(stab.quadratically_stable),
        "readings": {"road_scale": design.road_scale, "rho_bounds": design.rho_bounds,
                     "common_q": design.common_q},
    }
    if args.out:
        design.with_gains([r.K for r in rules]).save(args.out)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"design {design.name}: {design.rules} rules, road_scale {design.road_scale} m, "
          f"rho bounds the {'squared norm' if design.rho_bounds == 'squared' else 'norm'}"
          f"{', common Q' if design.common_q else ''}")
    print("rule   lam      rho        K1 [N/m]   K2 [N s/m]    K3 [N/m]   K4 [N s/m]"
          "       delta   |T_eF|^2")
    for i, (r, k) in enumerate(zip(rules, out["gains"], strict=True), start=1):
        print(f"{i:4d} {r.lam:6.4f} {r.rho:8.4g} " + " ".join(f"{x:12.5g}" for x in k)
              + f" {r.delta:11.5g} {r.h2_sq_eF:10.5g}")
    print(f"blend quadratically stable: {'yes' if stab.quadratically_stable else 'no'}")
    return 0


def cmd_reproduce(args) -> int:
    from tqdm import tqdm

    from fuzzyride.paper.reproduce import reproduce

    bars: dict = {}

    def progress(label, done, total):
        bar = bars.get(label)
        if bar is None:
            for b in bars.values():
                b.close()
            bar = bars[label] = tqdm(total=total, desc=f"{label:>22}", unit="run",
                                     file=sys.stderr, disable=args.quiet)
        bar.total = total
        bar.update(done - bar.n)

    try:
        results = reproduce(args.out, step=args.step, stop_time=args.stop_time,
                            common_q=not args.no_common_q, progress=progress)
    finally:
        for b in bars.values():
            b.close()
    print(f"wrote {args.out / 'report.md'}, {args.out / 'results.json'} and figures")
    print(f"{'design':24s} {'X(0,5)':>7s} {'paper':>6s} {'a* [cm]':>8s}")
    for name, e in results["designs"].items():
        px = e.get("paper_X_0_5")
        print(f"{name:24s} {e['X_0_5']:7.3f} {px if px else '':>6} {100 * e['a_star']:8.2f}")
    return 0


def cmd_refs(args) -> int:
    from fuzzyride.fmus.build import ensure_fmus
    from fuzzyride.interop.refs import generate_refs

    for path in generate_refs(args.out, fmus=ensure_fmus(args.fmu_dir)):
        print(path)
    return 0


# -- parser ------------------------------------------------------------------------------
def _add_controller_choice(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--passive", action="store_true",
                   help="the passive suspension, actuator removed (the paper's open loop)")
    g.add_argument("--design", metavar="D",
                   help="a design file (TOML/JSON) or the name of a shipped design")


def _add_run_options(p: argparse.ArgumentParser) -> None:
    from fuzzyride.cosim.master import DEFAULT_STEP, DEFAULT_STOP_TIME

    p.add_argument("--step", type=_positive("step"), default=DEFAULT_STEP,
                   help=f"communication step [s] (default {DEFAULT_STEP})")
    p.add_argument("--stop-time", type=_positive("stop time"), default=DEFAULT_STOP_TIME,
                   help=f"end of the simulation [s] (default {DEFAULT_STOP_TIME})")
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="folder of the FMUs, built there when missing or stale "
                   "(default $FUZZYRIDE_FMU_DIR or ~/.cache/fuzzyride/fmus)")
    p.add_argument("--plant-fmu", type=Path, default=None,
                   help="use this plant FMU file instead of the built one")
    p.add_argument("--controller-fmu", type=Path, default=None,
                   help="use this controller FMU file instead of the built one")


def _add_early_stop(p: argparse.ArgumentParser) -> None:
    p.add_argument("--early-stop", action="store_true",
                   help="end each bump run once the response has died out (docs/cosim.md: "
                   "the peaks it was checked to keep, the time it saves)")


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (usage stays behind --help)."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="fuzzyride",
        description="Fuzzy active-suspension control as FMUs (D'Amato & Viassolo, 2000). "
        "SI units throughout: lengths in metres.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("build", help="build the plant and controller FMUs")
    p.add_argument("--out", type=Path, default=None,
                   help="destination folder (default the library's FMU folder)")
    p.set_defaults(execute=cmd_build)

    p = sub.add_parser("simulate", help="co-simulate one bump")
    p.add_argument("--amplitude", type=_amplitude, required=True, help="bump height a [m]")
    _add_controller_choice(p)
    _add_run_options(p)
    p.add_argument("--csv", type=Path, help="write the time traces to this CSV file")
    p.add_argument("--plot", type=Path, help="write body acc., travel and force to this PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(execute=cmd_simulate)

    p = sub.add_parser("sweep", help="bump-amplitude sweep: X(a), a* and X(0,5)")
    _add_controller_choice(p)
    from fuzzyride.cosim.scenarios import DEFAULT_AMPLITUDES

    p.add_argument("--amplitudes", default=DEFAULT_AMPLITUDES, metavar="START:STOP:STEP",
                   help=f"amplitude grid in metres, STOP included (default {DEFAULT_AMPLITUDES})")
    _add_run_options(p)
    _add_early_stop(p)
    p.add_argument("--plot", type=Path, help="write the X(a) curve to this PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--progress", action="store_true", help="progress bar even with --json")
    p.set_defaults(execute=cmd_sweep)

    p = sub.add_parser("synthesize", help="GH2 gains of a design's rules and their bounds")
    p.add_argument("design", help="a design file or the name of a shipped design")
    p.add_argument("--common-q", action="store_true",
                   help="one Lyapunov matrix for all rules (certified blend)")
    p.add_argument("--out", type=Path, help="write the design with its gains to this file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(execute=cmd_synthesize)

    p = sub.add_parser("reproduce", help="the paper's numerical example end to end")
    p.add_argument("--out", type=Path, default=Path("reproduce"),
                   help="output folder (default ./reproduce)")
    _add_run_options(p)
    p.add_argument("--no-common-q", action="store_true",
                   help="skip the common-Lyapunov-matrix variants")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(execute=cmd_reproduce)
    p = sub.add_parser("refs", help="reference runs of both FMUs in the FMI cross-check "
                       "layout (<model>_in.csv, _ref.csv, _ref.opt)")
    p.add_argument("--out", type=Path, default=Path("refs"),
                   help="output folder, one subfolder per FMU (default ./refs)")
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="folder of the library's FMUs, built there when missing or stale")
    p.set_defaults(execute=cmd_refs)
    from fuzzyride.cli.tuning import add_commands
    add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.execute(args)
    except KeyboardInterrupt:
        print("fuzzyride: interrupted", file=sys.stderr)
        return 130
    except (DesignError, CLIError, FMUFileError, ValueError) as exc:
        print(f"fuzzyride: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (FMUError, SynthesisError, FuzzyrideError, ArithmeticError) as exc:
        print(f"fuzzyride: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:
        print(f"fuzzyride: error: {exc}", file=sys.stderr)
        return EXIT_FAILED


def _one_line(exc: Exception) -> str:
    return " | ".join(line.strip() for line in str(exc).splitlines() if line.strip())


if __name__ == "__main__":
    sys.exit(main())
