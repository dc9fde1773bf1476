"""Designs: the rules, abscissas, lambda_i, rho_i, inner-loop settings and gains of a
fuzzy controller, stored as TOML or JSON and validated on load.

A design file (all lengths in metres, gains in N/m and N s/m)::

    name = "my-design"
    rules = 2
    c = [0.044539]            # m, m - 1 values
    d = [0.075609]            # m, m - 1 values
    lam = [1.0, 0.0]          # optional: performance weights of the rules
    rho = [34.7462, 37.3661]  # optional: effort bounds of the rules
    gains = [[k1, k2, k3, k4], [k1, k2, k3, k4]]   # optional if lam and rho are given

    [inner_loop]              # optional, SPEC §5 defaults
    lam_t = 1260.0
    lam_c = 2000.0
    k_c = 10.0
    F1 = 3291.5               # N

    [scheduling]              # optional, SPEC §10 readings
    envelope_tau = 0.2        # s; peak-hold envelope of |z1|; 0 schedules on h = |z1|
    fcmd_derivative = "difference"

    [synthesis]               # optional, SPEC §10 readings of the GH2 problem
    road_scale = 1.0          # m: length unit of r
    rho_bounds = "norm"       # rho bounds the norm, or "squared": its square
    common_q = false          # true: one shared Lyapunov matrix for all rules
    disturbance = "road"      # the paper's; "road-velocity": SPEC §13 (below)

A design of the road-velocity family (docs/road_velocity.md) adds to ``[synthesis]``::

    disturbance = "road-velocity"
    road_class = "C"          # ISO 8608 class A-H of the disturbance
    speed = 20.0              # m/s
    mu = [0.0, 0.0]           # road-holding weight of each rule (default zeros)

and leaves road_scale at 1.0 (the named road sets the scale). Its gains feed back the
tire deflection x_w - r as z3 (``Design.controller_z3``), so it must be wired to the
plant's tire deflection, not x_w. A design of the paper family writes none of these keys
(its files are written exactly as before the formulation existed).

Shipped designs (``fuzzyride/designs/*.toml``) are usable by name wherever a design is
asked for.
"""

from __future__ import annotations

import difflib
import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from fuzzyride.checks import check_int, is_number
from fuzzyride.errors import DesignError
from fuzzyride.fmus.interface import Z3_SOURCES, abscissa_name, gain_name
from fuzzyride.fmus.membership import check_abscissas
from fuzzyride.fmus.parameters import (
    DEFAULT_FCMD_DERIVATIVE,
    FCMD_DERIVATIVE_OPTIONS,
    MAX_RULES,
    InnerLoopParameters,
    PlantParameters,
)
from fuzzyride.synthesis.disturbance import (
    DEFAULT_DISTURBANCE,
    DEFAULT_ROAD_CLASS,
    DEFAULT_SPEED,
    DISTURBANCES,
    Formulation,
    check_road,
)
from fuzzyride.synthesis.options import DEFAULT_RHO_BOUNDS, DEFAULT_ROAD_SCALE, RHO_BOUNDS

DESIGN_DIR = Path(__file__).resolve().parent.parent / "designs"

_TOP_KEYS = ("name", "rules", "c", "d", "lam", "rho", "gains", "inner_loop", "scheduling",
             "synthesis", "description")
_INNER_KEYS = ("lam_t", "lam_c", "k_c", "F1")
_SCHED_KEYS = ("envelope_tau", "fcmd_derivative")
_SYNTH_KEYS = ("road_scale", "rho_bounds", "common_q", "disturbance", "road_class", "speed",
               "mu")
#: The [synthesis] keys that only the road-velocity formulation has.
_ROAD_VELOCITY_KEYS = ("road_class", "speed", "mu")
#: Default scheduling variable: a peak-hold envelope of |z1| decaying with 0.2 s, the
#: paper's "suspension travel amplitude" (docs/options.md, docs/readings.md).
DEFAULT_ENVELOPE_TAU = 0.2


@dataclass(frozen=True)
class Design:
    """A fuzzy controller design (SI units). ``gains`` is None until synthesized."""

    name: str
    c: tuple[float, ...]
    d: tuple[float, ...]
    lam: tuple[float, ...] | None = None
    rho: tuple[float, ...] | None = None
    gains: tuple[tuple[float, float, float, float], ...] | None = None
    inner: InnerLoopParameters = field(default_factory=InnerLoopParameters)
    envelope_tau: float = DEFAULT_ENVELOPE_TAU
    fcmd_derivative: str = FCMD_DERIVATIVE_OPTIONS[DEFAULT_FCMD_DERIVATIVE]
    road_scale: float = DEFAULT_ROAD_SCALE
    rho_bounds: str = DEFAULT_RHO_BOUNDS
    common_q: bool = False
    description: str = ""
    disturbance: str = DEFAULT_DISTURBANCE
    road_class: str = DEFAULT_ROAD_CLASS
    speed: float = DEFAULT_SPEED
    mu: tuple[float, ...] | None = None

    @property
    def rules(self) -> int:
        return len(self.c) + 1

    @property
    def formulation(self) -> Formulation:
        """The disturbance model of the design's GH2 problems (synthesis/disturbance.py)."""
        return Formulation(self.disturbance, self.road_class, self.speed)

    @property
    def mu_values(self) -> tuple[float, ...]:
        """The rules' road-holding weights [1] (zeros when not given)."""
        return self.mu if self.mu is not None else (0.0,) * self.rules

    @property
    def controller_z3(self) -> str:
        """What the controller's z3 input must carry for these gains: "x_w" (the paper's
        family) or "tire_deflection" (x_w - r, the road-velocity family). A wiring that
        connects anything else must refuse the design."""
        return self.formulation.controller_z3

    def with_gains(self, gains) -> Design:
        return replace(self, gains=tuple(tuple(float(k) for k in row) for row in gains))

    def controller_start_values(self) -> dict[str, float | int]:
        """Start values of the SuspensionController FMU for this design."""
        if self.gains is None:
            raise DesignError("no gains: synthesize the design first", field="gains",
                              source=self.name)
        values: dict[str, float | int] = {"n_rules": self.rules}
        for i, (ci, di) in enumerate(zip(self.c, self.d, strict=True), start=1):
            values[abscissa_name("c", i)] = ci
            values[abscissa_name("d", i)] = di
        for i, row in enumerate(self.gains, start=1):
            for j, k in enumerate(row, start=1):
                values[gain_name(i, j)] = k
        values.update(lam_t=self.inner.lam_t, lam_c=self.inner.lam_c, k_c=self.inner.k_c,
                      F1=self.inner.F1, envelope_tau=self.envelope_tau)
        codes = {v: k for k, v in FCMD_DERIVATIVE_OPTIONS.items()}
        values["fcmd_derivative"] = codes[self.fcmd_derivative]
        if self.controller_z3 != "x_w":  # z3 wired to the tire deflection (a master reads it)
            values["z3_source"] = Z3_SOURCES.index(self.controller_z3)
        return values

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "rules": self.rules}
        if self.description:
            out["description"] = self.description
        out["c"] = list(self.c)
        out["d"] = list(self.d)
        if self.lam is not None:
            out["lam"] = list(self.lam)
        if self.rho is not None:
            out["rho"] = list(self.rho)
        if self.gains is not None:
            out["gains"] = [list(r) for r in self.gains]
        out["inner_loop"] = {k: getattr(self.inner, k) for k in _INNER_KEYS}
        out["scheduling"] = {"envelope_tau": self.envelope_tau,
                             "fcmd_derivative": self.fcmd_derivative}
        out["synthesis"] = {"road_scale": self.road_scale, "rho_bounds": self.rho_bounds,
                            "common_q": self.common_q}
        if self.disturbance != DEFAULT_DISTURBANCE:
            out["synthesis"].update(disturbance=self.disturbance, road_class=self.road_class,
                                    speed=self.speed, mu=list(self.mu_values))
        return out

    def save(self, path: str | Path) -> Path:
        """Write the design as JSON (``.json``) or TOML (any other suffix)."""
        path = Path(path)
        if path.suffix == ".json":
            path.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        else:
            path.write_text(_to_toml(self.to_dict()))
        return path


def _to_toml(d: dict[str, Any]) -> str:
    def val(v: Any) -> str:
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {val(v)}")
    for k, v in tables:
        lines.append(f"\n[{k}]")
        lines.extend(f"{kk} = {val(vv)}" for kk, vv in v.items())
    return "\n".join(lines) + "\n"


def _unknown(key: str, allowed: tuple[str, ...], where: str, source: str) -> DesignError:
    close = difflib.get_close_matches(key, allowed, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return DesignError(f"unknown key{hint}; allowed: {', '.join(allowed)}",
                       field=f"{where}{key}", source=source)


def _number(v: Any, fld: str, source: str) -> float:
    if not is_number(v):
        raise DesignError(f"{v!r} is not a number", field=fld, source=source)
    x = float(v)
    if not math.isfinite(x):
        raise DesignError(f"{v!r} is not finite", field=fld, source=source)
    return x


def _numbers(v: Any, n: int, fld: str, source: str) -> tuple[float, ...]:
    if not isinstance(v, list):
        raise DesignError(f"must be a list of {n} numbers, got {v!r}", field=fld, source=source)
    if len(v) != n:
        raise DesignError(f"must have {n} values, has {len(v)}", field=fld, source=source)
    return tuple(_number(x, f"{fld}[{i + 1}]", source) for i, x in enumerate(v))


def design_from_dict(
    data: dict[str, Any], source: str = "design", plant: PlantParameters | None = None
) -> Design:
    """Validate a design given as a dict (the parsed file); raise DesignError naming the
    offending field."""
    plant = plant or PlantParameters()
    if not isinstance(data, dict):
        raise DesignError("a design must be a table of keys", source=source)
    for k in data:
        if k not in _TOP_KEYS:
            raise _unknown(k, _TOP_KEYS, "", source)
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise DesignError(f"{name!r} must be a non-empty string", field="name", source=source)
    if "rules" not in data:
        raise DesignError("missing", field="rules", source=source)
    m = data["rules"]
    try:
        check_int("rules", m, 1, MAX_RULES)
    except ValueError:
        raise DesignError(f"{m!r} must be an integer from 1 to {MAX_RULES}", field="rules",
                          source=source) from None
    for key in ("c", "d"):
        if key not in data and m > 1:
            raise DesignError(f"missing ({m - 1} abscissas in metres)", field=key, source=source)
    c = _numbers(data.get("c", []), m - 1, "c", source)
    d = _numbers(data.get("d", []), m - 1, "d", source)
    reason = check_abscissas(c, d, plant.z1_max)
    if reason:
        raise DesignError(reason, field="c/d", source=source)
    lam = rho = gains = None
    if "lam" in data:
        lam = _numbers(data["lam"], m, "lam", source)
        for i, x in enumerate(lam, start=1):
            if not 0.0 <= x <= 1.0:
                raise DesignError(f"{x} must be in [0, 1]", field=f"lam[{i}]", source=source)
        if m > 1 and (lam[0] != 1.0 or lam[-1] != 0.0):
            raise DesignError(f"lam[1] must be 1 and lam[{m}] must be 0, got {list(lam)}",
                              field="lam", source=source)
    if "rho" in data:
        rho = _numbers(data["rho"], m, "rho", source)
        for i, x in enumerate(rho, start=1):
            if not x > 0.0:
                raise DesignError(f"{x} must be > 0", field=f"rho[{i}]", source=source)
    if "gains" in data:
        g = data["gains"]
        if not isinstance(g, list) or len(g) != m:
            raise DesignError(f"must be {m} rows of 4 gains", field="gains", source=source)
        gains = tuple(_numbers(row, 4, f"gains[{i + 1}]", source) for i, row in enumerate(g))
    if gains is None and (lam is None or rho is None):
        raise DesignError("give either gains, or lam and rho to synthesize them",
                          field="gains", source=source)
    inner_d = data.get("inner_loop", {})
    if not isinstance(inner_d, dict):
        raise DesignError("must be a table", field="inner_loop", source=source)
    for k in inner_d:
        if k not in _INNER_KEYS:
            raise _unknown(k, _INNER_KEYS, "inner_loop.", source)
    defaults = InnerLoopParameters()
    inner_vals = {k: _number(inner_d.get(k, getattr(defaults, k)), f"inner_loop.{k}", source)
                  for k in _INNER_KEYS}
    for k in ("lam_t", "lam_c", "F1"):
        if inner_vals[k] <= 0:
            raise DesignError(f"{inner_vals[k]} must be > 0", field=f"inner_loop.{k}",
                              source=source)
    if inner_vals["k_c"] < 0:
        raise DesignError("must be >= 0", field="inner_loop.k_c", source=source)
    if inner_vals["F1"] >= plant.max_force:
        raise DesignError(f"{inner_vals['F1']} N must be < Ps*A_p = {plant.max_force:.6g} N",
                          field="inner_loop.F1", source=source)
    sched = data.get("scheduling", {})
    if not isinstance(sched, dict):
        raise DesignError("must be a table", field="scheduling", source=source)
    for k in sched:
        if k not in _SCHED_KEYS:
            raise _unknown(k, _SCHED_KEYS, "scheduling.", source)
    tau = _number(sched.get("envelope_tau", DEFAULT_ENVELOPE_TAU), "scheduling.envelope_tau",
                  source)
    if tau < 0:
        raise DesignError("must be >= 0 s", field="scheduling.envelope_tau", source=source)
    deriv = sched.get("fcmd_derivative", FCMD_DERIVATIVE_OPTIONS[DEFAULT_FCMD_DERIVATIVE])
    if deriv not in FCMD_DERIVATIVE_OPTIONS.values():
        raise DesignError(f"{deriv!r} must be one of {sorted(FCMD_DERIVATIVE_OPTIONS.values())}",
                          field="scheduling.fcmd_derivative", source=source)
    syn = data.get("synthesis", {})
    if not isinstance(syn, dict):
        raise DesignError("must be a table", field="synthesis", source=source)
    for k in syn:
        if k not in _SYNTH_KEYS:
            raise _unknown(k, _SYNTH_KEYS, "synthesis.", source)
    road_scale = _number(syn.get("road_scale", DEFAULT_ROAD_SCALE), "synthesis.road_scale",
                         source)
    if road_scale <= 0:
        raise DesignError("must be > 0 m", field="synthesis.road_scale", source=source)
    rho_bounds = syn.get("rho_bounds", DEFAULT_RHO_BOUNDS)
    if rho_bounds not in RHO_BOUNDS:
        raise DesignError(f"{rho_bounds!r} must be one of {list(RHO_BOUNDS)}",
                          field="synthesis.rho_bounds", source=source)
    common_q = syn.get("common_q", False)
    if not isinstance(common_q, bool):
        raise DesignError(f"{common_q!r} must be true or false", field="synthesis.common_q",
                          source=source)
    formulation = _formulation(syn, m, road_scale, source)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise DesignError("must be a string", field="description", source=source)
    return Design(name=name, c=c, d=d, lam=lam, rho=rho, gains=gains,
                  inner=InnerLoopParameters(**inner_vals), envelope_tau=tau,
                  fcmd_derivative=deriv, road_scale=road_scale, rho_bounds=rho_bounds,
                  common_q=common_q, description=description, **formulation)


def _formulation(syn: dict[str, Any], m: int, road_scale: float, source: str) -> dict:
    """The disturbance keys of a [synthesis] table, checked: {} for the paper's family (which
    may not carry the road-velocity keys), else disturbance, road_class, speed and mu."""
    disturbance = syn.get("disturbance", DEFAULT_DISTURBANCE)
    if disturbance not in DISTURBANCES:
        raise DesignError(f"{disturbance!r} must be one of {list(DISTURBANCES)}",
                          field="synthesis.disturbance", source=source)
    if disturbance == DEFAULT_DISTURBANCE:
        for k in _ROAD_VELOCITY_KEYS:
            if k in syn:
                raise DesignError("only with disturbance = \"road-velocity\"",
                                  field=f"synthesis.{k}", source=source)
        return {}
    if road_scale != DEFAULT_ROAD_SCALE:
        raise DesignError(f"must be {DEFAULT_ROAD_SCALE} with disturbance = \"road-velocity\" "
                          "(the named road sets the scale)", field="synthesis.road_scale",
                          source=source)
    road_class = syn.get("road_class", DEFAULT_ROAD_CLASS)
    speed = _number(syn.get("speed", DEFAULT_SPEED), "synthesis.speed", source)
    if not isinstance(road_class, str):
        raise DesignError(f"{road_class!r} must be an ISO 8608 class A-H",
                          field="synthesis.road_class", source=source)
    try:
        road_class, speed = check_road(road_class, speed)
    except ValueError as exc:
        fld = "synthesis.speed" if "speed" in str(exc) else "synthesis.road_class"
        raise DesignError(str(exc), field=fld, source=source) from None
    mu = _numbers(syn.get("mu", [0.0] * m), m, "synthesis.mu", source)
    for i, x in enumerate(mu, start=1):
        if not x >= 0.0:
            raise DesignError(f"{x} must be >= 0", field=f"synthesis.mu[{i}]", source=source)
    return {"disturbance": disturbance, "road_class": road_class, "speed": speed, "mu": mu}


def shipped_designs() -> list[str]:
    """Names of the designs shipped with the package."""
    return sorted(p.stem for p in DESIGN_DIR.glob("*.toml"))


def load_design(ref: str | Path, plant: PlantParameters | None = None) -> Design:
    """Load a design by shipped name (e.g. ``paper-C2fs``), from a TOML/JSON file, or a
    member of a Pareto front (``front.json#INDEX``, written by ``tune --pareto``)."""
    member = _front_member(str(ref))
    if member is not None:
        return member
    path = Path(ref)
    if not path.is_file():
        shipped = DESIGN_DIR / f"{ref}.toml"
        if shipped.is_file():
            path = shipped
        else:
            names = shipped_designs()
            close = difflib.get_close_matches(str(ref), names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise DesignError(
                f"no design file or shipped design named {str(ref)!r}{hint}; shipped: "
                f"{', '.join(names) or 'none'}", source=str(ref))
    text = path.read_bytes()
    try:
        if path.suffix == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text.decode("utf-8"))
    except (json.JSONDecodeError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DesignError(f"cannot parse: {exc}", source=str(path)) from None
    design = design_from_dict(data, source=str(path), plant=plant)
    if design.gains is not None and design.lam is not None and design.rho is not None:
        check_gains_agree(design, plant, source=str(path))
    return design


def _front_member(ref: str) -> Design | None:
    """The design of ``FILE#INDEX`` (a tune --pareto front.json); None when ref is not of
    that form; DesignError for a file that is not a front or an index it does not hold."""
    file, sep, index = ref.rpartition("#")
    if not sep or not Path(file).is_file():
        return None
    try:
        doc = json.loads(Path(file).read_bytes())
        members = doc["members"] if doc.get("format") == "fuzzyride-front" else None
    except (json.JSONDecodeError, UnicodeDecodeError, AttributeError, KeyError):
        members = None
    if members is None:
        raise DesignError("not a Pareto front (front.json of fuzzyride tune --pareto)",
                          source=file)
    if not index.isdigit() or int(index) >= len(members):
        raise DesignError(f"#{index}: the front has members 0 to {len(members) - 1}",
                          source=file)
    return design_from_dict(members[int(index)]["design"], source=ref)


#: Largest difference between a file's gains and those its lam and rho give, relative to
#: the largest gain of the rule. Not tighter: the interior-point solution of an LMI moves
#: with the machine's floating point (tuned-m3's second rule comes out 1.2e-4 of its
#: largest gain, 2.3e-3 of one entry, off the file's on another CPU; the other shipped
#: rules within 5e-7); a gain edited by hand moves by far more.
GAINS_RTOL = 1e-3


def check_gains_agree(design: Design, plant: PlantParameters | None = None,
                      source: str = "design") -> None:
    """A design with gains and with lam and rho is ambiguous unless the gains are the
    ones lam and rho synthesize (as ``fuzzyride tune`` and ``synthesize --out`` write
    them): DesignError naming the difference otherwise."""
    fresh = synthesize_design(replace(design, gains=None), plant).gains
    worst = max(max(abs(k - f) for k, f in zip(row, frow, strict=True))
                / max(max(abs(f) for f in frow), 1e-12)
                for row, frow in zip(design.gains, fresh, strict=True))
    if worst > GAINS_RTOL:
        raise DesignError(
            f"the gains differ from those lam and rho synthesize (by up to {worst:.3g} "
            "of the rule's largest gain): remove gains to synthesize them from lam and "
            "rho, or remove lam and rho to use the gains as given", field="gains",
            source=source)


def synthesize_rule_gains(design: Design, plant: PlantParameters | None = None):
    """GH2 results of the design's rules (SPEC §7) under the design's readings: a list of
    :class:`~fuzzyride.synthesis.gh2.GH2Result`, one per rule, with the shared Q when
    ``design.common_q``. Raises DesignError when lam or rho is missing and SynthesisError
    when a rule's LMI is infeasible or inaccurate."""
    if design.lam is None or design.rho is None:
        raise DesignError("lam and rho are needed to synthesize gains", field="lam/rho",
                          source=design.name)
    from .common import synthesize_common
    from .gh2 import synthesize_rules

    if design.common_q:
        return list(synthesize_common(design.lam, design.rho, plant,
                                      road_scale=design.road_scale,
                                      rho_bounds=design.rho_bounds,
                                      formulation=design.formulation,
                                      mus=design.mu_values).rules)
    return synthesize_rules(design.lam, design.rho, plant, road_scale=design.road_scale,
                            rho_bounds=design.rho_bounds, formulation=design.formulation,
                            mus=design.mu_values)


def synthesize_design(design: Design, plant: PlantParameters | None = None) -> Design:
    """The design with its rules' GH2 gains (see :func:`synthesize_rule_gains`)."""
    return design.with_gains([r.K for r in synthesize_rule_gains(design, plant)])


def resolve_design(ref: str | Path | Design, plant: PlantParameters | None = None) -> Design:
    """Load a design (name, file or object) and synthesize its gains if it has none."""
    design = ref if isinstance(ref, Design) else load_design(ref, plant)
    if design.gains is None:
        design = synthesize_design(design, plant)
    return design
