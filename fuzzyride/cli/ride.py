"""``ride``, ``compare`` and ``bode``: designs on random roads (comfort, road holding),
several designs side by side, and the frequency view of their linear loops."""

from __future__ import annotations

import io
import json
from pathlib import Path

from fuzzyride.fmus.vehicle import BUMP_PATTERNS

from .options import (
    CLIError,
    add_controller_choice,
    add_csv_options,
    add_plant_option,
    add_quarter_only,
    add_run_options,
    add_vehicle_options,
    amplitude,
    check_csv,
    design_of,
    fmus_of,
    int_at_least,
    output_file,
    positive,
    progress_bar,
    road_settings,
    vehicle_model,
)

#: The metrics' rows of the text output and the Markdown table: key, header, scale, format.
TABLE = (("aw_body_acc", "a_w [m/s²]", 1.0, ".3f"),
         ("rms_body_acc", "RMS acc [m/s²]", 1.0, ".3f"),
         ("vdv", "VDV [m/s^1.75]", 1.0, ".3f"),
         ("crest_factor", "crest", 1.0, ".2f"),
         ("rms_tire_load_ratio", "RMS tire load ratio", 1.0, ".3f"),
         ("max_tire_load_ratio", "max tire load ratio", 1.0, ".3f"),
         ("lift_off_fraction", "lift-off [%]", 100.0, ".2f"),
         ("rms_travel", "RMS travel [cm]", 100.0, ".2f"),
         ("max_travel", "max travel [cm]", 100.0, ".2f"),
         ("stop_contacts", "stop contacts", 1.0, "d"),
         ("rms_force", "RMS force [N]", 1.0, ".0f"))


def _road(args, spec: str, vehicle=None):
    """The road of ``spec`` for ``vehicle`` (the quarter car's one track, the car's two)."""
    from fuzzyride.cosim.tracks import road_for

    return road_for(vehicle, spec, speed=args.speed, length=args.length, step=args.step,
                    seed=args.seed, lead_in=args.lead_in)


def _lift_off(args) -> dict:
    """More plant start values of a ride: the lift-off tire (every corner's on the car)."""
    return {"tire_lift_off": True} if args.lift_off else {}


def _cell(row: dict, key: str, scale: float, fmt: str) -> str:
    v = row[key]
    return format(int(v) if fmt == "d" else scale * v, fmt)


def markdown_table(rows: list[dict]) -> str:
    """The metrics of several rides as a Markdown table (one row per ride)."""
    head = ["design", "road", *(h for _, h, _, _ in TABLE)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        road = r["road"]["spec"] + (f" @ {road_speed} m/s" if (road_speed := r["road"]["speed"])
                                    else "")
        cells = [r["design"], road, *(_cell(r, k, s, f) for k, _, s, f in TABLE)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def cmd_ride(args) -> int:
    """``ride``: a design (or the passive suspension) on the quarter car or the car over
    a road (the car's: two tracks, fuzzyride/cosim/tracks.py)."""
    from fuzzyride.cosim.ride import ride
    from fuzzyride.files import atomic_open
    from fuzzyride.synthesis.design import resolve_design

    road_settings(args, ROAD_DEFAULTS, road=True)
    check_csv(args)
    vehicle = vehicle_model(args)
    road = _road(args, args.road, vehicle)  # a bad or too large road refused before work
    design = design_of(args)
    rear = resolve_design(args.rear_design) if getattr(args, "rear_design", None) else None
    if rear is not None and design is None:
        raise CLIError("--rear-design needs --design on the front axle")
    kwargs = dict(vehicle=vehicle, rear_design=rear, fmus=fmus_of(args, car=vehicle.is_car),
                  step=args.step, plant=_lift_off(args))
    record = None
    if args.csv:
        with atomic_open(args.csv) as f:
            result = ride(design, road, csv=f, csv_interval=args.csv_interval, **kwargs)
    elif args.plot and vehicle.is_car:  # the streamed record, one row a ms, for the figure
        record = io.StringIO()
        result = ride(design, road, csv=record, csv_interval=PLOT_INTERVAL, **kwargs)
    else:
        result = ride(design, road, **kwargs)
    if args.plot:
        _plot_ride(args, result, road, vehicle, design, kwargs,
                   record.getvalue() if record is not None else None)
    data = result.as_dict()
    if _printed_json(args, data):
        return 0
    if vehicle.is_car:
        _print_car_ride(result, road, data)
        return 0
    print(f"design   {result.design}")
    print(f"road     {road.spec}{_speed(road)}, {_length(road)}measured "
          f"{result.measured_seconds:.2f} s after a {road.measure_from:g} s lead-in"
          + _seed(road))
    for key, head, scale, fmt in TABLE:
        print(f"  {head:24s} {_cell(data, key, scale, fmt)}")
    print(f"  {'cosim seconds':24s} {result.cosim_seconds:.2f}")
    return 0


def _plot_ride(args, result, road, vehicle, design, kwargs, record: str | None) -> None:
    """--plot: the quarter car's ride with the passive one's (its PSDs), the car's record
    (``record``, or the --csv file's)."""
    if vehicle.is_car:
        from fuzzyride.plots import plot_car_ride

        series = _read_series(record if record is not None else args.csv.read_text())
        rear_name = f" / {result.rear_design}" if result.rear_design != result.design else ""
        plot_car_ride(series, args.plot, measure_from=road.measure_from,
                      z1_max=vehicle.corner.z1_max,
                      title=f"{result.design}{rear_name} on the car, {road.spec}"
                      + _speed(road))
        return
    from fuzzyride.cosim.ride import ride
    from fuzzyride.plots import plot_ride

    passive = ride(None, road, **kwargs) if design is not None else None
    plot_ride(result, args.plot, passive=passive,
              title=f"{result.design} on {road.spec}" + _speed(road))


#: The car's text output per corner: key, header, scale, format (of TABLE's).
CAR_CORNER_TABLE = tuple(row for row in TABLE if row[0] in (
    "aw_body_acc", "rms_body_acc", "rms_tire_load_ratio", "lift_off_fraction", "rms_travel",
    "max_travel", "stop_contacts"))


def _print_car_ride(result, road, data: dict) -> None:
    print(f"design   {result.design} (rear {result.rear_design}), the car")
    print(f"road     {road.spec}{_speed(road)}, rear wheels {road.delay:.3f} s later, "
          f"measured {result.measured_seconds:.2f} s" + _seed(road))
    print("  " + " " * 24 + "".join(f"{k:>8s}" for k in result.corners))
    for key, head, scale, fmt in CAR_CORNER_TABLE:
        print(f"  {head:24s}" + "".join(f"{_cell(c, key, scale, fmt):>8s}"
                                        for c in result.corners.values()))
    for key, head in (("aw_seat", "a_w seat [m/s²]"), ("aw_pitch", "a_w pitch [rad/s²]"),
                      ("aw_roll", "a_w roll [rad/s²]"), ("av_total", "a_v total [m/s²]")):
        print(f"  {head:24s} {data[key]:.3f}")
    print(f"  {'cosim seconds':24s} {result.cosim_seconds:.2f}")


#: The interval of the record a car ride's figure is drawn from, without --csv [s].
PLOT_INTERVAL = 1e-3


def _read_series(text: str) -> dict:
    """The columns of a ride CSV (``name [unit]`` header) by name."""
    import numpy as np

    head, _, body = text.partition("\n")
    names = [h.split(" [")[0] for h in head.split(",")]
    data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
    return {name: data[:, i] for i, name in enumerate(names)}


def _printed_json(args, data: dict) -> bool:
    """With --json, print ``data`` as one JSON object (and say so)."""
    if args.json:
        print(json.dumps(data))
    return bool(args.json)


def _seed(road) -> str:
    return f", seed {road.seed}" if road.seed is not None else ""


def _speed(road) -> str:
    return f" at {road.speed:g} m/s" if road.speed else ""


def _length(road) -> str:
    return f"{road.length:g} m, " if road.length and road.spec.startswith("iso") else ""


def cmd_compare(args) -> int:
    """``compare``: designs side by side on the quarter car or the car: their sweeps
    (``--bumps``: X(0,5), a*; the car's per corner), the car's single bumps
    (``--amplitude``) and rides on each ``--road`` (the car's on two tracks), against the
    passive suspension (fuzzyride/cosim/compare.py)."""
    from fuzzyride.cosim.compare import bump_rows, ride_row
    from fuzzyride.cosim.master import ClosedLoop
    from fuzzyride.cosim.plants import plant_changes
    from fuzzyride.cosim.ride import ride
    from fuzzyride.cosim.scenarios import DEFAULT_AMPLITUDES, parse_amplitudes
    from fuzzyride.synthesis.design import resolve_design

    if not args.designs and not args.passive:
        raise CLIError("compare needs at least one design or --passive")
    if not args.road and not args.bumps:
        raise CLIError("compare needs --road SPEC (repeatable) or --bumps")
    if args.lift_off and not args.road:
        raise CLIError("--lift-off is for the rides: add --road SPEC")
    car = getattr(args, "vehicle", "quarter") == "full"
    road_settings(args, ROAD_DEFAULTS, road=bool(args.road),
                  used=("speed",) if car and args.bumps else ())
    vehicle = vehicle_model(args)
    if args.amplitude and not car:
        raise CLIError("--amplitude is for the car's bumps: add --vehicle full (the quarter "
                       "car's --bumps is the sweep)")
    for flag, used in (("--amplitude", args.amplitude), ("--bump-pattern", args.bump_pattern)):
        if used and not args.bumps:
            raise CLIError(f"{flag} is for the car's bumps: add --bumps")
    roads = [_road(args, spec, vehicle) for spec in args.road]  # refused before any work
    designs = ([None] if args.passive else []) + [resolve_design(d) for d in args.designs]
    rear = resolve_design(args.rear_design) if getattr(args, "rear_design", None) else None
    if rear is not None and not args.designs:
        raise CLIError("--rear-design needs a design on the front axle, not --passive alone")
    fmus = fmus_of(args, car=car)
    sweep_runs = len(parse_amplitudes(DEFAULT_AMPLITUDES)) * (1 + len(args.designs))
    total = ((sweep_runs if args.bumps else 0)
             + (len(args.amplitude) * (1 + len(args.designs)) if args.amplitude else 0)
             + len(roads) * len(designs))
    bar = progress_bar(total=total, unit="run", desc="compare", leave=False,
                       disable=args.json and not args.progress)
    out: dict = ({"vehicle": "full"} if car else {})
    out["designs"] = [d.name if d else "passive" for d in designs]
    if car:
        out.update(rear_design=rear.name if rear else None,
                   plant=plant_changes(vehicle.corner))
    sweeps, rides = [], []
    try:
        if args.bumps:
            out["bumps"], sweeps = _compare_bumps(args, designs, fmus, vehicle, rear,
                                                  lambda: bar.update(1))
        if args.amplitude:
            out["bump_runs"] = bump_rows(
                designs, args.amplitude, vehicle, args.bump_pattern or "axle",
                rear_design=rear, fmus=fmus, step=args.step,
                progress=lambda done, _total: bar.update(1))
        plant_fmu = vehicle.plant_fmu(fmus)
        with ClosedLoop(plant_fmu, wiring=vehicle.wiring) as passive_loop, \
                ClosedLoop(plant_fmu, fmus.controller, wiring=vehicle.wiring) as loop:
            for road in roads:
                per_road = []
                for d in designs:
                    per_road.append(ride(d, road, vehicle=vehicle,
                                         rear_design=rear if d is not None else None,
                                         step=args.step, plant=_lift_off(args),
                                         loop=loop if d is not None else passive_loop))
                    bar.update(1)
                rides.append(per_road)
    finally:
        bar.close()
    rows = [ride_row(r) for per_road in rides for r in per_road]
    if rows:
        out["rides"] = rows
    if car:
        out["markdown"] = car_markdown_tables(out.get("bump_runs", []), rows,
                                              out.get("bumps", []))
    elif rows:
        out["markdown"] = markdown_table(rows)
    if args.plot:
        _plot_compare(args.plot, vehicle, roads, rides, sweeps, out, rear)
    if args.json:
        print(json.dumps(out))
        return 0
    if "bumps" in out and not car:
        print("| design | X(0,5) | a* [cm] | X_max over 5-9 cm |\n|---|---|---|---|")
        for row in out["bumps"]:
            print(f"| {row['design']} | {row['X_0_5']:.3f} | {100 * row['a_star']:.2f} | "
                  f"{row['X_max_mid']:.3f} |")
        print()
    if "markdown" in out:
        print(out["markdown"])
    return 0


def _plot_compare(path, vehicle, roads, rides, sweeps, out: dict, rear) -> None:
    """--plot of compare: the car's bump and ride rows in one figure; the quarter car's
    rides per road (PSDs and bars; -1, -2 ... for several roads) and its sweeps."""
    if vehicle.is_car:
        from fuzzyride.plots import plot_car_compare

        plot_car_compare(out.get("bump_runs", []), out.get("rides", []), path,
                         title="the car" + (f", rear axle {rear.name}" if rear else ""))
        return
    from fuzzyride.plots import plot_compare

    base = Path(path)
    for i, (road, per_road) in enumerate(zip(roads, rides, strict=True)):
        one = base if len(roads) == 1 else base.with_name(f"{base.stem}-{i + 1}{base.suffix}")
        plot_compare(per_road, one, title=f"{road.spec}{_speed(road)}")
    if sweeps:
        from fuzzyride.plots import plot_sweeps

        plot_sweeps(sweeps, base if not roads else
                    base.with_name(f"{base.stem}-bumps{base.suffix}"),
                    title="X(a): peak body acc. closed / open loop")


#: The car's bump table: key, header, scale, format (of compare --vehicle full's rows).
CAR_BUMP_TABLE = (("peak_body_acc", "worst body acc. [m/s²]", 1.0, ".3f"),
                  ("peak_travel", "worst travel [cm]", 100.0, ".2f"),
                  ("peak_force", "worst force [N]", 1.0, ".0f"),
                  ("peak_seat_acc", "seat acc. [m/s²]", 1.0, ".3f"),
                  ("peak_pitch_acc", "pitch acc. [rad/s²]", 1.0, ".3f"),
                  ("peak_roll_acc", "roll acc. [rad/s²]", 1.0, ".3f"))
#: The car's ride table (the worst corner's tire load and travel).
CAR_RIDE_TABLE = (("aw_seat", "a_w seat [m/s²]", 1.0, ".3f"),
                  ("aw_pitch", "a_w pitch [rad/s²]", 1.0, ".3f"),
                  ("aw_roll", "a_w roll [rad/s²]", 1.0, ".3f"),
                  ("av_total", "a_v total [m/s²]", 1.0, ".3f"),
                  ("rms_tire_load_ratio", "worst RMS tire load ratio", 1.0, ".3f"),
                  ("max_travel", "worst max travel [cm]", 100.0, ".2f"),
                  ("stop_contacts", "stop contacts", 1.0, "d"))


def _num(value, fmt: str) -> str:
    return "–" if value is None or value != value else format(value, fmt)


def _car_name(row: dict) -> str:
    rear = row["rear_design"]
    return row["design"] + (f" / {rear}" if rear != row["design"] else "")


def car_markdown_tables(bumps: list[dict], rides: list[dict],
                        sweeps: list[dict] = ()) -> str:
    """The rows of ``compare --vehicle full`` as Markdown tables: the sweeps' (X(0,5) and
    a*), the single bumps', the rides'."""
    from fuzzyride.fmus.vehicle import CORNERS

    tables = []
    if sweeps:
        head = ["design", "bump", "X(0,5) worst", *(f"X(0,5) {k}" for k in CORNERS),
                "a* [cm]", "max X 5-9 cm"]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in sweeps:
            cells = [_car_name(r), f"{r['pattern']} @ {r['speed']:g} m/s",
                     _num(r["X_0_5"], ".3f"),
                     *(_num(r["X_0_5_corners"][k], ".3f") for k in CORNERS),
                     _num(100 * r["a_star"], ".2f") + ("" if r["a_star_found"] else " (>)"),
                     _num(r["X_max_mid"], ".2f")]
            lines.append("| " + " | ".join(cells) + " |")
        tables.append("\n".join(lines))
    if bumps:
        head = ["design", "bump", *(h for _, h, _, _ in CAR_BUMP_TABLE),
                *(f"X {k}" for k in CORNERS), "stop contacts"]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in bumps:
            x = [format(r["X"][k], ".3f") if r["X"][k] is not None else "–" for k in CORNERS]
            cells = [_car_name(r), f"{100 * r['amplitude']:g} cm {r['pattern']} @ "
                     f"{r['speed']:g} m/s",
                     *(_cell(r, k, s, f) + (f" ({r[k + '_corner']})" if k + "_corner" in r
                                            else "") for k, _, s, f in CAR_BUMP_TABLE),
                     *x, str(r["stop_contacts"])]
            lines.append("| " + " | ".join(cells) + " |")
        tables.append("\n".join(lines))
    if rides:
        head = ["design", "road", *(h for _, h, _, _ in CAR_RIDE_TABLE)]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in rides:
            road = r["road"]["spec"] + (f" @ {v:g} m/s" if (v := r["road"]["speed"]) else "")
            cells = [_car_name(r), road,
                     *(_cell(r, k, s, f) + (f" ({r[k + '_corner']})" if k + "_corner" in r
                                            else "") for k, _, s, f in CAR_RIDE_TABLE)]
            lines.append("| " + " | ".join(cells) + " |")
        tables.append("\n".join(lines))
    return "\n\n".join(tables)


def _compare_bumps(args, designs, fmus, vehicle, rear=None, tick=None
                   ) -> tuple[list[dict], list]:
    """``compare --bumps``: each design's sweep over the default grid against one passive
    ``vehicle`` (the car: ``rear`` on its rear axle, --bump-pattern; its rows add X(0,5)
    per corner); ``tick()`` after each run."""
    from fuzzyride.cosim.scenarios import (
        DEFAULT_AMPLITUDES,
        PassiveResults,
        parse_amplitudes,
        sweep,
    )
    grid = parse_amplitudes(DEFAULT_AMPLITUDES)
    pattern = (args.bump_pattern or "axle") if vehicle.is_car else None
    passive = PassiveResults(fmus=fmus, vehicle=vehicle, step=args.step,
                             pattern=pattern)  # one open loop for all
    rows, sweeps = [], []
    for d in designs:
        if d is None:
            continue  # X(a) of the passive car is 1 by definition
        s = sweep(d, grid, fmus=fmus, vehicle=vehicle, rear_design=rear, pattern=pattern,
                  step=args.step, open_loop=passive,
                  progress=(lambda *_: tick()) if tick else None)
        sweeps.append(s)
        row = {"design": d.name, "X_0_5": s.X_0_5, "a_star": s.a_star,
               "X_max_mid": s.X_max_mid}
        if vehicle.is_car:
            row.update(rear_design=s.rear_design, pattern=pattern, speed=s.speed,
                       X_0_5_corners={k: s.X_0_5_of(k) for k in s.X_corners},
                       a_star_found=s.a_star_found)
        rows.append(row)
    return rows, sweeps


def cmd_bode(args) -> int:
    from fuzzyride.synthesis.frequency import design_transmissibilities, transmissibility

    design = design_of(args)
    curves = design_transmissibilities(design) if design else [transmissibility()]
    if args.plot:
        from fuzzyride.plots import plot_transmissibility

        plot_transmissibility(curves, args.plot, title=(design.name if design else "passive")
                              + ": transmissibility from road displacement")
    rows = []
    for c in curves:
        i, j = int(c.body_acc.argmax()), int(c.tire_load.argmax())
        rows.append({"loop": c.label, "peak_body_acc": float(c.body_acc[i]),
                     "peak_body_acc_hz": float(c.freq[i]),
                     "peak_tire_load": float(c.tire_load[j]),
                     "peak_tire_load_hz": float(c.freq[j])})
    if args.json:
        print(json.dumps({"design": design.name if design else "passive", "loops": rows}))
        return 0
    print("loop                 peak |acc/r| [(m/s²)/m] at [Hz]   peak |tire/r| [N/m] at [Hz]")
    for r in rows:
        print(f"{r['loop']:20s} {r['peak_body_acc']:14.1f} {r['peak_body_acc_hz']:10.2f}"
              f" {r['peak_tire_load']:22.0f} {r['peak_tire_load_hz']:10.2f}")
    return 0


#: The random road's settings and their defaults (the parser gives None: road_settings).
ROAD_DEFAULTS = {"speed": 20.0, "length": 200.0, "seed": 1, "lead_in": 1.0}


def _add_road_options(p) -> None:
    p.add_argument("--speed", type=positive("speed"), default=None,
                   help="vehicle speed [m/s] (default 20)")
    p.add_argument("--length", type=positive("length"), default=None,
                   help="measured length of a random road [m] (default 200)")
    p.add_argument("--seed", type=int_at_least("seed", 0), default=None,
                   help="seed of a random road: the same seed, the same road (default 1)")
    p.add_argument("--lead-in", type=positive("lead-in"), default=None, metavar="S",
                   help="a random road is faded in over S seconds, not measured (default 1)")
    p.add_argument("--lift-off", action="store_true",
                   help="a tire that can leave the ground (default: the paper's linear tire)")
    add_run_options(p, stop_time=False)
    add_plant_option(p)


def add_commands(sub) -> None:
    """Register ``ride``, ``compare`` and ``bode``."""
    specs = ("iso8608:A-H, sine:A@HZ, sweep:A@HZ-HZ, bump:A, pothole:A or csv:FILE (m, Hz); "
             "with --vehicle full two tracks, @left/@right/@diagonal/@axle for one")
    p = sub.add_parser("ride", help="a design or the passive car on a road: comfort "
                       "(ISO 2631-1), road holding, travel")
    add_controller_choice(p)
    p.add_argument("--road", default="iso8608:C", metavar="SPEC",
                   help=f"the road: {specs} (default iso8608:C)")
    _add_road_options(p)
    add_csv_options(p, "write time, road, body_acc, z1, tire_force, tire_load and F to this "
                    "CSV file as the run goes")
    p.add_argument("--plot", type=output_file, help="write the road, body acc., tire load "
                   "and the body acc. PSD (with the passive car's) to this PNG; with "
                   "--vehicle full the roads, seat, pitch and roll acc., travels and tire "
                   "loads of the four corners")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_vehicle_options(p, bumps=False)
    p.set_defaults(execute=cmd_ride)

    p = sub.add_parser("compare", help="several designs on the same road(s) or bumps: a "
                       "Markdown table and plots")
    p.add_argument("designs", nargs="*", metavar="D", help="shipped design names or files")
    p.add_argument("--passive", action="store_true", help="the passive car too")
    p.add_argument("--road", action="append", default=[], metavar="SPEC",
                   help=f"a road ({specs}); repeat for several")
    p.add_argument("--bumps", action="store_true",
                   help="the bump sweep too: X(0,5), a*, the largest X over 5-9 cm, X(a) "
                   "plot; with --vehicle full the car's bump at each --amplitude instead")
    p.add_argument("--amplitude", type=amplitude, action="append", default=[], metavar="A",
                   help="--vehicle full --bumps: the bump's height [m] (default 0.05); "
                   "repeat for several")
    p.add_argument("--bump-pattern", choices=tuple(BUMP_PATTERNS), default=None,
                   help="--vehicle full --bumps: which wheels meet the bump (default axle; "
                   "simulate --help)")
    _add_road_options(p)
    add_vehicle_options(p, bumps=False)
    p.set_defaults(car_flags=("--rear-design", "--vehicle-param", "--bump-pattern"))
    p.add_argument("--plot", type=output_file, help="PSDs and bars of a road to this PNG "
                   "(FILE-N.png for several roads; X(a) to FILE-bumps.png, or FILE alone); "
                   "--vehicle full: bars of X per corner and of the rides' comfort and "
                   "tire load, one PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--progress", action="store_true", help="progress bar even with --json")
    p.set_defaults(execute=cmd_compare)

    p = sub.add_parser("bode", help="transmissibility from road displacement of the passive "
                       "car and of each rule's linear closed loop")
    add_controller_choice(p)
    p.add_argument("--plot", type=output_file, help="write the Bode magnitudes to this PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_quarter_only(
        p, (
            "bode is the frequency response of one corner's linear loop, the "
            "quarter car the GH2 synthesis designs on; the car has no linear "
            "model here (its corners on roads: ride --vehicle full)"))
    p.set_defaults(execute=cmd_bode)
