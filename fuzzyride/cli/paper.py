"""``reproduce``: the paper's numerical example end to end."""

from __future__ import annotations

from .options import add_quarter_only, add_run_options, fmus_of, output_dir, progress_bar


def cmd_reproduce(args) -> int:
    from fuzzyride.paper.reproduce import reproduce

    bars: dict = {}

    def progress(label, done, total):
        bar = bars.get(label)
        if bar is None:
            for b in bars.values():
                b.close()
            bar = bars[label] = progress_bar(total=total, desc=f"{label:>22}", unit="run",
                                             disable=args.quiet)
        bar.total = total
        bar.update(done - bar.n)

    try:
        results = reproduce(args.out, step=args.step, stop_time=args.stop_time,
                            common_q=not args.no_common_q, progress=progress,
                            fmus=fmus_of(args))
    finally:
        for b in bars.values():
            b.close()
    print(f"wrote {args.out / 'report.md'}, {args.out / 'results.json'} and figures")
    print(f"{'design':24s} {'X(0,5)':>7s} {'paper':>6s} {'a* [cm]':>8s}")
    for name, e in results["designs"].items():
        px = e.get("paper_X_0_5")
        print(f"{name:24s} {e['X_0_5']:7.3f} {px if px else '':>6} {100 * e['a_star']:8.2f}")
    return 0


def add_commands(sub) -> None:
    """Register ``reproduce``."""
    p = sub.add_parser("reproduce", help="the paper's numerical example end to end")
    p.add_argument("--out", type=output_dir, default="reproduce",
                   help="output folder (default ./reproduce)")
    add_run_options(p)
    p.add_argument("--no-common-q", action="store_true",
                   help="skip the common-Lyapunov-matrix variants")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_quarter_only(
        p, (
            "the paper's example is the quarter car's; the car's counterpart is "
            "report DESIGN --vehicle full"))
    p.set_defaults(execute=cmd_reproduce)
