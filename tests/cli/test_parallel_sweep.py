"""``sweep --workers N``: the grid's runs in worker processes give the serial sweep's
results bit for bit (each run starts from reset FMU instances; wall times aside)."""

import json

from .test_cli import run


def _without_timings(data: dict) -> dict:
    for row in data["curve"]:
        row.pop("cosim_seconds", None)
    return data


def test_a_sweep_on_two_workers_equals_the_serial_sweep(cli_env):
    """tuned-m2 (its force command jumps, the most sensitive design) with Mb = 320 kg on
    a 1 cm grid: every curve value, a*, X(0,5), X_max_mid and the coarse-step list equal."""
    args = ["sweep", "--design", "tuned-m2", "--plant", "Mb=320", "--amplitudes",
            "0.01:0.12:0.01", "--json"]
    serial = json.loads(run([*args, "--workers", "1"], cli_env, check=True).stdout)
    parallel = json.loads(run([*args, "--workers", "2"], cli_env, check=True).stdout)
    assert _without_timings(parallel) == _without_timings(serial)
    assert len(serial["curve"]) == 12 and serial["plant"] == {"Mb": 320.0}
