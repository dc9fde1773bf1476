"""The GA's search space (SPEC §8): the variables of an m-rule design and their encoding.

Encoding (all variables in [0, 1] except log10 rho):

* the 2(m-1) abscissas p_1..p_n = c_1, d_1, c_2, ..., d_(m-1) are decoded in order:
  p_k = p_(k-1) + f_k (z1_max - p_(k-1)), p_0 = 0, with f_k = 1 - (1 - u_k)^(1/(n-k+1)).
  Every u in [0, 1]^n gives 0 <= p_1 <= ... <= p_n <= z1_max, and u uniform gives the
  abscissas the distribution of n sorted uniform samples on [0, z1_max] (no crowding).
  Only the strict c_i < d_i can fail (u = 0 at a d): that candidate is penalised;
* lam_2..lam_(m-1) directly in [0, 1] (lam_1 = 1, lam_m = 0);
* log10 rho_i in [log10 rho_min, log10 rho_max] for i = 1..m;
* the road-velocity family only (SPEC §13, ``mu_range`` set): mu_1..mu_m directly in
  [mu_min, mu_max], after the rho genes. The paper's family has no mu genes: its vector,
  and everything computed from it, is that of the four items above.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fuzzyride.checks import check_int
from fuzzyride.fmus.parameters import MAX_RULES, PlantParameters
from fuzzyride.synthesis.design import Design

#: Default search range of rho_i (log scale); the paper's values are 28-96.
DEFAULT_RHO_RANGE = (1.0, 1000.0)

#: Default search range of rho_i for the road-velocity family: there rho bounds the RMS of
#: F / 13 kN on the named road (docs/road_velocity.md), 1e-3 to 1 is 13 N to 13 kN RMS; on
#: class C at 20 m/s a lam = 0 rule's K1 reaches paper-C2fs's travel rule (-1.1e5 N/m) near
#: rho = 0.04, and a lam = 1 rule's gains stop changing above about 0.1.
ROAD_VELOCITY_RHO_RANGE = (1e-3, 1.0)

#: Default search range of mu_i (road-velocity family; docs/road_velocity.md, "The mu
#: trade-off of one rule"): below mu* (about 0.07 for a comfort rule on class C at 20 m/s)
#: mu changes nothing, and at mu = 1 the rule is already 1.6 times as harsh as the passive
#: car for a 30 % lower tire load; 0 (no road-holding channel) is in the range.
MU_RANGE = (0.0, 1.0)


@dataclass(frozen=True)
class SearchSpace:
    """The GA's variables for a design of ``rules`` rules (see the module docstring).

    Attributes:
        rules: number m of rules, 2 to MAX_RULES
        z1_max: upper end of the abscissas [m]
        rho_min, rho_max: search range of every rho_i (searched as log10 rho)
        mu_range: None (the paper's family: no mu genes) or (mu_min, mu_max), the search
            range of every mu_i of the road-velocity family (searched linearly)
    """

    rules: int
    z1_max: float = PlantParameters().z1_max
    rho_min: float = DEFAULT_RHO_RANGE[0]
    rho_max: float = DEFAULT_RHO_RANGE[1]
    mu_range: tuple[float, float] | None = None

    def __post_init__(self):
        check_int("rules", self.rules, 2, MAX_RULES)
        if not (math.isfinite(self.z1_max) and self.z1_max > 0):
            raise ValueError(f"z1_max = {self.z1_max!r} m must be a finite number > 0")
        if not (math.isfinite(self.rho_min) and math.isfinite(self.rho_max)
                and 0 < self.rho_min < self.rho_max):
            raise ValueError(f"rho range ({self.rho_min!r}, {self.rho_max!r}) must satisfy "
                             "0 < rho_min < rho_max, both finite")
        if self.mu_range is not None:
            try:
                lo, hi = (float(v) for v in self.mu_range)
            except (TypeError, ValueError):
                raise ValueError(f"mu_range {self.mu_range!r} must be two numbers "
                                 "(mu_min, mu_max)") from None
            if not (math.isfinite(hi) and 0.0 <= lo < hi):
                raise ValueError(f"mu range ({lo!r}, {hi!r}) must satisfy 0 <= mu_min < "
                                 "mu_max, both finite")
            object.__setattr__(self, "mu_range", (lo, hi))

    @property
    def n_mu(self) -> int:
        """Number of mu genes: one per rule for the road-velocity family, else 0."""
        return self.rules if self.mu_range is not None else 0

    @property
    def n_abscissas(self) -> int:
        return 2 * (self.rules - 1)

    @property
    def n_var(self) -> int:
        return self.n_abscissas + (self.rules - 2) + self.rules + self.n_mu

    @property
    def names(self) -> tuple[str, ...]:
        m = self.rules
        ab = [f"u_{k}{i}" for i in range(1, m) for k in ("c", "d")]
        return (*ab, *(f"lam{i}" for i in range(2, m)),
                *(f"log10_rho{i}" for i in range(1, m + 1)),
                *(f"mu{i}" for i in range(1, self.n_mu + 1)))

    @property
    def xl(self) -> np.ndarray:
        return np.array([0.0] * (self.n_abscissas + self.rules - 2)
                        + [math.log10(self.rho_min)] * self.rules
                        + [self.mu_range[0] if self.n_mu else 0.0] * self.n_mu)

    @property
    def xu(self) -> np.ndarray:
        return np.array([1.0] * (self.n_abscissas + self.rules - 2)
                        + [math.log10(self.rho_max)] * self.rules
                        + [self.mu_range[1] if self.n_mu else 0.0] * self.n_mu)

    def decode(self, x: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...],
                                                 tuple[float, ...], tuple[float, ...]]:
        """(c, d, lam, rho) of a variable vector; abscissas in metres. Does not check the
        strict c_i < d_i (see :func:`check_abscissas`)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_var,) or not np.all(np.isfinite(x)):
            raise ValueError(f"x must be {self.n_var} finite numbers, got {x!r}")
        n, m = self.n_abscissas, self.rules
        u = np.clip(x[:n], 0.0, 1.0)
        p, prev = [], 0.0
        for k in range(n):
            f = 1.0 - (1.0 - u[k]) ** (1.0 / (n - k))
            prev = min(prev + f * (self.z1_max - prev), self.z1_max)
            p.append(float(prev))
        lam = (1.0, *(float(v) for v in np.clip(x[n:n + m - 2], 0.0, 1.0)), 0.0)
        rho = tuple(float(10.0 ** v) for v in x[n + m - 2:n + 2 * m - 2])
        return tuple(p[0::2]), tuple(p[1::2]), lam, rho

    def decode_mu(self, x: Sequence[float]) -> tuple[float, ...] | None:
        """mu_1..mu_m of a variable vector (clipped to mu_range), None without mu genes."""
        if not self.n_mu:
            return None
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_var,) or not np.all(np.isfinite(x)):
            raise ValueError(f"x must be {self.n_var} finite numbers, got {x!r}")
        lo, hi = self.mu_range
        return tuple(float(v) for v in np.clip(x[self.n_var - self.n_mu:], lo, hi))

    def encode(self, c: Sequence[float], d: Sequence[float], lam: Sequence[float],
               rho: Sequence[float], mu: Sequence[float] | None = None) -> np.ndarray:
        """The inverse of :meth:`decode` and :meth:`decode_mu` (for ordered abscissas in
        [0, z1_max]); ``mu`` is needed with mu genes and refused without."""
        m, n = self.rules, self.n_abscissas
        if not (len(c) == len(d) == m - 1 and len(lam) == len(rho) == m):
            raise ValueError(f"need {m - 1} c, {m - 1} d, {m} lam and {m} rho values")
        if (mu is None) != (not self.n_mu) or (mu is not None and len(mu) != m):
            raise ValueError(f"need {m} mu values" if self.n_mu else
                             "mu values without mu genes (the paper's family)")
        p = [v for pair in zip(c, d, strict=True) for v in pair]
        u, prev = [], 0.0
        for k, pk in enumerate(p):
            room = self.z1_max - prev
            f = 0.0 if room <= 0 else min(max((pk - prev) / room, 0.0), 1.0)
            u.append(1.0 - (1.0 - f) ** (n - k))
            prev = pk
        return np.array([*u, *lam[1:-1], *(math.log10(r) for r in rho), *(mu or ())],
                        dtype=float)

    def to_dict(self) -> dict:
        """The space as JSON-able data (the paper's family: without ``mu_range``)."""
        out = dataclasses.asdict(self)
        if self.mu_range is None:
            del out["mu_range"]
        else:
            out["mu_range"] = list(self.mu_range)
        return out


@dataclass(frozen=True)
class AxleSpace:
    """The genes of two designs (``tune --vehicle full --per-axle``): the front axle's,
    then the rear axle's, each a ``design`` space's vector (module docstring)."""

    design: SearchSpace

    @property
    def rules(self) -> int:
        return self.design.rules

    @property
    def n_var(self) -> int:
        return 2 * self.design.n_var

    @property
    def names(self) -> tuple[str, ...]:
        return (*(f"front.{n}" for n in self.design.names),
                *(f"rear.{n}" for n in self.design.names))

    @property
    def xl(self) -> np.ndarray:
        return np.concatenate([self.design.xl, self.design.xl])

    @property
    def xu(self) -> np.ndarray:
        return np.concatenate([self.design.xu, self.design.xu])

    def split(self, x: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """(front genes, rear genes) of ``x``; ValueError for a vector of another size."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_var,):
            raise ValueError(f"x must be {self.n_var} numbers (front then rear), got {x!r}")
        n = self.design.n_var
        return x[:n], x[n:]

    def to_dict(self) -> dict:
        return {"per_axle": True, **self.design.to_dict()}


def embed_design(design: Design, space: SearchSpace | AxleSpace) -> np.ndarray:
    """x of ``design`` in the m-rule ``space`` (m >= the design's rules; an AxleSpace: the
    design on both axles). A design with fewer rules is embedded exactly: its last rule is
    repeated, and the transitions between the copies (which blend identical gains, so
    change nothing) are spread evenly between its last abscissa and z1_max. A space with
    mu genes takes designs of the road-velocity family only (its mu within the range), a
    space without only the paper's (ValueError otherwise)."""
    if isinstance(space, AxleSpace):
        x = embed_design(design, space.design)
        return np.concatenate([x, x])
    m, k = space.rules, design.rules
    if design.lam is None or design.rho is None:
        raise ValueError(f"{design.name}: an initial design needs lam and rho")
    if k > m:
        raise ValueError(f"{design.name} has {k} rules, more than the {m} searched")
    if design.formulation.road_velocity != bool(space.n_mu):
        wanted = "road-velocity" if space.n_mu else "road"
        raise ValueError(f"{design.name}: a design of the {design.disturbance!r} family, the "
                         f"space searches the {wanted!r} family")
    lo, hi = space.rho_min, space.rho_max
    if not all(lo <= r <= hi for r in design.rho):
        raise ValueError(f"{design.name}: rho {list(design.rho)} outside the search range "
                         f"[{lo}, {hi}]")
    mu = list(design.mu_values) if space.n_mu else None
    if mu is not None and not all(space.mu_range[0] <= v <= space.mu_range[1] for v in mu):
        raise ValueError(f"{design.name}: mu {mu} outside the search range "
                         f"{list(space.mu_range)}")
    c, d = list(design.c), list(design.d)
    lam, rho = list(design.lam), list(design.rho)
    extra = m - k
    if extra:
        start = d[-1] if d else 0.0
        pts = [start + (space.z1_max - start) * j / (2 * extra + 1)
               for j in range(1, 2 * extra + 1)]
        c += pts[0::2]
        d += pts[1::2]
        lam += [lam[-1]] * extra
        rho += [rho[-1]] * extra
        if mu is not None:
            mu += [mu[-1]] * extra
    return space.encode(c, d, lam, rho, mu)
