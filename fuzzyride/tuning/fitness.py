"""Fitness of a candidate: a function of its metrics per named scenario (SPEC §8).

An evaluation maps scenario names (``bump:0.05``, ``bump:0.11``, ...) to metrics; a
fitness names the scenarios it reads (``scenarios``) and turns their metrics into J (to be
maximised) and its terms. :class:`PaperFitness` is the paper's J and the default; any
frozen, picklable object with the same two members can replace it (``TuningSettings``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from fuzzyride.cosim.scenarios import bump_scenario, scenario_amplitude
from fuzzyride.fmus.vehicle import VEHICLE_UNITS, VehicleParameters

from .scenario_set import as_variant, bump_on, ride_on

#: Bump amplitudes of the paper's fitness [m].
SMALL_BUMP = 0.05
LARGE_BUMP = 0.11


class ScenarioMetrics(Protocol):
    """What a fitness reads of one scenario: X (closed/open-loop peak |x_b''|, 1) and the
    peak travel [m]."""

    X: float
    peak_travel: float


class Fitness(Protocol):
    """A fitness over named scenarios (see the module docstring)."""

    @property
    def scenarios(self) -> tuple[str, ...]: ...

    def __call__(self, metrics: Mapping[str, ScenarioMetrics], z1_max: float
                 ) -> tuple[float, tuple[float, ...]]: ...

    def describe(self) -> dict: ...


def fitness_terms(X5: float, X11: float, Z1: float, z1_max: float) -> tuple[float, float, float]:
    """(J1, J2, J3) of SPEC §8 for X(5 cm), X(11 cm) (closed/open-loop peak |x_b''|
    ratios, 1) and the peak travel Z1 [m] at 11 cm, with rattle-space limit z1_max [m]."""
    for name, v in (("X5", X5), ("X11", X11), ("Z1", Z1)):
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"{name} = {v!r} must be a finite number >= 0")
    if not (math.isfinite(z1_max) and z1_max > 0.0):
        raise ValueError(f"z1_max = {z1_max!r} m must be a finite number > 0")
    J1 = 1500.0 * X5 if X5 < 1.0 / 3.0 else (1500.0 / 3.0) * (3.0 * X5) ** 4
    J2 = 0.0 if X11 <= 2.0 / 3.0 else 100.0 * (1.5 * X11 - 1.0)
    J3 = 1e6 if z1_max - Z1 < 1e-4 * z1_max else 0.0
    return J1, J2, J3


def fitness(X5: float, X11: float, Z1: float, z1_max: float) -> float:
    """The paper's fitness J = 1 / (J1 + J2 + J3) (SPEC §8), to be maximised.

    The exact forms of J1 and J2 are read from a garbled PDF; this reading makes both
    continuous (J1 = 500 and J2 = 0 at the thresholds X = 1/3 and X = 2/3). Any
    module-level function with this signature can replace it (``PaperFitness(function=)``).
    """
    total = math.fsum(fitness_terms(X5, X11, Z1, z1_max))
    return math.inf if total == 0.0 else 1.0 / total


def check_small_bumps(bumps: Sequence[float]) -> None:
    """Raise ValueError unless every small bump is a finite amplitude in (0, 11 cm) [m]."""
    for a in bumps:
        if not (math.isfinite(a) and 0.0 < a < LARGE_BUMP):
            raise ValueError(f"small bump {a!r} m must be > 0 and < {LARGE_BUMP} m")


@dataclass(frozen=True)
class PaperFitness:
    """The paper's J over bump scenarios: J1 of the largest X over ``small`` (the 5 cm bump;
    with extra small bumps, closer to X(0,5)), J2 of X at ``large`` (11 cm), J3 of the
    peak travel at ``large``. ``function`` J(X_small, X_large, Z1, z1_max) is a module-level
    function (picklable); its terms are always :func:`fitness_terms`'s."""

    small: tuple[str, ...] = (bump_scenario(SMALL_BUMP),)
    large: str = bump_scenario(LARGE_BUMP)
    function: Callable[[float, float, float, float], float] = fitness

    def __post_init__(self):
        if not self.small:
            raise ValueError("the paper's fitness needs at least one small-bump scenario")
        for name in (*self.small, self.large):
            scenario_amplitude(name)  # ValueError for a name that is not a bump
        check_small_bumps([scenario_amplitude(n) for n in self.small])

    @classmethod
    def with_small_bumps(cls, amplitudes: Sequence[float] = (),
                         function: Callable[[float, float, float, float], float] = fitness
                         ) -> PaperFitness:
        """The paper's J, with extra small bumps [m] whose X joins X(5 cm) in J1 (the
        largest counts); () is the paper's J."""
        check_small_bumps(amplitudes)
        small = (bump_scenario(SMALL_BUMP), *(bump_scenario(a) for a in amplitudes))
        return cls(small=small, function=function)

    @property
    def scenarios(self) -> tuple[str, ...]:
        """The scenarios to simulate, in order: 5 cm, 11 cm, then the extra small bumps."""
        return (self.small[0], self.large, *self.small[1:])

    @property
    def small_bumps(self) -> tuple[float, ...]:
        """The extra small-bump amplitudes [m] (beyond 5 cm)."""
        return tuple(scenario_amplitude(n) for n in self.small[1:])

    def __call__(self, metrics: Mapping[str, ScenarioMetrics], z1_max: float
                 ) -> tuple[float, tuple[float, float, float]]:
        """(J, (J1, J2, J3)) of the metrics by scenario name; ValueError or ArithmeticError
        for metrics the fitness cannot judge."""
        X_small = max(metrics[n].X for n in self.small)
        large = metrics[self.large]
        J = float(self.function(X_small, large.X, large.peak_travel, z1_max))
        return J, fitness_terms(X_small, large.X, large.peak_travel, z1_max)

    def describe(self) -> dict:
        f = self.function
        out = {"fitness_function": f"{f.__module__}.{f.__qualname__}"}
        if self.small_bumps:  # only when on, as the paper's J has none
            out["small_bumps"] = list(self.small_bumps)
        return out


# ------------------------------------------------------------------ robust objectives
#: Cost per unit of X_max_mid above 1 (J4 of the robust fitness; J2's slope over X(11 cm)
#: is 150, so a mid-range bump that doubles the passive peak costs 100).
MID_WEIGHT = 100.0
#: Cost per m/s^2 of a_w on the ride (J5; a_w 0.68 m/s^2, paper-C2fs on class C at
#: 20 m/s, costs 680 - of the order of J1 at X(0,5) = 0.4).
RIDE_WEIGHT = 1000.0
#: The ride values of a candidate not driven on the road (infeasible on the bumps).
NOT_DRIVEN = 1e9
#: The objectives and limits a robust fitness knows: (worst over the variants of) ...
OBJECTIVES = {
    "X_0_5": "the largest X over the small bumps",
    "X_max_mid": "the largest X over the mid-range bumps",
    "X_11": "X at the large bump",
    "aw": "a_w on the ride [m/s^2]",
    "tire_load": "the RMS dynamic tire load ratio on the ride",
    "lift_off": "the lift-off fraction on the ride",
    "aw_seat": "the car's a_w at the seat on the ride [m/s^2] (the full car only)",
    "av_total": "the car's vibration total value at the seat on the ride [m/s^2] (the "
                "full car only)",
}
#: The car's comfort objectives (a robust fitness of ``vehicle`` "full"); on the car,
#: aw, tire_load and lift_off are the worst corner's.
CAR_OBJECTIVES = ("aw_seat", "av_total")
RIDE_OBJECTIVES = ("aw", "tire_load", "lift_off", *CAR_OBJECTIVES)
#: The vehicles a robust fitness judges: the quarter car, or the full car (its variants
#: the body's and corners': DEFAULT_CAR_VARIANTS).
VEHICLES = ("quarter", "full")
#: The robust fitness's default plant variants: the nominal car, 40 kg lighter and
#: 60 kg heavier (SPEC §11's payload range 250-350 kg).
DEFAULT_VARIANTS = ((), (("Mb", 250.0),), (("Mb", 350.0),))


def payload(scale: float, body=None) -> tuple[tuple[str, float], ...]:
    """The car's payload variant: ``body`` (default the default car) with its mass and
    both inertias times ``scale`` (the radii of gyration kept)."""
    b = body or VehicleParameters()
    # 12 digits: 1160 kg x 250/290 is 1000 kg in the scenario names, not 999.9999999999999
    return tuple(sorted((name, float(f"{getattr(b, name) * scale:.12g}"))
                        for name in ("mass", "Ixx", "Iyy")))


#: The car's default variants: the quarter car's payload (each corner 250 and 350 kg
#: instead of 290) on the whole body: mass and inertias times 250/290 and 350/290.
DEFAULT_CAR_VARIANTS = ((), payload(250.0 / 290.0), payload(350.0 / 290.0))
#: What each plant variant runs besides the large bump (``on_variants``); the rest comes
#: from the nominal car. Default "large": the payload moves a* most (docs/robust.md) and
#: X over the small bumps least, and a robust run keeps to an hour on 2 cores.
VARIANT_SCOPES = {"large": (), "bumps": ("bumps",), "all": ("bumps", "ride")}
#: The ride when an objective or limit needs one and none is given (``tune --ride``):
#: class C at 20 m/s over 50 m, road seed 1 (benchmarks/ride_length.py: it ranks designs
#: as the 200 m ride of the ride tables does, in a quarter of the time).
DEFAULT_RIDE = ("C", 20.0, 50.0, 1)
DEFAULT_SMALL = (0.03, 0.05)
DEFAULT_MID = (0.065, 0.08)


@dataclass(frozen=True)
class RobustFitness:
    """A worst case over plant variants of bumps over the whole range and, optionally, a
    ride (docs/tuning.md "Robust objectives").

    For each plant variant v (the nominal car with ``variants[k]`` changed; the open loop
    of X is the passive car of v; by default (``on_variants`` "large") a variant runs only
    the large bump and takes the other values from the nominal car, "bumps" runs every
    bump on every variant, "all" the ride too):

        X_0_5(v) = max X over ``small`` [m],   X_max_mid(v) = max X over ``mid`` [m],
        X_11(v), Z1(v) at ``large`` [m],       a_w(v), tire load, lift-off on ``ride``
        cost(v) = J1(X_0_5) + J2(X_11) + J3(Z1) + J4 + J5 + J6
        J4 = MID_WEIGHT max(0, X_max_mid - 1)   J5 = RIDE_WEIGHT a_w (with a ride, else 0)
        J6 = 1e6 (1 + excess) for each ``limits`` entry (name, bound) exceeded

    and the cost is the worst cost(v) (J = 1 / cost, terms those of the worst variant).
    ``vehicle`` "full" (``tune --vehicle full``): the metrics are the car's (X, Z1 of the
    worst corner; aw, tire_load, lift_off the worst corner's on the ride), J5 charges the
    seat's a_w (``aw_seat``), the objectives aw_seat and av_total join, and the only
    variant is the nominal car.
    With ``objectives`` (names of :data:`OBJECTIVES`, each the worst over the variants)
    the fitness is also a multi-objective problem for NSGA-II (:meth:`objectives_of`):
    the constraints are no stop contact at ``large`` on any variant and the ``limits``.
    """

    small: tuple[float, ...] = DEFAULT_SMALL
    mid: tuple[float, ...] = DEFAULT_MID
    large: float = LARGE_BUMP
    variants: tuple[tuple[tuple[str, float], ...], ...] = DEFAULT_VARIANTS
    ride: tuple[str, float, float, int] | None = None  # (class, m/s, m, road seed)
    objectives: tuple[str, ...] = ()
    limits: tuple[tuple[str, float], ...] = ()
    on_variants: str = "large"
    vehicle: str = "quarter"

    def __post_init__(self):
        if self.vehicle not in VEHICLES:
            raise ValueError(f"vehicle {self.vehicle!r} is not one of {', '.join(VEHICLES)}")
        if self.on_variants not in VARIANT_SCOPES:
            raise ValueError(f"on_variants {self.on_variants!r} is not one of "
                             f"{', '.join(VARIANT_SCOPES)}")
        if not self.small or not self.mid:
            raise ValueError("a robust fitness needs small and mid-range bumps")
        check_small_bumps(self.small)
        for a in (*self.mid, self.large):
            if not (math.isfinite(a) and 0.0 < a <= 0.5):
                raise ValueError(f"bump {a!r} m must be > 0 and <= 0.5 m")
        if self.vehicle == "full" and self.variants is DEFAULT_VARIANTS:
            object.__setattr__(self, "variants", DEFAULT_CAR_VARIANTS)
        if not self.variants or self.variants[0] != ():
            raise ValueError("the first plant variant of a robust fitness is the nominal "
                             "car, ()")
        object.__setattr__(self, "variants", tuple(as_variant(v) for v in self.variants))
        names = (*self.objectives, *(k for k, _ in self.limits))
        for name in names:
            if name not in OBJECTIVES:
                raise ValueError(f"objective {name!r} is not one of {', '.join(OBJECTIVES)}")
        car_only = [n for n in names if n in CAR_OBJECTIVES]
        if car_only and self.vehicle != "full":
            raise ValueError(f"{', '.join(car_only)}: the car's seat comfort, only with the "
                             "full car (--vehicle full)")
        body = sorted({k for v in self.variants for k, _ in v if k in VEHICLE_UNITS})
        if body and self.vehicle != "full":
            raise ValueError(f"{body[0]} is the car's body: plant variants of it only with "
                             "the full car (--vehicle full)")
        if self.vehicle == "full" and any(k == "Mb" for v in self.variants for k, _ in v):
            raise ValueError("Mb: the car has no Mb; its sprung mass is the body's mass "
                             "(a variant of mass, Ixx, Iyy: its payload)")
        if len(set(self.objectives)) != len(self.objectives):
            raise ValueError(f"objectives {list(self.objectives)} name one twice")
        if any(n in RIDE_OBJECTIVES for n in names) and self.ride is None:
            raise ValueError(f"{', '.join(n for n in names if n in RIDE_OBJECTIVES)} "
                             "need a ride (RobustFitness(ride=(class, speed, length, seed)))")
        # the scenario names of every variant, made once (read on every evaluation);
        # not a field: equality, hash and repr stay those of the fields
        object.__setattr__(self, "_by_variant", tuple(self._make_names(v)
                                                      for v in self.variants))

    def _make_names(self, variant) -> tuple[list[str], list[str], str, str | None]:
        """The scenarios giving each of a variant's values (the nominal car's where the
        variant does not run its own, :attr:`on_variants`); ValueError for a bad road."""
        scope = VARIANT_SCOPES[self.on_variants]

        def on(kind):
            return variant if kind in scope else ()

        small = [bump_on(a, on("bumps")) for a in self.small]
        mid = [bump_on(a, on("bumps")) for a in self.mid]
        ride = ride_on(*self.ride, on("ride")) if self.ride is not None else None
        return small, mid, bump_on(self.large, variant), ride

    @property
    def scenarios(self) -> tuple[str, ...]:
        """Every variant's scenarios; the nominal car's 5 cm bump (when it is a small
        bump) and large bump first, as in the paper's fitness, the rides last."""
        out = []
        for small, mid, large, ride in self._by_variant:
            out += [*small, *mid, large] + ([ride] if ride else [])
        first = [n for n in (bump_scenario(SMALL_BUMP), bump_scenario(self.large))
                 if n in out]
        bumps = [n for n in out if not n.startswith("ride:")]
        return tuple(dict.fromkeys([*first, *bumps, *(n for n in out if n not in bumps)]))

    @property
    def n_obj(self) -> int:
        return len(self.objectives)

    def _bump_rows(self, metrics: Mapping[str, ScenarioMetrics], z1_max: float):
        """Each variant's bump values with its ride's scenario name (None without a ride)."""
        for variant, (small, mid, large, ride) in zip(self.variants, self._by_variant,
                                                      strict=True):
            row = {"X_0_5": max(metrics[n].X for n in small),
                   "X_max_mid": max(metrics[n].X for n in mid),
                   "X_11": metrics[large].X, "Z1": metrics[large].peak_travel}
            z1 = dict(variant).get("z1_max", z1_max)
            row["stop_margin"] = z1 * (1.0 - 1e-4) - row["Z1"]  # < 0: hit the stop
            yield row, ride

    def per_variant(self, metrics: Mapping[str, ScenarioMetrics], z1_max: float
                    ) -> list[dict[str, float]]:
        """The values of :data:`OBJECTIVES` (and Z1, the peak travel at the large bump
        [m], and the stop margin [m]) for each variant."""
        out = []
        for row, ride in self._bump_rows(metrics, z1_max):
            if ride is not None and ride in metrics:
                r = metrics[ride]
                row.update(aw=r.aw_body_acc, tire_load=r.rms_tire_load_ratio,
                           lift_off=r.lift_off_fraction)
                if self.vehicle == "full":
                    row.update(aw_seat=r.aw_seat, av_total=r.av_total)
            elif ride is not None:  # not driven (see bumps_feasible)
                row.update(aw=NOT_DRIVEN, tire_load=NOT_DRIVEN, lift_off=NOT_DRIVEN)
                if self.vehicle == "full":
                    row.update(aw_seat=NOT_DRIVEN, av_total=NOT_DRIVEN)
            out.append(row)
        return out

    def _cost(self, row: Mapping[str, float]) -> tuple[float, ...]:
        z1 = row["Z1"] + row["stop_margin"]  # z1_max (1 - 1e-4)
        J1, J2, J3 = fitness_terms(row["X_0_5"], row["X_11"], row["Z1"], z1 / (1.0 - 1e-4))
        J4 = MID_WEIGHT * max(0.0, row["X_max_mid"] - 1.0)
        comfort = "aw_seat" if self.vehicle == "full" else "aw"
        J5 = (RIDE_WEIGHT * row[comfort] if row.get(comfort, NOT_DRIVEN) != NOT_DRIVEN
              else 0.0)
        J6 = sum(1e6 * (1.0 + (row[k] - b) / max(abs(b), 1e-12))
                 for k, b in self.limits if row[k] > b and row[k] != NOT_DRIVEN)
        return J1, J2, J3, J4, J5, J6

    @property
    def rides(self) -> tuple[str, ...]:
        """The ride scenarios (simulated last, and only for a candidate the bumps find
        feasible: :meth:`bumps_feasible`)."""
        return tuple(n for n in self.scenarios if n.startswith("ride:"))

    def bumps_feasible(self, metrics: Mapping[str, ScenarioMetrics], z1_max: float) -> bool:
        """Whether the bumps of ``metrics`` leave the candidate feasible: no stop contact
        at the large bump on any variant, every limit on a bump value kept. A candidate
        that is not is not driven on the road (its ride saves a few seconds, its cost
        and constraints come from the bumps alone: 1e6 and more already, and NSGA-II
        ranks infeasible candidates by their constraints only); its ride objectives
        read NOT_DRIVEN."""
        return not any(row["stop_margin"] < 0
                       or any(row[k] > b for k, b in self.limits if k in row)
                       for row, _ in self._bump_rows(metrics, z1_max))

    def __call__(self, metrics: Mapping[str, ScenarioMetrics], z1_max: float
                 ) -> tuple[float, tuple[float, ...]]:
        costs = [self._cost(row) for row in self.per_variant(metrics, z1_max)]
        worst = max(costs, key=math.fsum)
        total = math.fsum(worst)
        return (math.inf if total == 0.0 else 1.0 / total), worst

    def objectives_of(self, metrics: Mapping[str, ScenarioMetrics], z1_max: float
                      ) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(F, G) for NSGA-II: each objective's worst over the variants (minimised) and
        the constraints (feasible where <= 0): the stop at the large bump on every
        variant [m of travel past the limit], then each limit's excess."""
        rows = self.per_variant(metrics, z1_max)
        F = tuple(max(r[n] for r in rows) for n in self.objectives)
        G = (max(-r["stop_margin"] for r in rows),
             *(max(r[k] for r in rows if r[k] != NOT_DRIVEN) - b
               if any(r[k] != NOT_DRIVEN for r in rows) else 0.0 for k, b in self.limits))
        return F, G

    def describe(self) -> dict:
        return {"fitness": "robust", "small": list(self.small), "mid": list(self.mid),
                "large": self.large, "variants": [dict(v) for v in self.variants],
                "ride": list(self.ride) if self.ride else None,
                "objectives": list(self.objectives),
                "limits": {k: b for k, b in self.limits}, "on_variants": self.on_variants,
                # the car (the settings' "vehicle" says which): J5 charges the seat's a_w
                **({"comfort": "aw_seat"} if self.vehicle == "full" else {})}
