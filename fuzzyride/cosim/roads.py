"""Road profiles for the plant's ``road_in`` input: ISO 8608 random roads, simple shapes and
recorded profiles, as displacement [m] against time [s] at a vehicle speed.

ISO 8608:2016 (SPEC §11): displacement PSD Gd(n) = Gd(n0) (n / n0)^-w, n0 = 0.1 cycles/m,
waviness w = 2, the classes' geometric-mean Gd(n0) below (class bounds at half and double),
spatial band 0.011-2.83 cycles/m by default. A profile is a sum of harmonics with random
phases (the harmonic superposition method): N spatial frequencies n_i evenly spaced over
the band, amplitudes A_i = sqrt(2 Gd(n_i) dn), phases uniform from a
``numpy.random.Generator`` seeded by the caller, so the same seed gives the same road on
every machine (to rounding). Its variance is sum A_i^2 / 2 = sum Gd(n_i) dn, the midpoint
rule of the integral of Gd over the band. The sum is exp(i 2 pi n_1 x) times an envelope
of period 1/dn, which one inverse FFT gives exactly on a fine distance grid (<= 2 mm); the
envelope is interpolated linearly at the sample distances, the carrier evaluated exactly
(max error 2e-5 of the road's RMS against the direct sum). N is chosen (by default) so
that the envelope's period is at least twice the road.

A random road is driven after a lead-in (default 1 s): the same profile faded in by a
half cosine over the lead-in, so the car starts at rest on a flat road and the metrics,
which start after the lead-in (``Road.measure_from``), see no start transient.

Spec strings (``road_from_spec``): ``iso8608:C`` (a class A-H), ``sine:0.01@2`` (amplitude
[m] @ frequency [Hz]), ``sweep:0.01@0.5-20`` (a linear sine sweep [m] @ from-to [Hz] over
the duration), ``bump:0.05`` / ``pothole:0.03`` (the paper's (1 - cos) bump up or down at
0.5-0.75 s), ``csv:FILE`` (a CSV with a header: ``time`` [s] or ``distance`` [m], then the
road displacement [m]). Amplitudes, heights and depths are > 0 (a pothole of -3 cm is a
bump: say bump:0.03), frequencies below half the sampling rate; a road whose making or
driving would take more than MAX_ROAD_BYTES is refused before any of it is made. Every
refusal is a :class:`~fuzzyride.errors.RoadError` (a ValueError), one line.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fuzzyride.errors import RoadError
from fuzzyride.fmus.interface import DEFAULT_STEP
from fuzzyride.fmus.parameters import BAND, ISO8608_CLASSES, N0, WAVINESS, RoadBump

from .master import MAX_RECORD_BYTES
from .scenarios import MAX_BUMP_AMPLITUDE, check_amplitude
from .stepping import fixed_step

DEFAULT_HARMONICS = 2000
#: Lead-in of a random road [s]: faded in over it, and not measured (module docstring).
DEFAULT_LEAD_IN = 1.0
_GRID = 2e-3  # m: the largest spacing of the distance grid the harmonic sum is evaluated on
SPECS = ("iso8608:CLASS", "sine:A@HZ", "sweep:A@HZ-HZ", "bump:A", "pothole:A", "csv:FILE")
#: Memory a road may take [bytes] at its peak, while it is made (iso8608_road, the shapes)
#: or driven (its record and the master's road input, one value per communication step):
#: the 2 GiB a run's record may take (master.MAX_RECORD_BYTES). At 20 m/s and the default
#: 5e-5 s step an ISO 8608 road of up to 16.7 km fits (1.75 GiB); 100 km would take
#: 11.7 GiB (road_bytes; measured 11.72 GiB, 9.8 GiB resident, 170 s to make). Refused
#: above, before any of it is made.
MAX_ROAD_BYTES = MAX_RECORD_BYTES
# Peak bytes (tracemalloc, tests/cosim/test_roads.py) of making an ISO 8608 road, per point
# of the FFT grid and per sample: the inverse FFT, then the harmonic sum at the samples
# (the grid kept); of making a shape, per sample; of a drive, per communication step (the
# master's road input and its temporaries, beside the road's own record).
_ISO_FFT_BYTES = (52, 16)
_ISO_SUM_BYTES = (40, 72)
_SHAPE_BYTES = 32
_DRIVE_BYTES = 16


@dataclass(frozen=True)
class Road:
    """A road displacement record [m] at times [s] (increasing), with its spec, the speed
    [m/s], the seed of a random road and the time from which a run is measured [s]."""

    time: np.ndarray
    displacement: np.ndarray
    spec: str
    speed: float | None = None
    seed: int | None = None
    measure_from: float = 0.0

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """Displacement [m] at ``t`` [s] (linear between samples, the end values held)."""
        return np.interp(t, self.time, self.displacement)

    @property
    def duration(self) -> float:
        return float(self.time[-1])

    @property
    def length(self) -> float | None:
        """Distance travelled while measured [m] (None without a speed)."""
        if self.speed is None:
            return None
        return self.speed * (self.duration - self.measure_from)

    def describe(self) -> dict:
        return {"spec": self.spec, "speed": self.speed, "length": self.length,
                "seed": self.seed, "duration": self.duration,
                "measure_from": self.measure_from}


def iso8608_psd(n: np.ndarray, road_class: str) -> np.ndarray:
    """Gd(n) [m^3] of an ISO 8608 class at spatial frequencies n [cycles/m]."""
    gd0 = _class_gd0(road_class)
    return gd0 * (np.asarray(n, dtype=float) / N0) ** -WAVINESS


def _class_gd0(road_class: str) -> float:
    key = str(road_class).upper()
    if key not in ISO8608_CLASSES:
        raise RoadError(f"ISO 8608 class {road_class!r} is not one of A-H")
    return ISO8608_CLASSES[key]


def iso8608_variance(road_class: str, band: tuple[float, float] = BAND) -> float:
    """The displacement variance [m^2] of a class over a band: Gd(n0) n0^2 (1/n_lo - 1/n_hi)
    for w = 2 (the closed form of the integral)."""
    lo, hi = band
    return _class_gd0(road_class) * N0**2 * (1.0 / lo - 1.0 / hi)


def _positive(**values: float) -> None:
    for name, v in values.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise RoadError(f"{name} = {v!r} must be a finite number > 0")


def _gib(n_bytes: float) -> str:
    gib = n_bytes / 2**30
    return f"{gib:.3g} GiB" if gib < 1000 else f"{gib:.0f} GiB"


def _samples(duration: float, step: float) -> int:
    """Samples of a road of ``duration`` [s] every ``step`` [s], both ends included."""
    return int(round(duration / step)) + 1


def _grid_points(harmonics: int, band: tuple[float, float]) -> int:
    """Points of the grid one inverse FFT gives the envelope on (iso8608_profile)."""
    period = 1.0 / ((band[1] - band[0]) / harmonics)
    return 1 << max(int(math.ceil(math.log2(max(harmonics, period / _GRID)))), 1)


def _check_band(band: tuple[float, float]) -> tuple[float, float]:
    lo, hi = band
    if not 0 < lo < hi < math.inf:
        raise RoadError(f"band {band!r} must be 0 < low < high cycles/m")
    return lo, hi


def harmonics_for(length: float, band: tuple[float, float] = BAND) -> int:
    """The default number of harmonics: DEFAULT_HARMONICS, or more so that the profile's
    period 1/dn is at least twice ``length`` [m]."""
    return max(DEFAULT_HARMONICS, math.ceil(2.0 * length * (band[1] - band[0])))


def iso8608_profile(road_class: str, distance: np.ndarray, *, seed: int,
                    band: tuple[float, float] = BAND, harmonics: int | None = None,
                    ) -> np.ndarray:
    """The random profile [m] of a class at ``distance`` [m] (>= 0; module docstring)."""
    distance = np.asarray(distance, dtype=float)
    n, amp, rng = iso8608_harmonics(road_class, distance, seed=seed, band=band,
                                    harmonics=harmonics)
    phase = rng.uniform(0.0, 2.0 * np.pi, len(n))
    return harmonic_sum(amp * np.exp(1j * phase), n, distance, band)


def iso8608_harmonics(road_class: str, distance: np.ndarray, *, seed: int,
                      band: tuple[float, float] = BAND, harmonics: int | None = None,
                      ) -> tuple[np.ndarray, np.ndarray, np.random.Generator]:
    """The harmonics of :func:`iso8608_profile` at ``distance`` [m]: their spatial
    frequencies n_i [cycles/m], amplitudes A_i [m] and the seeded generator their phases
    are drawn from next (a second track draws more from it: fuzzyride/cosim/tracks.py)."""
    lo, hi = _check_band(band)
    span = float(np.max(distance, initial=0.0))
    harmonics = harmonics_for(span, band) if harmonics is None else int(harmonics)
    rng = np.random.default_rng(seed)
    dn = (hi - lo) / harmonics
    n = lo + dn * (np.arange(harmonics) + 0.5)
    amp = np.sqrt(2.0 * iso8608_psd(n, road_class) * dn)
    return n, amp, rng


def harmonic_sum(coef: np.ndarray, n: np.ndarray, distance: np.ndarray,
                 band: tuple[float, float] = BAND) -> np.ndarray:
    """Re sum_i c_i exp(i 2 pi n_i x) [m] at ``distance`` x [m] for the evenly spaced
    frequencies ``n`` of :func:`iso8608_harmonics` and complex amplitudes ``coef`` [m]."""
    harmonics = len(n)
    dn = (band[1] - band[0]) / harmonics
    # z(x) = Re(exp(i 2 pi n_1 x) S(x)), S(x) = sum_i c_i exp(i 2 pi i dn x), c_i = A_i
    # exp(i phi_i): S has the period 1/dn and on the grid x_j = j / (M dn) it is M ifft(c),
    # exact for M >= harmonics; S is interpolated, the carrier evaluated exactly
    period = 1.0 / dn
    m = _grid_points(harmonics, band)
    spectrum = np.zeros(m, dtype=complex)
    spectrum[:harmonics] = coef
    s = m * np.fft.ifft(spectrum)
    s = np.append(s, s[0])  # one period and its first point again
    grid = np.arange(m + 1) * (period / m)
    xm = np.mod(distance, period)
    envelope = np.interp(xm, grid, s.real) + 1j * np.interp(xm, grid, s.imag)
    return np.real(envelope * np.exp(2j * np.pi * n[0] * distance))


def road_bytes(*, speed: float, length: float, step: float,
               lead_in: float = DEFAULT_LEAD_IN, band: tuple[float, float] = BAND,
               harmonics: int | None = None) -> int:
    """The peak memory [bytes] of making the ISO 8608 road of :func:`iso8608_road` with
    these arguments (MAX_ROAD_BYTES): within 8 % of tracemalloc's measure (2.3 % below
    to 7.5 % above, 20 m to 100 km; tests/cosim/test_roads.py)."""
    n = _samples(lead_in + length / speed, step)
    span = speed * step * (n - 1)
    m = _grid_points(harmonics_for(span, band) if harmonics is None else int(harmonics),
                     band)
    return max(grid * m + sample * n for grid, sample in (_ISO_FFT_BYTES, _ISO_SUM_BYTES))


def _longest(fits, high: float) -> float:
    """The largest length in [0, ``high``] [m] that ``fits`` (a bisection: fits is
    monotone), 0 when none does."""
    low = 0.0
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if fits(mid) else (low, mid)
    return low


def iso8608_road(road_class: str, *, speed: float, length: float, step: float,
                 seed: int, band: tuple[float, float] = BAND,
                 harmonics: int | None = None, lead_in: float = DEFAULT_LEAD_IN) -> Road:
    """A random ISO 8608 road of ``length`` [m] driven at ``speed`` [m/s] after a lead-in
    of ``lead_in`` [s], sampled every ``step`` [s] (the module docstring). RoadError,
    before anything is made, for a road shorter than one step or one whose making would
    take more than MAX_ROAD_BYTES (:func:`road_bytes`)."""
    _positive(speed=speed, length=length, step=step)
    _class_gd0(road_class)
    _check_band(band)
    if harmonics is not None and not (isinstance(harmonics, (int, np.integer))
                                      and harmonics >= 1):
        raise RoadError(f"harmonics = {harmonics!r} must be a whole number >= 1")
    if not (math.isfinite(lead_in) and lead_in >= 0):
        raise RoadError(f"lead_in = {lead_in!r} s must be a finite number >= 0")
    n = _samples(lead_in + length / speed, step)
    if n - 1 - int(round(lead_in / step)) < 1:
        raise RoadError(f"{length:g} m at {speed:g} m/s is {length / speed:.3g} s, less "
                        f"than one step of {step:g} s: nothing to measure")
    size = dict(speed=speed, step=step, lead_in=lead_in, band=band, harmonics=harmonics)
    need = road_bytes(length=length, **size)
    if need > MAX_ROAD_BYTES:
        longest = _longest(lambda x: road_bytes(length=x, **size) <= MAX_ROAD_BYTES, length)
        fits = (f"at most {longest:.0f} m fits at this speed and step" if longest >= 1.0
                else "take a coarser step")
        raise RoadError(f"{length:g} m at {speed:g} m/s after a {lead_in:g} s lead-in, "
                        f"every {step:g} s, is {n:.3g} points: making them would take about "
                        f"{_gib(need)}, more than the {_gib(MAX_ROAD_BYTES)} a road may "
                        f"take; {fits}")
    t = step * np.arange(n)
    z = iso8608_profile(road_class, speed * t, seed=seed, band=band, harmonics=harmonics)
    z = fade_in(t, z, lead_in)
    return Road(time=t, displacement=z, spec=f"iso8608:{road_class.upper()}", speed=speed,
                seed=seed, measure_from=t[int(round(lead_in / step))] if lead_in else 0.0)


def fade_in(t: np.ndarray, z: np.ndarray, lead_in: float) -> np.ndarray:
    """The profile ``z`` [m] at times ``t`` [s] faded in by a half cosine over ``lead_in``
    [s] from 0 (unchanged for no lead-in)."""
    if lead_in <= 0:
        return z
    ramp = np.clip(t / lead_in, 0.0, 1.0)
    return (z - z[0]) * 0.5 * (1.0 - np.cos(np.pi * ramp))


def read_csv_road(path: str | Path, *, speed: float | None = None, column: int = 1) -> Road:
    """A road from a CSV file with a header line: the first column ``time`` [s] or
    ``distance`` [m] (then ``speed`` [m/s] turns it into time), increasing, its first row
    the start of the run; the second (``column``) the road displacement [m]. ValueError
    (one line) for a file that is not such a table."""
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as f:
            header = f.readline().strip().lower().split(",")
            body = f.read()
        if not body.strip():
            raise ValueError(f"{path}: has no rows of data after the header")
        data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: {exc.strerror if isinstance(exc, OSError) else exc}"
                         ) from None
    except ValueError as exc:
        if str(exc).startswith(str(path)):
            raise
        raise ValueError(f"{path}: not a table of numbers after the header ({exc})") from None
    axis = header[0].split("[")[0].strip() if header else ""
    if axis not in ("time", "distance") or data.shape[1] < column + 1:
        form = ("'time,<road>' or 'distance,<road>' and two" if column == 1 else
                "'time,left,right' or 'distance,left,right' and three")
        raise ValueError(f"{path}: needs a header {form} columns")
    if data.shape[0] < 2:
        raise ValueError(f"{path}: needs at least two rows, has {data.shape[0]}")
    if not np.all(np.isfinite(data[:, [0, column]])):
        raise ValueError(f"{path}: has values that are not finite numbers")
    x, z = data[:, 0], data[:, column]
    if np.max(np.abs(z)) > MAX_BUMP_AMPLITUDE:
        raise ValueError(f"{path}: road displacement up to {np.max(np.abs(z)):.3g} m; more "
                         f"than {MAX_BUMP_AMPLITUDE} m is taken for a unit mistake (metres, "
                         "not mm?)")
    if np.any(np.diff(x) <= 0):
        raise ValueError(f"{path}: the {axis} column must increase from row to row")
    if axis == "distance":
        if speed is None:
            raise ValueError(f"{path}: a distance-based road needs a speed")
        _positive(speed=speed)
        x = x / speed
    x = x - x[0]  # the table's first row is the start of the run, t = 0
    return Road(time=x, displacement=z, spec=f"csv:{path}", speed=speed)


def drive_bytes(road: Road, step: float) -> int:
    """The peak memory [bytes] of driving ``road`` at ``step`` [s]: its record and the
    master's road input (one value per communication step, with its temporaries)."""
    points = int(round(road.duration / step)) * getattr(road, "inputs", 1)
    return road.time.nbytes + road.displacement.nbytes + _DRIVE_BYTES * points


def check_drive(road: Road, step: float) -> None:
    """RoadError (one line) when driving ``road`` at ``step`` [s] would take more than
    MAX_ROAD_BYTES; called before any run is started."""
    need = drive_bytes(road, step)
    if need > MAX_ROAD_BYTES:
        raise RoadError(f"{road.duration:g} s every {step:g} s is "
                        f"{road.duration / step:.3g} steps: driving them would take about "
                        f"{_gib(need)}, more than the {_gib(MAX_ROAD_BYTES)} a road may "
                        "take; take a shorter road or a coarser step", spec=road.spec)


def road_from_spec(spec: str, *, speed: float = 20.0, length: float = 200.0,
                   step: float | str = DEFAULT_STEP, seed: int = 1, duration: float = 1.5,
                   lead_in: float = DEFAULT_LEAD_IN) -> Road:
    """The road of a spec string (module docstring); ``duration`` [s] for the shapes;
    ``step`` [s] the road is sampled and driven at. RoadError (a ValueError, one line) for
    a spec or value that is not one, or a road too large to make or drive
    (MAX_ROAD_BYTES), raised before any of it is made."""
    step = fixed_step(step, DEFAULT_STEP)  # "auto": a road is sampled on a fixed grid
    kind, _, arg = str(spec).partition(":")
    try:
        if kind == "iso8608":
            return iso8608_road(arg, speed=speed, length=length, step=step, seed=seed,
                                lead_in=lead_in)
        if kind == "csv":
            road = read_csv_road(arg, speed=speed)
            _positive(step=step)
            check_drive(road, step)
            return road
        if kind not in ("sine", "sweep", "bump", "pothole"):
            raise LookupError
        _positive(step=step, duration=duration)
        if kind == "sine":
            a, f = _numbers(arg, "@", "sine:AMPLITUDE@HZ, e.g. sine:0.01@2")
            _amplitude(a, "sine amplitude", "its sign is only a phase")
            _frequency(step, frequency=f)
        elif kind == "sweep":
            amp, _, freqs = arg.partition("@")
            form = "sweep:AMPLITUDE@HZ-HZ, e.g. sweep:0.01@0.5-20"
            (a,) = _numbers(amp, None, form)
            f0, f1 = _numbers(freqs, "-", form)
            _amplitude(a, "sweep amplitude", "its sign is only a phase")
            _frequency(step, start_frequency=f0, end_frequency=f1)
        else:
            (a,) = _numbers(arg, None, f"{kind}:AMPLITUDE, e.g. {kind}:0.05")
            other = "pothole" if kind == "bump" else "bump"
            _amplitude(a, "bump height" if kind == "bump" else "pothole depth",
                       f"a {kind} of {a:g} m is a {other}: {other}:{-a:g}")
        t = step * np.arange(_shape_samples(duration, step))
        if kind == "sine":
            return Road(time=t, displacement=a * np.sin(2 * np.pi * f * t), spec=spec,
                        speed=speed)
        if kind == "sweep":
            phase = 2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / duration * t**2)
            return Road(time=t, displacement=a * np.sin(phase), spec=spec, speed=speed)
        bump = RoadBump(amplitude=a if kind == "bump" else -a)  # the plant FMU's own bump
        z = np.array([bump(x) for x in t])
        return Road(time=t, displacement=z, spec=spec, speed=speed)
    except LookupError:
        pass
    except ValueError as exc:
        if isinstance(exc, RoadError) and exc.spec is not None:
            raise
        raise RoadError(str(exc), spec=spec) from None
    raise RoadError(f"must be one of {', '.join(SPECS)} (metres, Hz)", spec=spec)


def _amplitude(a: float, name: str, why: str) -> None:
    """An amplitude, height or depth [m]: finite, > 0 and at most MAX_BUMP_AMPLITUDE (the
    bump check of every run); ``why`` says what a negative one would be."""
    check_amplitude(a)
    if a == 0:
        raise RoadError(f"{name} 0 m must be > 0: a flat road has nothing to measure")
    if a < 0:
        raise RoadError(f"{name} {a:g} m must be > 0 ({why})")


def _frequency(step: float, **frequencies: float) -> None:
    """Frequencies [Hz]: finite, > 0 and below half the sampling rate 1/``step`` (at or
    above it the samples are those of a slower sine, or of a flat road)."""
    _positive(**frequencies)
    nyquist = 0.5 / step
    for name, f in frequencies.items():
        if f >= nyquist:
            raise RoadError(f"{name.replace('_', ' ')} {f:g} Hz is at or above the "
                            f"{nyquist:g} Hz a step of {step:g} s can sample (half its "
                            "rate): take a smaller step")


def _shape_samples(duration: float, step: float) -> int:
    """Samples of a shape of ``duration`` [s] every ``step`` [s]; RoadError for fewer than
    two or for more than MAX_ROAD_BYTES holds."""
    n = _samples(duration, step)
    if n < 2:
        raise RoadError(f"duration {duration:g} s is less than one step of {step:g} s")
    need = _SHAPE_BYTES * n
    if need > MAX_ROAD_BYTES:
        raise RoadError(f"{duration:g} s every {step:g} s is {n:.3g} points: making them "
                        f"would take about {_gib(need)}, more than the "
                        f"{_gib(MAX_ROAD_BYTES)} a road may take; take a coarser step")
    return n


def _numbers(text: str, sep: str | None, form: str) -> tuple[float, ...]:
    """The numbers of ``text`` split at ``sep`` (one number if None); ValueError naming
    the expected ``form`` otherwise."""
    parts = [text] if sep is None else text.split(sep)
    try:
        if sep is not None and len(parts) != 2:
            raise ValueError
        return tuple(float(p) for p in parts)
    except ValueError:
        raise ValueError(f"{text!r} is not of the form {form} (metres, Hz)") from None
