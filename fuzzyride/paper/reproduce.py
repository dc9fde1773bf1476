"""Reproduction of the paper's numerical example (Tables 1-6, Figs. 5-12).

For each of the paper's three designs: synthesize the rules' GH2 gains, certify (or not)
the stability of the blend, co-simulate through the FMUs over an amplitude grid from 0 to
12 cm, compute X(0,5) and a*, and draw the paper's figures; beside them two linear GH2
controllers (one rule each: the comfort gain and the travel gain of C2fs) and, beyond the
paper, each design re-synthesized with a common Lyapunov matrix. Everything is written
into one folder as it is computed (``results.json`` after every design), so a stopped run
keeps what it had.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from fuzzyride.cosim.master import DEFAULT_STEP, DEFAULT_STOP_TIME
from fuzzyride.cosim.scenarios import (
    BumpRunner,
    PassiveResults,
    SweepResult,
    parse_amplitudes,
    sweep,
)
from fuzzyride.files import atomic_write
from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis.design import (
    Design,
    load_design,
    shipped_designs,
    synthesize_rule_gains,
)
from fuzzyride.synthesis.stability import common_lyapunov

from .results import PAPER_DESIGNS, PAPER_OPEN_LOOP_A_STAR, PAPER_RESULTS

#: Grid of the sweeps: 1 mm steps up to 5 cm (where X(0,5) is taken), 2.5 mm beyond.
DEFAULT_GRID = ("0.001:0.05:0.001", "0.0525:0.12:0.0025")


def default_grid() -> np.ndarray:
    return np.unique(np.concatenate([parse_amplitudes(s) for s in DEFAULT_GRID]).round(10))


def linear_baselines(reference: Design) -> list[Design]:
    """One-rule (linear) GH2 controllers from the first and last rule of ``reference``."""
    out = []
    for i, label in ((0, "comfort"), (reference.rules - 1, "travel")):
        out.append(dataclasses.replace(
            reference, name=f"linear-{label}", c=(), d=(), lam=(reference.lam[i],),
            rho=(reference.rho[i],), gains=None,
            description=f"one rule: rule {i + 1} of {reference.name} everywhere"))
    return out


def _report_readings():
    from fuzzyride.paper.readings import Reading

    return (Reading(1.0, "squared", 0.0), Reading(1.0, "norm", 0.0),
            Reading(0.2, "squared", 0.0), Reading(1.0, "norm", 0.2))


def tick_rows(progress, total):
    count = {"n": 0}

    def on_row(_row):
        count["n"] += 1
        if progress:
            progress("readings", count["n"], total)

    return on_row


def _write_json(path: Path, data) -> None:
    atomic_write(path, json.dumps(data, indent=1))


def _save(out: Path, results: dict) -> None:
    """results.json: an object keyed by design name ("passive" for the open loop), each
    with X_0_5, a_star [m] and the paper's values; run.json: the settings of the run."""
    by_design = {"passive": {"X_0_5": 1.0, **results["open_loop"]}, **results["designs"]}
    _write_json(out / "results.json", by_design)
    _write_json(out / "run.json", {k: results[k] for k in ("plant", "step", "stop_time",
                                                           "grid", "readings")
                                   if k in results})


def _entry(design: Design, rules, stab, sw: SweepResult, seconds: float) -> dict:
    paper = PAPER_RESULTS.get(design.name, {})
    return {
        "design": design.to_dict(),
        "X_0_5": sw.X_0_5,
        "a_star": sw.a_star,
        "a_star_bracket": list(sw.a_star_bracket),
        "a_star_found": sw.a_star_found,
        "paper_X_0_5": paper.get("X_0_5"),
        "paper_a_star_at_least": paper.get("a_star_at_least"),
        "rules": [r.bounds() for r in rules],
        "quadratically_stable": bool(stab.quadratically_stable),
        # amplitudes whose runs are not step-converged (the force command jumps > 0.5 F1)
        "step_too_coarse_at": list(sw.coarse),
        "curve": {"amplitude": sw.amplitudes.tolist(), "X": sw.X.tolist(),
                  "peak_travel": [c.peak_travel for c in sw.closed]},
        "seconds": seconds,
    }


def reproduce(
    out_dir: str | Path = "reproduce",
    *,
    designs: tuple[str, ...] = PAPER_DESIGNS,
    amplitudes: np.ndarray | None = None,
    step: float = DEFAULT_STEP,
    stop_time: float = DEFAULT_STOP_TIME,
    common_q: bool = True,
    linear: bool = True,
    readings: bool = True,
    tuned: tuple[str, ...] | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    fmus: FMUPaths | None = None,
) -> dict:
    """Run the reproduction into ``out_dir``; return the results (``designs`` by name,
    ``open_loop``, settings), written as results.json and run.json (see :func:`_save`).

    ``tuned`` names GA-tuned designs to sweep beside the paper's (default: the shipped
    ``tuned-*`` designs). ``progress(label, done, total)`` is called after every
    co-simulation of a sweep. ``fmus``: the FMUs to run (default the built pythonfmu
    ones; ``ensure_fmus(kind="native")`` for the C ones).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    grid = default_grid() if amplitudes is None else np.asarray(amplitudes, dtype=float)
    plant = PlantParameters()
    fmus = fmus or ensure_fmus()
    base = [load_design(name) for name in designs]
    jobs: list[tuple[str, Design]] = [("paper", d) for d in base]
    if linear and base:
        jobs += [("linear", d) for d in linear_baselines(base[0])]
    if tuned is None:
        tuned = tuple(n for n in shipped_designs() if n.startswith("tuned-"))
    jobs += [("tuned", load_design(name)) for name in tuned]
    if common_q:
        jobs += [("common-Q", dataclasses.replace(d, name=f"{d.name}+commonQ", common_q=True))
                 for d in base]
    results: dict = {"plant": plant.as_dict(), "step": step, "stop_time": stop_time,
                     "grid": grid.tolist(), "designs": {}, "open_loop": {}}
    open_cache = PassiveResults(fmus=fmus, plant=plant, step=step, stop_time=stop_time)
    sweeps: dict[str, SweepResult] = {}

    def tick(label):
        return (lambda done, total: progress(label, done, total)) if progress else None

    passive = sweep(None, grid, fmus=fmus, step=step, stop_time=stop_time,
                    open_loop=open_cache, progress=tick("open loop"))
    results["open_loop"] = {"a_star": passive.a_star, "paper_a_star": PAPER_OPEN_LOOP_A_STAR,
                            "a_star_bracket": list(passive.a_star_bracket)}
    _save(out, results)

    for kind, design in jobs:
        t0 = time.perf_counter()
        rules = synthesize_rule_gains(design, plant)
        design = design.with_gains([r.K for r in rules])
        stab = common_lyapunov([r.K for r in rules], plant)
        sw = sweep(design, grid, fmus=fmus, step=step, stop_time=stop_time,
                   open_loop=open_cache, progress=tick(design.name))
        sweeps[design.name] = sw
        entry = _entry(design, rules, stab, sw, time.perf_counter() - t0)
        entry["kind"] = kind
        results["designs"][design.name] = entry
        _save(out, results)

    if readings and base:
        from fuzzyride.paper.readings import COARSE_AMPLITUDES, format_table, readings_table

        chosen = _report_readings()
        rows = readings_table(base, chosen, COARSE_AMPLITUDES,
                              on_row=tick_rows(progress, len(chosen) * len(base)))
        results["readings"] = {"amplitudes": list(COARSE_AMPLITUDES), "rows": rows,
                               "table": format_table(rows)}
        _save(out, results)
    _figures(out, base, sweeps, fmus, step, stop_time, plant, passive)
    figures = sorted(p.name for p in out.glob("fig*.png"))
    (out / "report.md").write_text(report_markdown(results, figures))
    return results


def _figures(out, base, sweeps, fmus, step, stop_time, plant, passive) -> None:
    from fuzzyride.plots import plot_bump, plot_memberships, plot_sweeps

    if base:
        plot_memberships(base, out / "fig05_memberships.png", plant.z1_max)
    with BumpRunner(None, fmus=fmus, step=step, stop_time=stop_time) as r:
        open_traces = {a: r.trace(a) for a in (0.05, 0.11)}
    fig = 6
    for d in base:
        name = d.name
        if name not in sweeps:
            continue
        from fuzzyride.synthesis.design import synthesize_design

        design = synthesize_design(d, plant)
        with BumpRunner(design, fmus=fmus, step=step, stop_time=stop_time) as r:
            for a in (0.11, 0.05):
                plot_bump(r.trace(a), open_traces[a],
                          out / f"fig{fig:02d}_{name}_{round(a * 100)}cm.png",
                          title=f"{name}, {a * 100:.0f} cm bump", z1_max=plant.z1_max)
                fig += 1
    paper = [sweeps[d.name] for d in base if d.name in sweeps]
    others = [s for n, s in sweeps.items() if n.startswith("linear-")]
    plot_sweeps(paper + others, out / "fig12_amplification.png",
                title="acceleration amplification X(a)")
    tuned = [s for n, s in sweeps.items() if n.startswith("tuned-")]
    if tuned:
        plot_sweeps(paper + tuned, out / "fig12c_tuned.png",
                    title="X(a): the paper's designs and the GA-tuned ones")
    common = [s for n, s in sweeps.items() if n.endswith("+commonQ")]
    if common:
        plot_sweeps(paper + common, out / "fig12b_common_q.png",
                    title="X(a): independent rules vs common Lyapunov matrix")


def _cm(x) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{100 * x:.2f} cm"


def report_markdown(results: dict, figures: list[str] = ()) -> str:
    """The report: paper vs ours, with the gaps, the stability verdicts and the figures."""
    lines = ["# Reproduction of D'Amato & Viassolo (2000), Section 6", ""]
    ol = results["open_loop"]
    lines += [
        f"Communication step {results['step']} s, horizon {results['stop_time']} s. "
        "X(0,5) is the largest closed/open-loop peak-acceleration ratio over the grid "
        "amplitudes 0 < a <= 5 cm (1 mm apart); a* the largest amplitude that does not hit "
        "the 8 cm rattle-space limit, bisected to 0.05 mm.",
        "",
        f"Open loop (passive): a* = {_cm(ol['a_star'])} (paper: 9.3 cm).",
        "",
        "| design | kind | X(0,5) ours | X(0,5) paper | gap | a* ours | a* paper | "
        "blend quadratically stable |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, e in results["designs"].items():
        px = e.get("paper_X_0_5")
        gap = f"{e['X_0_5'] - px:+.3f}" if px is not None else "–"
        pa = "≥ 11 cm" if e.get("paper_a_star_at_least") else "–"
        a_star = _cm(e["a_star"]) if e["a_star_found"] else f"> {_cm(e['a_star'])}"
        lines.append(
            f"| {name} | {e['kind']} | {e['X_0_5']:.3f} | "
            f"{px if px is not None else '–'} | {gap} | {a_star} | {pa} | "
            f"{'yes' if e['quadratically_stable'] else 'no'} |")
    coarse = {n: e["step_too_coarse_at"] for n, e in results["designs"].items()
              if e.get("step_too_coarse_at")}
    for name, amps in coarse.items():
        lines += ["", f"Not step-converged at this step: {name} from {_cm(min(amps))} to "
                  f"{_cm(max(amps))} ({len(amps)} grid points; its force command jumps by more "
                  "than 0.5 F1 in one step, docs/cosim.md): its curve there is not the "
                  "continuous-time answer."]
    d0 = next(iter(results["designs"].values()), None)
    if d0:
        syn = d0["design"]["synthesis"]
        sch = d0["design"]["scheduling"]
        lines += ["", f"Readings (SPEC §10): road_scale = {syn['road_scale']} m, rho bounds the "
                  f"{'squared norm' if syn['rho_bounds'] == 'squared' else 'norm'}, "
                  f"h = {'|z1|' if sch['envelope_tau'] == 0 else 'envelope of |z1|'}, "
                  f"dF_cmd/dt by {sch['fcmd_derivative']}, F1 = "
                  f"{d0['design']['inner_loop']['F1']:.1f} N. See docs/options.md."]
    if "readings" in results:
        amps = ", ".join(f"{100 * a:g}" for a in results["readings"]["amplitudes"])
        lines += ["", "## The open readings (SPEC §10)", "",
                  f"X(0,5) on the coarse grid {amps} cm and the check at 11 cm (ok or HIT, "
                  "with the peak travel in cm) under four readings: s = road_scale, ρ bounds "
                  "the norm or its square, tau = envelope time constant (0: h = |z1|), "
                  "dF_cmd/dt by difference. The full study: docs/readings.md "
                  "(benchmarks/readings_study.py).", "", results["readings"]["table"]]
    lines += ["", "## Gains and bounds", ""]
    for name, e in results["designs"].items():
        lines.append(f"**{name}**")
        lines.append("")
        lines.append("| rule | λ | ρ | K (z1, z2, z3, z4) [N/m, N s/m] | δ | ‖T_eF‖² |")
        lines.append("|---|---|---|---|---|---|")
        for i, (r, k) in enumerate(zip(e["rules"], e["design"]["gains"], strict=True), 1):
            ks = ", ".join(f"{v:.4g}" for v in k)
            lines.append(f"| {i} | {r['lam']:.4g} | {r['rho']:.4g} | {ks} | {r['delta']:.4g} | "
                         f"{r['h2_sq_eF']:.4g} |")
        lines.append("")
    lines += ["## Figures", "",
              "Fig. 5: memberships; Figs. 6-11: time traces at 11 and 5 cm (solid closed "
              "loop, dashed open loop); Fig. 12: X(a) with the linear GH2 controllers; 12b: "
              "independent rules against a common Lyapunov matrix; 12c: the GA-tuned "
              "designs beside the paper's.", ""]
    lines += [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"
