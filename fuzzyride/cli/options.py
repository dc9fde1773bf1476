"""Option types and option groups shared by the commands; exit codes."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fuzzyride.cosim.master import AUTO, DEFAULT_STEP, DEFAULT_STOP_TIME, FIXED_STEP
from fuzzyride.cosim.scenarios import check_amplitude
from fuzzyride.errors import CLIError
from fuzzyride.files import check_output_dir, check_output_file

EXIT_FAILED = 1
EXIT_BAD_INPUT = 2

__all__ = ["CLIError", "EXIT_BAD_INPUT", "EXIT_FAILED"]


def positive(kind: str):
    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} {text!r} is not a number") from None
        if not (x > 0 and x < float("inf")):
            raise argparse.ArgumentTypeError(f"{kind} {text!r} must be a finite number > 0")
        return x

    return parse


def amplitude(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"amplitude {text!r} is not a number") from None
    if not (x >= 0 and x < float("inf")):
        raise argparse.ArgumentTypeError(f"amplitude {text!r} must be a finite number >= 0 m")
    try:
        return check_amplitude(x)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def output_file(text: str) -> Path:
    """An output file, checked at parsing (before any work): not a folder, writable."""
    try:
        return check_output_file(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def output_dir(text: str) -> Path:
    """An output folder, checked at parsing (before any work): created, writable."""
    try:
        return check_output_dir(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def built_fmus(args):
    """The library's FMUs of ``--fmus`` (python or native) in ``--fmu-dir``, (re)built
    when missing or stale."""
    from fuzzyride.fmus.build import ensure_fmus

    return ensure_fmus(args.fmu_dir, kind=args.fmus)


def fmus_of(args, car: bool = False):
    """The FMUs of the run options: the built ones (of ``--fmus``) unless a file is
    given; each file checked before any work (FMUFileError, one line). On the car
    (``car``) the --plant-fmu file is the vehicle plant (the FMUPaths' ``vehicle``)."""
    from fuzzyride.cosim.fmu import load_fmu
    from fuzzyride.fmus.build import FMUPaths

    plant, ctrl = args.plant_fmu, args.controller_fmu
    for path in (plant, ctrl):
        if path is not None:
            load_fmu(path)  # FMUFileError (one line) for a missing or corrupt file
    built = built_fmus(args) if plant is None or ctrl is None else None
    ctrl = Path(ctrl) if ctrl is not None else built.controller
    if car:
        vehicle = Path(plant) if plant is not None else built.vehicle
        return FMUPaths(plant=built.plant if built else vehicle, controller=ctrl,
                        vehicle=vehicle)
    return FMUPaths(plant=Path(plant) if plant is not None else built.plant, controller=ctrl)


def design_of(args):
    """The design of --design, None for --passive."""
    if args.passive:
        return None
    from fuzzyride.synthesis.design import resolve_design

    return resolve_design(args.design)


def int_at_least(kind: str, low: int, high: int | None = None):
    def parse(text: str) -> int:
        try:
            x = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} {text!r} is not an integer") from None
        if x < low or (high is not None and x > high):
            span = f"from {low} to {high}" if high is not None else f">= {low}"
            raise argparse.ArgumentTypeError(f"{kind} {text!r} must be an integer {span}")
        return x

    return parse


def step_setting(text: str) -> float | str:
    """``--step``: ``auto`` (the master's step control) or a fixed step [s] > 0."""
    if text.strip().lower() == AUTO:
        return AUTO
    return positive("step")(text)


STEP_HELP = (f"communication step: {AUTO!r} (default: the master chooses each step for "
             f"accuracy; road runs use the fixed {FIXED_STEP:g} s) or a fixed step [s]")


def small_bumps(text: str) -> tuple[float, ...]:
    """Comma-separated amplitudes [m]; their range is checked by the tuning itself."""
    return tuple(amplitude(part.strip()) for part in text.split(","))


def add_controller_choice(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--passive", action="store_true",
                   help="the passive suspension, actuator removed (the paper's open loop)")
    g.add_argument("--design", metavar="D",
                   help="a design file (TOML/JSON) or the name of a shipped design")


def add_fmu_kind(p: argparse.ArgumentParser) -> None:
    """--fmus python|native (read by :func:`built_fmus`)."""
    from fuzzyride.fmus.layout import DEFAULT_FMU_KIND, FMU_KINDS

    p.add_argument("--fmus", choices=FMU_KINDS, default=DEFAULT_FMU_KIND,
                   help="which FMUs run: 'python' (default: pythonfmu's, the Python model "
                   "inside) or 'native' (the same models compiled from C: no Python in "
                   "the host, several times faster; docs/native.md)")


def add_fmu_options(p: argparse.ArgumentParser) -> None:
    """--fmu-dir, --fmus, --plant-fmu and --controller-fmu (read by :func:`fmus_of`)."""
    p.add_argument("--fmu-dir", type=output_dir, default=None,
                   help="folder of the FMUs, built there when missing or stale "
                   "(default $FUZZYRIDE_FMU_DIR or ~/.cache/fuzzyride/fmus; the native "
                   "ones in its native/)")
    add_fmu_kind(p)
    p.add_argument("--plant-fmu", type=Path, default=None,
                   help="use this plant FMU file instead of the built one (with --vehicle "
                   "full a VehiclePlant FMU)")
    p.add_argument("--controller-fmu", type=Path, default=None,
                   help="use this controller FMU file instead of the built one")


def add_run_options(p: argparse.ArgumentParser, stop_time: bool = True) -> None:
    p.add_argument("--step", type=step_setting, default=DEFAULT_STEP, help=STEP_HELP)
    if stop_time:
        p.add_argument("--stop-time", type=positive("stop time"), default=DEFAULT_STOP_TIME,
                       help=f"end of the simulation [s] (default {DEFAULT_STOP_TIME})")
    add_fmu_options(p)


def add_link_python(p: argparse.ArgumentParser) -> None:
    p.add_argument("--link-python", action="store_true",
                   help="link the FMUs with this Python so that hosts that are not Python "
                   "processes (fmusim, OMSimulator, ecos, ...) load them with no "
                   "LD_PRELOAD or PYTHONHOME (Linux; needs patchelf and a C compiler; "
                   "binds the FMUs to this machine's Python: docs/elsewhere.md)")


def name_value(kind: str, form: str):
    """An option type for ``NAME=VALUE`` texts (the value checked later): ``kind`` and
    ``form`` (e.g. "NAME=VALUE, e.g. Mb=350") name it in the one-line error."""
    def parse(text: str) -> tuple[str, str]:
        name, sep, value = text.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise argparse.ArgumentTypeError(f"{kind} {text!r} must be {form}")
        return name.strip(), value.strip()

    return parse


#: ``NAME=VALUE`` of --plant (checked with the others in :func:`plant_of`).
plant_setting = name_value("plant setting", "NAME=VALUE, e.g. Mb=350 or Kt=-10%")


def plant_of(args):
    """The plant variant of the --plant settings (the nominal car without any): VALUE in
    the parameter's SI unit, or +P% / -P% of its nominal value. ValueError (one line) for
    an unknown name or a value the plant would refuse."""
    from fuzzyride.cosim.plants import plant_value, plant_variant

    changes = {name: plant_value(name, text) for name, text in getattr(args, "plant", None)
               or ()}
    return plant_variant(changes) if changes else None


def add_plant_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plant", type=plant_setting, action="append", metavar="NAME=VALUE",
                   help="a plant variant: any plant parameter (Mb, Mw, Ka, Ca, Kt, alpha, "
                   "beta, gamma, Ps, A_p, z1_max, ...) in SI units or as +P%%/-P%% of the "
                   "nominal value; repeatable. The controller keeps its gains; the open "
                   "loop of X(a) is the passive car with the same variant")


#: ``NAME=VALUE`` of --vehicle-param (checked in :func:`vehicle_of`).
vehicle_setting = name_value("vehicle parameter", "NAME=VALUE, e.g. mass=1300")
VEHICLES = ("quarter", "full")


def add_quarter_only(p: argparse.ArgumentParser, why: str) -> None:
    """--vehicle on a command that is the quarter car's: ``full`` refused in one line
    saying ``why`` (:func:`check_quarter_only`, before any work)."""
    p.add_argument("--vehicle", choices=VEHICLES, default="quarter",
                   help=f"quarter (default; full is refused: {why})")
    p.set_defaults(quarter_only=why)


def check_quarter_only(args) -> None:
    """CLIError (one line) for --vehicle full on a command that is the quarter car's."""
    why = getattr(args, "quarter_only", None)
    if why and getattr(args, "vehicle", "quarter") == "full":
        raise CLIError(f"--vehicle full: {why}")


def add_vehicle_options(p: argparse.ArgumentParser, rear_design: bool = True,
                        bumps: bool = True) -> None:
    """--vehicle, --vehicle-param, (``bumps``) --speed and --bump-pattern and
    (``rear_design``) --rear-design (read by :func:`vehicle_of`); a command whose roads
    have their own --speed (``ride``) takes ``bumps`` False."""
    p.add_argument("--vehicle", choices=VEHICLES, default="quarter",
                   help="quarter: the paper's quarter car (default); full: the car, four "
                   "corners on a body that heaves, pitches and rolls (docs/vehicle.md)")
    p.add_argument("--vehicle-param", type=vehicle_setting, action="append",
                   metavar="NAME=VALUE", help="a parameter of the car's body in SI units "
                   "(mass, Ixx, Iyy, a, b, track_front, track_rear, seat_x, seat_y, "
                   "anti_roll_front, anti_roll_rear); repeatable; --vehicle full")
    if not bumps:
        p.set_defaults(car_flags=("--rear-design", "--vehicle-param"))
    else:
        _add_bump_options(p)
    if rear_design:
        p.add_argument("--rear-design", metavar="D2", default=None,
                       help="the rear axle's design (default: --design on all four corners); "
                       "--vehicle full")


def _add_bump_options(p: argparse.ArgumentParser) -> None:
    from fuzzyride.cosim.vehicles import DEFAULT_SPEED
    from fuzzyride.fmus.vehicle import BUMP_PATTERNS

    p.add_argument("--speed", type=positive("speed"), default=None, metavar="V",
                   help=f"the car's speed [m/s] (default {DEFAULT_SPEED:g}): the rear wheels "
                   "meet a bump (a + b)/V after the front ones; --vehicle full")
    p.add_argument("--bump-pattern", choices=tuple(BUMP_PATTERNS), default=None,
                   help="which wheels meet the bump: axle (default: both front wheels, then "
                   "both rear), left, right (one track), diagonal (front left, then rear "
                   "right); --vehicle full")


def vehicle_of(args):
    """The car of the vehicle options (VehicleParameters) for --vehicle full, None for the
    quarter car; CLIError (one line) for a car option without --vehicle full, an unknown
    parameter, a value that is not a number or one the car refuses."""
    from fuzzyride.fmus.vehicle import VehicleParameters, vehicle_refusal

    settings = getattr(args, "vehicle_param", None) or ()
    if getattr(args, "vehicle", "quarter") != "full":
        car_flags = getattr(args, "car_flags", None)
        for flag, value in (("--rear-design", getattr(args, "rear_design", None)),
                            ("--vehicle-param", settings or None),
                            ("--speed", getattr(args, "speed", None)),
                            ("--bump-pattern", getattr(args, "bump_pattern", None))):
            if value is not None and (car_flags is None or flag in car_flags):
                raise CLIError(f"{flag} is for the car: add --vehicle full")
        return None
    nominal = VehicleParameters()
    known = nominal.as_dict()
    changes = {}
    for name, text in settings:
        if name not in known:
            raise CLIError(f"vehicle parameter {name!r} is not one of {', '.join(known)}")
        try:
            changes[name] = float(text)
        except ValueError:
            raise CLIError(f"vehicle parameter {name}={text}: {text!r} is not a number "
                           "(SI units)") from None
    reason = vehicle_refusal({**known, **changes})
    if reason:
        raise CLIError(f"vehicle parameters: {reason}")
    plant = plant_of(args)
    if plant is not None and plant.Mb != nominal.corner.Mb:
        raise CLIError("--plant Mb: the car has no Mb; its sprung mass is --vehicle-param "
                       "mass=M (each corner carries its share)")
    return nominal.replace(**changes, **({"corner": plant} if plant is not None else {}))


def vehicle_model(args):
    """The vehicle a command runs (cosim.vehicles.Vehicle): the quarter car of --plant, or
    with --vehicle full the car of the vehicle options (:func:`vehicle_of`) at --speed
    (default 20 m/s); CLIError (one line) as vehicle_of."""
    from fuzzyride.cosim.vehicles import DEFAULT_SPEED, Vehicle

    body = vehicle_of(args)
    if body is None:
        return Vehicle.quarter(plant_of(args))
    return Vehicle.car(body, body.corner, getattr(args, "speed", None) or DEFAULT_SPEED)


def add_csv_options(p: argparse.ArgumentParser, what: str) -> None:
    """--csv FILE (``what`` it holds) and --csv-interval S (read by :func:`check_csv`)."""
    p.add_argument("--csv", type=output_file, help=what)
    p.add_argument("--csv-interval", type=positive("csv interval"), default=None, metavar="S",
                   help="one CSV row every S seconds (default: every communication point); "
                   "with --csv")


def check_csv(args) -> None:
    """--csv-interval without --csv refused in one line."""
    if args.csv_interval is not None and not args.csv:
        raise CLIError("--csv-interval is the CSV's: add --csv FILE")


def road_settings(args, defaults: dict, road: bool, used: tuple[str, ...] = ()) -> None:
    """Settings of a random road (``defaults``: attribute -> its default; given as None
    by the parser, so that a given one is told from the default): with no road
    (``road`` false) a given one is refused in one line, unless it is in ``used`` (a
    setting something else takes too, as the car's speed its bump); then the defaults
    fill in."""
    if not road:
        for name, _ in defaults.items():
            if getattr(args, name) is not None and name not in used:
                flag = "--" + name.replace("_", "-")
                raise CLIError(f"{flag} is a setting of the road: add --road SPEC")
    for name, value in defaults.items():
        if getattr(args, name) is None:
            setattr(args, name, value)


def add_executor_options(p: argparse.ArgumentParser, what: str, least: int = 0) -> None:
    """--workers N (local processes, at least ``least``; 0: this process) or --scheduler
    ADDRESS (a Dask cluster), exclusive; ``what`` is run there (for the help)."""
    w = p.add_mutually_exclusive_group()
    zero = "; 0 runs in this process" if least == 0 else ": in this process"
    w.add_argument("--workers", type=int_at_least("workers", least), default=1,
                   help=f"local worker processes for {what} (default 1{zero})")
    w.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help=f"run {what} on the Dask cluster of this scheduler instead")


def add_early_stop(p: argparse.ArgumentParser) -> None:
    p.add_argument("--early-stop", action="store_true",
                   help="end each bump run once the response has died out (docs/cosim.md: "
                   "the peaks it was checked to keep, the time it saves)")


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (usage stays behind --help) and no
    abbreviated flags (``--plant`` must never be taken as ``--plant-fmu``)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class PlainProgress:
    """Progress for a stderr that is not a terminal (a log file, a pipe): a plain line at
    most every ``every`` seconds and one at the end, no carriage-return redraws. Takes the
    part of tqdm's interface the commands use."""

    def __init__(self, total=None, initial=0, desc="", unit="it", every=10.0, **_):
        import time

        self._clock = time.monotonic
        self.total, self.n, self.desc, self.unit = total, initial, desc.strip(), unit
        self.every, self.postfix = every, ""
        self._last = self._clock()
        self._closed = False

    def _line(self) -> None:
        of = f"/{self.total}" if self.total else ""
        extra = f" ({self.postfix})" if self.postfix else ""
        print(f"{self.desc}: {self.n}{of} {self.unit}{extra}", file=sys.stderr, flush=True)
        self._last = self._clock()

    def update(self, n=1) -> None:
        self.n += n
        if self._clock() - self._last >= self.every:
            self._line()

    def set_postfix_str(self, text: str) -> None:
        self.postfix = text

    def refresh(self) -> None:
        if self._clock() - self._last >= self.every:
            self._line()

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            if self.n:
                self._line()


def run_bar(args, desc: str, unit: str = "run"):
    """The progress bar of a command's runs: shown unless --json or --quiet, always with
    --progress; None when not shown."""
    if not args.json and not getattr(args, "quiet", False) or getattr(args, "progress", False):
        return progress_bar(total=None, unit=unit, desc=desc, leave=False)
    return None


def progress_callback(bar):
    """``progress(done, total)`` for a library call, moving ``bar`` (None: nothing)."""
    def progress(done, total):
        if bar is not None:
            bar.total = total
            bar.update(done - bar.n)

    return progress


def progress_bar(**kw):
    """A tqdm bar on a terminal, :class:`PlainProgress` lines otherwise (keywords: tqdm's;
    ``disable`` True gives no output at all)."""
    if kw.pop("disable", False):
        from tqdm import tqdm

        return tqdm(disable=True)
    if sys.stderr.isatty():
        from tqdm import tqdm

        return tqdm(file=sys.stderr, **kw)
    return PlainProgress(**kw)
