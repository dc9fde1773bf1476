"""Roads for the car: two tracks (left, right) and the four wheels on them.

Every road spec of fuzzyride/cosim/roads.py has a vehicle meaning at speed V
(:func:`car_road_from_spec`); the front wheels run on the left and right tracks, the rear
wheels on the front wheels' tracks delayed by (a + b)/V (SPEC §12):

* ``iso8608:C``: two ISO 8608 tracks a track width B apart, correlated by the isotropic
  surface model (Dodds & Robson 1973; Kamash & Robson 1978; Bogsjö 2008): for waviness
  w = 2 the left/right cross-spectrum is rho(n) Gd(n) with rho(n) = x K1(x), x = 2 pi n B
  (K1 the modified Bessel function of the second kind), so the coherence is rho(n)^2.
  The left track is the quarter car's road of the same seed; the right one has the same
  amplitudes A_i and the coefficients A_i (rho_i e^(i phi_i) + sqrt(1 - rho_i^2)
  e^(i psi_i)), psi_i drawn next from the same generator: its PSD is Gd, its coherence
  with the left rho^2, exactly in expectation.
* ``sine:…``, ``sweep:…``, ``bump:A``, ``pothole:A``: the same shape on both tracks (an
  axle excitation); ``…@left`` / ``…@right`` on one track (the other flat); ``…@diagonal``
  front left, then rear right (the car's built-in ``diagonal`` bump pattern); ``…@axle``
  both tracks (``iso8608:C@axle``: identical tracks).
* ``csv:FILE``: columns ``time,left,right`` [s, m, m] or ``distance,left,right`` [m];
  ``csv:FILE@left`` a one-track file (roads.read_csv_road) on one side.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import special

from fuzzyride.errors import RoadError
from fuzzyride.fmus.interface import DEFAULT_STEP
from fuzzyride.fmus.vehicle import VehicleParameters

from .roads import (
    BAND,
    DEFAULT_LEAD_IN,
    MAX_ROAD_BYTES,
    Road,
    check_drive,
    fade_in,
    harmonic_sum,
    iso8608_harmonics,
    iso8608_road,
    read_csv_road,
    road_bytes,
    road_from_spec,
)
from .stepping import fixed_step

#: Where a one-track spec puts its track: (track of fl, fr, rl, rr), 0 left, 1 right.
SIDES = {"axle": (0, 0, 0, 0), "left": (0, 1, 0, 1), "right": (1, 0, 1, 0),
         "diagonal": (0, 1, 1, 0)}
TWO_TRACKS = (0, 1, 0, 1)
COHERENCE_MODEL = "isotropic (Dodds & Robson 1973), w = 2: gamma^2 = (x K1(x))^2, x = 2 pi n B"


def isotropic_correlation(n: np.ndarray, track: float) -> np.ndarray:
    """rho(n) = x K1(x), x = 2 pi n B: the left/right cross-spectrum over the PSD of an
    isotropic surface of waviness 2 at spatial frequency n [cycles/m], tracks B [m]
    apart (1 at n = 0, falling with n B)."""
    x = 2.0 * np.pi * np.asarray(n, dtype=float) * track
    with np.errstate(invalid="ignore"):
        rho = np.where(x > 0, x * special.k1(np.where(x > 0, x, 1.0)), 1.0)
    return rho


def isotropic_coherence(n: np.ndarray, track: float) -> np.ndarray:
    """The magnitude-squared coherence rho(n)^2 of the two tracks (module docstring)."""
    return isotropic_correlation(n, track) ** 2


def iso8608_tracks(road_class: str, distance: np.ndarray, *, seed: int, track: float,
                   band: tuple[float, float] = BAND, harmonics: int | None = None,
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The left and right profiles [m] at ``distance`` [m] of an ISO 8608 road whose
    tracks lie ``track`` [m] apart (module docstring); the left one is
    roads.iso8608_profile of the same seed."""
    distance = np.asarray(distance, dtype=float)
    n, amp, rng = iso8608_harmonics(road_class, distance, seed=seed, band=band,
                                    harmonics=harmonics)
    phase = rng.uniform(0.0, 2.0 * np.pi, len(n))
    other = rng.uniform(0.0, 2.0 * np.pi, len(n))
    rho = isotropic_correlation(n, track)
    left = harmonic_sum(amp * np.exp(1j * phase), n, distance, band)
    right = harmonic_sum(amp * (rho * np.exp(1j * phase)
                                + np.sqrt(1.0 - rho**2) * np.exp(1j * other)), n, distance, band)
    return left, right


@dataclass(frozen=True)
class CarRoad(Road):
    """A Road of two tracks: ``displacement`` has the columns left, right [m] at ``time``
    [s]; ``wheels`` says which track each wheel runs on (CORNERS order, 0 left, 1 right),
    the rear wheels ``delay`` [s] after the front ones. ``at(t)`` gives the four
    corners' roads."""

    delay: float = 0.0
    wheels: tuple[int, int, int, int] = TWO_TRACKS
    track_width: float | None = None
    coherence: str | None = None
    #: road inputs of the car per communication step (roads.drive_bytes)
    inputs: int = 4

    @property
    def tracks(self) -> np.ndarray:
        """The left and right tracks [m], shape (samples, 2)."""
        return self.displacement

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """The road [m] of fl, fr, rl, rr at ``t`` [s], shape (len(t), 4): the front
        wheels' tracks at t, the rear wheels' at t - delay (linear between samples, the
        end values held)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        delays = (0.0, 0.0, self.delay, self.delay)
        return np.column_stack([np.interp(t - d, self.time, self.displacement[:, i])
                                for i, d in zip(self.wheels, delays, strict=True)])

    def describe(self) -> dict:
        return {**super().describe(), "rear_delay": self.delay,
                "track_width": self.track_width, "coherence": self.coherence}


def read_csv_tracks(path: str | Path, *, speed: float | None = None) -> tuple[Road, Road]:
    """The left and right roads of a CSV ``time,left,right`` or ``distance,left,right``
    (each column checked as roads.read_csv_road checks one); ValueError (one line)."""
    return (read_csv_road(path, speed=speed, column=1),
            read_csv_road(path, speed=speed, column=2))


def car_road_from_spec(spec: str, *, vehicle: VehicleParameters | None = None,
                       speed: float = 20.0, length: float = 200.0,
                       step: float | str = DEFAULT_STEP, seed: int = 1, duration: float = 1.5,
                       lead_in: float = DEFAULT_LEAD_IN) -> CarRoad:
    """The car's road of a spec (module docstring) at ``speed`` [m/s] for ``vehicle``
    (its wheelbase gives the rear delay, its front track the ISO tracks' distance).
    RoadError (one line) for a spec that is not one, before any of it is made."""
    vehicle = vehicle or VehicleParameters()
    step = fixed_step(step, DEFAULT_STEP)
    base, side = str(spec), None
    head, sep, tail = base.rpartition("@")
    if sep and tail in SIDES:
        base, side = head, tail
    elif sep and tail.isalpha():
        raise RoadError(f"side {tail!r} is not one of {', '.join(SIDES)}", spec=spec)
    kind = base.partition(":")[0]
    if not (isinstance(speed, (int, float)) and 0 < speed < np.inf):
        raise RoadError(f"speed = {speed!r} m/s must be a finite number > 0", spec=spec)
    delay = vehicle.wheelbase / speed
    common = dict(spec=str(spec), delay=delay, speed=speed)
    if side is None and kind == "iso8608":
        size = dict(speed=speed, length=length, step=step, lead_in=lead_in)
        left = iso8608_road(base.partition(":")[2], seed=seed, **size)  # every check
        if 2 * road_bytes(**size) > MAX_ROAD_BYTES:
            raise RoadError(f"{length:g} m on two tracks would take more than the "
                            f"{MAX_ROAD_BYTES / 2**30:g} GiB a road may take", spec=spec)
        t = left.time
        _, right = iso8608_tracks(base.partition(":")[2], speed * t, seed=seed,
                                  track=vehicle.track_front)
        right = fade_in(t, right, lead_in)
        road = CarRoad(time=t, displacement=np.column_stack([left.displacement, right]),
                       seed=seed, measure_from=left.measure_from,
                       track_width=vehicle.track_front, coherence=COHERENCE_MODEL, **common)
    elif side is None and kind == "csv":
        try:
            left, right = read_csv_tracks(base.partition(":")[2], speed=speed)
        except ValueError as exc:
            raise RoadError(str(exc), spec=spec) from None
        if len(left.time) != len(right.time):
            raise RoadError("the left and right columns have different lengths", spec=spec)
        road = CarRoad(time=left.time, displacement=np.column_stack([left.displacement,
                                                               right.displacement]), **common)
    else:
        one = road_from_spec(base, speed=speed, length=length, step=step, seed=seed,
                             duration=duration, lead_in=lead_in)
        z = one.displacement
        road = CarRoad(time=one.time, displacement=np.column_stack([z, np.zeros_like(z)]),
                       wheels=SIDES[side or "axle"], seed=one.seed,
                       measure_from=one.measure_from, **common)
    check_drive(road, step)
    return road


def road_for(vehicle, spec: str, *, speed: float = 20.0, length: float = 200.0,
             step: float | str = DEFAULT_STEP, seed: int = 1, duration: float = 1.5,
             lead_in: float = DEFAULT_LEAD_IN) -> Road | CarRoad:
    """The road of ``spec`` for ``vehicle`` (a cosim.vehicles.Vehicle; None: the quarter
    car): the quarter car's one track (roads.road_from_spec), the car's two tracks for its
    body (:func:`car_road_from_spec`). RoadError (one line) before any of it is made."""
    size = dict(speed=speed, length=length, step=step, seed=seed, duration=duration,
                lead_in=lead_in)
    if vehicle is None or not vehicle.is_car:
        return road_from_spec(spec, **size)
    return car_road_from_spec(spec, vehicle=vehicle.body, **size)
