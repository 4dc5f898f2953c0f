"""The package layout: layers import only downward, modules stay small (issue: layers you can see)."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "synergrasp"

# Layers from the bottom up; a module may import its own layer and the layers below it.
LAYERS = [
    {"errors"},
    {"linalg", "checks", "_data", "_version", "_dask"},
    {"model"},
    {"hands", "forces", "objects"},
    {"io", "metrics"},
    {"view", "sweep", "plan"},
    {"paper"},
    {"cli"},
]
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}
MAX_LINES = 450
# Modules over MAX_LINES that are still to be split by concern; the list may only shrink.
OVERSIZE: set[str] = set()


def _top(module_path: Path) -> str:
    return module_path.relative_to(SRC).parts[0].removesuffix(".py")


def _imported_tops(path: Path) -> set[str]:
    """First-level synergrasp subpackages that ``path`` imports (relative or absolute)."""
    rel = path.relative_to(SRC)
    pkg = list(rel.parts[:-1])
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - (node.level - 1)] if node.level > 1 else pkg
                parts = base + (node.module.split(".") if node.module else [])
                if not parts:  # "from . import x" at the top level
                    parts = [a.name for a in node.names]
                    out.update(parts)
                    continue
                out.add(parts[0])
            elif node.module and node.module.split(".")[0] == "synergrasp":
                parts = node.module.split(".")
                if len(parts) > 1:
                    out.add(parts[1])
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == "synergrasp" and len(parts) > 1:
                    out.add(parts[1])
    return out


def _modules():
    return [p for p in SRC.rglob("*.py") if p.name != "__main__.py" and p != SRC / "__init__.py"]


def test_every_subpackage_has_a_layer():
    tops = {_top(p) for p in _modules()}
    assert tops <= set(RANK), f"subpackages without a layer: {sorted(tops - set(RANK))}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_imports_point_downward(path):
    own = RANK[_top(path)]
    upward = {t for t in _imported_tops(path) if t in RANK and RANK[t] > own}
    assert not upward, f"{path.relative_to(SRC)} imports a higher layer: {sorted(upward)}"


def test_import_checker_catches_an_upward_import(tmp_path, monkeypatch):
    # the check above must be able to fail: a model module importing the CLI is caught
    fake = SRC / "model" / "grasp.py"
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: "from ..cli import main\n")
    assert _imported_tops(fake) == {"cli"}


def test_modules_stay_small():
    big = {
        str(p.relative_to(SRC)): n
        for p in SRC.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > MAX_LINES
    }
    new = set(big) - OVERSIZE
    assert not new, f"modules over {MAX_LINES} lines (split them by concern): {new}"
    stale = OVERSIZE - set(big)
    assert not stale, f"split already, remove from OVERSIZE: {sorted(stale)}"


@pytest.mark.skipif(
    shutil.which("lint-imports") is None
    and not (Path(sys.executable).parent / "lint-imports").exists(),
    reason="import-linter not installed",
)
def test_import_linter_contracts():
    exe = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    root = SRC.parents[1]
    r = subprocess.run([exe, "--no-cache"], cwd=root, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "0 broken" in r.stdout
