"""What a candidate scored on one scenario, on either vehicle: one bump score, one ride
score.

A vehicle is corners on a body (fuzzyride/cosim/vehicles.py); a score is its worst
corner's, so the paper's J (fitness.py) judges the quarter car's one corner and the car's
worst corner alike:

* :class:`BumpScore`: ``X`` the largest corner X (closed/open-loop peak |x_b''| at the
  corner's body point, against the passive vehicle's same corner on the same bump),
  ``peak_body_acc`` that corner's [m/s^2], ``peak_travel`` [m] and ``peak_force`` [N] the
  largest of any corner, ``limit_hit`` any corner's. The car adds ``worst_corner``, each
  corner's X and peak travel and the body's peaks (heave and seat [m/s^2], pitch and roll
  [rad/s^2]).
* :class:`RideScore`: ``aw_body_acc`` [m/s^2], ``rms_tire_load_ratio``,
  ``lift_off_fraction`` [1] and ``max_travel`` [m], each the largest over the corners,
  the stop contacts of all corners. The car adds the seat's a_w and vibration total value
  [m/s^2], the body's pitch and roll a_w [rad/s^2] and the corner of the largest tire load
  ratio.

The car's fields are None on the quarter car (not NaN: scores compare equal run to run,
the executors' tests rely on it); ``as_dict()`` gives the JSON of a score, the car's
fields only on the car (the quarter car's keys are those it always had).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

from fuzzyride.cosim.bumps import BODY_PEAKS, BumpResult
from fuzzyride.fmus.vehicle import CORNERS

#: The fields of a BumpScore only the car has.
CAR_BUMP_FIELDS = ("worst_corner", "X_corners", "peak_travel_corners",
                   *(f"peak_{name}" for name in BODY_PEAKS))
#: The fields of a RideScore only the car has.
CAR_RIDE_FIELDS = ("aw_seat", "av_total", "aw_pitch", "aw_roll", "tire_load_corner")


@dataclass(frozen=True)
class BumpScore:
    """A candidate's metrics on one bump scenario (module docstring)."""

    X: float
    peak_body_acc: float
    peak_travel: float
    peak_force: float
    limit_hit: bool
    worst_corner: str = ""
    X_corners: dict[str, float] = field(default_factory=dict)
    peak_travel_corners: dict[str, float] = field(default_factory=dict)
    peak_heave_acc: float | None = None
    peak_pitch_acc: float | None = None
    peak_roll_acc: float | None = None
    peak_seat_acc: float | None = None

    @classmethod
    def of(cls, result: BumpResult, open_loop: float | Sequence[float]) -> BumpScore:
        """The score of a run against the passive vehicle's peak |x_b''| [m/s^2]: the
        quarter car's one number, the car's one per corner (CORNERS order). The worst
        corner is the one of largest X (the first in CORNERS order of equal ones)."""
        common = dict(peak_travel=result.peak_travel, peak_force=result.peak_force,
                      limit_hit=result.limit_hit)  # the largest of any corner (BumpResult)
        if not result.corners:
            return cls(X=result.peak_body_acc / open_loop,
                       peak_body_acc=result.peak_body_acc, **common)
        X = {k: result.corners[k].peak_body_acc / p
             for k, p in zip(CORNERS, open_loop, strict=True)}
        worst = max(CORNERS, key=lambda k: X[k])
        return cls(X=X[worst], peak_body_acc=result.corners[worst].peak_body_acc, **common,
                   worst_corner=worst, X_corners=X,
                   peak_travel_corners={k: r.peak_travel for k, r in result.corners.items()},
                   **{f"peak_{name}": result.body[name] for name in BODY_PEAKS})

    def as_dict(self) -> dict:
        return _fields(self, () if self.worst_corner else CAR_BUMP_FIELDS)


@dataclass(frozen=True)
class RideScore:
    """A candidate's metrics on one ride scenario (module docstring; docs/ride.md)."""

    aw_body_acc: float
    rms_tire_load_ratio: float
    lift_off_fraction: float
    max_travel: float
    stop_contacts: int
    aw_seat: float | None = None
    av_total: float | None = None
    aw_pitch: float | None = None
    aw_roll: float | None = None
    tire_load_corner: str = ""

    @classmethod
    def of(cls, m) -> RideScore:
        """The score of a ride's metrics (cosim.ride: the quarter car's RideMetrics, the
        car's CarRideMetrics)."""
        if not hasattr(m, "corners"):
            return cls(aw_body_acc=m.aw_body_acc, rms_tire_load_ratio=m.rms_tire_load_ratio,
                       lift_off_fraction=m.lift_off_fraction, max_travel=m.max_travel,
                       stop_contacts=int(m.stop_contacts))
        worst, tire = m.worst("rms_tire_load_ratio")
        return cls(aw_body_acc=m.worst("aw_body_acc")[1], rms_tire_load_ratio=tire,
                   lift_off_fraction=m.worst("lift_off_fraction")[1],
                   max_travel=m.worst("max_travel")[1],
                   stop_contacts=int(m.stop_contacts), aw_seat=m.aw_seat,
                   av_total=m.av_total, aw_pitch=m.aw_pitch, aw_roll=m.aw_roll,
                   tire_load_corner=worst)

    def as_dict(self) -> dict:
        return _fields(self, () if self.tire_load_corner else CAR_RIDE_FIELDS)


def _fields(score, drop: tuple[str, ...]) -> dict:
    return {k: v for k, v in dataclasses.asdict(score).items() if k not in drop}
