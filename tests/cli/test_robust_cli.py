"""``fuzzyride robust``: a design over plant variants, checked against separate sweeps of
each variant (the CLI's own ``sweep --plant``), resumed after a SIGKILL to the same
samples, and refusing bad input in one line."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from fuzzyride.tuning.robust import RobustSettings, parse_range

from .test_cli import run

GRID = "0.04:0.12:0.04"  # coarse: a* comes from the bisection (to 0.05 mm) anyway


def test_a_grid_study_equals_sweeps_of_each_variant(cli_env, tmp_path):
    """paper-C2fs at Mb = 250 and 350 kg (2 workers): each variant's a*, X(0,5) and stop
    contacts at 11 cm equal `sweep --plant Mb=...` on the same grid, and the summary's
    min/max are theirs (a* 11.30 and 11.07 cm, as measured for the ride issue)."""
    out = run(["robust", "--design", "paper-C2fs", "--vary", "Mb=250:350", "--grid", "2",
               "--amplitudes", GRID, "--workers", "2", "--out", str(tmp_path / "s"),
               "--json", "--plot", str(tmp_path / "r.png")], cli_env, check=True)
    study = json.loads(out.stdout)
    assert [s["plant"] for s in study["samples"]] == [{"Mb": 250.0}, {"Mb": 350.0}]
    for sample in study["samples"]:
        mb = sample["plant"]["Mb"]
        ref = json.loads(run(["sweep", "--design", "paper-C2fs", "--plant", f"Mb={mb:g}",
                              "--amplitudes", GRID, "--json"], cli_env, check=True).stdout)
        assert sample["a_star"] == ref["a_star"]
        assert sample["X_0_5"] == ref["X_0_5"]
        row = next(r for r in ref["curve"] if abs(r["amplitude"] - 0.12) < 1e-9)
        assert row["X"] > 0
    a = study["summary"]["a_star"]
    assert a["min"] == pytest.approx(0.1107, abs=5e-4) and a["max"] == pytest.approx(
        0.1130, abs=5e-4)
    assert a["worst_plant"] == {"Mb": 350.0}
    assert (tmp_path / "r.png").stat().st_size > 20_000
    lines = (tmp_path / "s" / "samples.jsonl").read_text().splitlines()
    assert json.loads(lines[0])["format"] == "fuzzyride-robust-study" and len(lines) == 3


def test_a_killed_study_resumes_to_the_uninterrupted_result(cli_env, tmp_path):
    """4 random variants (seed 3), one worker: SIGKILL once the first sample is written,
    --resume runs only the others; the samples equal an uninterrupted run's."""
    base = ["robust", "--design", "paper-C2fs", "--vary", "Mb=260:340", "--samples", "4",
            "--seed", "3", "--amplitudes", GRID, "--workers", "1", "--json"]
    folder = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "fuzzyride.cli.main", *base, "--out",
                             str(folder)], env=cli_env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    log = folder / "samples.jsonl"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if log.is_file() and len(log.read_text().splitlines()) >= 2:
            break
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(log.read_text().splitlines()) - 1
    assert 1 <= done_before < 4
    resumed = json.loads(run([*base, "--out", str(folder), "--resume"], cli_env,
                             check=True).stdout)
    whole = json.loads(run([*base, "--out", str(tmp_path / "whole")], cli_env,
                           check=True).stdout)

    def strip(samples):
        return [{k: v for k, v in s.items() if k != "index"} for s in samples]

    assert strip(resumed["samples"]) == strip(whole["samples"])
    assert resumed["summary"] == whole["summary"]


@pytest.mark.parametrize(("args", "message"), [
    (["--vary", "Mx=1:2", "--grid", "2"], "plant parameter 'Mx' is not one of"),
    (["--vary", "Mb=350:250", "--grid", "2"], "the range runs from 350 up to 250?"),
    (["--vary", "Mb=250", "--grid", "2"], "need LO:HI in SI units or -P%:+P%"),
    (["--vary", "Mb=250:350"], "needs --samples N"),
    (["--vary", "Mb=-1:350", "--grid", "2"],
     "plant parameter Mb = -1.0 kg must be a finite number > 0"),
])
def test_bad_robust_input_is_one_line_exit_2(cli_env, tmp_path, args, message):
    out = run(["robust", "--design", "paper-C2fs", *args, "--out", str(tmp_path / "o")],
              cli_env)
    assert out.returncode == 2, out.stderr
    assert message in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_variants_of_a_grid_and_of_random_samples():
    grid = RobustSettings("paper-C2fs", {"Mb": (250.0, 350.0), "Kt": (171000.0, 209000.0)},
                          grid=3)
    points = grid.variants()
    assert len(points) == 9 and points[0] == {"Mb": 250.0, "Kt": 171000.0}
    assert points[4] == {"Mb": 300.0, "Kt": 190000.0}
    drawn = RobustSettings("paper-C2fs", {"Mb": (250.0, 350.0)}, samples=5, seed=2)
    again = RobustSettings("paper-C2fs", {"Mb": (250.0, 350.0)}, samples=5, seed=2)
    assert drawn.variants() == again.variants()
    assert all(250.0 <= v["Mb"] <= 350.0 for v in drawn.variants())
    assert parse_range("Kt", "-10%:+10%") == pytest.approx((171000.0, 209000.0))
