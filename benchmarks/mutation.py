"""Mutation campaign over the physics and decision core, with cosmic-ray; a benchmark, not a
test (not in the default CI run).

    pip install cosmic-ray            # not a project dependency: only this script needs it
    python benchmarks/mutation.py [--modules membership quarter_car ...] [--limit N]
        [--out benchmarks/results/mutation.json] [--survivors-only] [--work /tmp/mut]

Each module is mutated in a COPY of the repository (``--work``/repo; the tree this script
sits in is never touched): cosmic-ray writes one mutant at a time into the copy's file,
runs the module's targeted test selection there (``PYTHONPATH`` = the copy, FMUs in
``--work``/fmus; the tests that build FMUs rebuild them from the mutated sources, since
their staleness check hashes the sources) and restores the file. A mutant is killed when
the selection fails (or runs past the timeout), survived when it passes.

Operators (cosmic-ray's core set, narrowed to the ones that make sense for float code):
arithmetic + - * / (and ** // % replaced by those), comparisons < <= > >= == != (and
is/is not swapped), and/or swapped, True/False swapped, ``not`` added to conditions or
removed, unary minus removed, numbers +-1 (so an index [0] becomes [1] or [-1]),
break/continue swapped, for loops with zero iterations. Bitwise replacements, decorator
removal and cosmic-ray's variable replacer/inserter (random) are left out.

For modules with a ``functions`` list only the mutants inside those functions are run.
``--survivors-only`` runs again just the survivors recorded in ``--out`` (after new tests
were added): the earlier counts are kept in the module's ``before`` entry.

Writes ``--out`` (JSON: per module mutants, killed, survived, timeouts, incompetent, each
survivor's location, operator and diff) and the same name with .md (a table); entries of
modules not run this time are kept.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable
CR = str(Path(PY).parent / "cosmic-ray")

#: module -> its targeted tests (each selection runs in well under 20 s unmutated) and,
#: optionally, the functions (or Class.method) whose mutants are run
MODULES: dict[str, dict] = {
    "membership": {
        "path": "fuzzyride/fmus/membership.py",
        "tests": ["tests/fmus/test_membership.py", "tests/fmus/test_properties.py",
                  "tests/fmus/test_control_law.py", "tests/fmus/test_mutants.py"],
    },
    "quarter_car": {
        "path": "fuzzyride/fmus/quarter_car.py",
        "tests": ["tests/fmus/test_quarter_car.py", "tests/fmus/test_properties.py",
                  "tests/fmus/test_control_law.py", "tests/fmus/test_mutants.py"],
    },
    "control_law": {
        "path": "fuzzyride/fmus/control_law.py",
        "tests": ["tests/fmus/test_control_law.py", "tests/fmus/test_properties.py",
                  "tests/fmus/test_mutants.py",
                  "tests/cosim/test_stepping.py::test_the_controller_hint_follows_its_loops",
                  "tests/cosim/test_stepping.py::"
                  "test_hold_compensation_predicts_z2_at_the_step_midpoint",
                  "tests/cosim/test_stepping.py::"
                  "test_hold_compensation_2_also_takes_the_valve_at_the_predicted_force"],
    },
    "scenarios": {
        "path": "fuzzyride/cosim/scenarios.py",
        "tests": ["tests/cosim/test_mutants.py",
                  "tests/cosim/test_closed_loop.py", "-k",
                  "mutant or a_star or sweep or stop_is_engaged or diverged"],
        "functions": ["bump_metrics", "find_a_star", "bracket_a_star", "SweepResult.X_max_mid",
                      "SweepResult.X_max_over"],
    },
    "gh2": {
        "path": "fuzzyride/synthesis/gh2.py",
        "tests": ["tests/synthesis/test_mutants.py", "tests/synthesis/test_gh2.py",
                  "-m", "not slow"],
        "functions": ["_verify", "verified_candidate"],
    },
    # the LMI assembly of gh2: the synthesizer (parameters, variables, passes) and the
    # scaled coordinates and LMIs of one rule it builds from frames.py
    "gh2_lmi": {
        "path": "fuzzyride/synthesis/gh2.py",
        "tests": ["tests/synthesis/test_mutants.py", "tests/synthesis/test_gh2.py",
                  "-m", "not slow"],
        "functions": ["GH2Synthesizer.__init__", "GH2Synthesizer._solve_in",
                      "GH2Synthesizer.solve"],
    },
    "gh2_frames": {
        "path": "fuzzyride/synthesis/frames.py",
        "tests": ["tests/synthesis/test_mutants.py", "tests/synthesis/test_gh2.py",
                  "-m", "not slow"],
        "functions": ["Frame.data", "Frame.gain", "fixed_frame", "principal_frame", "sym",
                      "rule_constraints"],
    },
}

KEEP_OPERATORS = re.compile(
    r"core/(ReplaceBinaryOperator_(Add|Sub|Mul|Div|Pow|FloorDiv|Mod)_(Add|Sub|Mul|Div)"
    r"|ReplaceComparisonOperator_(Eq|NotEq|Lt|LtE|Gt|GtE)_(Eq|NotEq|Lt|LtE|Gt|GtE)"
    r"|ReplaceComparisonOperator_(Is_IsNot|IsNot_Is)"
    r"|ReplaceUnaryOperator_Delete_(USub|Not)"
    r"|ReplaceTrueWithFalse|ReplaceFalseWithTrue|ReplaceAndWithOr|ReplaceOrWithAnd"
    r"|ReplaceBreakWithContinue|ReplaceContinueWithBreak"
    r"|NumberReplacer|AddNot|ZeroIterationForLoop)$"
)


def copy_repo(dest: Path) -> None:
    """The repository without .git, .venv and caches, into ``dest`` (replaced)."""
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)

    def keep(info: tarfile.TarInfo):
        parts = Path(info.name).parts
        skip = {".git", ".venv", "__pycache__", ".pytest_cache", ".ruff_cache"}
        return None if skip.intersection(parts) else info

    tmp = dest.parent / "repo.tar"
    with tarfile.open(tmp, "w") as tar:
        for child in ROOT.iterdir():
            if child.name not in {".git", ".venv"}:
                tar.add(child, arcname=child.name, filter=keep)
    with tarfile.open(tmp) as tar:
        tar.extractall(dest, filter="tar")
    tmp.unlink()


def function_lines(path: Path, names: list[str]) -> list[tuple[int, int]]:
    """1-based inclusive line ranges of the named functions (``Class.method`` for methods)."""
    tree = ast.parse(path.read_text())
    found: dict[str, tuple[int, int]] = {}

    def visit(node, prefix=""):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                name = prefix + child.name
                if not isinstance(child, ast.ClassDef):
                    found[name] = (child.lineno, child.end_lineno)
                visit(child, name + ".")

    visit(tree)
    missing = [n for n in names if n not in found]
    if missing:
        raise SystemExit(f"{path}: no function {', '.join(missing)}")
    return [found[n] for n in names]


def test_command(spec: dict, basetemp: Path, new_tests: bool = True) -> str:
    tests = [t for t in spec["tests"] if not t.endswith(".py") or (Path.cwd() / t).exists()]
    if not new_tests:
        tests = [t for t in tests if not t.endswith("test_mutants.py")]
    args = [PY, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
            f"--basetemp={basetemp}", *tests]
    return " ".join(f"'{a}'" if " " in a else a for a in args)


def write_config(path: Path, module_path: str, command: str, timeout: float) -> None:
    path.write_text(
        "[cosmic-ray]\n"
        f'module-path = "{module_path}"\n'
        f"timeout = {timeout}\n"
        "excluded-modules = []\n"
        f"test-command = {json.dumps(command)}\n\n"
        "[cosmic-ray.distributor]\n"
        'name = "local"\n'
    )


def select(session: Path, ranges, limit: int | None, only: set | None) -> int:
    """Mark the mutants not run as skipped; return how many remain."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    def skip(db, job_id, why):
        db.set_result(job_id, WorkResult(output=why, worker_outcome=WorkerOutcome.SKIPPED))

    with use_db(str(session), WorkDB.Mode.open) as db:
        kept = []
        for item in db.pending_work_items:
            (m,) = item.mutations
            line = m.start_pos[0]
            if not KEEP_OPERATORS.match(m.operator_name):
                skip(db, item.job_id, "operator not in the set")
            elif ranges and not any(lo <= line <= hi for lo, hi in ranges):
                skip(db, item.job_id, "outside the selected functions")
            elif only is not None and (m.operator_name, m.occurrence) not in only:
                skip(db, item.job_id, "not a survivor of the last run")
            else:
                kept.append(item.job_id)
        if limit is not None and len(kept) > limit:
            step = len(kept) / limit
            chosen = {kept[int(i * step)] for i in range(limit)}
            for job in kept:
                if job not in chosen:
                    skip(db, job, "--limit")
            kept = [j for j in kept if j in chosen]
        return len(kept)


def collect(session: Path, source_lines: list[str]) -> dict:
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    out = {"mutants": 0, "killed": 0, "survived": 0, "timeouts": 0, "incompetent": 0,
           "survivors": []}
    with use_db(str(session), WorkDB.Mode.open) as db:
        for item, result in db.completed_work_items:
            if result.worker_outcome == WorkerOutcome.SKIPPED:
                continue
            out["mutants"] += 1
            (m,) = item.mutations
            if result.test_outcome == TestOutcome.SURVIVED:
                out["survived"] += 1
                line = m.start_pos[0]
                out["survivors"].append({
                    "line": line, "col": m.start_pos[1], "operator": m.operator_name,
                    "occurrence": m.occurrence, "source": source_lines[line - 1].strip(),
                    "diff": [d for d in (result.diff or "").splitlines()
                             if d.startswith(("+", "-")) and not d.startswith(("+++", "---"))],
                })
            elif result.test_outcome == TestOutcome.INCOMPETENT:
                out["incompetent"] += 1
            else:
                out["killed"] += 1
                if result.output == "timeout":
                    out["timeouts"] += 1
    out["survivors"].sort(key=lambda s: (s["line"], s["col"], s["operator"]))
    return out


def run_module(name: str, work: Path, timeout: float, limit: int | None,
               previous: dict | None, new_tests: bool = True) -> dict:
    spec = MODULES[name]
    repo = work / "repo"
    copy_repo(repo)
    env = dict(os.environ, PYTHONPATH=str(repo), FUZZYRIDE_FMU_DIR=str(work / "fmus"),
               PYTHONDONTWRITEBYTECODE="1")
    where = subprocess.run([PY, "-c", "import fuzzyride; print(fuzzyride.__file__)"],
                           cwd=repo, env=env, capture_output=True, text=True, check=True)
    if not where.stdout.strip().startswith(str(repo)):
        raise SystemExit(f"fuzzyride imports from {where.stdout.strip()}, not the copy")
    os.chdir(repo)
    command = test_command(spec, work / "pytest", new_tests)
    cfg, session = work / f"{name}.toml", work / f"{name}.sqlite"
    session.unlink(missing_ok=True)

    t0 = time.monotonic()
    base = subprocess.run(command, shell=True, cwd=repo, env=env, capture_output=True,
                          text=True)
    baseline = time.monotonic() - t0
    if base.returncode != 0:
        raise SystemExit(f"{name}: the unmutated tests fail:\n{base.stdout[-3000:]}")
    print(f"[{name}] baseline {baseline:.1f} s: {command}", flush=True)
    write_config(cfg, spec["path"], command, max(timeout, 3.0 * baseline))

    subprocess.run([CR, "init", str(cfg), str(session)], cwd=repo, env=env,
                   check=True)
    path = repo / spec["path"]
    ranges = function_lines(path, spec["functions"]) if spec.get("functions") else None
    only = None
    if previous is not None:
        only = {(s["operator"], s["occurrence"]) for s in previous.get("survivors", [])}
    n = select(session, ranges, limit, only)
    print(f"[{name}] {n} mutants to run", flush=True)

    from cosmic_ray.work_db import WorkDB, use_db

    t0 = time.monotonic()
    proc = subprocess.Popen([CR, "exec", str(cfg), str(session)], cwd=repo, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        last = t0
        while proc.poll() is None:
            time.sleep(1)
            if time.monotonic() - last < 15:
                continue
            last = time.monotonic()
            try:
                with use_db(str(session), WorkDB.Mode.open) as db:
                    left = sum(1 for _ in db.pending_work_items)
            except Exception:  # the database is being written: try again
                continue
            el = time.monotonic() - t0
            print(f"[{name}] {n - left}/{n} done, {el:.0f} s", flush=True)
    except KeyboardInterrupt:
        proc.terminate()
        proc.wait()
        print(f"[{name}] interrupted: partial counts", flush=True)
    seconds = time.monotonic() - t0
    # the file the last mutant was written to is restored by cosmic-ray; check it anyway
    if path.read_bytes() != (ROOT / spec["path"]).read_bytes():
        shutil.copy2(ROOT / spec["path"], path)
    res = collect(session, path.read_text().splitlines())
    res.update(module=spec["path"], functions=spec.get("functions"), tests=command.split(
        "--basetemp=")[1].split(" ", 1)[1], seconds=round(seconds, 1),
        baseline_seconds=round(baseline, 1), complete=proc.returncode == 0 and n ==
        res["mutants"], limit=limit)
    if previous is not None:
        # only the earlier survivors ran: the earlier kills stand
        before = {k: previous[k] for k in ("mutants", "killed", "survived", "timeouts",
                                           "incompetent")}
        res["before"] = previous.get("before", before)
        for k in ("mutants", "killed", "timeouts", "incompetent"):
            res[k] += previous[k] - (previous["survived"] if k == "mutants" else 0)
        res["seconds"] = round(previous.get("seconds", 0.0) + seconds, 1)
    print(f"[{name}] mutants {res['mutants']}, killed {res['killed']}, survived "
          f"{res['survived']}, timeouts {res['timeouts']} ({seconds:.0f} s)", flush=True)
    os.chdir(ROOT)
    return res


def write_markdown(path: Path, results: dict) -> None:
    lines = ["# Mutation campaign (cosmic-ray)", "",
             "| module | mutants | killed | survived | timeouts | before: killed/survived "
             "| seconds |", "| --- | ---: | ---: | ---: | ---: | --- | ---: |"]
    for name, r in results.items():
        before = r.get("before")
        b = f"{before['killed']}/{before['survived']}" if before else ""
        lines.append(f"| {name} (`{r['module']}`) | {r['mutants']} | {r['killed']} | "
                     f"{r['survived']} | {r['timeouts']} | {b} | {r['seconds']} |")
    for name, r in results.items():
        if r["survivors"]:
            lines += ["", f"## Survivors of {name}", ""]
            for s in r["survivors"]:
                lines.append(f"* line {s['line']}, {s['operator']}: `{s['source']}` -> "
                             f"`{next((d[1:].strip() for d in s['diff'] if d[0] == '+'), '')}`")
    path.write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--modules", nargs="+", default=list(MODULES), choices=list(MODULES))
    ap.add_argument("--limit", type=int, default=None, help="at most N mutants per module")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/mutation.json")
    ap.add_argument("--work", type=Path, default=Path("/tmp/mut"))
    ap.add_argument("--timeout", type=float, default=20.0,
                    help="least timeout [s] of one test run (else 3x the baseline)")
    ap.add_argument("--survivors-only", action="store_true",
                    help="run again only the survivors recorded in --out")
    ap.add_argument("--without-new-tests", action="store_true",
                    help="leave tests/*/test_mutants.py out (the counts before them)")
    args = ap.parse_args(argv)
    if not Path(CR).exists():
        print("cosmic-ray is not installed: pip install cosmic-ray", file=sys.stderr)
        return 2
    out = args.out.resolve()
    results = json.loads(out.read_text()) if out.exists() else {}
    args.work.mkdir(parents=True, exist_ok=True)
    for name in args.modules:
        previous = results.get(name) if args.survivors_only else None
        if args.survivors_only and previous is None:
            print(f"[{name}] no earlier run in {out}: skipped", flush=True)
            continue
        results[name] = run_module(name, args.work.resolve(), args.timeout, args.limit,
                                   previous, not args.without_new_tests)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(results, indent=2) + "\n")
        write_markdown(out.with_suffix(".md"), results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
