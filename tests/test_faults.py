"""Faults and bad input beyond the ordinary: FMI calls out of order, bad steps, inputs
that make the state diverge, FMU files of another kind, damaged checkpoints, a scheduler
that cannot be reached. Each must give a clear error, never a crash or a silent NaN."""

import json
import math
import pickle
import signal
import subprocess
import sys
import time
import zipfile

import pytest

from fuzzyride.cosim.fmu import FMUInstance, load_fmu
from fuzzyride.errors import FMUError, FMUFileError


@pytest.fixture()
def plant(fmus):
    inst = FMUInstance(fmus.plant)
    yield inst
    inst.free()


def _outputs_finite(inst):
    values = inst.get_real(["z1", "z2", "z3", "z4", "F", "body_acc", "road"])
    return all(math.isfinite(v) for v in values)


def test_do_step_before_initialisation_is_refused(plant):
    plant.call("setupExperiment", None, 0.0, None)
    with pytest.raises(FMUError, match="discard") as e:
        plant.call("doStep", 0.0, 1e-4)
    assert "before exitInitializationMode" in str(e.value)


@pytest.mark.parametrize("step", [0.0, -1e-4, float("nan")])
def test_zero_negative_or_nan_step_is_refused(plant, step):
    plant.initialize({"bump_amplitude": 0.05}, 0.0, 1.0)
    with pytest.raises(FMUError, match="communication step") as e:
        plant.call("doStep", 0.0, step)
    assert e.value.fmu == "QuarterCarPlant"


def test_nan_input_is_refused_and_outputs_stay_finite(plant):
    plant.initialize({"bump_amplitude": 0.05}, 0.0, 1.0)
    plant.call("doStep", 0.0, 1e-4)
    plant.set_values({"u": float("nan")})
    with pytest.raises(FMUError, match=r"input u = nan at t=0.0001 s"):
        plant.call("doStep", 1e-4, 1e-4)
    assert _outputs_finite(plant)


def test_diverging_state_is_refused_and_outputs_stay_finite(plant):
    plant.initialize({}, 0.0, 1.0)
    # an absurd road: the tire force overflows within a step (an absurd valve input no
    # longer does: the force of a valve opened that far settles at the supply limit)
    plant.set_values({"road_in": 1e306})
    with pytest.raises(FMUError, match="state diverged"):
        plant.call("doStep", 0.0, 1e-4)
    assert _outputs_finite(plant)
    with pytest.raises(FMUError, match="after an error"):  # and it stays refused
        plant.call("doStep", 1e-4, 1e-4)


def test_controller_refuses_nan_measurement(fmus):
    with FMUInstance(fmus.controller) as ctrl:
        ctrl.initialize({"n_rules": 1, "K[1,1]": 1000.0}, 0.0, 1.0)
        ctrl.set_values({"z1": float("inf")})
        with pytest.raises(FMUError, match=r"input z1 = inf"):
            ctrl.call("doStep", 0.0, 1e-4)


def test_finite_inputs_whose_sum_overflows_are_not_taken_for_nan(fmus):
    """The slaves test their inputs' sum first; a sum that overflows must lead to the full
    per-input check, which finds them finite (the run then fails later, for its reason)."""
    with FMUInstance(fmus.plant) as plant:
        plant.initialize({}, 0.0, 1.0)
        plant.set_values({"u": 1e308, "road_in": 1e308})
        with pytest.raises(FMUError, match="state diverged") as e:
            plant.call("doStep", 0.0, 1e-4)
        assert "input" not in str(e.value)
    with FMUInstance(fmus.controller) as ctrl:
        ctrl.initialize({"n_rules": 1, "K[1,1]": 1000.0}, 0.0, 1.0)
        ctrl.set_values({"z1": 1e308, "z2": 1e308})
        with pytest.raises(FMUError, match=r"u = (nan|inf|-inf) at t=0.0 s") as e:
            ctrl.call("doStep", 0.0, 1e-4)
        assert "input" not in str(e.value)


def _rewrite(src, dst, drop=(), replace=None):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            if any(item.filename.startswith(d) for d in drop):
                continue
            data = zin.read(item.filename)
            if replace and item.filename == "modelDescription.xml":
                data = replace(data)
            zout.writestr(item, data)
    return dst


def test_fmu_of_another_fmi_version_is_refused(fmus, tmp_path):
    bad = _rewrite(fmus.plant, tmp_path / "v3.fmu",
                   replace=lambda d: d.replace(b'fmiVersion="2.0"', b'fmiVersion="3.0"'))
    with pytest.raises(FMUFileError, match="FMI version 3.0, only 2.0 is supported"):
        load_fmu(bad)


def test_fmu_without_a_binary_for_this_platform_is_refused(fmus, tmp_path):
    bad = _rewrite(fmus.plant, tmp_path / "nobin.fmu", drop=("binaries/linux64/",))
    with pytest.raises(FMUFileError, match="no binary for this platform"):
        load_fmu(bad)


def test_truncated_and_foreign_checkpoints_are_refused(tmp_path, fmus):
    from fuzzyride.errors import TuningError
    from fuzzyride.tuning.driver import tune
    from fuzzyride.tuning.evaluation import TuningSettings
    from fuzzyride.tuning.space import SearchSpace

    s2 = TuningSettings(space=SearchSpace(2), step=2e-4, stop_time=1.0)
    run = dict(population=4, generations=1, seed=3, workers=0, fmus=fmus)
    good = tmp_path / "good.pkl"
    tune(s2, checkpoint=good, **run)
    truncated = tmp_path / "truncated.pkl"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(TuningError, match="unreadable checkpoint"):
        tune(s2, checkpoint=truncated, resume=True, **run)
    foreign = tmp_path / "foreign.pkl"
    foreign.write_bytes(pickle.dumps({"something": "else"}))
    with pytest.raises(TuningError, match="not a fuzzyride tuning checkpoint"):
        tune(s2, checkpoint=foreign, resume=True, **run)


@pytest.mark.parametrize("version, module, name", [
    (1, "fuzzyride.cosim.tuning", "Evaluation"),
    (2, "fuzzyride.tuning.car", "CarBumpScore"),
])
def test_checkpoint_of_an_older_version_is_refused_naming_the_version(tmp_path, version,
                                                                      module, name):
    """A version-1 checkpoint names classes of modules that are gone (fuzzyride.cosim.
    tuning), a version-2 one of the car's scores (the one scoring path replaced them):
    the refusal still reads and names its version, in one line."""
    from fuzzyride.errors import TuningError
    from fuzzyride.tuning.checkpoint import (
        CHECKPOINT_FORMAT,
        CHECKPOINT_VERSION,
        load_checkpoint,
    )

    # the opcodes of a pickled {"format": ..., "version": V, "best": <old class>}
    old = pickle.dumps({"format": CHECKPOINT_FORMAT, "version": version, "best": None},
                       protocol=2)
    gone = pickle.GLOBAL + f"{module}\n{name}\n".encode() + pickle.EMPTY_TUPLE \
        + pickle.REDUCE
    path = tmp_path / f"v{version}.pkl"
    path.write_bytes(old.replace(pickle.NONE, gone, 1))
    with pytest.raises((ImportError, AttributeError)):
        pickle.loads(path.read_bytes())  # the old classes are gone
    with pytest.raises(TuningError) as info:
        load_checkpoint(path)
    message = str(info.value)
    assert (f"checkpoint version {version}, this fuzzyride reads version "
            f"{CHECKPOINT_VERSION}") in message and CHECKPOINT_VERSION == 3
    assert "\n" not in message


def test_unreachable_scheduler_fails_within_the_timeout(cli_env, tmp_path):
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "fuzzyride.cli.main", "tune", "--rules", "2",
         "--population", "4", "--generations", "1", "--scheduler", "tcp://127.0.0.1:9",
         "--scheduler-timeout", "3", "--out", str(tmp_path / "t"), "--quiet"],
        env=cli_env, capture_output=True, text=True, timeout=120)
    elapsed = time.monotonic() - t0
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot reach the Dask scheduler" in lines[0]
    assert "Traceback" not in proc.stderr
    assert elapsed < 60  # 3 s to give up, plus start-up; far below the default 30 s wait


def test_a_slave_error_never_takes_the_host_down(fmus):
    # many refused runs in one process, then a good one: the interpreter is intact
    from fuzzyride.cosim.master import simulate

    for _ in range(5):
        with pytest.raises(FMUError):
            simulate({"Mb": -1.0}, {"n_rules": 1}, fmus=fmus, stop_time=0.01)
    tr = simulate({"bump_amplitude": 0.01}, passive=True, fmus=fmus, stop_time=0.6)
    assert abs(tr["z1"]).max() > 0.005  # compression of a 1 cm bump



def test_no_command_leaves_folders_in_tmpdir(cli_env, tmp_path):
    """simulate, sweep and a tune run with a private TMPDIR: nothing of ours remains there
    (the FMUs are unpacked once, by content, into the FMU folder's extracted/)."""
    private = tmp_path / "tmpdir"
    private.mkdir()
    env = dict(cli_env, TMPDIR=str(private))
    runs = [["simulate", "--design", "paper-C2fs", "--amplitude", "0.05", "--json"],
            ["sweep", "--passive", "--amplitudes", "0.05:0.1:0.05", "--json"],
            ["tune", "--rules", "2", "--population", "2", "--generations", "1", "--seed", "1",
             "--workers", "1", "--stop-time", "1.0", "--step", "2e-4", "--quiet",
             "--out", str(tmp_path / "tuned")]]
    for args in runs:
        done = subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", *args], env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in private.iterdir()) == []


@pytest.mark.parametrize("car", [False, True], ids=["quarter", "full"])
def test_ctrl_c_stops_a_sweep_between_fmi_calls_and_keeps_the_finished_points(
        fmus, native_fmus, car):
    """A SIGINT during a sweep (sent by its own progress callback after 3 closed-loop
    runs) is deferred to the master loop's next safe point: no FMU is cut off inside its
    code (no fatal), the sweep raises Interrupted with the 3 finished points (the car's:
    each one's X per corner), and the same process runs again afterwards."""
    import os
    import signal

    from fuzzyride.cosim import interrupts
    from fuzzyride.cosim.scenarios import sweep
    from fuzzyride.cosim.vehicles import Vehicle
    from fuzzyride.errors import Interrupted

    grid = [0.01, 0.02, 0.03, 0.04, 0.05, 0.06]
    opts = (dict(vehicle=Vehicle.car(), fmus=native_fmus) if car
            else dict(fmus=fmus, step=2e-4))
    previous = signal.getsignal(signal.SIGINT)
    interrupts.install()
    try:
        def progress(done, total):
            if done == len(grid) + 3:  # the passive runs, then 3 closed-loop runs
                os.kill(os.getpid(), signal.SIGINT)

        with pytest.raises(Interrupted) as info:
            sweep("paper-C2fs", grid, progress=progress, **opts)
    finally:
        signal.signal(signal.SIGINT, previous)
        interrupts.REQUEST.requested = False
    partial = info.value.partial
    assert partial["interrupted"] is True
    assert [p["amplitude"] for p in partial["curve"]] == grid[:3]
    again = sweep("paper-C2fs", grid[:3], **opts)
    want = ([{k: again.X_corners[k][i] for k in again.X_corners} for i in range(3)] if car
            else again.X.tolist())
    assert [p["X"] for p in partial["curve"]] == want


@pytest.mark.parametrize("vehicle", ["quarter", "full"])
def test_ctrl_c_ends_a_command_with_exit_130_and_one_line(cli_env, vehicle):
    proc = subprocess.Popen(
        [sys.executable, "-m", "fuzzyride.cli.main", "sweep", "--design", "paper-C2fs",
         "--vehicle", vehicle, "--amplitudes", "0.0025:0.12:0.0025", "--json"], env=cli_env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.strip() == "fuzzyride: interrupted"
    if out.strip():  # interrupted in the closed-loop runs: the finished points printed
        assert json.loads(out)["interrupted"] is True


def _tune_until_checkpoint(cli_env, out, workers: int) -> subprocess.Popen:
    """A long ``tune`` in a process group of its own (a terminal's), once its first
    checkpoint exists."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "fuzzyride.cli.main", "tune", "--rules", "2", "--population",
         "6", "--generations", "200", "--seed", "1", "--workers", str(workers),
         "--stop-time", "1.0", "--step", "2e-4", "--out", str(out), "--quiet"], env=cli_env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not (out / "checkpoint.pkl").exists():
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    return proc


def test_ctrl_c_during_tune_keeps_the_checkpoint_and_leaves_no_half_outputs(cli_env,
                                                                            tmp_path):
    """SIGINT to the process group (as a terminal sends it) of ``tune --workers 2`` once a
    checkpoint exists: exit 130 with one line, the checkpoint there and none of the
    outputs of a finished run (the workers ignore the signal; the parent stops the pool)."""
    import os

    out = tmp_path / "run"
    proc = _tune_until_checkpoint(cli_env, out, workers=2)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    lines = err.strip().splitlines()  # the step warning of these short runs, then the stop
    assert proc.returncode == 130 and lines[-1] == "fuzzyride: interrupted", err
    assert all(line.startswith("fuzzyride: warning: step") for line in lines[:-1]), err
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.pkl"]


def test_a_second_ctrl_c_while_tune_stops_leaves_at_once(cli_env, tmp_path):
    """Two SIGINTs to the process group 0.3 s apart (Ctrl-C pressed twice): the second
    lands while the first unwinds the run (the process pool shutting down, the exit) and
    is ignored: exit 130 with one line, the checkpoint kept. Raised there as a
    KeyboardInterrupt it hung the exit inside concurrent.futures' shutdown (measured:
    still running 40 s later)."""
    import os

    out = tmp_path / "run"
    proc = _tune_until_checkpoint(cli_env, out, workers=1)
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(0.3)
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise AssertionError("still running 60 s after the second Ctrl-C") from None
    lines = err.strip().splitlines()
    assert proc.returncode == 130 and lines[-1] == "fuzzyride: interrupted", err
    assert "Traceback" not in err and lines.count("fuzzyride: interrupted") == 1, err
    assert (out / "checkpoint.pkl").exists()
