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

Sections 3-6 are one code for both vehicles (``_vehicle_sections``). With ``vehicle`` (the
full car, VehicleParameters) they run again on the car, after a heading, before the
commands: the car's X(0,5) (the worst corner's, and per corner) and a* for the axle, left
and diagonal bumps (over CAR_AMPLITUDES; the X(a) figure of the worst corner), its 5 and
11 cm axle and diagonal bump runs as figures (heave, pitch, roll, the seat and the four
travels), its rides on the quarter car's ISO 8608 classes beside the passive car's (a_w
at the seat, a_v, the worst corner's RMS tire load ratio and max travel), and its payload
(the body's mass as the quarter car's payloads: X(0,5), max X, a*, the passive a*, stop
contacts at 11 cm). Without it the page is the quarter car's alone.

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
from fuzzyride.cosim.scenarios import (
    DEFAULT_AMPLITUDES,
    BumpRunner,
    PassiveResults,
    parse_amplitudes,
    sweep,
)
from fuzzyride.cosim.stepping import describe_step
from fuzzyride.cosim.tracks import road_for
from fuzzyride.cosim.vehicles import DEFAULT_SPEED, Vehicle, body_changes
from fuzzyride.files import atomic_write
from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.fmus.interface import GAIN_UNITS
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.fmus.vehicle import CORNERS, VehicleParameters
from fuzzyride.plots import plot_bump, plot_car, plot_memberships, plot_sweeps
from fuzzyride.synthesis.design import Design, resolve_design, synthesize_rule_gains
from fuzzyride.synthesis.stability import common_lyapunov
from fuzzyride.tuning.robust import RobustSettings, measure_variant

REFERENCE = "paper-C2fs"
CLASSES = ("A", "B", "C", "D")
PAYLOADS = (250.0, 290.0, 350.0)
#: The car section's bump patterns and amplitude grids (full report, --quick) [m].
CAR_PATTERNS = ("axle", "left", "diagonal")
CAR_AMPLITUDES = "0.01:0.12:0.01"
CAR_AMPLITUDES_QUICK = "0.03:0.12:0.03"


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
                 progress: Callable[[str], None] | None = None,
                 vehicle: VehicleParameters | None = None,
                 rear_design: str | Path | Design | None = None) -> Path:
    """Write the report of a design into the folder ``out`` (module docstring); returns
    the path of report.md. ``vehicle``: the car section too, ``rear_design`` on the car's
    rear axle (default the design on all four corners)."""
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

    rep = _Run(design=design, ref=ref, out=out, fmus=fmus, step=step, quick=quick,
               say=say, blocks=blocks, rear_ref=None if rear_design is None
               else str(rear_design), classes=classes, length=length, payloads=payloads)
    commands = _vehicle_sections(rep, Vehicle.quarter(), None, data, amplitudes)
    car_commands: list[str] = []
    if vehicle is not None:
        car_commands = _car_section(rep, data, vehicle, rear_design)

    # 7. commands
    blocks += [Block("h2", "Commands that give these numbers"), Block("code", "\n".join([
        f"fuzzyride synthesize {ref}",
        *commands,
        *car_commands,
        f"fuzzyride report {ref}" + (" --quick" if quick else "")
        + (" --vehicle full" if vehicle is not None else "") + f" --out {out.name}",
    ]))]
    atomic_write(out / "report.json", json.dumps(data, indent=1) + "\n")
    atomic_write(out / "report.html", render_html(blocks, f"Design report: {design.name}"))
    return atomic_write(out / "report.md", render_markdown(blocks))


@dataclass
class _Run:
    """What every section of one report shares."""

    design: Design
    ref: str
    out: Path
    fmus: FMUPaths
    step: object
    quick: bool
    say: Callable[[str], None]
    blocks: list
    #: the car's rear design as given (a name or a file), for the commands
    rear_ref: str | None
    classes: tuple[str, ...]
    length: float
    payloads: tuple[float, ...]


def _car_section(rep: _Run, data: dict, vehicle: VehicleParameters, rear_design
                 ) -> list[str]:
    """The car's heading and the vehicle sections on the car (module docstring), its
    numbers in ``data["car"]``; returns the commands that give them."""
    design = rep.design
    rear = resolve_design(rear_design) if rear_design is not None else None
    rear_name = rear.name if rear is not None else design.name
    amplitudes = CAR_AMPLITUDES_QUICK if rep.quick else CAR_AMPLITUDES
    car: dict = {"vehicle": {**vehicle.as_dict(), "corner": vehicle.corner.as_dict()},
                 "rear_design": rear_name, "speed": DEFAULT_SPEED, "amplitudes": amplitudes,
                 "sweeps": {}}
    data["car"] = car
    rep.blocks += [
        Block("h2", "The full car"),
        Block("p", f"{_on(design, rear)} on all four corners of the car (docs/vehicle.md: "
              f"{vehicle.mass:g} kg, a = {vehicle.a:g} m, b = {vehicle.b:g} m) at "
              f"{DEFAULT_SPEED:g} m/s. X of a corner is its peak body acceleration "
              "over the passive car's same corner on the same bump; a* is the "
              "largest bump no corner hits its stop on.")]
    return _vehicle_sections(rep, Vehicle.car(vehicle, vehicle.corner, DEFAULT_SPEED), rear,
                             car, amplitudes)


def _on(design: Design, rear: Design | None) -> str:
    """The design(s) a car runs: "D", or "D front, R rear"."""
    rear_name = rear.name if rear is not None else design.name
    return design.name + (f" front, {rear_name} rear" if rear_name != design.name else "")


def _vehicle_sections(rep: _Run, vehicle: Vehicle, rear: Design | None, data: dict,
                      amplitudes: str) -> list[str]:
    """The sections every vehicle has, in order: bumps (X(a), a*), time traces, rides,
    payload; their numbers into ``data``. Returns the commands that give them."""
    return [*_bumps(rep, vehicle, rear, data, amplitudes), *_traces(rep, vehicle, rear),
            *_rides(rep, vehicle, rear, data), *_payload(rep, vehicle, data, amplitudes)]


def _flags(rep: _Run, vehicle: Vehicle, rear: Design | None) -> str:
    """The command-line flags of ``vehicle`` (the car's, its body's changes, the rear)."""
    if not vehicle.is_car:
        return ""
    return " --vehicle full" + "".join(
        f" --vehicle-param {k}={x:g}" for k, x in body_changes(vehicle.body).items()) + (
        f" --rear-design {rep.rear_ref}" if rear is not None else "")


def _bumps(rep: _Run, vehicle: Vehicle, rear, data: dict, amplitudes: str) -> list[str]:
    """X(a), X(0,5) and a*: the quarter car's beside paper-C2fs (one figure), the car's
    per bump pattern (per corner and the worst)."""
    rep.say("car bumps" if vehicle.is_car else "X(a)")
    grid = parse_amplitudes(amplitudes)
    v, ref = _flags(rep, vehicle, rear), rep.ref
    if vehicle.is_car:
        rows = [["bump", "X(0,5) worst", *(f"X(0,5) {k}" for k in CORNERS), "a* [cm]"]]
        sweeps = []
        for pattern in CAR_PATTERNS:
            s = sweep(rep.design, grid, vehicle=vehicle, rear_design=rear, pattern=pattern,
                      fmus=rep.fmus, step=rep.step)
            sweeps.append(s)
            data["sweeps"][pattern] = s.to_dict()
            a_star = _fmt(100 * s.a_star) + ("" if s.a_star_found else " (lower bound)")
            rows.append([pattern, _fmt(s.X_0_5), *(_fmt(s.X_0_5_of(k)) for k in CORNERS),
                         a_star])
        plot_sweeps(sweeps, rep.out / "car_x_of_a.png",
                    title="The car: X(a) of the worst corner per bump pattern (passive = 1)")
        rep.blocks += [Block("p", f"Bumps over {amplitudes} m:"), Block("table", rows),
                       Block("img", ("car_x_of_a.png", "the car's X(a)"))]
        return [f"fuzzyride sweep{v} --design {ref} --amplitudes {amplitudes} "
                f"--bump-pattern {p} --json" for p in CAR_PATTERNS]
    passive = PassiveResults(fmus=rep.fmus, step=rep.step)  # the open loop of both sweeps
    mine = sweep(rep.design, grid, fmus=rep.fmus, step=rep.step, open_loop=passive)
    sweeps = [mine]
    if rep.design.name != REFERENCE:
        sweeps.append(sweep(REFERENCE, grid, fmus=rep.fmus, step=rep.step,
                            open_loop=passive))
    plot_sweeps(sweeps, rep.out / "x_of_a.png",
                title="X(a): closed / open loop (passive = 1)")
    data["sweeps"] = {s.design: {"X_0_5": s.X_0_5, "X_max_mid": s.X_max_mid,
                                 "a_star": s.a_star, "step_too_coarse_at": list(s.coarse)}
                      for s in sweeps}
    rows = [["design", "X(0,5)", "max X, 5-9 cm", "a* [cm]"]]
    rows += [[s.design, _fmt(s.X_0_5), _fmt(s.X_max_mid), _fmt(100 * s.a_star)]
             for s in sweeps]
    rep.blocks += [Block("h2", "Bumps: X(a)"), Block("table", rows),
                   Block("img", ("x_of_a.png", "X(a)"))]
    if mine.coarse:
        rep.blocks.append(Block("p", f"Not step-converged at {len(mine.coarse)} amplitudes "
                                "(the force command jumps by more than 0.5 F1 in one step): "
                                "run with a smaller step for those."))
    q = f" --amplitudes {amplitudes}" if rep.quick else ""
    return [f"fuzzyride sweep --design {ref}{q} --json",
            f"fuzzyride sweep --design {REFERENCE}{q} --json"]


def _traces(rep: _Run, vehicle: Vehicle, rear) -> list[str]:
    """The 5 and 11 cm bumps against the passive suspension's (the car's: its axle and
    diagonal bumps: heave, pitch, roll, the seat, the four travels)."""
    car = vehicle.is_car
    rep.say("car traces" if car else "traces")
    if not car:
        rep.blocks.append(Block("h2", "Time traces"))
    design, z1_max = rep.design, vehicle.corner.z1_max
    patterns = ("axle", "diagonal") if car else (None,)
    plot = plot_car if car else plot_bump
    opts = dict(vehicle=vehicle, fmus=rep.fmus, step=rep.step)
    commands = []
    with BumpRunner(design, rear_design=rear, **opts) as closed, \
            BumpRunner(None, **opts) as passive:
        for pattern in patterns:
            for a in (0.05, 0.11):
                cm = f"{100 * a:g} cm"
                if car:
                    name = f"car_{pattern}_{round(100 * a)}cm.png"
                    title = (f"{_on(design, rear)} on the car, {pattern} bump a = {cm} at "
                             f"{vehicle.speed:g} m/s")
                    caption = f"the car, {cm} {pattern} bump"
                else:
                    name = f"bump_{round(100 * a)}cm.png"
                    title, caption = f"{design.name}, bump a = {cm}", f"{cm} bump"
                plot(closed.trace(a, pattern), passive.trace(a, pattern), rep.out / name,
                     title=title, z1_max=z1_max)
                rep.blocks.append(Block("img", (name, caption)))
                commands.append(f"fuzzyride simulate{_flags(rep, vehicle, rear)} --design "
                                f"{rep.ref} --amplitude {a:g}"
                                + (f" --bump-pattern {pattern}" if car else "")
                                + f" --plot {name}")
    return commands


def _rides(rep: _Run, vehicle: Vehicle, rear, data: dict) -> list[str]:
    """The design and the passive suspension on ISO 8608 roads at 20 m/s, seed 1 (the
    car's on two tracks: the seat's comfort, the worst corners' road holding)."""
    car = vehicle.is_car
    rep.say("car ride" if car else "ride")
    if car:
        rows = [["road", "design", "a_w seat [m/s²]", "a_v total [m/s²]",
                 "worst RMS tire load ratio", "worst max travel [cm]", "stop contacts"]]
    else:
        rows = [["road", "design", "a_w [m/s²]", "RMS tire load ratio", "lift-off [%]",
                 "max travel [cm]", "stop contacts"]]
    data["ride"] = []
    for cls in rep.classes:
        road = road_for(vehicle, f"iso8608:{cls}", speed=DEFAULT_SPEED, length=rep.length,
                        seed=1, step=rep.step)
        for d in (None, rep.design):
            m = ride(d, road, vehicle=vehicle, rear_design=rear if d is not None else None,
                     fmus=rep.fmus, step=rep.step, spectra=False)
            data["ride"].append(m.as_dict())
            rows.append([f"ISO 8608 {cls}", *_ride_cells(m, vehicle, d, rear)])
    if car:
        rep.blocks += [Block("p", f"Random roads on two tracks, {DEFAULT_SPEED:g} m/s, "
                             f"{rep.length:g} m, seed 1, linear tire:"), Block("table", rows)]
    else:
        rep.blocks += [Block("h2", f"Random roads (20 m/s, {rep.length:g} m, seed 1, linear "
                             "tire)"), Block("table", rows)]
    return [f"fuzzyride ride{_flags(rep, vehicle, rear)} --design {rep.ref} --road "
            f"iso8608:{c} --speed {DEFAULT_SPEED:g} --length {rep.length:g} --seed 1"
            for c in rep.classes]


def _ride_cells(m, vehicle: Vehicle, d, rear) -> list[str]:
    """A ride's table cells after the road: the quarter car's a_w and road holding, the
    car's seat and the worst corners (with the corner)."""
    if not vehicle.is_car:
        return [m.design, _fmt(m.aw_body_acc), _fmt(m.rms_tire_load_ratio),
                _fmt(100 * m.lift_off_fraction, 3), _fmt(100 * m.max_travel),
                str(m.stop_contacts)]
    tire, ratio = m.worst("rms_tire_load_ratio")
    travel, z1 = m.worst("max_travel")
    return [m.design if d is None else _on(d, rear), _fmt(m.aw_seat), _fmt(m.av_total),
            f"{_fmt(ratio)} ({tire})", f"{_fmt(100 * z1)} ({travel})", str(m.stop_contacts)]


def _payload(rep: _Run, vehicle: Vehicle, data: dict, amplitudes: str) -> list[str]:
    """X(0,5), max X, a*, the passive a* and the stop contacts at 11 cm over the payload
    (nominal gains): the quarter car's Mb, the car's body mass at four times a corner's
    share (robust's measure_variant, the same numbers as its command)."""
    car = vehicle.is_car
    rep.say("car payload" if car else "payload")
    data["payload"] = []
    rows = [[*(("a corner's share [kg]", "mass [kg]") if car else ("Mb [kg]",)),
             "X(0,5) worst" if car else "X(0,5)",
             "max X, 5 cm..passive a*", "a* [cm]", "passive a* [cm]",
             "stop contacts at 11 cm"]]
    if car:
        name = "mass"
        values = [vehicle.body.mass * mb / PlantParameters().Mb for mb in rep.payloads]
        extra = dict(vehicle="full", speed=vehicle.speed, body=body_changes(vehicle.body))
    else:
        name, values, extra = "Mb", list(rep.payloads), {}
    settings = RobustSettings(design=rep.ref, vary={name: (min(values), max(values))},
                              grid=len(values), step=rep.step, amplitudes=amplitudes,
                              **extra)
    for mb, value in zip(rep.payloads, values, strict=True):
        s = measure_variant(settings, rep.fmus, {name: value})
        data["payload"].append(s)
        rows.append([*((_fmt(mb), _fmt(value)) if car else (_fmt(mb),)), _fmt(s["X_0_5"]),
                     _fmt(s["X_max_mid"]), _fmt(100 * s["a_star"]),
                     _fmt(100 * s["passive_a_star"]), str(s["stop_contacts_11cm"])])
    if car:
        rep.blocks += [Block("p", "Payload on the axle bump: the body's mass as the quarter "
                             "car's payloads, four times a corner's share at 4 x 290 kg (the "
                             "inertias as the car's; nominal gains):"), Block("table", rows)]
        grid, out = f" --amplitudes {amplitudes}", "car-payload"
    else:
        rep.blocks += [Block("h2", "Payload (nominal gains)"), Block("table", rows)]
        grid, out = (f" --amplitudes {amplitudes}" if rep.quick else ""), "payload"
    return robust_commands(f"fuzzyride robust{_flags(rep, vehicle, None)} --design "
                           f"{rep.ref}", name, values, grid, out)


def robust_commands(head: str, name: str, values, tail: str, out: str) -> list[str]:
    """The ``robust`` commands (``head`` and ``tail`` around the --vary) that give the
    rows of ``name`` at ``values``: one grid study when the values are a --grid of their
    range (robust's linspace), else one study of one point per value (250, 290, 350 kg
    is no grid: a grid of 3 gives 300 kg)."""
    import numpy as np

    lo, hi, n = min(values), max(values), len(values)
    if np.allclose(values, np.linspace(lo, hi, n), rtol=0.0,
                   atol=1e-9 * max(abs(v) for v in values)):
        return [f"{head} --vary {name}={lo:g}:{hi:g} --grid {n}{tail} --out {out}/"]
    return [f"{head} --vary {name}={v:g}:{v:g} --grid 1{tail} --out {out}-{v:g}/"
            for v in values]
