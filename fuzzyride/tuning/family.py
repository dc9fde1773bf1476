"""The design family a tuning run searches (SPEC §8, §13; docs/road_velocity.md, "Tuning the
family").

The family is the base design's formulation (``TuningSettings.base``; no base: the paper's):

* ``"road"``, the paper's: genes c, d, lam, rho; the GH2 problems see the road displacement;
* ``"road-velocity"``: the same genes and mu_1..mu_m (``SearchSpace.mu_range``); the GH2
  problems see the road velocity of the base design's named road (class and speed: fixed by
  the run, not genes), and every candidate's controller reads the tire deflection as z3
  (``z3_source`` 1 in its start values).
"""

from __future__ import annotations

import dataclasses

from fuzzyride.synthesis.design import Design
from fuzzyride.synthesis.disturbance import DEFAULT_DISTURBANCE, Formulation, check_road
from fuzzyride.synthesis.options import DEFAULT_ROAD_SCALE

from .space import SearchSpace


def base_formulation(base: Design | None) -> Formulation:
    """The family of a run with this base design (None: the paper's)."""
    return base.formulation if base is not None else Formulation()


def check_family(space: SearchSpace, base: Design | None) -> None:
    """ValueError (one line) when the space's genes and the base design's family differ."""
    f = base_formulation(base)
    if f.road_velocity and not space.n_mu:
        raise ValueError(f"{base.name}: a road-velocity base design needs a space with mu "
                         "genes (SearchSpace(mu_range=...))")
    if space.n_mu and not f.road_velocity:
        raise ValueError("a space with mu genes searches the road-velocity family: give a "
                         "base design with disturbance = 'road-velocity'")


def family_base(base: Design | None, disturbance: str | None, road_class: str | None = None,
                speed: float | None = None) -> Design | None:
    """The base design of a run of ``disturbance`` (None: the base's own family) on the
    named road (None: the base's road, else class C at 20 m/s): ``base`` with its readings
    and that formulation, or a design of default readings when there is no base. The paper's
    family takes no road (ValueError). The base's rules, c, d, lam, rho, mu and gains are
    not used by the tuning (the candidates replace them)."""
    family = disturbance or (base.disturbance if base is not None else DEFAULT_DISTURBANCE)
    if family == DEFAULT_DISTURBANCE:
        if road_class is not None or speed is not None:
            raise ValueError("a road class and speed are the road-velocity family's: add "
                             "--disturbance road-velocity")
        if base is not None and base.formulation.road_velocity:
            raise ValueError(f"{base.name} is of the road-velocity family; the paper's "
                             "family needs a base of the paper's (disturbance 'road')")
        return base
    if base is None:
        base = Design(name="defaults", c=(0.01,), d=(0.02,), lam=(1.0, 0.0), rho=(1.0, 1.0))
    elif not base.formulation.road_velocity and base.road_scale != DEFAULT_ROAD_SCALE:
        raise ValueError(f"{base.name}: road_scale {base.road_scale!r} m is the paper's unit "
                         "of r; the road-velocity family is scaled by its named road")
    own = base.formulation if base.formulation.road_velocity else Formulation(family)
    road_class, speed = check_road(own.road_class if road_class is None else road_class,
                                   own.speed if speed is None else speed)
    return dataclasses.replace(base, disturbance=family, road_class=road_class, speed=speed,
                               mu=None, gains=None)
