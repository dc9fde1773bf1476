"""The house rules, enforced: the layering contracts of pyproject.toml (import-linter), no
import circle between any two modules (grimp, deferred imports included), no module above
600 lines. docs/architecture.md describes the floors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "fuzzyride"
MAX_LINES = 600


def test_import_contracts_are_kept():
    """``lint-imports`` with the contracts of pyproject.toml: the floors (fmus <- synthesis
    <- cosim <- plots <- tuning | interop | paper <- cli) and the rooms of cli and tuning."""
    code = "from importlinter.cli import lint_imports_command; lint_imports_command()"
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "broken" in done.stdout and " 0 broken" in done.stdout


def test_no_import_circles():
    grimp = pytest.importorskip("grimp")
    graph = grimp.build_graph("fuzzyride")
    circles = []
    for module in sorted(graph.modules):
        for imported in graph.find_modules_directly_imported_by(module):
            if graph.chain_exists(importer=imported, imported=module):
                circles.append((module, imported))
    assert not circles, circles


def test_modules_stay_small():
    big = {str(p.relative_to(ROOT)): n for p in PACKAGE.rglob("*.py")
           if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not big, big
