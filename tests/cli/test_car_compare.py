"""``compare --vehicle full``, ``report --vehicle full`` and ``ride --vehicle full --plot``
(issue 24): their numbers are those of the car's own commands (``simulate``, ``ride``,
``sweep --vehicle full``) run separately, their files are written, bad input is one line
with exit 2."""

from __future__ import annotations

import json

import pytest

from fuzzyride.fmus.vehicle import CORNERS

from .test_cli import run

REL = 1e-9


def _json(args, env):
    proc = run(args, env)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_compare_on_a_bump_is_two_simulate_runs_and_their_sweeps(cli_env):
    """Two designs, the rear axle on a third, on the car's diagonal bump at 15 m/s (the
    native FMUs: the same numbers as the python ones, tests/fmus/test_native_fmus.py):
    each 5 cm row's worst-corner peaks, seat acceleration and X per corner are those of
    ``simulate --vehicle full --json`` of that design and of the passive car; each
    design's sweep row (X(0,5) worst and per corner, a*) is ``sweep --vehicle full``'s."""
    common = ["--vehicle", "full", "--bump-pattern", "diagonal", "--speed", "15",
              "--fmus", "native"]
    out = _json(["compare", "paper-C2fs", "tuned-m2", "--passive", "--bumps", "--amplitude",
                 "0.05", "--rear-design", "paper-C3fs", "--json", *common], cli_env)
    assert out["designs"] == ["passive", "paper-C2fs", "tuned-m2"] and "rides" not in out
    swept = {row["design"]: row for row in out["bumps"]}
    assert set(swept) == {"paper-C2fs", "tuned-m2"}
    one = _json(["sweep", "--design", "paper-C2fs", "--rear-design", "paper-C3fs", "--json",
                 *common], cli_env)
    row = swept["paper-C2fs"]
    assert (row["X_0_5"], row["X_0_5_corners"], row["a_star"]) == (
        one["X_0_5_worst"], one["X_0_5"], one["a_star"])
    assert "X(0,5) worst" in out["markdown"] and "a* [cm]" in out["markdown"]
    rows = {row["design"]: row for row in out["bump_runs"]}
    sim = ["simulate", "--amplitude", "0.05", "--json", *common]
    passive = _json([*sim, "--passive"], cli_env)
    assert rows["passive"]["X"] == dict.fromkeys(CORNERS, 1.0)
    for name in ("paper-C2fs", "tuned-m2"):
        one = _json([*sim, "--design", name, "--rear-design", "paper-C3fs"], cli_env)
        row = rows[name]
        assert row["rear_design"] == "paper-C3fs" == one["rear_design"]
        assert (row["pattern"], row["speed"], row["amplitude"]) == ("diagonal", 15.0, 0.05)
        for key in ("peak_body_acc", "peak_travel", "peak_force"):
            corner = max(CORNERS, key=lambda k, key=key: one["corners"][k][key])
            assert row[f"{key}_corner"] == corner
            assert row[key] == pytest.approx(one["corners"][corner][key], rel=REL)
        for key in ("peak_seat_acc", "peak_pitch_acc", "peak_roll_acc", "stop_contacts"):
            assert row[key] == pytest.approx(one[key], rel=REL), key
        for k in CORNERS:
            x = one["corners"][k]["peak_body_acc"] / passive["corners"][k]["peak_body_acc"]
            assert row["X"][k] == pytest.approx(x, rel=REL), k
        assert row["X_worst"] == max(row["X"].values())
    assert rows["tuned-m2"]["peak_seat_acc"] < rows["passive"]["peak_seat_acc"]


def test_compare_on_a_road_is_the_ride_and_the_ride_plot(cli_env, tmp_path):
    """compare --vehicle full on 10 m of class C gives ``ride --vehicle full --json``'s
    comfort numbers and the worst corner's tire load and travel; the same ride with
    --plot writes the figure, compare --plot its bars."""
    road = ["--road", "iso8608:C", "--length", "10", "--lead-in", "0.5", "--vehicle", "full"]
    bars = tmp_path / "compare.png"
    out = _json(["compare", "tuned-m2", "--json", "--plot", str(bars), *road], cli_env)
    assert "bumps" not in out and len(out["rides"]) == 1
    assert bars.stat().st_size > 10_000
    row = out["rides"][0]
    png = tmp_path / "ride.png"
    one = _json(["ride", "--design", "tuned-m2", "--json", "--plot", str(png), *road],
                cli_env)
    assert png.stat().st_size > 20_000
    assert row["road"] == one["road"] and row["design"] == one["design"] == "tuned-m2"
    for key in ("aw_seat", "aw_pitch", "aw_roll", "av_total", "stop_contacts"):
        assert row[key] == pytest.approx(one[key], rel=REL), key
    for key in ("rms_tire_load_ratio", "max_travel"):
        worst = max(one["corners"][k][key] for k in CORNERS)
        assert row[key] == pytest.approx(worst, rel=REL), key
        assert one["corners"][row[f"{key}_corner"]][key] == row[key]
    assert "| tuned-m2 | iso8608:C @ 20 m/s |" in out["markdown"]


def test_ride_plot_of_the_car_with_a_csv(cli_env, tmp_path):
    """--plot beside --csv: the figure is drawn from the CSV the ride writes; the passive
    car on a one-track bump road."""
    png, csv = tmp_path / "ride.png", tmp_path / "ride.csv"
    proc = run(["ride", "--passive", "--vehicle", "full", "--road", "bump:0.03@left",
                "--csv", str(csv), "--csv-interval", "0.002", "--plot", str(png)], cli_env)
    assert proc.returncode == 0, proc.stderr
    assert png.stat().st_size > 20_000 and len(csv.read_text().splitlines()) > 500


@pytest.mark.slow
def test_report_of_the_car(cli_env, fmus, tmp_path):
    """report --vehicle full --quick with --plant-fmu (a copy of the vehicle plant FMU):
    the car's section, its figures present (5 and 11 cm), its X(0,5) and a* per pattern
    those of ``sweep --vehicle full --json`` on the same grid, its payload rows those of
    ``robust --vehicle full`` at those masses."""
    import shutil

    from fuzzyride.report import CAR_AMPLITUDES_QUICK, CAR_PATTERNS

    out = tmp_path / "rep"
    plant = shutil.copy(fmus.vehicle, tmp_path / "car_plant.fmu")
    proc = run(["report", "tuned-m2", "--quick", "--vehicle", "full", "--out", str(out),
                "--plant-fmu", str(plant), "--quiet"], cli_env)
    assert proc.returncode == 0, proc.stderr
    md = (out / "report.md").read_text()
    assert "## The full car" in md and "--vehicle full" in md
    for name in ("car_axle_5cm.png", "car_diagonal_5cm.png", "car_axle_11cm.png",
                 "car_diagonal_11cm.png", "car_x_of_a.png"):
        assert f"]({name})" in md and (out / name).stat().st_size > 20_000
        assert name in (out / "report.html").read_text()
    car = json.loads((out / "report.json").read_text())["car"]
    assert set(car["sweeps"]) == set(CAR_PATTERNS) and len(car["ride"]) == 2
    pattern = "diagonal"
    sweep = _json(["sweep", "--vehicle", "full", "--design", "tuned-m2", "--amplitudes",
                   CAR_AMPLITUDES_QUICK, "--bump-pattern", pattern, "--json"], cli_env)
    mine = car["sweeps"][pattern]
    assert mine["X_0_5_worst"] == pytest.approx(sweep["X_0_5_worst"], rel=REL)
    for k in CORNERS:
        assert mine["X_0_5"][k] == pytest.approx(sweep["X_0_5"][k], rel=REL)
    assert mine["a_star"] == pytest.approx(sweep["a_star"], rel=REL)
    assert [p["plant"]["mass"] for p in car["payload"]] == [1000.0, 1400.0]
    robust = _json(["robust", "--design", "tuned-m2", "--vehicle", "full", "--vary",
                    "mass=1000:1400", "--grid", "2", "--amplitudes", CAR_AMPLITUDES_QUICK,
                    "--out", str(tmp_path / "rob"), "--json"], cli_env)
    for mine, theirs in zip(car["payload"], robust["samples"], strict=True):
        assert {k: mine[k] for k in ("X_0_5", "a_star", "stop_contacts_11cm")} == {
            k: theirs[k] for k in ("X_0_5", "a_star", "stop_contacts_11cm")}


def test_the_quarter_report_takes_no_car_option(cli_env, tmp_path):
    out = run(["report", "tuned-m2", "--rear-design", "paper-C3fs", "--out",
               str(tmp_path / "r")], cli_env)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "--rear-design is for the car: add --vehicle full" in out.stderr


@pytest.mark.parametrize("args, says", [
    (["paper-C2fs", "--bumps", "--rear-design", "paper-C3fs"],
     "--rear-design is for the car: add --vehicle full"),
    (["paper-C2fs", "--bumps", "--amplitude", "0.05"], "--amplitude is for the car's bumps"),
    (["paper-C2fs", "--road", "iso8608:C", "--vehicle", "full", "--amplitude", "0.05"],
     "--amplitude is for the car's bumps: add --bumps"),
    (["--passive", "--bumps", "--vehicle", "full", "--rear-design", "paper-C3fs"],
     "--rear-design needs a design"),
    (["paper-C2fs", "--bumps", "--bump-pattern", "left"],
     "--bump-pattern is for the car: add --vehicle full"),
])
def test_bad_compare_input_is_one_line_exit_2(cli_env, tmp_path, args, says):
    proc = run(["compare", *args], cli_env)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and says in proc.stderr, proc.stderr
    assert proc.stdout == "" and list(tmp_path.iterdir()) == []
