"""Shared fixtures: the FMUs are built once per test session into a temporary folder;
``sigkill_when`` kills a command-line run at a point of its progress."""

from __future__ import annotations

import os
import subprocess
import time

import pytest

from fuzzyride.fmus.build import build_fmus


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    build_fmus(out)
    return out


@pytest.fixture(scope="session")
def fmus(fmu_dir):
    from fuzzyride.fmus.build import ensure_fmus

    return ensure_fmus(fmu_dir)


@pytest.fixture(scope="session")
def native_fmus(fmu_dir):
    """The native (C) FMUs, built into the session's FMU folder (its native/); skipped
    without a C compiler."""
    from fuzzyride.fmus.binaries import c_compiler
    from fuzzyride.fmus.build import ensure_fmus

    if c_compiler() is None:
        pytest.skip("the native FMUs need a C compiler (cc)")
    return ensure_fmus(fmu_dir, kind="native")


@pytest.fixture()
def cli_env(fmu_dir):
    env = dict(os.environ)
    env["FUZZYRIDE_FMU_DIR"] = str(fmu_dir)
    return env


def _sigkill_when(cmd, env, path, timeout=120.0):
    """Start ``cmd``, SIGKILL it once ``path`` exists (e.g. the first checkpoint: the next
    generation is being evaluated); fails if the run ends or ``timeout`` [s] passes first."""
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + timeout
        while not path.exists():
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline
            time.sleep(0.01)
        proc.kill()
    finally:
        proc.wait(timeout=60)
        proc.stderr.close()


@pytest.fixture()
def sigkill_when():
    """``sigkill_when(cmd, env, path, timeout=120)``: run cmd, SIGKILL it once path exists."""
    return _sigkill_when
