"""The documentation: it builds in strict mode with no warnings, and every Python snippet in it
runs (the snippets of one page run in order in one interpreter, as a reader would run them)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def _pages_with_code():
    out = []
    for p in sorted(DOCS.rglob("*.md")):
        blocks = FENCE.findall(p.read_text())
        if blocks:
            out.append(pytest.param(p, blocks, id=str(p.relative_to(DOCS))))
    return out


def _env():
    env = dict(os.environ, MPLBACKEND="Agg", NO_MKDOCS_2_WARNING="1")
    src = str(ROOT / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_docs_have_snippets():
    pages = _pages_with_code()
    assert len(pages) >= 10
    concepts = {p.values[0].name for p in pages if p.values[0].parent.name == "concepts"}
    assert concepts == {p.name for p in (DOCS / "concepts").glob("*.md")}, (
        "a concept page lacks code"
    )


@pytest.mark.slow
@pytest.mark.parametrize(("page", "blocks"), _pages_with_code())
def test_snippets_run(tmp_path, page, blocks):
    script = tmp_path / "snippets.py"
    script.write_text("\n\n".join(blocks))
    r = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, f"{page.name}:\n{r.stdout[-2000:]}\n{r.stderr[-4000:]}"


@pytest.mark.slow
def test_docs_build_strict(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    site = tmp_path / "site"
    r = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    log = r.stdout + r.stderr
    assert r.returncode == 0, log[-6000:]
    assert "WARNING" not in log, log[-6000:]
    pages = ("grasp-file", "sweep-file", "cli")
    for page in (f"reference/{p}/index.html" for p in pages):
        assert (site / page).is_file(), page
    ref = (site / "reference/grasp-file/index.html").read_text()
    from synergrasp.io.grasp_file import GraspFile

    for name, info in GraspFile.model_fields.items():  # every top-level field is documented
        assert f"<code>{name}</code>" in ref, name
        if info.description:
            assert info.description.split(" (")[0][:30] in ref, name
    cli = (site / "reference/cli/index.html").read_text()
    from synergrasp.cli.app import COMMANDS

    for cmd in COMMANDS:
        assert f"synergrasp {cmd}" in cli, cmd
