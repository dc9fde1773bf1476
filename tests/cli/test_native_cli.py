"""``--fmus native`` on the commands that run FMUs: the same JSON as the python FMUs
(wall times aside), and its one-line refusals."""

from __future__ import annotations

import json
import zipfile

import pytest

from fuzzyride.fmus.binaries import c_compiler

from .test_cli import run

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="needs a C compiler (cc)")


def _timeless(obj):
    """``obj`` without its wall times (the one thing the kinds may differ in)."""
    if isinstance(obj, dict):
        return {k: _timeless(v) for k, v in obj.items()
                if not any(w in k for w in ("seconds", "wall", "elapsed"))}
    if isinstance(obj, list):
        return [_timeless(v) for v in obj]
    return obj


@pytest.mark.parametrize("args", [
    ["simulate", "--amplitude", "0.11", "--design", "paper-C2fs", "--json"],
    ["sweep", "--vehicle", "full", "--design", "paper-C2fs", "--amplitudes", "0.05:0.11:0.06",
     "--bump-pattern", "diagonal", "--json"],
    ["ride", "--road", "iso8608:C", "--speed", "20", "--length", "20", "--design",
     "paper-C2fs", "--json"],
    ["ride", "--vehicle", "full", "--road", "iso8608:C", "--speed", "20", "--length", "20",
     "--design", "paper-C2fs", "--json"],
])
def test_native_gives_the_python_fmus_results(cli_env, args):
    python = json.loads(run([*args, "--fmus", "python"], cli_env, check=True).stdout)
    native = json.loads(run([*args, "--fmus", "native"], cli_env, check=True).stdout)
    assert _timeless(native) == _timeless(python)


def test_export_native_carries_sources_binary_and_the_design(cli_env, tmp_path):
    out = tmp_path / "exp"
    data = json.loads(run(["export", "paper-C2fs", "--out", str(out), "--fmus", "native",
                           "--ssp", "--json"], cli_env, check=True).stdout)
    with zipfile.ZipFile(data["controller"]) as z:
        names = z.namelist()
        config = z.read("sources/config.h").decode()
    assert "binaries/linux64/SuspensionController.so" in names
    assert "sources/buildDescription.xml" in names
    assert not any(n.endswith(".py") for n in names)
    assert data["start_values"]["n_rules"] == 2 and '"n_rules", FR_INTEGER' in config
    assert data["ssp"]


@pytest.mark.parametrize("args,message", [
    (["build", "--fmus", "native", "--link-python"], "--link-python is for the python FMUs"),
    (["simulate", "--amplitude", "0.05", "--passive", "--fmus", "c"], "invalid choice: 'c'"),
])
def test_refusals_in_one_line(cli_env, args, message, tmp_path):
    proc = run([*args, *(["--out", str(tmp_path)] if args[0] == "build" else [])], cli_env)
    assert proc.returncode == 2 and message in proc.stderr
    assert not any(tmp_path.iterdir())
