"""The scripts in examples/ run (each with --quick: a short horizon or a coarse step) and
print what they claim. The road-from-CSV loop is checked against the library master: a
CSV that samples the plant's own (1 - cos) bump every 1e-4 s, fed through road_in, gives
the peaks of the built-in bump within 1 % (measured: equal to the 4-5 digits printed;
the CSV road is held over each step, the built-in bump evaluated inside the RK4 substeps)."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fuzzyride.cosim.master import ClosedLoop
from fuzzyride.synthesis.design import resolve_design

EXAMPLES = Path(__file__).parents[1] / "examples"
NUMBER = r"([-+0-9.e]+)"


def run_example(name, *args, env):
    done = subprocess.run([sys.executable, str(EXAMPLES / name), "--quick", *args],
                          capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_road_from_csv_matches_the_built_in_bump(cli_env, fmus, tmp_path):
    t = np.arange(0.0, 0.5 + 1e-9, 1e-4)
    x = np.clip(t - 0.1, 0.0, 0.25)
    road = np.where((t >= 0.1) & (t <= 0.35), 0.025 * (1 - np.cos(2 * math.pi * x / 0.25)), 0)
    csv = tmp_path / "bump.csv"
    np.savetxt(csv, np.column_stack([t, road]), delimiter=",", header="time,road_in",
               comments="", fmt="%.10g")
    out = run_example("road_from_csv.py", "--road", str(csv), env=cli_env)
    m = re.search(rf"\|body_acc\| {NUMBER} m/s\^2, \|z1\| {NUMBER} m, \|F\| {NUMBER} N", out)
    assert m, out
    acc, z1, force = (float(g) for g in m.groups())
    design = resolve_design("paper-C2fs")
    with ClosedLoop(fmus.plant, fmus.controller) as loop:
        tr = loop.run({"bump_amplitude": 0.05, "bump_start": 0.1},
                      design.controller_start_values(), stop_time=0.5, step=1e-4)
    assert acc == pytest.approx(np.max(np.abs(tr["body_acc"])), rel=0.01)
    assert z1 == pytest.approx(np.max(np.abs(tr["z1"])), rel=0.01)
    assert force == pytest.approx(np.max(np.abs(tr["F"])), rel=0.01)


def test_road_from_csv_shipped_profile_and_bad_file(cli_env, tmp_path):
    out = run_example("road_from_csv.py", env=cli_env)
    assert "road road.csv" in out and float(re.search(rf"\|z1\| {NUMBER}", out)[1]) > 0.005
    bad = tmp_path / "bad.csv"
    bad.write_text("t,r\n0,0\n1,0\n")
    done = subprocess.run([sys.executable, str(EXAMPLES / "road_from_csv.py"), "--road",
                           str(bad)], capture_output=True, text=True, timeout=120, env=cli_env)
    assert done.returncode != 0
    assert done.stderr.strip().splitlines() == [
        f"{bad}: need a header 'time,road_in' and at least two rows"]


def test_mass_study(cli_env):
    out = run_example("mass_study.py", env=cli_env)
    rows = [line.split() for line in out.splitlines()[1:]]
    assert [float(r[0]) for r in rows] == [230.0, 290.0]
    for r in rows:
        assert 0.2 < float(r[1]) < 1.0  # the controller beats the passive car at 5 cm
    # a lighter body accelerates more under the same bump
    assert float(rows[0][2]) > float(rows[1][2])


def test_skyhook_beats_passive(cli_env):
    out = run_example("skyhook.py", env=cli_env)
    ratio = float(re.search(rf"ratio {NUMBER}", out)[1])
    assert 0.5 < ratio < 0.97, out
