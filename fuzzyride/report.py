"""A design report to send: one Markdown page and the same as HTML, with its figures.

``build_report(design, out)`` writes into ``out``: ``report.md``, ``report.html``,
``report.json`` (every number of the page) and the figures (PNG):

1. the design: its rules (abscissas, lambda, rho, gains with units), each rule's GH2 bounds
   (when the design has lam and rho) and the stability certificate's verdict;
2. its memberships;
3. X(a) beside paper-C2fs (the passive car is X = 1 by definition), with X(0,5), the
   largest X over 5-9 cm and a*;
4. time traces at 5 and 11 cm with the passive car's;
5. ride metrics on ISO 8608 classes A-D (20 m/s, 200 m, seed 1) beside the passive car;
6. robustness over payload: X(0,5), the largest X over 5 cm..passive a*, a* and stop
   contacts at 11 cm for Mb = 250, 290 and 350 kg (nominal gains);
7. the commands that give every number.

The page is made of blocks (headings, paragraphs, tables, figures, code), rendered once as
Markdown and once as HTML (escaped, figures linked by relative paths), so both say the
same. ``quick`` uses coarse grids and short roads (a smoke report, for tests).
"""

from __future__ import annotations

import datetime
import html
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from fuzzyride import __version__
from fuzzyride.cosim.master import DEFAULT_STEP
from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.cosim.scenarios import (
    DEFAULT_AMPLITUDES,
    BumpRunner,
    PassiveResults,
    parse_amplitudes,
    sweep,
)
from fuzzyride.cosim.stepping import describe_step
from fuzzyride.files import atomic_write
from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.fmus.interface import GAIN_UNITS
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.plots import plot_bump, plot_memberships, plot_sweeps
from fuzzyride.synthesis.design import Design, resolve_design, synthesize_rule_gains
from fuzzyride.synthesis.stability import common_lyapunov
from fuzzyride.tuning.robust import RobustSettings, measure_variant

REFERENCE = "paper-C2fs"
CLASSES = ("A", "B", "C", "D")
PAYLOADS = (250.0, 290.0, 350.0)


@dataclass(frozen=True)
class Block:
    """One piece of the page: kind 'h1'/'h2'/'p'/'table'/'img'/'code' and its content
    (text; rows with a header first; (file, caption))."""

    kind: str
    content: object


def _fmt(x, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    return f"{x:.{digits}g}"


def render_markdown(blocks: list[Block]) -> str:
    out = []
    for b in blocks:
        if b.kind in ("h1", "h2"):
            out.append(("# " if b.kind == "h1" else "## ") + str(b.content))
        elif b.kind == "p":
            out.append(str(b.content))
        elif b.kind == "table":
            rows = [[c.replace("|", "\\|") for c in r] for r in b.content]
            out.append("| " + " | ".join(rows[0]) + " |")
            out.append("|" + "---|" * len(rows[0]))
            out += ["| " + " | ".join(r) + " |" for r in rows[1:]]
        elif b.kind == "img":
            file, caption = b.content
            out.append(f"![{caption}]({file})")
        elif b.kind == "code":
            out.append("```\n" + str(b.content) + "\n```")
        out.append("")
    return "\n".join(out)


def render_html(blocks: list[Block], title: str) -> str:
    e = html.escape
    body = []
    for b in blocks:
        if b.kind in ("h1", "h2"):
            body.append(f"<{b.kind}>{e(str(b.content))}</{b.kind}>")
        elif b.kind == "p":
            body.append(f"<p>{e(str(b.content))}</p>")
        elif b.kind == "table":
            rows = b.content
            head = "".join(f"<th>{e(c)}</th>" for c in rows[0])
            cells = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>"
                            for r in rows[1:])
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{cells}</tbody></table>")
        elif b.kind == "img":
            file, caption = b.content
            body.append(f'<figure><img src="{e(file)}" alt="{e(caption)}">'
                        f"<figcaption>{e(caption)}</figcaption></figure>")
        elif b.kind == "code":
            body.append(f"<pre><code>{e(str(b.content))}</code></pre>")
    style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}"
             "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
             "padding:2px 6px;text-align:right}th{background:#eee}img{max-width:100%}"
             "pre{background:#f5f5f5;padding:0.5em;overflow-x:auto}")
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{e(title)}</title><style>{style}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")


def build_report(design_ref: str | Path | Design, out: str | Path, *,
                 fmus: FMUPaths | None = None, step: float = DEFAULT_STEP,
                 quick: bool = False,
                 progress: Callable[[str], None] | None = None) -> Path:
    """Write the report of a design into the folder ``out`` (module docstring); returns
    the path of report.md."""
    say = progress or (lambda _msg: None)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fmus = fmus or ensure_fmus()
    design = resolve_design(design_ref)
    ref = str(design_ref)
    amplitudes = "0.02:0.12:0.02" if quick else DEFAULT_AMPLITUDES
    classes, length = (("C",), 40.0) if quick else (CLASSES, 200.0)
    payloads = (250.0, 350.0) if quick else PAYLOADS
    data: dict = {"design": design.to_dict(), "fuzzyride": __version__, "step": step,
                  "quick": quick}
    blocks = [Block("h1", f"Design report: {design.name}"),
              Block("p", f"fuzzyride {__version__}, "
                    f"{datetime.date.today().isoformat()}; communication step "
                    f"{describe_step(step)}."
                    + (" Quick report: coarse grids, a short road." if quick else ""))]
    if design.description:
        blocks.append(Block("p", design.description))

    # 1. rules, gains, bounds, certificate
    say("rules")
    blocks.append(Block("h2", "Rules and gains"))
    rows = [["rule", "c [cm]", "d [cm]", "λ", "ρ",
             *(f"K{j + 1} [{u}]" for j, u in enumerate(GAIN_UNITS))]]
    for i, k in enumerate(design.gains, start=1):
        c = _fmt(100 * design.c[i - 1]) if i <= len(design.c) else "–"
        d = _fmt(100 * design.d[i - 1]) if i <= len(design.d) else "–"
        rows.append([str(i), c, d, _fmt(design.lam[i - 1]) if design.lam else "–",
                     _fmt(design.rho[i - 1]) if design.rho else "–",
                     *(_fmt(x, 6) for x in k)])
    blocks.append(Block("table", rows))
    blocks.append(Block("p", "c[i], d[i]: where the transition from rule i to rule i + 1 "
                        "starts and ends (suspension travel amplitude h)."))
    stab = common_lyapunov([list(k) for k in design.gains])
    data["quadratically_stable"] = bool(stab.quadratically_stable)
    if design.lam is not None and design.rho is not None:
        bounds = [r.bounds() for r in synthesize_rule_gains(design)]
        data["bounds"] = bounds
        rows = [["rule", "δ (GH2 bound)", "‖T_e1‖²", "‖T_e2‖²", "‖T_eF‖² (≤ ρ)",
                 "largest Re λ [1/s]"]]
        rows += [[str(i), _fmt(b["delta"]), _fmt(b["h2_sq_e1"]), _fmt(b["h2_sq_e2"]),
                  _fmt(b["h2_sq_eF"]), _fmt(b["max_real_eigenvalue"])]
                 for i, b in enumerate(bounds, start=1)]
        blocks.append(Block("table", rows))
    blocks.append(Block("p", "Blend quadratically stable (one Lyapunov matrix for every "
                        "rule's closed loop): "
                        + ("yes" if stab.quadratically_stable else
                           "no (the test is sufficient, not necessary: this proves "
                           "nothing either way)") + "."))

    # 2. memberships
    z1_max = PlantParameters().z1_max
    plot_memberships([design], out / "memberships.png", z1_max)
    blocks += [Block("h2", "Memberships"), Block("img", ("memberships.png", "memberships"))]

    # 3. X(a) beside paper-C2fs
    say("X(a)")
    grid = parse_amplitudes(amplitudes)
    passive = PassiveResults(fmus=fmus, step=step)  # the open loop of both sweeps, once
    mine = sweep(design, grid, fmus=fmus, step=step, open_loop=passive)
    sweeps = [mine]
    if design.name != REFERENCE:
        sweeps.append(sweep(REFERENCE, grid, fmus=fmus, step=step, open_loop=passive))
    plot_sweeps(sweeps, out / "x_of_a.png", title="X(a): closed / open loop (passive = 1)")
    data["sweeps"] = {s.design: {"X_0_5": s.X_0_5, "X_max_mid": s.X_max_mid,
                                 "a_star": s.a_star, "step_too_coarse_at": list(s.coarse)}
                      for s in sweeps}
    rows = [["design", "X(0,5)", "max X, 5-9 cm", "a* [cm]"]]
    rows += [[s.design, _fmt(s.X_0_5), _fmt(s.X_max_mid), _fmt(100 * s.a_star)]
             for s in sweeps]
    blocks += [Block("h2", "Bumps: X(a)"), Block("table", rows),
               Block("img", ("x_of_a.png", "X(a)"))]
    if mine.coarse:
        blocks.append(Block("p", f"Not step-converged at {len(mine.coarse)} amplitudes "
                            "(the force command jumps by more than 0.5 F1 in one step): "
                            "run with a smaller step for those."))

    # 4. time traces
    say("traces")
    blocks.append(Block("h2", "Time traces"))
    with BumpRunner(design, fmus=fmus, step=step) as closed, \
            BumpRunner(None, fmus=fmus, step=step) as passive:
        for a in (0.05, 0.11):
            name = f"bump_{round(100 * a)}cm.png"
            plot_bump(closed.trace(a), passive.trace(a), out / name, z1_max=z1_max,
                      title=f"{design.name}, bump a = {100 * a:g} cm")
            blocks.append(Block("img", (name, f"{100 * a:g} cm bump")))

    # 5. ride
    say("ride")
    rows = [["road", "design", "a_w [m/s²]", "RMS tire load ratio", "lift-off [%]",
             "max travel [cm]", "stop contacts"]]
    data["ride"] = []
    for cls in classes:
        road = road_from_spec(f"iso8608:{cls}", speed=20.0, length=length, seed=1,
                              step=step)
        for d in (None, design):
            m = ride(d, road, fmus=fmus, step=step, spectra=False)
            data["ride"].append(m.as_dict())
            rows.append([f"ISO 8608 {cls}", m.design, _fmt(m.aw_body_acc),
                         _fmt(m.rms_tire_load_ratio), _fmt(100 * m.lift_off_fraction, 3),
                         _fmt(100 * m.max_travel), str(m.stop_contacts)])
    blocks += [Block("h2", f"Random roads (20 m/s, {length:g} m, seed 1, linear tire)"),
               Block("table", rows)]

    # 6. payload
    say("payload")
    rows = [["Mb [kg]", "X(0,5)", "max X, 5 cm..passive a*", "a* [cm]", "passive a* [cm]",
             "stop contacts at 11 cm"]]
    settings = RobustSettings(design=ref, vary={"Mb": (payloads[0], payloads[-1])},
                              grid=len(payloads), step=step, amplitudes=amplitudes)
    data["payload"] = []
    for mb in payloads:
        s = measure_variant(settings, fmus, {"Mb": mb})
        data["payload"].append(s)
        rows.append([_fmt(mb), _fmt(s["X_0_5"]), _fmt(s["X_max_mid"]),
                     _fmt(100 * s["a_star"]), _fmt(100 * s["passive_a_star"]),
                     str(s["stop_contacts_11cm"])])
    blocks += [Block("h2", "Payload (nominal gains)"), Block("table", rows)]

    # 7. commands
    q = f" --amplitudes {amplitudes}" if quick else ""
    blocks += [Block("h2", "Commands that give these numbers"), Block("code", "\n".join([
        f"fuzzyride synthesize {ref}",
        f"fuzzyride sweep --design {ref}{q} --json",
        f"fuzzyride sweep --design {REFERENCE}{q} --json",
        f"fuzzyride simulate --design {ref} --amplitude 0.05 --plot bump_5cm.png",
        f"fuzzyride simulate --design {ref} --amplitude 0.11 --plot bump_11cm.png",
        *(f"fuzzyride ride --design {ref} --road iso8608:{c} --speed 20 --length {length:g}"
          " --seed 1" for c in classes),
        f"fuzzyride robust --design {ref} --vary Mb={payloads[0]:g}:{payloads[-1]:g} "
        f"--grid {len(payloads)}{q} --out payload/",
        f"fuzzyride report {ref}" + (" --quick" if quick else "") + f" --out {out.name}",
    ]))]
    atomic_write(out / "report.json", json.dumps(data, indent=1) + "\n")
    atomic_write(out / "report.html", render_html(blocks, f"Design report: {design.name}"))
    return atomic_write(out / "report.md", render_markdown(blocks))
