"""The ``fuzzyride`` command: a thin layer over the library.

Every flag is a keyword of a library function; the command modules add parsing, progress
bars, output formats and exit codes: 0 success, 1 a run failed (an FMU refused, a solver
failed), 2 bad input (arguments, design files, FMU files), 130 interrupted. Errors are
one line on stderr, without a traceback.

One module per command group, each with its ``add_commands``: run (build, simulate,
sweep), ride (ride, compare, bode), design (synthesize), paper (reproduce), interop
(export, refs), tuning (tune), robust (robust), report (report); options holds the
shared option types.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from fuzzyride.cosim import interrupts
from fuzzyride.errors import DesignError, FMUError, FMUFileError, FuzzyrideError, SynthesisError

from . import design, interop, paper, report, ride, robust, run, tuning
from .options import EXIT_BAD_INPUT, EXIT_FAILED, CLIError, Parser, check_quarter_only


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="fuzzyride",
        description="Fuzzy active-suspension control as FMUs (D'Amato & Viassolo, 2000). "
        "SI units throughout: lengths in metres.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for group in (run, ride, design, paper, interop, tuning, robust, report):
        group.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    interrupts.install()  # Ctrl-C stops at the next safe point, not inside an FMU
    warnings.showwarning = _warn_one_line
    try:
        check_quarter_only(args)
        code = args.execute(args)
        interrupts.check()  # a Ctrl-C during the last writes: still an interrupted run
        return code
    except KeyboardInterrupt:
        interrupts.REQUEST.leaving = True  # a further Ctrl-C while exiting: ignored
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


def _warn_one_line(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"fuzzyride: warning: {message}", file=sys.stderr)


def _one_line(exc: Exception) -> str:
    return " | ".join(line.strip() for line in str(exc).splitlines() if line.strip())


if __name__ == "__main__":
    sys.exit(main())
