"""Readings of the paper's open choices (SPEC §10) and how well each reproduces its results.

A :class:`Reading` fixes the choices the paper leaves open, all at once:

* ``road_scale`` [m]: the length unit of r in the GH2 problem (1.0 = metres);
* ``rho_bounds``: ``"squared"`` (rho bounds ||T_eF||_2^2) or ``"norm"`` (rho bounds ||T_eF||_2);
* ``envelope_tau`` [s]: 0 schedules on h = |z1|, > 0 on a peak-hold envelope of |z1|;
* ``fcmd_derivative``: ``"difference"`` or ``"zero"`` (how dF_cmd/dt is formed);
* ``F1`` [N]: the inner loop's saturation level, None for the design's own (0.95 Ps A_p).

:func:`apply_reading` gives a design under a reading (gains re-synthesized),
:func:`evaluate_reading` its X(0,5), the 11 cm check and optionally a*, and
:func:`readings_table` / :func:`format_table` compare readings against the paper's values
(:data:`PAPER_RESULTS`). Amplitudes are in metres throughout; X is dimensionless.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

from fuzzyride.cosim.scenarios import A_STAR_TOL, BumpRunner, PassiveResults, bracket_a_star
from fuzzyride.fmus.parameters import FCMD_DERIVATIVE_OPTIONS, PlantParameters
from fuzzyride.synthesis.design import RHO_BOUNDS, Design, synthesize_design

from .results import PAPER_RESULTS

#: Coarse grid of small bump amplitudes [m] for X(0,5).
COARSE_AMPLITUDES = (0.005, 0.01, 0.02, 0.03, 0.04, 0.05)

#: Upper end [m] of the a* search when a = a_star_check does not hit the limit.
A_STAR_SEARCH_LIMIT = 0.3

RunnerFactory = Callable[[Design | None], Any]
"""Makes a bump runner for a design (None: passive): a context manager with
``run(amplitude [m]) -> BumpResult``. The default is :class:`BumpRunner`."""


@dataclass(frozen=True)
class Reading:
    """One reading of the paper's open choices (SPEC §10). Units: m, s, N."""

    road_scale: float = 1.0
    rho_bounds: str = "squared"
    envelope_tau: float = 0.0
    fcmd_derivative: str = "difference"
    F1: float | None = None

    def __post_init__(self):
        if not (math.isfinite(self.road_scale) and self.road_scale > 0):
            raise ValueError(f"road_scale must be > 0 m, got {self.road_scale!r}")
        if self.rho_bounds not in RHO_BOUNDS:
            raise ValueError(f"rho_bounds must be one of {RHO_BOUNDS}, got {self.rho_bounds!r}")
        if not (math.isfinite(self.envelope_tau) and self.envelope_tau >= 0):
            raise ValueError(f"envelope_tau must be >= 0 s, got {self.envelope_tau!r}")
        if self.fcmd_derivative not in FCMD_DERIVATIVE_OPTIONS.values():
            raise ValueError(f"fcmd_derivative must be one of "
                             f"{sorted(FCMD_DERIVATIVE_OPTIONS.values())}, "
                             f"got {self.fcmd_derivative!r}")
        if self.F1 is not None and not (math.isfinite(self.F1) and self.F1 > 0):
            raise ValueError(f"F1 must be > 0 N or None, got {self.F1!r}")

    @property
    def label(self) -> str:
        """Short label, e.g. ``s=0.05 m, norm, tau=0 s, diff, F1=0.95``; F1 as a fraction
        of Ps A_p of the paper's plant, and only when given."""
        parts = [f"s={self.road_scale:g} m", self.rho_bounds, f"tau={self.envelope_tau:g} s",
                 "diff" if self.fcmd_derivative == "difference" else "dF=0"]
        if self.F1 is not None:
            parts.append(f"F1={self.F1 / PlantParameters().max_force:.3g}")
        return ", ".join(parts)

    @classmethod
    def with_f1_fraction(cls, fraction: float, **kw) -> Reading:
        """A reading with F1 = fraction * Ps A_p (the paper's plant) [N]."""
        return cls(F1=fraction * PlantParameters().max_force, **kw)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def apply_reading(design: Design, reading: Reading) -> Design:
    """``design`` under ``reading``, with its gains re-synthesized (SPEC §7).

    Raises DesignError if the design has no lam/rho and SynthesisError if a rule's LMI is
    infeasible or its solution fails verification."""
    inner = design.inner if reading.F1 is None else replace(design.inner, F1=reading.F1)
    changed = replace(design, road_scale=reading.road_scale, rho_bounds=reading.rho_bounds,
                      envelope_tau=reading.envelope_tau,
                      fcmd_derivative=reading.fcmd_derivative, inner=inner, gains=None)
    return synthesize_design(changed)


def _error(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def evaluate_reading(
    design: Design,
    reading: Reading,
    small_amplitudes: Sequence[float] = COARSE_AMPLITUDES,
    *,
    a_star_check: float = 0.11,
    a_star: bool = False,
    a_star_tol: float = 5 * A_STAR_TOL,
    refine: int = 0,
    runner_factory: RunnerFactory | None = None,
    passive: PassiveResults | None = None,
) -> dict[str, Any]:
    """X(0,5) and the travel check of ``design`` under ``reading``.

    Args:
        design: a design with lam and rho (its own gains are replaced)
        reading: the reading to apply
        small_amplitudes: grid of bump amplitudes [m] for X(0,5) (values > 0)
        a_star_check: amplitude [m] at which the travel limit must not be hit (11 cm)
        a_star: also bracket a* by bisection to ``a_star_tol`` [m]
        refine: levels of local refinement of the maximum of X: each level evaluates the
            midpoints on either side of the current argmax (2 runs per level)
        runner_factory: makes bump runners (default :class:`BumpRunner`)
        passive: shared cache of passive peaks (default: a new one)

    Returns a JSON-ready dict: ``design``, ``reading`` (its fields), ``label``, ``gains``
    [N/m, N s/m, N/m, N s/m], ``curve`` (amplitude [m], X, peak_travel [m], limit_hit per
    evaluated amplitude, sorted), ``X_0_5`` and ``a_at_max`` [m], ``hit_check`` and
    ``travel_check`` [m] at ``a_star_check``, ``a_star`` [m] (no hit) and
    ``a_star_bracket`` when asked (a_star None if no hit up to :data:`A_STAR_SEARCH_LIMIT`),
    ``error`` (None, or the synthesis/simulation failure as a string) and ``seconds``.
    Never raises for a failed synthesis or simulation.
    """
    t0 = time.perf_counter()
    factory = runner_factory or BumpRunner
    passive = passive or PassiveResults(runner_factory=lambda: factory(None))
    out: dict[str, Any] = {
        "design": design.name, "reading": reading.to_dict(), "label": reading.label,
        "gains": None, "curve": [], "X_0_5": None, "a_at_max": None, "a_star_check": a_star_check,
        "hit_check": None, "travel_check": None, "error": None,
    }
    grid = sorted({float(a) for a in small_amplitudes})
    if not grid or grid[0] <= 0:
        raise ValueError("small_amplitudes must be a non-empty list of amplitudes > 0 m")
    try:
        applied = apply_reading(design, reading)
    except Exception as exc:  # noqa: BLE001 - recorded, never raised
        out["error"] = "synthesis: " + _error(exc)
        out["seconds"] = time.perf_counter() - t0
        return out
    out["gains"] = [list(row) for row in applied.gains]
    curve: dict[float, dict[str, Any]] = {}
    try:
        passive.fill(grid + [a_star_check])
        with factory(applied) as runner:

            def point(a: float) -> dict[str, Any]:
                if a not in curve:
                    r = runner.run(a)
                    curve[a] = {"amplitude": a, "X": r.peak_body_acc / passive.peak(a),
                                "peak_travel": r.peak_travel, "limit_hit": r.limit_hit}
                return curve[a]

            for a in grid:
                point(a)
            spacing = min((b - a for a, b in zip(grid, grid[1:], strict=False)),
                          default=grid[0]) / 2
            for _ in range(refine):
                best = max(curve.values(), key=lambda p: p["X"])["amplitude"]
                for a in (best - spacing, best + spacing):
                    if 0 < a <= grid[-1] + 1e-12:
                        point(a)
                spacing /= 2
            top = max(curve.values(), key=lambda p: p["X"])
            out["X_0_5"], out["a_at_max"] = top["X"], top["amplitude"]
            check = runner.run(a_star_check)
            out["hit_check"], out["travel_check"] = check.limit_hit, check.peak_travel
            if a_star:
                out["a_star_bracket"] = _bracket_a_star(runner.run, grid, curve, check,
                                                        a_star_check, a_star_tol)
                out["a_star"] = out["a_star_bracket"][0] if out["a_star_bracket"] else None
    except Exception as exc:  # noqa: BLE001 - recorded, never raised
        out["error"] = "simulation: " + _error(exc)
    out["curve"] = [curve[a] for a in sorted(curve)]
    out["seconds"] = time.perf_counter() - t0
    return out


def _bracket_a_star(run, grid, curve, check, a_check, tol) -> list[float] | None:
    """(no hit, hit) bracket of a* [m] from the grid and the check amplitude, or None if
    nothing up to the search limit hits (amplitudes tried 1 cm apart above the check)."""
    hits = {a: curve[a]["limit_hit"] for a in grid}
    hits[a_check] = check.limit_hit
    bracket, found = bracket_a_star(run, hits, tol, next_above=lambda a: a + 0.01,
                                    limit=A_STAR_SEARCH_LIMIT)
    return list(bracket) if found else None


def readings_table(
    designs: Sequence[Design],
    readings: Sequence[Reading],
    small_amplitudes: Sequence[float] = COARSE_AMPLITUDES,
    *,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    runner_factory: RunnerFactory | None = None,
    passive: PassiveResults | None = None,
    **kw,
) -> list[dict[str, Any]]:
    """:func:`evaluate_reading` for every (reading, design) pair, readings outermost.

    ``on_row`` is called with each row as soon as it is computed (e.g. to save progress);
    further keywords (``a_star_check``, ``a_star``, ``refine`` ...) go to
    :func:`evaluate_reading`. Each row also gets ``paper_X_0_5`` and ``gap`` (X_0_5 minus
    the paper's value) when the design is one of :data:`PAPER_RESULTS`."""
    passive = passive or PassiveResults(runner_factory=lambda: (runner_factory or BumpRunner)(None))
    rows = []
    for reading in readings:
        for design in designs:
            row = evaluate_reading(design, reading, small_amplitudes,
                                   runner_factory=runner_factory, passive=passive, **kw)
            paper = PAPER_RESULTS.get(design.name)
            row["paper_X_0_5"] = paper["X_0_5"] if paper else None
            row["gap"] = (row["X_0_5"] - paper["X_0_5"]
                          if paper and row["X_0_5"] is not None else None)
            rows.append(row)
            if on_row:
                on_row(row)
    return rows


def reading_score(rows: Iterable[dict[str, Any]]) -> float:
    """RMS gap of X(0,5) to the paper over the rows of one reading, plus 1 per row that
    failed or hits the limit at the check amplitude (inf if no row has a gap)."""
    gaps, penalty = [], 0.0
    for r in rows:
        if r.get("error") or r.get("gap") is None:
            penalty += 1.0
            continue
        gaps.append(r["gap"])
        penalty += 1.0 if r.get("hit_check") else 0.0
    if not gaps:
        return math.inf
    return math.sqrt(sum(g * g for g in gaps) / len(gaps)) + penalty


def format_table(rows: Sequence[dict[str, Any]], *, sort: bool = False) -> str:
    """Markdown table, one line per reading: per design X(0,5) (gap to the paper) and the
    check result (``ok`` or ``HIT``, peak travel in cm), then the score of
    :func:`reading_score`. ``sort`` orders the readings by score."""
    designs: list[str] = []
    by_label: dict[str, dict[str, dict[str, Any]]] = {}
    for r in rows:
        if r["design"] not in designs:
            designs.append(r["design"])
        by_label.setdefault(r["label"], {})[r["design"]] = r
    labels = list(by_label)
    if sort:
        labels.sort(key=lambda lb: reading_score(by_label[lb].values()))
    short = [d.removeprefix("paper-") for d in designs]
    head = ["reading"]
    for name, d in zip(short, designs, strict=True):
        paper = PAPER_RESULTS.get(d)
        ref = f" (paper {paper['X_0_5']:.3f})" if paper else ""
        head += [f"{name} X(0,5){ref}", f"{name} check"]
    head.append("score")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for lb in labels:
        cells = [lb]
        for d in designs:
            r = by_label[lb].get(d)
            if r is None:
                cells += ["", ""]
            elif r.get("error") and r.get("X_0_5") is None:
                cells += [f"error: {r['error'].split(':')[0]}", ""]
            else:
                gap = f" ({r['gap']:+.3f})" if r.get("gap") is not None else ""
                cells.append(f"{r['X_0_5']:.3f}{gap}")
                if r.get("hit_check") is None:
                    cells.append(f"error: {r['error'].split(':')[0]}" if r.get("error") else "")
                else:
                    flag = "HIT" if r["hit_check"] else "ok"
                    cells.append(f"{flag} {100 * r['travel_check']:.2f}")
        cells.append(f"{reading_score(by_label[lb].values()):.3f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
