"""The project's tooling: pyright is clean on src/, the version is written in one place, the
pytest markers select the fast subset, the pre-commit configuration is valid."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import synergrasp
from synergrasp._version import __version__

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "synergrasp"
IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")


def _pyright(*args: str, timeout: float) -> subprocess.CompletedProcess:
    """``python -m pyright`` of this interpreter (the pip wrapper fetches the pyright npm
    package on first use; ``.ci/run`` warms it before the tests)."""
    return subprocess.run(
        [sys.executable, "-m", "pyright", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _skip_or_fail(reason: str):
    if IN_CI:
        pytest.fail(f"pyright must run in CI: {reason}")
    pytest.skip(reason)


@pytest.mark.slow
def test_pyright_is_clean_on_src():
    """pyright in basic mode ([tool.pyright] in pyproject.toml) reports no error on src/.

    pyright reads the packages from ``.venv`` (``venv`` in [tool.pyright]), the environment
    ``dev.sh`` and ``.ci/run`` create; an import it cannot resolve means it checked less."""
    try:
        version = _pyright("--version", timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        _skip_or_fail(f"pyright could not start ({exc})")
    if version.returncode != 0 or not version.stdout.startswith("pyright "):
        _skip_or_fail(
            "pyright is not installed or could not fetch its npm package: "
            f"{(version.stdout + version.stderr).strip()[-500:]}; pip install -e '.[test]'"
        )
    r = _pyright("--outputjson", "src", timeout=1800)
    try:
        report = json.loads(r.stdout)
    except json.JSONDecodeError:
        pytest.fail(
            f"pyright did not report (exit {r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
        )
    errors = [d for d in report["generalDiagnostics"] if d["severity"] == "error"]
    lines = [
        f"{Path(d['file']).relative_to(ROOT)}:{d['range']['start']['line'] + 1}: "
        f"{d['message'].splitlines()[0]} ({d.get('rule', '')})"
        for d in errors
    ]
    assert report["summary"]["filesAnalyzed"] >= 60, report["summary"]
    # an import pyright cannot resolve is only a warning, but everything from it goes unchecked
    unresolved = [
        d["message"]
        for d in report["generalDiagnostics"]
        if d.get("rule") == "reportMissingImports"
    ]
    if unresolved:
        _skip_or_fail(
            f"pyright cannot resolve {unresolved[:3]}: it reads the packages of .venv "
            "([tool.pyright] venv); install there with bash dev.sh test"
        )
    assert errors == [], f"{len(errors)} pyright errors:\n" + "\n".join(lines[:60])


def test_the_version_is_written_once():
    """pyproject.toml reads the version from synergrasp._version (dynamic), the package exports
    it, and no other file under src/ spells it out."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"]
    assert "version" in project["project"]["dynamic"]
    attr = project["tool"]["setuptools"]["dynamic"]["version"]["attr"]
    assert attr == "synergrasp._version.__version__"
    assert synergrasp.__version__ == __version__
    assert re.fullmatch(r"\d+\.\d+\.\d+(?:[.-]?\w+)?", __version__), __version__
    literal = re.compile(rf"(?<![\d.]){re.escape(__version__)}(?!\.?\d)")
    others = [
        str(p.relative_to(ROOT))
        for p in sorted(SRC.rglob("*"))
        if p.is_file()
        and p.suffix in (".py", ".toml", ".json", ".md", ".txt", ".cfg")
        and p.name != "_version.py"
        and literal.search(p.read_text("utf-8", errors="replace"))
    ]
    assert others == [], f"the version {__version__} is also written in {others}"


def test_cli_prints_the_version(capsys):
    from synergrasp.cli.app import main

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"synergrasp {__version__}\n"


def test_the_markers_are_registered():
    ini = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    names = sorted(m.split(":")[0] for m in ini["markers"])
    assert names == ["browser", "slow"]


@pytest.mark.slow
def test_the_fast_subset_leaves_out_the_slow_and_browser_tests():
    """``-m "not slow and not browser"`` (``bash dev.sh quick``) collects most tests but none of
    the browser tests and none of reproduce's (which run the reduced reproduce job)."""

    def collect(*args):
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "pytest",
                "--collect-only",
                "-q",
                "-p",
                "no:cacheprovider",
                *args,
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
        return [line for line in r.stdout.splitlines() if "::" in line]

    everything = collect()
    quick = collect("-m", "not slow and not browser")
    assert 0.5 * len(everything) < len(quick) < len(everything)
    assert not [
        t for t in quick if t.startswith(("tests/test_browser.py", "tests/test_reproduce.py"))
    ]
    assert "tests/test_tooling.py::test_pyright_is_clean_on_src" not in quick
    browser = collect("-m", "browser")
    assert browser and all(t.startswith("tests/test_browser.py") for t in browser)


def test_pre_commit_config_is_valid_and_local():
    """The hooks run ruff, ruff format and the import contract from the installed tools (local
    hooks: pre-commit needs no network)."""
    text = (ROOT / ".pre-commit-config.yaml").read_text()
    yaml = pytest.importorskip("yaml")
    config = yaml.safe_load(text)
    assert [r["repo"] for r in config["repos"]] == ["local"]
    hooks = {h["id"]: h for h in config["repos"][0]["hooks"]}
    assert {h: hooks[h]["entry"].split()[:2] for h in hooks} == {
        "ruff": ["ruff", "check"],
        "ruff-format": ["ruff", "format"],
        "import-linter": ["lint-imports"],
    }
    assert all(h["language"] == "system" for h in hooks.values())
    exe = shutil.which("pre-commit") or str(Path(sys.executable).with_name("pre-commit"))
    if not Path(exe).exists():
        pytest.skip("pre-commit is not installed (pip install -e '.[test]')")
    r = subprocess.run(
        [exe, "validate-config", ".pre-commit-config.yaml"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stdout + r.stderr
