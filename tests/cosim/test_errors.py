"""Bad input reaches the user as a clear error naming the FMU and the variable."""

import zipfile

import pytest

from fuzzyride.cosim.fmu import FMUInstance, load_fmu
from fuzzyride.cosim.master import ClosedLoop, simulate
from fuzzyride.errors import DesignError, FMUError, FMUFileError
from fuzzyride.synthesis.design import design_from_dict, load_design

GOOD = {"name": "t", "rules": 2, "c": [0.02], "d": [0.05],
        "gains": [[1e4, 0, 0, 0], [-1e4, 0, 0, 0]]}


def test_negative_mass_is_refused_by_the_plant(fmus):
    with pytest.raises(FMUError) as e:
        simulate({"Mb": -290.0, "bump_amplitude": 0.05}, passive=True, fmus=fmus)
    err = e.value
    assert err.fmu == "QuarterCarPlant"
    assert err.function == "fmi2ExitInitializationMode"
    assert "Mb = -290.0 kg must be a finite number > 0" in str(err)


def test_nan_amplitude_is_refused_by_the_plant(fmus):
    with pytest.raises(FMUError, match=r"QuarterCarPlant.*bump_amplitude = nan"):
        simulate({"bump_amplitude": float("nan")}, passive=True, fmus=fmus)


def test_c_not_below_d_is_refused_by_the_controller(fmus):
    values = {"n_rules": 2, "c[1]": 0.05, "d[1]": 0.04}
    with pytest.raises(FMUError) as e:
        simulate({"bump_amplitude": 0.05}, values, fmus=fmus)
    assert e.value.fmu == "SuspensionController"
    assert "c1 = 0.05 m must be < d1 = 0.04 m" in str(e.value)


def test_unknown_variable_is_named_before_any_call(fmus):
    with pytest.raises(FMUError) as e:
        simulate({"bump_amplitud": 0.05}, passive=True, fmus=fmus)
    assert e.value.variable == "bump_amplitud" and e.value.fmu == "QuarterCarPlant"


def test_wrong_type_of_start_value(fmus):
    with pytest.raises(FMUError, match="n_rules = 2.5 is not an integer"):
        simulate({}, {"n_rules": 2.5}, fmus=fmus)


def test_loop_recovers_after_a_refused_run(fmus):
    with ClosedLoop(fmus.plant, fmus.controller) as loop:
        with pytest.raises(FMUError):
            loop.run({"Ka": float("nan")}, {"n_rules": 1}, stop_time=0.1)
        tr = loop.run({"bump_amplitude": 0.0}, {"n_rules": 1}, stop_time=0.1)
    assert tr["z1"].max() == 0.0


def test_bad_step_is_refused_before_work(fmus):
    with ClosedLoop(fmus.plant) as loop:
        with pytest.raises(ValueError, match="communication step"):
            loop.run({}, stop_time=0.1, step=0.0)
        with pytest.raises(ValueError, match="stop time"):
            loop.run({}, stop_time=float("nan"))


def test_corrupt_fmu_file(tmp_path):
    bad = tmp_path / "QuarterCarPlant.fmu"
    bad.write_bytes(b"this is not a zip file")
    with pytest.raises(FMUFileError, match="corrupt FMU"):
        FMUInstance(bad)
    with pytest.raises(FMUFileError, match="no such FMU"):
        load_fmu(tmp_path / "missing.fmu")


def test_fmu_with_escaping_zip_entry_is_refused_before_extraction(tmp_path):
    bad = tmp_path / "evil.fmu"
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
        z.writestr("../outside.txt", "x")
    with pytest.raises(FMUFileError, match="points outside"):
        load_fmu(bad)
    assert not (tmp_path.parent / "outside.txt").exists()


@pytest.mark.parametrize(
    "change,field",
    [
        ({"rules": 0}, "rules"),
        ({"c": [0.06]}, "c/d"),
        ({"gains": [[1, 2, 3], [1, 2, 3, 4]]}, "gains[1]"),
        ({"lam": [0.5, 0.0]}, "lam"),
        ({"rho": [1.0, -1.0]}, "rho[2]"),
        ({"gian": 1}, "gian"),
        ({"inner_loop": {"lamt": 1.0}}, "inner_loop.lamt"),
        ({"inner_loop": {"F1": 4000.0}}, "inner_loop.F1"),
        ({"scheduling": {"fcmd_derivative": "model"}}, "scheduling.fcmd_derivative"),
    ],
)
def test_design_validation_names_the_field(change, field):
    with pytest.raises(DesignError) as e:
        design_from_dict({**GOOD, **change}, source="x.toml")
    assert e.value.field == field
    assert str(e.value).startswith("x.toml: ")


def test_design_typo_suggests_the_key():
    with pytest.raises(DesignError, match="did you mean 'gains'"):
        design_from_dict({**GOOD, "gian": 1})


def test_unknown_design_name(tmp_path):
    with pytest.raises(DesignError, match="did you mean 'paper-C2fs'"):
        load_design("paper-C2f")
    broken = tmp_path / "broken.toml"
    broken.write_text("rules = [\n")
    with pytest.raises(DesignError, match="cannot parse"):
        load_design(broken)


def test_bump_runs_refuse_unit_mistakes_and_horizons_without_the_bump(fmus):
    """A 5 m bump (meant 5 cm) and a horizon that ends before the bump are refused before
    any simulation, naming the fix; the largest accepted amplitude still runs."""
    from fuzzyride.cosim.scenarios import MAX_BUMP_AMPLITUDE, BumpRunner, sweep

    with BumpRunner(None, fmus=fmus, step=2e-4, stop_time=1.0) as runner:
        with pytest.raises(ValueError, match="lengths are in metres"):
            runner.run(5.0)
        assert runner.run(MAX_BUMP_AMPLITUDE).limit_hit
    with pytest.raises(ValueError, match="ends before the bump"):
        BumpRunner(None, fmus=fmus, stop_time=0.3)
    with pytest.raises(ValueError, match="ends before the bump"):
        sweep(None, [0.05], fmus=fmus, stop_time=0.75)
    with pytest.raises(ValueError, match="lengths are in metres"):
        sweep(None, [0.05, 0.6], fmus=fmus)


def test_sweep_and_runner_take_a_design_name_or_say_what_to_pass(fmus):
    from fuzzyride.cosim.scenarios import BumpRunner, sweep
    from fuzzyride.synthesis.design import resolve_design

    by_name = sweep("paper-C2fs", [0.05], fmus=fmus, step=2e-4, stop_time=1.0)
    by_object = sweep(resolve_design("paper-C2fs"), [0.05], fmus=fmus, step=2e-4,
                      stop_time=1.0)
    assert by_name.design == "paper-C2fs" and by_name.X.tolist() == by_object.X.tolist()
    with pytest.raises(TypeError, match="must be a Design, the name of a shipped design"):
        BumpRunner(42, fmus=fmus)


def test_a_failed_run_is_recorded_and_the_sweep_goes_on(fmus):
    """tuned-m2 with its second rule's gains times 1e300: a 5 cm bump stays in the first
    rule, a 30 cm bump brings the second in, its force command overflows and the
    controller refuses the step (u = inf); the sweep keeps every other point and marks
    that one as failed (JSON-able)."""
    import dataclasses
    import json

    from fuzzyride.cosim.scenarios import sweep

    base = load_design("tuned-m2")
    absurd = dataclasses.replace(base, lam=None, rho=None, gains=(
        base.gains[0], tuple(k * 1e300 for k in base.gains[1])))
    result = sweep(absurd, [0.05, 0.3], fmus=fmus)
    data = result.to_dict()
    assert data["failed"] == [0.3]
    good, bad = data["curve"]
    assert good["X"] > 0 and "error" not in good
    assert bad["X"] is None and "u = inf" in bad["error"]
    assert result.X_0_5 == good["X"]
    json.dumps(data, allow_nan=False)  # no NaN in the output


def test_a_design_with_gains_that_lam_and_rho_do_not_give_is_refused(tmp_path):
    """Both gains and lam/rho: accepted when the gains are those lam and rho synthesize
    (a tuned design as written), refused naming the difference when they are not."""
    import tomllib

    from fuzzyride.synthesis.design import DESIGN_DIR

    text = (DESIGN_DIR / "tuned-m2.toml").read_text()
    assert load_design("tuned-m2").gains is not None  # as shipped: consistent
    data = tomllib.loads(text)
    k = data["gains"][0][0]  # the largest gain of the first rule
    assert abs(k) == max(abs(v) for v in data["gains"][0])
    edited = tmp_path / "edited.toml"
    edited.write_text(text.replace(repr(k), repr(k * 1.01), 1))
    with pytest.raises(DesignError, match=r"gains: the gains differ .*by up to 0.01 of the "
                       r"rule's largest gain"):
        load_design(edited)
    # within the solver's reproducibility across machines (1e-3 of the largest gain)
    edited.write_text(text.replace(repr(k), repr(k * (1 + 5e-4)), 1))
    assert load_design(edited).gains[0][0] == pytest.approx(k * (1 + 5e-4), rel=1e-15)


def test_sweep_refuses_abscissas_the_controller_would_refuse_before_any_run():
    """A Design built in Python is not checked against the plant's z1_max until the
    controller FMU refuses it at every run; sweep says so once, before building or running
    anything (it used to record each run as failed: NaN X, a* 0)."""
    from fuzzyride.cosim.scenarios import sweep
    from fuzzyride.fmus.parameters import PlantParameters
    from fuzzyride.synthesis.design import Design
    beyond = Design(name="beyond", c=(0.045, 0.08), d=(0.075, 0.095), lam=(1.0, 0.0, 0.0),
                    rho=(34.0, 37.0, 40.0))
    with pytest.raises(DesignError, match=r"beyond: c/d: d2 = 0\.095 m must be <= z1_max"):
        sweep(beyond, [0.03], fmus=None)
    shorter = PlantParameters(z1_max=0.07)
    inside = Design(name="inside", c=(0.045,), d=(0.075,), lam=(1.0, 0.0), rho=(34.0, 37.0))
    with pytest.raises(DesignError, match="d1 = 0.075 m must be <= z1_max = 0.07 m"):
        sweep(inside, [0.03], plant=shorter)
