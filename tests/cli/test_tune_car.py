"""``fuzzyride tune --vehicle full`` (issue 24): a tiny per-axle run on two local worker
processes, resumed from its checkpoint, with both designs written and named; other
vehicle settings refused on resume (the quarter car's too: tests/tuning/test_car_tuning.py);
bad input in one line with exit 2.

Short simulations, stated here: a fixed step of 2e-4 s and a horizon of 1.0 s (the default
car's rear wheels meet the bump at 0.64-0.89 s); population 4, 2 generations.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from fuzzyride.synthesis.design import load_design
from fuzzyride.tuning.space import AxleSpace, SearchSpace

SHORT = ["--step", "2e-4", "--stop-time", "1.0"]


def run(args, env, timeout=600):
    return subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", *args], env=env,
                          capture_output=True, text=True, timeout=timeout)


def tune_args(out, generations, workers, *extra):
    return ["tune", "--rules", "2", "--population", "4", "--generations", str(generations),
            "--seed", "3", "--workers", str(workers), "--vehicle", "full", *SHORT,
            "--out", str(out), "--quiet", *extra]


def test_a_per_axle_run_resumes_and_writes_both_designs(cli_env, tmp_path):
    out = tmp_path / "car"
    first = run(tune_args(out, 1, 2, "--per-axle", "--json"), cli_env)
    assert first.returncode == 0, first.stderr
    assert json.loads(first.stdout)["generations"] == 1
    proc = run(tune_args(out, 2, 0, "--per-axle", "--resume"), cli_env)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert "ga-m2-seed3-front (front axle" in text
    assert "rear design   ga-m2-seed3-rear (rear axle, best-rear.toml)" in text
    assert "worst corner" in text and "best-rear.toml" in text.splitlines()[-1]
    m = json.loads((out / "best.metrics.json").read_text())
    assert m["resumed_from_generation"] == 1 and m["evaluations"] == 8
    assert m["designs"] == {"front": "ga-m2-seed3-front", "rear": "ga-m2-seed3-rear"}
    assert m["settings"]["vehicle"] == {**m["settings"]["vehicle"], "model": "full",
                                        "per_axle": True, "speed": 20.0, "pattern": "axle"}
    assert len(m["x"]) == 8 and m["x_names"][4] == "rear.u_c1"
    assert set(m["worst_corner"]) == {"bump:0.05", "bump:0.11"}
    assert len(json.loads((out / "history.json").read_text())) == 2
    # best.toml is the front axle's design, best-rear.toml the rear's: the two halves of x
    front, rear = load_design(out / "best.toml"), load_design(out / "best-rear.toml")
    space = SearchSpace(2)
    for design, x in zip((front, rear), AxleSpace(space).split(m["x"]), strict=True):
        c, d, lam, rho = space.decode(x)
        assert (design.c, design.d, design.lam, design.rho) == (c, d, lam, rho)
        assert design.gains is not None
    assert (front.name, rear.name) == ("ga-m2-seed3-front", "ga-m2-seed3-rear")
    assert "front axle" in front.description and "rear axle" in rear.description
    # resumed with other vehicle settings: refused in one line, nothing run
    other = run(tune_args(out, 3, 0, "--per-axle", "--resume", "--speed", "25"), cli_env)
    assert other.returncode == 2 and one_error(other.stderr).endswith(
        "vehicle.speed is 20.0 there, 25.0 here")


def one_error(stderr: str) -> str:
    """The one error line of a run's stderr (the short step's warning may stand before
    it); fails on a traceback or more lines."""
    lines = [ln for ln in stderr.splitlines() if not ln.startswith("fuzzyride: warning:")]
    assert len(lines) == 1 and lines[0].startswith("fuzzyride: error: "), stderr
    return lines[0]


@pytest.mark.parametrize("args, message", [
    (["--per-axle"], "--per-axle is for the car: add --vehicle full"),
    (["--vehicle", "full", "--objective", "robust", "--variant", "Mb=350"],
     "the car has no Mb"),
    (["--objective", "robust", "--variant", "mass=1400"], "mass is the car's body"),
    (["--pareto", "aw_seat,X_0_5"], "aw_seat: the car's seat comfort, only with the full car"),
])
def test_bad_car_tuning_input_is_one_line_exit_2(args, message, cli_env, tmp_path):
    out = tmp_path / "o"
    proc = run(["tune", "--rules", "2", *args, "--out", str(out), "--quiet"], cli_env,
               timeout=120)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1  # one line, no traceback
    assert not (out / "checkpoint.pkl").exists()


@pytest.mark.slow
def test_a_per_axle_pareto_run_on_the_car_writes_both_designs_of_each_member(cli_env,
                                                                            tmp_path):
    """NSGA-II on the car's seat comfort and worst tire load over a 5 m ride (the robust
    grid's five bumps and the ride per candidate: slow), on the decoupled car, started
    from paper-C2fs on both axles (which clears the stop there: a feasible member)."""
    out = tmp_path / "front"
    proc = run(["tune", "--rules", "2", "--population", "4", "--generations", "1",
                "--seed", "2", "--workers", "0", "--vehicle", "full", "--per-axle",
                "--vehicle-param", "a=1.4", "--vehicle-param", "b=1.4",
                "--vehicle-param", f"Iyy={1160 * 1.4 * 1.4}", "--pareto",
                "aw_seat,av_total,tire_load", "--ride", "C,20,5,1", "--initial", "paper-C2fs",
                *SHORT,
                "--out", str(out), "--quiet", "--json"], cli_env)
    assert proc.returncode == 0, proc.stderr
    m = json.loads(proc.stdout)
    assert set(m["objectives"]) == {"aw_seat", "av_total", "tire_load"}
    assert m["settings"]["vehicle"]["per_axle"] is True
    doc = json.loads((out / "front.json").read_text())
    assert doc["members"] and "paper-C2fs" in doc["references"]
    for member in doc["members"]:
        assert member["design"]["name"].endswith(f"-front-front{member['index']}")
        assert member["rear_design"]["name"].endswith(f"-rear-front{member['index']}")
    assert (out / "best-rear.toml").exists()
