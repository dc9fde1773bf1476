"""Membership functions of the fuzzy rules (SPEC §6), shared by the controller FMU and plots.

The rules are parameterised by the free abscissas c_1 < d_1 <= c_2 < d_2 <= ... of the
m - 1 transitions, in metres of suspension travel amplitude h = |z1|. Each transition
[c_i, d_i] is the 7th-order smoothstep p(x) = 35x^4 - 84x^5 + 70x^6 - 20x^7, whose first
three derivatives vanish at both ends. Standard library only (runs inside the FMU).
"""

from __future__ import annotations

import math
from collections.abc import Sequence


def smoothstep7(h: float, q: float, s: float) -> float:
    """p_{q,s}(h): 0 for h <= q, 1 for h >= s, the 7th-order smoothstep in between."""
    if h <= q:
        return 0.0
    if h >= s:
        return 1.0
    x = (h - q) / (s - q)
    x4 = x * x * x * x
    p = x4 * (35.0 + x * (-84.0 + x * (70.0 - 20.0 * x)))
    # rounding lifts the polynomial above 1 for some x near 1 (by up to ~5e-15): clamped,
    # or 1 - p would make a membership negative
    return p if p < 1.0 else 1.0


def memberships(h: float, c: Sequence[float], d: Sequence[float]) -> list[float]:
    """mu_1..mu_m at travel amplitude h [m] for transitions (c_i, d_i), m = len(c) + 1."""
    m = len(c) + 1
    if m == 1:
        return [1.0]
    rises = [smoothstep7(h, c[i], d[i]) for i in range(m - 1)]
    mu = [1.0 - rises[0]]
    for i in range(1, m - 1):
        mu.append(rises[i - 1] * (1.0 - rises[i]))
    mu.append(rises[m - 2])
    return mu


def normalized_memberships(h: float, c: Sequence[float], d: Sequence[float]) -> list[float]:
    """eta_i = mu_i / sum_j mu_j (SPEC §6). With d_i <= c_(i+1) the sum is already 1."""
    mu = memberships(h, c, d)
    total = math.fsum(mu)
    return [v / total for v in mu]


def check_abscissas(c: Sequence[float], d: Sequence[float], z1_max: float) -> str | None:
    """Return a reason if the abscissas are not 0 <= c1 < d1 <= c2 < ... < d_(m-1) <= z1_max,
    else None. Names the offending abscissa with 1-based indices."""
    if len(c) != len(d):
        return f"{len(c)} c abscissas but {len(d)} d abscissas"
    prev = 0.0
    for i, (ci, di) in enumerate(zip(c, d), start=1):
        if not (math.isfinite(ci) and math.isfinite(di)):
            return f"c{i} = {ci!r} m, d{i} = {di!r} m must be finite"
        if ci < prev:
            which = "0" if i == 1 else f"d{i - 1} = {prev:.6g} m"
            return f"c{i} = {ci:.6g} m must be >= {which}"
        if not ci < di:
            return f"c{i} = {ci:.6g} m must be < d{i} = {di:.6g} m"
        prev = di
    if c and prev > z1_max:
        return f"d{len(d)} = {prev:.6g} m must be <= z1_max = {z1_max:.6g} m"
    return None
