"""The files a tuning run leaves: the best design, its metrics, the history, a plot."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fuzzyride.files import atomic_write
from fuzzyride.plots import plot_convergence, plot_front

from .driver import TuningResult


@dataclass(frozen=True)
class TuningFiles:
    design: Path
    metrics: Path
    history: Path
    plot: Path
    front: Path | None = None  # a multi-objective run's front.json (.csv, .png beside it)
    rear_design: Path | None = None  # the full car per axle: the rear axle's best-rear.toml


FRONT_FORMAT = "fuzzyride-front"
#: The rear axle's design of a per-axle run on the full car (best.toml: the front axle's).
REAR_FILE = "best-rear.toml"


def save_tuning(result: TuningResult, out_dir: str | Path,
                references: dict | None = None) -> TuningFiles:
    """Write what a run leaves into ``out_dir``: ``best.toml`` (the design with its gains,
    :meth:`Design.save`), ``best.metrics.json`` (its metrics and the run's settings),
    ``history.json`` (per generation) and ``convergence.png``; for a multi-objective run
    also the front (:func:`save_front`). The full car per axle: ``best.toml`` is the front
    axle's design and ``best-rear.toml`` the rear axle's (the metrics name both)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    design = result.design.save(out / "best.toml")
    rear = (result.rear_design.save(out / REAR_FILE) if result.rear_design is not None
            else None)
    metrics = atomic_write(out / "best.metrics.json",
                           json.dumps(_jsonable(result.metrics()), indent=2) + "\n")
    history = atomic_write(out / "history.json",
                           json.dumps([r.to_dict() for r in result.history], indent=2) + "\n")
    plot = plot_convergence(result.history, out / "convergence.png")
    front = save_front(result, out, references) if result.front else None
    return TuningFiles(design=design, metrics=metrics, history=history, plot=plot,
                       front=front, rear_design=rear)


def front_members(result: TuningResult) -> list[dict]:
    """The front of a multi-objective run as JSON-able members: index, objectives by
    name, constraints, J and cost of the robust fitness, the design (with gains: a design
    file's content; the full car per axle: the front axle's, and ``rear_design`` the rear
    axle's) and the metrics by scenario."""
    names = result.settings.fitness.objectives
    out = []
    for i, ev in enumerate(result.front):
        designs = [dataclasses.replace(d, name=f"{d.name}-front{i}",
                                       description=f"member {i} of the Pareto front of "
                                       f"{d.name} (fuzzyride tune --pareto)")
                   for d in result.settings.designs(ev.x, gains=ev.gains)]
        out.append({"index": i, "objectives": dict(zip(names, ev.objectives, strict=True)),
                    "constraints": list(ev.constraints), "J": ev.J, "cost": ev.cost,
                    "x": list(ev.x), "design": designs[0].to_dict(),
                    **({"rear_design": designs[1].to_dict()} if len(designs) > 1 else {}),
                    "scenarios": {k: v.as_dict() for k, v in ev.scenarios.items()}})
    return out


def save_front(result: TuningResult, out: Path, references: dict | None = None) -> Path:
    """``front.json`` (format fuzzyride-front: objectives, constraints, members; a member
    loads as a design with ``front.json#INDEX``), ``front.csv`` (one row per member) and
    ``front.png`` (each pair of objectives; the dominated feasible evaluations in grey;
    ``references``: name -> objectives row of reference designs, starred)."""
    names = list(result.settings.fitness.objectives)
    members = front_members(result)
    doc = {"format": FRONT_FORMAT, "objectives": names,
           "constraints": ["stop_large_bump", *(f"{k}<={b!r}" for k, b in
                                                result.settings.fitness.limits)],
           "design": result.design.name, "evaluations": result.evaluations,
           "references": references or {}, "members": members,
           "settings": result.settings.describe()}
    path = atomic_write(out / "front.json", json.dumps(_jsonable(doc), indent=2) + "\n")
    lines = [",".join(["index", *names, "J", *result.settings.genes.names])]
    for m in members:
        lines.append(",".join(repr(float(v)) if not isinstance(v, int) else str(v) for v in
                              (m["index"], *m["objectives"].values(), m["J"], *m["x"])))
    atomic_write(out / "front.csv", "\n".join(lines) + "\n")
    on_front = {ev.x for ev in result.front}
    others = [ev.objectives for ev in result.feasible if ev.x not in on_front]
    plot_front(names, [ev.objectives for ev in result.front], others,
               [(k, list(v)) for k, v in (references or {}).items()], out / "front.png",
               title=f"{result.design.name}: Pareto front, {len(members)} of "
               f"{result.evaluations} evaluations")
    return path


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
