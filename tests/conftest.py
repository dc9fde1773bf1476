"""Shared fixtures: the FMUs are built once per test session into a temporary folder."""

from __future__ import annotations

import os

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


@pytest.fixture()
def cli_env(fmu_dir):
    env = dict(os.environ)
    env["FUZZYRIDE_FMU_DIR"] = str(fmu_dir)
    return env
