"""The cells of docs/vehicles.md's table (command x flag x vehicle) that no other test
tries: each run through the command line (``main`` in this process, the FMU folder of the
session) on the quarter car and on the car, and checked against the library call it
stands for or against the same command without the flag; a refused cell by its one line
(exit 2, nothing written). The runs use the native FMUs where the FMU kind is not the
point (the python and native FMUs give the same numbers: tests/fmus/test_native_fmus.py).
"""

from __future__ import annotations

import json
import signal
import warnings

import pytest

from fuzzyride.cli.main import main
from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.scenarios import parse_amplitudes, sweep
from fuzzyride.cosim.tracks import road_for
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.fmus.parameters import PlantParameters

CAR = ["--vehicle", "full"]
NATIVE = ["--fmus", "native"]
#: what differs between two runs of the same numbers
TIMES = ("cosim_seconds", "wall_seconds", "seconds")
GRID = "0.05:0.11:0.06"


@pytest.fixture()
def cli(fmu_dir, monkeypatch, capsys):
    """``cli(args)`` -> (exit code, stdout, stderr) of ``fuzzyride args`` in this process,
    the session's FMU folder; the SIGINT handler and warnings' hook put back."""
    monkeypatch.setenv("FUZZYRIDE_FMU_DIR", str(fmu_dir))

    def run(args):
        sigint, show = signal.getsignal(signal.SIGINT), warnings.showwarning
        capsys.readouterr()
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # argparse's refusals
            code = exc.code
        finally:
            signal.signal(signal.SIGINT, sigint)
            warnings.showwarning = show
        out = capsys.readouterr()
        return code, out.out, out.err

    return run


def _json(cli, args) -> dict:
    code, out, err = cli([*args, "--json"])
    assert code == 0, err
    return json.loads(out)


def _drop(data, keys=TIMES):
    if isinstance(data, dict):
        return {k: _drop(v, keys) for k, v in data.items() if k not in keys}
    if isinstance(data, list):
        return [_drop(v, keys) for v in data]
    return data


@pytest.mark.parametrize("args, says", [
    (["simulate", "--passive", "--amplitude", "0.05", "--vehicle-param", "mass=1200"],
     "--vehicle-param is for the car: add --vehicle full"),
    (["simulate", "--passive", "--amplitude", "0.05", "--speed", "15"],
     "--speed is for the car: add --vehicle full"),
    (["simulate", "--passive", "--amplitude", "0.05", "--csv-interval", "0.01"],
     "--csv-interval is the CSV's: add --csv FILE"),
    (["ride", *CAR, "--passive", "--road", "iso8608:C", "--csv-interval", "0.01"],
     "--csv-interval is the CSV's: add --csv FILE"),
    (["compare", "paper-C2fs", "--bumps", "--length", "50"],
     "--length is a setting of the road: add --road SPEC"),
    (["compare", "paper-C2fs", "--bumps", "--lead-in", "0.2"],
     "--lead-in is a setting of the road: add --road SPEC"),
    (["compare", "paper-C2fs", *CAR, "--bumps", "--lead-in", "0.2"],
     "--lead-in is a setting of the road: add --road SPEC"),
    (["compare", "paper-C2fs", *CAR, "--bumps", "--seed", "3"],
     "--seed is a setting of the road: add --road SPEC"),
    (["tune", "--rules", "2", "--bump-pattern", "diagonal"],
     "--bump-pattern is for the car: add --vehicle full"),
    (["tune", *CAR, "--rules", "2", "--plant", "Mb=350"], "unrecognized arguments: --plant"),
    (["robust", "--design", "paper-C2fs", "--vary", "Mb=250:350", "--grid", "2", "--length",
      "5"], "--length is a setting of the road: add --road SPEC"),
    (["robust", "--design", "paper-C2fs", *CAR, "--vary", "mass=1000:1400", "--grid", "2",
      "--length", "5"], "--length is a setting of the road: add --road SPEC"),
    (["robust", "--design", "paper-C2fs", *CAR, "--vary", "mass=1000:1400", "--grid", "2",
      "--road-seed", "5"], "--road-seed is a setting of the road: add --road SPEC"),
    (["report", "paper-C2fs", "--controller-fmu", "missing.fmu"],
     "missing.fmu: no such FMU file"),
    (["report", "paper-C2fs", *CAR, "--controller-fmu", "missing.fmu"],
     "missing.fmu: no such FMU file"),
    (["export", "paper-C2fs", "--vehicle-param", "mass=1500"],
     "--vehicle-param is for the car: add --vehicle full"),
    (["export", "paper-C2fs", "--speed", "15"], "--speed is for the car: add --vehicle full"),
    (["export", "paper-C2fs", "--bump-pattern", "left"],
     "--bump-pattern is for the car: add --vehicle full"),
    (["export", "paper-C2fs", *CAR, "--bump-pattern", "left"],
     "they need --ssp or --single-fmu"),
    (["export", "paper-C2fs", *NATIVE, "--link-python"],
     "--link-python is for the python FMUs: the native ones embed no Python"),
    (["export", "paper-C2fs", *CAR, *NATIVE, "--link-python"],
     "--link-python is for the python FMUs: the native ones embed no Python"),
    (["refs", "--vehicle-param", "mass=1300"], "--vehicle-param has no meaning for refs"),
    (["build", *CAR], "unrecognized arguments: --vehicle full"),
    (["sweep", "--design", "paper-C2fs", "--rear-design", "tuned-m2"],
     "--rear-design is for the car: add --vehicle full"),
    (["ride", "--design", "paper-C2fs", "--road", "iso8608:C", "--vehicle-param",
      "mass=1200"], "--vehicle-param is for the car: add --vehicle full"),
    (["robust", "--design", "paper-C2fs", "--vary", "Mb=250:350", "--grid", "2",
      "--bump-pattern", "left"], "--bump-pattern is for the car: add --vehicle full"),
    (["report", "paper-C2fs", "--vehicle-param", "mass=1200"],
     "--vehicle-param is for the car: add --vehicle full"),
    (["tune", "--rules", "2", "--per-axle"], "--per-axle is for the car: add --vehicle full"),
    (["tune", "--rules", "2", "--speed", "15"], "--speed is for the car: add --vehicle full"),
])
def test_refused_in_one_line_with_nothing_written(cli, tmp_path, args, says):
    out = tmp_path / "out"
    takes_out = args[0] in ("tune", "robust", "report", "export", "refs", "build")
    code, stdout, err = cli([*args, *(["--out", out] if takes_out else [])])
    lines = err.strip().splitlines()
    assert code == 2 and says in lines[-1] and "Traceback" not in err, err
    assert stdout == "" and (not out.exists() or not any(out.iterdir()))


@pytest.mark.parametrize("car", [False, True], ids=["quarter", "full"])
@pytest.mark.parametrize("command", [
    ["simulate", "--design", "paper-C2fs", "--amplitude", "0.05"],
    ["sweep", "--design", "paper-C2fs", "--amplitudes", GRID, "--stop-time", "1.0"],
    ["ride", "--design", "paper-C2fs", "--road", "iso8608:C", "--length", "5"],
    ["compare", "paper-C2fs", "--passive", "--road", "iso8608:C", "--length", "5"],
    ["robust", "--design", "paper-C2fs", "--grid", "2", "--amplitudes", "0.04:0.12:0.04"],
], ids=lambda c: c[0])
def test_the_fmu_files_given_are_run(cli, native_fmus, tmp_path, command, car):
    """--plant-fmu (the car's: the vehicle plant) and --controller-fmu naming the native
    FMUs give the numbers of --fmus native, the run without files."""
    args = [*command, *NATIVE, *(CAR if car else [])]
    if command[0] == "robust":
        args += ["--vary", "mass=1000:1400" if car else "Mb=250:350"]
    plant = native_fmus.vehicle if car else native_fmus.plant
    outs = [["--out", tmp_path / name] if command[0] == "robust" else []
            for name in ("built", "given")]
    built = _json(cli, [*args, *outs[0]])
    given = _json(cli, [*args, *outs[1], "--plant-fmu", plant, "--controller-fmu",
                        native_fmus.controller])
    if command[0] == "robust":  # its settings name the output folder
        given, built = ({k: d[k] for k in ("samples", "summary")} for d in (given, built))
    assert _drop(given) == _drop(built)


@pytest.mark.parametrize("car", [False, True], ids=["quarter", "full"])
def test_tune_runs_the_fmu_files_given(cli, native_fmus, tmp_path, car):
    base = ["tune", "--rules", "2", "--population", "4", "--generations", "1", "--seed", "1",
            "--workers", "0", "--initial", "paper-C2fs", "--quiet", *NATIVE,
            *(CAR if car else [])]
    built = _json(cli, [*base, "--out", tmp_path / "a"])
    plant = native_fmus.vehicle if car else native_fmus.plant
    given = _json(cli, [*base, "--out", tmp_path / "b", "--plant-fmu", plant,
                        "--controller-fmu", native_fmus.controller])
    assert given["J"] == built["J"] and given["scenarios"] == built["scenarios"]
    assert ("worst_corner" in given["scenarios"]["bump:0.05"]) == car


@pytest.mark.parametrize("car", [False, True], ids=["quarter", "full"])
def test_the_fmu_folder_flag_is_the_folder_run(cli, fmu_dir, monkeypatch, car):
    """--fmu-dir names the FMU folder (here with no FUZZYRIDE_FMU_DIR set): the numbers of
    the run on that folder through the environment."""
    args = ["simulate", "--design", "paper-C2fs", "--amplitude", "0.05", *NATIVE,
            *(CAR if car else [])]
    through_env = _json(cli, args)
    monkeypatch.delenv("FUZZYRIDE_FMU_DIR")
    monkeypatch.setenv("HOME", str(fmu_dir / "no-home"))  # no default folder to fall on
    assert _drop(_json(cli, [*args, "--fmu-dir", fmu_dir])) == _drop(through_env)


def test_the_cars_simulate_takes_a_step_and_a_thinned_csv(cli, tmp_path):
    """simulate --vehicle full at a fixed 2e-4 s: the coarse step warned in one line as on
    the quarter car; --csv with
    --csv-interval 0.01: one row each 10 ms, each corner's
    memberships among the columns."""
    csv = tmp_path / "car.csv"
    with warnings.catch_warnings():
        warnings.simplefilter("always")  # said however often this process said it before
        code, out, err = cli(["simulate", *CAR, "--design", "paper-C2fs", "--amplitude",
                              "0.05", "--step", "2e-4", "--stop-time", "1.0", *NATIVE,
                              "--csv", csv, "--csv-interval", "0.01"])
    assert code == 0, err
    assert "fuzzyride: warning: step 0.0002 s is beyond 5e-05 s" in err
    head, *rows = csv.read_text().splitlines()
    names = [h.split(" [")[0] for h in head.split(",")]
    assert {"eta[1]_fl", "eta[2]_rr", "z1_fl", "heave_acc"} <= set(names)
    times = [float(r.split(",")[0]) for r in rows]
    assert len(times) == 101 and times[1] - times[0] == pytest.approx(0.01)


@pytest.mark.parametrize("car", [False, True], ids=["quarter", "full"])
def test_sweep_takes_its_step_and_stop_time(cli, native_fmus, car):
    """sweep --step 2e-4 --stop-time 1.0: the library sweep of the same step and horizon."""
    vehicle = Vehicle.car() if car else Vehicle.quarter()
    data = _json(cli, ["sweep", "--design", "paper-C2fs", "--amplitudes", GRID, "--step",
                       "2e-4", "--stop-time", "1.0", *NATIVE, *(CAR if car else [])])
    lib = sweep("paper-C2fs", parse_amplitudes(GRID), vehicle=vehicle, fmus=native_fmus,
                step=2e-4, stop_time=1.0, pattern="axle" if car else None)
    assert data["a_star"] == lib.a_star
    assert data["X_0_5" if not car else "X_0_5_worst"] == lib.X_0_5


def test_the_quarter_cars_sweep_plot_and_early_stop(cli, tmp_path):
    """sweep --plot writes the X(a) figure; --early-stop gives the whole horizon's X and
    a* (the quarter car's JSON with and without it)."""
    args = ["sweep", "--design", "paper-C2fs", "--amplitudes", GRID, *NATIVE]
    png = tmp_path / "x.png"
    whole = _json(cli, [*args, "--plot", png])
    assert png.stat().st_size > 10_000
    short = _json(cli, [*args, "--early-stop"])
    assert (short["X_0_5"], short["a_star"]) == (whole["X_0_5"], whole["a_star"])
    assert [p["X"] for p in short["curve"]] == [p["X"] for p in whole["curve"]]


@pytest.mark.parametrize("car, flags, plant", [
    (False, ["--plant", "Mb=350"], {"Mb": 350.0}),
    (False, ["--lead-in", "0.2", "--step", "1e-4"], {}),
    (True, ["--plant", "Kt=+10%", "--seed", "2"], {"Kt": 1.1 * PlantParameters().Kt}),
    (True, ["--lift-off", "--step", "1e-4"], {}),
], ids=["quarter-plant", "quarter-lead-in-step", "full-plant-seed", "full-lift-off-step"])
def test_ride_flags_are_the_library_ride(cli, native_fmus, car, flags, plant):
    """ride with --plant, --lead-in, --step, --seed, --lift-off: the library's ride of the
    same vehicle and road, to the last digit."""
    data = _json(cli, ["ride", "--design", "paper-C2fs", "--road", "iso8608:C", "--length",
                       "5", *NATIVE, *(CAR if car else []), *flags])
    opt = {f: v for f, v in zip(flags, [*flags[1:], ""], strict=True) if f.startswith("--")}
    corner = PlantParameters().replace(**plant)
    vehicle = Vehicle.car(None, corner) if car else Vehicle.quarter(corner)
    step = float(opt.get("--step", 5e-5))
    road = road_for(vehicle, "iso8608:C", length=5.0, step=step,
                    seed=int(opt.get("--seed", 1)), lead_in=float(opt.get("--lead-in", 1.0)))
    lift = {"tire_lift_off": True} if "--lift-off" in flags else {}
    lib = ride("paper-C2fs", road, vehicle=vehicle, fmus=native_fmus, step=step, plant=lift,
               spectra=False).as_dict()
    assert _drop(data) == _drop(json.loads(json.dumps(lib)))
    assert data["road"]["seed"] == int(opt.get("--seed", 1))


@pytest.mark.parametrize("car", [False, True], ids=["quarter", "full"])
@pytest.mark.parametrize("flags", [["--plant", "Kt=+10%"], ["--speed", "10"],
                                   ["--lead-in", "0.2"], ["--seed", "3"], ["--lift-off"]],
                         ids=lambda f: f[0])
def test_compares_rides_are_the_rides(cli, car, flags):
    """A compare row on a road with --plant, --speed, --lead-in, --seed or --lift-off is
    the ride of the same flags (the car's: its seat, body and worst corners)."""
    common = ["--road", "iso8608:C", "--length", "5", *NATIVE, *(CAR if car else []), *flags]
    row = _json(cli, ["compare", "paper-C2fs", *common])["rides"][0]
    alone = _json(cli, ["ride", "--design", "paper-C2fs", *common])
    if car:
        worst = {k: max(c[k] for c in alone["corners"].values())
                 for k in ("rms_tire_load_ratio", "max_travel")}
        alone = {**{k: alone[k] for k in ("aw_seat", "aw_pitch", "aw_roll", "av_total",
                                          "vdv_seat", "stop_contacts", "road")}, **worst}
        row = {k: row[k] for k in alone}
    assert _drop(row) == _drop(alone)


def test_the_quarter_cars_compare_bumps_are_its_sweeps(cli):
    row = _json(cli, ["compare", "paper-C2fs", "--bumps", *NATIVE])["bumps"][0]
    alone = _json(cli, ["sweep", "--design", "paper-C2fs", *NATIVE])
    assert (row["X_0_5"], row["a_star"]) == (alone["X_0_5"], alone["a_star"])


@pytest.mark.parametrize("car", [False, True], ids=["quarter", "full"])
def test_tune_early_stop_variants_and_checkpoint(cli, tmp_path, car):
    """tune --early-stop --variant ... --on-variants bumps (the car also --bump-pattern
    diagonal): the scores of the run without the early stop, each variant's bumps among
    the scenarios; the checkpoint (--checkpoint F) resumes to the next generation."""
    variant = "mass=1400" if car else "Mb=330"
    base = ["tune", "--rules", "2", "--population", "4", "--generations", "1", "--seed", "2",
            "--workers", "0", "--initial", "paper-C2fs", "--quiet", *NATIVE,
            "--objective", "robust", "--variant", variant, "--on-variants", "bumps",
            *(CAR + ["--bump-pattern", "diagonal"] if car else [])]
    checkpoint = tmp_path / "run.pkl"
    fast = _json(cli, [*base, "--early-stop", "--out", tmp_path / "a", "--checkpoint",
                       checkpoint])
    whole = _json(cli, [*base, "--out", tmp_path / "b"])
    assert fast["scenarios"] == whole["scenarios"] and fast["J"] == whole["J"]
    name, value = variant.split("=")
    assert {f"bump:0.05@{name}={float(value)}", f"bump:0.11@{name}={float(value)}"} <= set(
        fast["scenarios"])
    assert checkpoint.exists()
    longer = [*base[:6], "2", *base[7:]]  # --generations 2
    again = _json(cli, [*longer, "--early-stop", "--out", tmp_path / "a", "--checkpoint",
                        checkpoint, "--resume"])
    assert again["resumed_from_generation"] == 1


@pytest.mark.parametrize("car", [False, True], ids=["quarter", "full"])
def test_export_single_fmu_and_link_python_through_the_command(cli, tmp_path, car):
    """export --ssp --single-fmu --link-python (the car also --vehicle-param mass=1300
    --speed 15): the container and the SSP carry the car's values, every FMU is linked
    with this Python."""
    from fmpy import read_model_description

    from fuzzyride.errors import FMUFileError
    from fuzzyride.fmus.linking import _tool

    try:
        _tool("patchelf", "pip install patchelf")
    except FMUFileError as exc:
        pytest.skip(str(exc))

    from fuzzyride.fmus.linking import linked_python
    from fuzzyride.interop.ssp import bound_parameters

    out = tmp_path / "exp"
    info = _json(cli, ["export", "paper-C2fs", "--out", out, "--ssp", "--single-fmu",
                       "--link-python", *(CAR + ["--vehicle-param", "mass=1300", "--speed",
                                                 "15"] if car else [])])
    name = "closed_loop_car" if car else "closed_loop"
    assert info["container"] == str(out / f"{name}.fmu")
    assert info["ssp"] == str(out / f"{name}.ssp")
    assert linked_python(info["plant"]) is not None
    assert linked_python(info["controller"]) is not None
    start = {v.name: v.start for v in read_model_description(info["container"]).modelVariables}
    assert float(start["bump_amplitude"]) == 0.05
    if car:
        assert (float(start["mass"]), float(start["speed"])) == (1300.0, 15.0)
        plant = bound_parameters(info["ssp"])["plant"]
        assert (float(plant["mass"]), float(plant["speed"])) == (1300.0, 15.0)


@pytest.mark.parametrize("car", [False, True], ids=["quarter", "full"])
def test_robust_with_a_road_and_its_settings(cli, tmp_path, car):
    """robust with --road --length --speed --road-seed (the car also --vehicle-param,
    --samples, --workers 2, --plot, then --resume): each sample's ride metrics are those
    of ``ride`` with the sample's parameter on the same road; the resumed study runs
    nothing again and gives the same samples."""
    out = tmp_path / "study"
    road = ["--road", "iso8608:C", "--length", "5", "--speed", "15"]
    if car:
        args = ["robust", "--design", "paper-C2fs", *CAR, "--vehicle-param", "a=1.4",
                "--vary", "mass=1000:1400", "--samples", "2", "--workers", "2", "--plot",
                tmp_path / "r.png", "--amplitudes", "0.04:0.12:0.04", *road,
                "--road-seed", "4", *NATIVE]
    else:
        args = ["robust", "--design", "paper-C2fs", "--vary", "Mb=250:350", "--grid", "2",
                "--amplitudes", "0.04:0.12:0.04", *road, "--road-seed", "4", *NATIVE]
    study = _json(cli, [*args, "--out", out])
    sample = study["samples"][-1]
    if car:
        on = ["--vehicle-param", "a=1.4", "--vehicle-param", f"mass={sample['plant']['mass']!r}"]
        alone = _json(cli, ["ride", "--design", "paper-C2fs", *CAR, *on, *road, "--seed", "4",
                            *NATIVE])
        assert sample["ride_aw_seat"] == alone["aw_seat"]
        assert sample["ride_av_total"] == alone["av_total"]
        assert (tmp_path / "r.png").stat().st_size > 10_000
        again = _json(cli, [*args, "--out", out, "--resume"])
        assert _drop(again["samples"]) == _drop(study["samples"])
    else:
        alone = _json(cli, ["ride", "--design", "paper-C2fs", "--plant",
                            f"Mb={sample['plant']['Mb']!r}", *road, "--seed", "4", *NATIVE])
        assert sample["ride_aw_body_acc"] == alone["aw_body_acc"]
        assert sample["ride_rms_tire_load_ratio"] == alone["rms_tire_load_ratio"]


def test_sweep_and_tune_on_a_dask_cluster_through_the_command(cli, tmp_path):
    """--scheduler: a real LocalCluster on loopback; the quarter car's and the car's sweep
    and the car's tuning give the numbers of the run in this process."""
    distributed = pytest.importorskip("distributed")
    sweeps = [["sweep", "--design", "paper-C2fs", "--amplitudes", GRID, "--stop-time", "1.0",
               *NATIVE, *extra] for extra in ([], CAR)]
    tune = ["tune", *CAR, "--rules", "2", "--population", "4", "--generations", "1",
            "--seed", "1", "--initial", "paper-C2fs", "--quiet", *NATIVE]
    alone = [_json(cli, s) for s in sweeps]
    tuned = _json(cli, [*tune, "--workers", "0", "--out", tmp_path / "a"])
    import dask

    with dask.config.set({"temporary-directory": str(tmp_path)}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     host="127.0.0.1", dashboard_address=None,
                                     silence_logs=50) as cluster:  # its scratch in tmp_path
        on = ["--scheduler", cluster.scheduler_address]
        assert [_drop(_json(cli, [*s, *on])) for s in sweeps] == [_drop(a) for a in alone]
        far = _json(cli, [*tune, *on, "--out", tmp_path / "b"])
    assert far["J"] == tuned["J"] and far["scenarios"] == tuned["scenarios"]


def test_the_quarter_report_runs_the_fmu_files_given(cli, native_fmus, tmp_path):
    """report --quick with --fmus native and with --plant-fmu/--controller-fmu naming
    copies of the native FMUs: the same report.json, times aside."""
    import shutil

    plant = shutil.copy(native_fmus.plant, tmp_path / "plant.fmu")
    controller = shutil.copy(native_fmus.controller, tmp_path / "controller.fmu")
    base = ["report", "tuned-m2", "--quick", "--quiet"]
    reports = []
    for name, extra in (("built", NATIVE), ("given", ["--plant-fmu", plant,
                                                      "--controller-fmu", controller])):
        code, _, err = cli([*base, *extra, "--out", tmp_path / name])
        assert code == 0, err
        reports.append(json.loads((tmp_path / name / "report.json").read_text()))
    assert _drop(reports[0]) == _drop(reports[1])
