"""The full car in the tuning (``tune --vehicle full``): what its settings add.

With :class:`CarTuning` in the settings (``TuningSettings(car=...)``) the vehicle of every
scenario is the car (``TuningSettings.vehicle``): a bump scenario ``bump:A`` runs the one
BumpRunner on the car over the bump of amplitude A [m] in ``pattern`` (default axle: both
front wheels meet the paper's bump, the rear ones a wheelbase later) at the car's speed,
a ride scenario ``ride:CLASS,SPEED,LENGTH,SEED`` the one ride on two correlated ISO 8608
tracks (cosim/tracks.py); both are scored as the quarter car's (scores.py: the worst
corner's, so the paper's J judges the worst corner). Plant variants change the body
(mass, Ixx, Iyy, a, b, ...) and every corner (``TuningSettings.vehicle``:
``Vehicle.with_changes``).

One design runs on all four corners or, ``per_axle``, the front design on the front axle
and the rear design on the rear axle (the genes: space.AxleSpace).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fuzzyride.checks import check_positive
from fuzzyride.cosim.vehicles import DEFAULT_SPEED, check_pattern, check_vehicle
from fuzzyride.fmus.vehicle import VehicleParameters

#: The bump pattern of the car's tuning: both front wheels, then both rear ones.
PATTERN = "axle"


@dataclass(frozen=True)
class CarTuning:
    """What a tuning run on the full car adds to its settings.

    Attributes:
        vehicle: the body and its geometry (VehicleParameters); its ``corner`` must be the
            settings' plant (TuningSettings checks), the corner of all four wheels
        speed: the car's speed over the bumps [m/s]: the rear wheels meet a bump
            (a + b) / speed after the front ones
        per_axle: a front and a rear design (the genes twice) instead of one design on
            all four corners
        pattern: the bump pattern of every bump scenario (default axle)
    """

    vehicle: VehicleParameters = field(default_factory=VehicleParameters)
    speed: float = DEFAULT_SPEED
    per_axle: bool = False
    pattern: str = PATTERN

    def __post_init__(self):
        check_vehicle(self.vehicle)  # ValueError (one line)
        object.__setattr__(self, "speed", check_positive("speed", self.speed, "m/s"))
        check_pattern(self.pattern)

    def describe(self) -> dict:
        """JSON-able (the run's settings, the checkpoint's check)."""
        return {"model": "full", "body": self.vehicle.as_dict(), "speed": self.speed,
                "pattern": self.pattern, "per_axle": self.per_axle}


