"""Flags the car used to accept and drop: each is now used, or refused in one line (exit
2, nothing written). The car's runs use the native FMUs where only some FMU is needed
(the python and native FMUs give the same numbers: tests/fmus/test_native_fmus.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fuzzyride.cosim.plants import plant_value
from fuzzyride.cosim.scenarios import BumpRunner, sweep
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.fmus.parameters import PlantParameters

from .test_cli import run

CAR = ["--vehicle", "full", "--design", "paper-C2fs"]


def _refused(proc, says):
    assert proc.returncode == 2, proc.stderr
    assert says in proc.stderr.strip().splitlines()[-1] and "Traceback" not in proc.stderr


@pytest.mark.parametrize("args,says", [
    (["simulate", *CAR, "--amplitude", "0.05", "--plant", "Mb=350"], "the car has no Mb"),
    (["sweep", *CAR, "--plant", "Mb=+10%"], "the car has no Mb"),
    (["ride", *CAR, "--road", "iso8608:C", "--plant", "Mb=350"], "the car has no Mb"),
    (["compare", "paper-C2fs", "--vehicle", "full", "--road", "iso8608:C",
      "--bump-pattern", "diagonal"], "--bump-pattern is for the car's bumps: add --bumps"),
    (["simulate", *CAR, "--amplitude", "0.05", "--plant-fmu", "missing.fmu"],
     "missing.fmu: no such FMU file"),
    (["sweep", *CAR, "--controller-fmu", "missing.fmu"], "missing.fmu: no such FMU file"),
    (["ride", *CAR, "--road", "iso8608:C", "--plant-fmu", "missing.fmu"],
     "no such FMU file"),
    (["compare", "paper-C2fs", "--vehicle", "full", "--road", "iso8608:C", "--plant-fmu",
      "missing.fmu"], "no such FMU file"),
    (["tune", "--vehicle", "full", "--rules", "2", "--plant-fmu", "missing.fmu"],
     "no such FMU file"),
    (["reproduce", "--plant-fmu", "missing.fmu"], "no such FMU file"),
    (["tune", "--rules", "2", "--plant", "Mb=350"], "unrecognized arguments: --plant"),
    (["compare", "paper-C2fs", "--bumps", "--lift-off"], "--lift-off is for the rides"),
    (["simulate", *CAR, "--amplitude", "0.05", "--csv-interval", "0.01"],
     "--csv-interval is the CSV's: add --csv FILE"),
    (["ride", "--passive", "--road", "iso8608:C", "--csv-interval", "0.01"],
     "--csv-interval is the CSV's"),
    (["compare", "paper-C2fs", "--bumps", "--seed", "3"],
     "--seed is a setting of the road: add --road SPEC"),
    (["compare", "paper-C2fs", "--bumps", "--speed", "15"], "--speed is a setting of the road"),
    (["compare", "paper-C2fs", "--vehicle", "full", "--bumps", "--length", "50"],
     "--length is a setting of the road"),
    (["robust", "--design", "paper-C2fs", "--vary", "Mb=250:350", "--grid", "2", "--speed",
      "15"], "--speed is a setting of the road: add --road SPEC"),
    (["robust", "--design", "paper-C2fs", "--vary", "Mb=250:350", "--grid", "2",
      "--road-seed", "4"], "--road-seed is a setting of the road"),
    (["compare", "paper-C2fs", "--vehicle", "full", "--bumps", "--lift-off"],
     "--lift-off is for the rides: add --road SPEC"),
    (["robust", "--design", "paper-C2fs", "--vary", "Mb=250:350", "--plant", "Mb=350"],
     "unrecognized arguments"),
    (["report", "paper-C2fs", "--vehicle", "full", "--plant-fmu", "missing.fmu"],
     "missing.fmu: no such FMU file"),
    (["bode", "--design", "paper-C2fs", "--vehicle", "full"],
     "--vehicle full: bode is the frequency response of one corner's linear loop"),
    (["synthesize", "paper-C2fs", "--vehicle", "full"],
     "--vehicle full: the GH2 gains are synthesized on the quarter car"),
    (["reproduce", "--vehicle", "full"], "--vehicle full: the paper's example is the quarter"),
])
def test_refused_in_one_line_before_any_work(cli_env, tmp_path, args, says):
    out = (["--out", str(tmp_path / "out")]
           if args[0] in ("tune", "reproduce", "robust", "report") else [])
    _refused(run([*args, *out], cli_env), says)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_export_of_the_car_needs_the_ssp_for_its_vehicle_parameters(cli_env, tmp_path):
    out = tmp_path / "exp"
    _refused(run(["export", "paper-C2fs", "--vehicle", "full", "--vehicle-param",
                  "mass=1500", "--out", str(out)], cli_env), "it needs --ssp or --single-fmu")
    assert not out.exists() or not any(out.iterdir())


def test_the_car_runs_the_vehicle_plant_file_it_is_given(cli_env, native_fmus):
    """--plant-fmu on the car is the vehicle plant: the native one given beside the python
    controller runs (the same peaks as the python pair), a quarter-car plant is refused."""
    base = ["simulate", *CAR, "--amplitude", "0.05", "--json"]
    given = run([*base, "--plant-fmu", str(native_fmus.vehicle)], cli_env, check=True)
    built = run(base, cli_env, check=True)
    drop = ("cosim_seconds",)
    a, b = (json.loads(p.stdout) for p in (given, built))
    assert {k: v for k, v in a.items() if k not in drop} == {
        k: v for k, v in b.items() if k not in drop}
    _refused(run([*base, "--plant-fmu", str(native_fmus.plant)], cli_env),
             "a QuarterCarPlant FMU given as the plant, which must be a VehiclePlant")


def test_the_car_sweep_takes_its_stop_time_and_records_the_plant(cli_env, native_fmus):
    """At 5 m/s the rear wheels meet the bump at 1.06 s: with the horizon ended at 1.0 s
    the rear corners' X is that of the pitch the front bump sets off (not the whole
    horizon's), the front's as over the whole horizon; the command line's sweep is the library's."""
    kt = PlantParameters(Kt=plant_value("Kt", "+10%"))
    opts = dict(vehicle=Vehicle.car(plant=kt, speed=5.0), fmus=native_fmus, a_star_tol=0.02)
    whole = sweep("paper-C2fs", [0.03, 0.12], **opts)
    short = sweep("paper-C2fs", [0.03, 0.12], stop_time=1.0, **opts)
    assert np.array_equal(whole.X_corners["fl"], short.X_corners["fl"])
    assert not np.array_equal(short.X_corners["rl"], whole.X_corners["rl"])
    proc = run(["sweep", *CAR, "--amplitudes", "0.03:0.12:0.09", "--plant", "Kt=+10%",
                "--speed", "5", "--stop-time", "1.0", "--fmus", "native", "--json"], cli_env,
               check=True)
    data = json.loads(proc.stdout)
    assert data["plant"] == {"Kt": pytest.approx(209000.0)}
    assert data["X"]["rl"] == short.X_corners["rl"].tolist()


def test_a_car_runner_refuses_a_quarter_car_body_mass():
    with pytest.raises(ValueError, match="the car has no Mb"):
        BumpRunner("paper-C2fs", vehicle=Vehicle.car(plant=PlantParameters(Mb=350.0)))


def test_the_car_sweep_on_two_workers_is_the_serial_sweep_bit_for_bit(cli_env, tmp_path):
    """sweep --vehicle full on two local worker processes: the same JSON as in this
    process (wall times aside: there are none in a sweep's JSON); --plot draws it."""
    args = ["sweep", *CAR, "--amplitudes", "0.03:0.12:0.03", "--bump-pattern", "diagonal",
            "--fmus", "native", "--json"]
    serial = json.loads(run([*args, "--workers", "1"], cli_env, check=True).stdout)
    plot = tmp_path / "car-sweep.png"
    parallel = json.loads(run([*args, "--workers", "2", "--plot", str(plot)], cli_env,
                              check=True).stdout)
    assert parallel == serial and serial["a_star_found"] and serial["failed"] == []
    assert plot.stat().st_size > 10_000


def test_the_car_sweep_records_a_refused_run_and_goes_on(native_fmus):
    """tuned-m2 with its second rule's gains times 1e300 on the car: the 30 cm bump's
    valve inputs overflow (u = inf, refused); that run is recorded as failed (X NaN at
    every corner, JSON null), the 5 cm one kept."""
    import dataclasses

    from fuzzyride.synthesis.design import load_design

    base = load_design("tuned-m2")
    absurd = dataclasses.replace(base, lam=None, rho=None, gains=(
        base.gains[0], tuple(k * 1e300 for k in base.gains[1])))
    result = sweep(absurd, [0.05, 0.3], vehicle=Vehicle.car(), fmus=native_fmus)
    data = result.to_dict()
    assert data["failed"] == [0.3] and "inf" in result.closed[1].error
    assert all(x[0] > 0 and x[1] is None for x in data["X"].values())
    assert result.X_0_5 == max(x[0] for x in data["X"].values())
    json.dumps(data, allow_nan=False)


def test_the_car_sweep_with_early_stop_keeps_every_x_and_a_star(cli_env, native_fmus):
    """--early-stop on the car ends each run once every corner has died out after the
    rear wheels' bump: the runs end before the horizon, and the sweep's X of every
    corner and a* are those of the whole horizon (benchmarks/car_early_stop.py: every
    pattern, three designs)."""
    with BumpRunner("paper-C2fs", vehicle=Vehicle.car(), fmus=native_fmus,
                    early_stop=True) as runner:
        trace = runner.trace(0.05, "diagonal", start_time=0.5)
    assert trace.stopped_early and trace["time"][-1] < 1.4
    args = ["sweep", *CAR, "--amplitudes", "0.02:0.12:0.02", "--bump-pattern", "diagonal",
            "--fmus", "native", "--json"]
    whole = json.loads(run(args, cli_env, check=True).stdout)
    early = json.loads(run([*args, "--early-stop"], cli_env, check=True).stdout)
    assert early == whole


def test_robust_over_the_cars_body_and_corners_is_the_cars_sweep(cli_env, tmp_path,
                                                                  native_fmus):
    """robust --vehicle full --vary mass=... --vary Kt=...: each variant's X(0,5), a* and
    stop contacts at 11 cm are those of the car's sweep of that body and corner; Mb on the
    car and mass on the quarter car are refused in one line."""
    grid = "0.02:0.12:0.02"
    proc = run(["robust", "--design", "paper-C2fs", "--vehicle", "full", "--vary",
                "mass=1000:1400", "--vary", "Kt=-10%:+10%", "--grid", "2", "--amplitudes",
                grid, "--bump-pattern", "diagonal", "--fmus", "native", "--out",
                str(tmp_path / "rob"), "--json"], cli_env, check=True)
    study = json.loads(proc.stdout)
    assert len(study["samples"]) == 4 and study["settings"]["vehicle"] == "full"
    sample = next(s for s in study["samples"] if s["plant"]["mass"] == 1400.0
                  and s["plant"]["Kt"] > 190000.0)
    from fuzzyride.cosim.scenarios import parse_amplitudes
    from fuzzyride.fmus.vehicle import VehicleParameters

    one = sweep("paper-C2fs", parse_amplitudes(grid), pattern="diagonal",
                vehicle=Vehicle.car(VehicleParameters(mass=1400.0),
                                    PlantParameters(Kt=sample["plant"]["Kt"])),
                fmus=native_fmus)
    assert (sample["X_0_5"], sample["a_star"]) == (one.X_0_5, one.a_star)
    assert sample["X_0_5_corners"] == {k: one.X_0_5_of(k) for k in one.X_corners}
    for args, says in ((["--vehicle", "full", "--vary", "Mb=250:350"], "the car has no Mb"),
                       (["--vary", "mass=1000:1400"], "mass is the car's body")):
        _refused(run(["robust", "--design", "paper-C2fs", *args, "--grid", "2", "--out",
                      str(tmp_path / "bad")], cli_env), says)
