"""Several designs side by side, on either vehicle: one row of numbers per bump run or
ride, what ``compare`` prints: a flat dict (SI units: m, m/s^2, rad/s^2, N).

* a ride (:func:`ride_row`): the quarter car's is its RideMetrics' ``as_dict()``; the
  car's (a :class:`~fuzzyride.cosim.ride.CarRideMetrics`) ``aw_seat``, ``aw_pitch``,
  ``aw_roll``, ``av_total``, the worst corner's ``rms_tire_load_ratio`` and ``max_travel``
  (with the corners), stop contacts;
* a single bump of the car (:func:`bump_rows`, the plant's built-in bump of a
  :class:`~fuzzyride.cosim.runner.BumpRunner` on the car, the run of ``simulate``):
  ``peak_body_acc``, ``peak_travel``, ``peak_force`` of the worst corner (each the
  largest over the four corners, with the corner it is at), ``peak_seat_acc``,
  ``peak_pitch_acc``, ``peak_roll_acc``, X of each corner against the passive car's
  same corner on the same bump (``X``, and ``X_worst`` the largest), stop contacts.
  The quarter car's bumps are its sweeps (``compare --bumps``: X(0,5), a*).
"""

from __future__ import annotations

import math

from fuzzyride.fmus.vehicle import CORNERS

from .bumps import BumpResult
from .master import DEFAULT_STEP
from .runner import BumpRunner
from .vehicles import Vehicle

#: The worst-corner keys of a bump row (the corners' BumpResult fields).
BUMP_WORST = ("peak_body_acc", "peak_travel", "peak_force")
#: The worst-corner keys of a ride row (CarRideMetrics.corners' keys).
RIDE_WORST = ("rms_tire_load_ratio", "max_travel")


def _worst(values: dict[str, float]) -> tuple[str, float]:
    """The corner with the largest value (the first in CORNERS order on a tie)."""
    corner = max(CORNERS, key=lambda k: values[k])
    return corner, values[corner]


def bump_row(result: BumpResult, passive: BumpResult, design: str,
                 rear_design: str) -> dict:
    """The row of one car bump run (``result``) against the passive car's same bump."""
    row: dict = {"design": design, "rear_design": rear_design,
                 "amplitude": result.amplitude, "pattern": result.pattern,
                 "speed": result.speed}
    for key in BUMP_WORST:
        corner, value = _worst({k: getattr(r, key) for k, r in result.corners.items()})
        row[key], row[f"{key}_corner"] = value, corner
    row.update({f"peak_{name}": result.body[name]
                for name in ("seat_acc", "heave_acc", "pitch_acc", "roll_acc")})
    ratios = result.ratios(passive)
    row["X"] = {k: (None if not math.isfinite(x) else x) for k, x in ratios.items()}
    finite = [x for x in ratios.values() if math.isfinite(x)]
    row["X_worst"] = max(finite) if finite else None
    row.update(stop_contacts=result.stop_contacts, limit_hit=result.limit_hit)
    return row


def bump_rows(designs, amplitudes, vehicle: Vehicle, pattern: str | None = None, *,
              rear_design=None, fmus=None, step: float | str = DEFAULT_STEP,
              progress=None) -> list[dict]:
    """The bump rows of ``designs`` (Designs, None the passive car) at each of
    ``amplitudes`` [m] on the car ``vehicle`` in ``pattern`` (default axle),
    ``rear_design`` on the rear axle of every design (None: each design on all four
    corners). Each run is ``simulate``'s (from t = 0, the default stop time); the passive
    car runs once per amplitude. ``progress(done, total)`` after each run."""
    if not vehicle.is_car:
        raise ValueError("single bump rows are the car's: the quarter car's bumps are its "
                         "sweeps")
    opts = dict(vehicle=vehicle, fmus=fmus, step=step)
    controlled = [d for d in designs if d is not None]
    total = len(amplitudes) * (1 + len(controlled))
    done = 0
    rows = []
    opts["start_at_bump"] = False  # from t = 0, as simulate
    with BumpRunner(None, **opts) as open_loop:
        runners = {id(d): BumpRunner(d, rear_design=rear_design, **opts) for d in controlled}
        try:
            for a in amplitudes:
                passive = open_loop.run(a, pattern)
                done += 1
                if progress is not None:
                    progress(done, total)
                for d in designs:
                    if d is None:
                        rows.append(bump_row(passive, passive, "passive", "passive"))
                        continue
                    runner = runners[id(d)]
                    rows.append(bump_row(runner.run(a, pattern), passive, d.name,
                                         runner.rear_design.name))
                    done += 1
                    if progress is not None:
                        progress(done, total)
        finally:
            for runner in runners.values():
                runner.close()
    return rows


def ride_row(metrics) -> dict:
    """The row of one ride: the quarter car's RideMetrics as_dict(), the car's (a
    CarRideMetrics) its body's and seat's comfort and its worst corners."""
    if not hasattr(metrics, "corners"):
        return metrics.as_dict()
    row: dict = {"design": metrics.design, "rear_design": metrics.rear_design,
                 "road": metrics.road}
    for key in ("aw_seat", "aw_pitch", "aw_roll", "av_total", "vdv_seat"):
        row[key] = getattr(metrics, key)
    for key in RIDE_WORST:
        row[f"{key}_corner"], row[key] = metrics.worst(key)
    row["stop_contacts"] = metrics.stop_contacts
    return row
