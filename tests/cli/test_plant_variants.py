"""``--plant NAME=VALUE`` on the run commands: a plant variant with the design's nominal
gains, the open loop of X(a) the passive car with the same variant; checked against a
linear simulation written here and against the separate passive run."""

import json
import math

import numpy as np
import pytest
from scipy import signal

from fuzzyride.fmus.parameters import PlantParameters, RoadBump

from .test_cli import run


def linear_passive_peak(p: PlantParameters, amplitude: float) -> float:
    """Peak |x_b''| of the linear passive quarter car (absolute coordinates) over the
    paper's bump, by scipy's lsim on a fine grid."""
    a = np.array([[0, 1, 0, 0],
                  [-p.Ka / p.Mb, -p.Ca / p.Mb, p.Ka / p.Mb, p.Ca / p.Mb],
                  [0, 0, 0, 1],
                  [p.Ka / p.Mw, p.Ca / p.Mw, -(p.Ka + p.Kt) / p.Mw, -p.Ca / p.Mw]])
    b = np.array([[0], [0], [0], [p.Kt / p.Mw]])
    c = a[1:2]
    t = np.arange(0.0, 1.5, 1e-5)
    bump = RoadBump(amplitude=amplitude)
    road = np.array([bump(x) for x in t])
    _, y, _ = signal.lsim(signal.StateSpace(a, b, c, np.zeros((1, 1))), road, t)
    return float(np.max(np.abs(y)))


@pytest.mark.parametrize("setting", ["Mb=350", "Mb=250", "Kt=-10%"])
def test_simulate_a_passive_variant_matches_the_linear_car(cli_env, setting):
    """5 cm, passive: the variant's peak equals the linear car with the same parameters
    within 0.1 % (the stop is not reached; measured within 0.01 %) and SPEC §11's
    independent figure for Mb = 350 kg (3.45 m/s²)."""
    out = run(["simulate", "--amplitude", "0.05", "--passive", "--plant", setting,
               "--json"], cli_env, check=True)
    data = json.loads(out.stdout)
    name, value = setting.split("=")
    nominal = getattr(PlantParameters(), name)
    expected_value = nominal * 0.9 if value.endswith("%") else float(value)
    assert data["plant"] == {name: pytest.approx(expected_value)}
    p = PlantParameters().replace(**{name: expected_value})
    assert data["peak_body_acc"] == pytest.approx(linear_passive_peak(p, 0.05), rel=1e-3)
    if setting == "Mb=350":
        assert data["peak_body_acc"] == pytest.approx(3.45, abs=0.005)


def test_sweep_of_a_variant_uses_the_variants_open_loop(cli_env):
    """paper-C2fs with Mb = 350 kg (gains for 290 kg): a* 11.07 cm (the ride issue's
    measurement), and every open-loop peak of the sweep is the passive variant's own run."""
    out = run(["sweep", "--design", "paper-C2fs", "--plant", "Mb=350", "--amplitudes",
               "0.10:0.12:0.01", "--json"], cli_env, check=True)
    data = json.loads(out.stdout)
    assert data["plant"] == {"Mb": 350.0}
    assert data["a_star"] == pytest.approx(0.1107, abs=5e-4)
    assert data["X_max_mid"] is None  # no grid point in 5-9 cm
    row = next(r for r in data["curve"] if math.isclose(r["amplitude"], 0.11))
    passive = json.loads(run(["simulate", "--amplitude", "0.11", "--passive", "--plant",
                              "Mb=350", "--json"], cli_env, check=True).stdout)
    # the sweep steps from the bump on, simulate from 0 s: under step control their grids
    # differ (1.6e-9 relative measured); the nominal car's peak (86.9 m/s^2) is 36 % away
    assert row["open_loop_peak_body_acc"] == pytest.approx(passive["peak_body_acc"],
                                                           rel=1e-7)


@pytest.mark.parametrize(("setting", "message"), [
    ("Mx=3", "plant parameter 'Mx' is not one of Mb, Mw"),
    ("Mb=-3", "plant parameter Mb = -3.0 kg must be a finite number > 0"),
    ("Ca=-1", "plant parameter Ca = -1.0 N.s/m must be a finite number >= 0"),
    ("Kt=abc", "'abc' is not a number or +P% / -P%"),
    ("Mb", "must be NAME=VALUE"),
    ("Mb=nan", "plant parameter Mb = nan kg must be a finite number > 0"),
])
@pytest.mark.parametrize("command", [["simulate", "--amplitude", "0.05"], ["sweep"],
                                     ["ride", "--length", "10"]])
def test_bad_plant_settings_are_one_line_exit_2(cli_env, setting, message, command):
    out = run([*command, "--passive", "--plant", setting], cli_env)
    assert out.returncode == 2, out.stderr
    assert message in out.stderr and len(out.stderr.strip().splitlines()) == 1
