"""What a plain ``pip install synergrasp`` gives: the numerical core and its CLI commands work
without the optional extras and without plotting; the commands that need an extra say which."""

from __future__ import annotations

import pkgutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import synergrasp

ROOT = Path(__file__).resolve().parents[1]
SPHERE = ROOT / "examples" / "grasps" / "precision_sphere.toml"
QUICK_SWEEP = ROOT / "examples" / "sweep_quick.toml"
CORE_COMMANDS = (
    ["analyze", str(SPHERE)],
    ["closure", str(SPHERE), "--synergies", "2"],
    ["optimize", str(SPHERE), "--cost", "f2"],
    ["optimize", str(SPHERE), "--cost", "barrier", "--f-max", "30"],
)


def _import_names(requirement: str) -> list[str]:
    """Top-level import names of a pyproject requirement like ``dask[distributed]>=2024.1``."""
    name = requirement.split(">")[0].split("=")[0].split("<")[0].strip()
    base, _, extras = name.partition("[")
    return [base.replace("-", "_"), *(e for e in extras.rstrip("]").split(",") if e)]


def _extras_only_packages() -> list[str]:
    """Import names in the 'report' and 'sweep' extras that are not core dependencies."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = {n for r in project["dependencies"] for n in _import_names(r)}
    extra = project["optional-dependencies"]
    names = {n for key in ("report", "sweep") for r in extra[key] for n in _import_names(r)}
    return sorted(names - core)


def _run_without(blocked: list[str], code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter in which ``blocked`` cannot be imported."""
    prelude = f"import sys\nfor m in {blocked!r}:\n    sys.modules[m] = None\n"
    return subprocess.run(
        [sys.executable, "-c", prelude + code], capture_output=True, text=True, timeout=300
    )


def test_extras_only_packages_are_the_optional_ones():
    assert _extras_only_packages() == [
        "dask",
        "distributed",
        "matplotlib",
        "pandas",
        "plotly",
        "pyarrow",
        "tomli_w",
    ]


@pytest.mark.slow
def test_core_commands_work_without_the_extras():
    """analyze/closure/optimize (and every core module) with none of the extras installed."""
    skip = (
        "synergrasp.view",
        "synergrasp.paper.report",
        "synergrasp.paper.studies",
        "synergrasp.sweep",
        "synergrasp.forces.batch",
        "synergrasp.paper.layouts",
        "synergrasp.cli",
    )
    modules = [
        m.name
        for m in pkgutil.walk_packages(synergrasp.__path__, "synergrasp.")
        if not m.name.startswith(skip) and m.name != "synergrasp.__main__"
    ]
    code = (
        "import importlib\n"
        f"for m in {modules!r}:\n    importlib.import_module(m)\n"
        "from synergrasp.cli.app import main\n"
        f"for argv in {list(CORE_COMMANDS)!r}:\n"
        "    assert main(argv) == 0, argv\n"
    )
    r = _run_without(_extras_only_packages(), code)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "worst cone residual" in r.stdout and r.stderr == ""


@pytest.mark.slow
@pytest.mark.parametrize(
    ("argv", "blocked", "extra"),
    [
        (["sweep", str(QUICK_SWEEP), "--out", "OUT"], ["pyarrow"], "sweep"),
        (["sweep", str(QUICK_SWEEP), "--out", "OUT", "--workers", "2"], ["distributed"], "sweep"),
        (["view", str(SPHERE), "--out", "OUT/g.html"], ["plotly"], "report"),
        (
            ["view", str(SPHERE), "--out", "OUT/g.html", "--png", "OUT/g.png"],
            ["matplotlib"],
            "report",
        ),
        (["reproduce", "--quick", "--out", "OUT"], ["pandas", "matplotlib"], "report"),
    ],
)
def test_a_missing_extra_is_a_one_line_error_naming_it(tmp_path, argv, blocked, extra):
    argv = [a.replace("OUT", str(tmp_path)) for a in argv]
    code = f"from synergrasp.cli.app import main\nsys.exit(main({argv!r}))\n"
    r = _run_without(blocked, code)
    assert r.returncode == 2, r.stderr[-3000:]
    assert r.stderr == (
        f"synergrasp: error: {argv[0]}: expected the optional packages {', '.join(blocked)} "
        f"(the '{extra}' extra), got them not installed; install them with: "
        f"pip install 'synergrasp[{extra}]'\n"
    )
    assert list(tmp_path.iterdir()) == []  # failed before doing any work


@pytest.mark.slow
def test_plotting_stays_out_of_the_core(tmp_path):
    """Every module outside view/ and report/ imported, the core commands and a sweep run: no
    matplotlib or plotly in the interpreter afterwards."""
    modules = [
        m.name
        for m in pkgutil.walk_packages(synergrasp.__path__, "synergrasp.")
        if not m.name.startswith(("synergrasp.view.", "synergrasp.paper.report"))
        and m.name != "synergrasp.__main__"
    ]
    code = (
        "import contextlib, importlib, io, sys\n"
        f"for m in {modules!r}:\n    importlib.import_module(m)\n"
        "from synergrasp.cli.app import main\n"
        f"argvs = {[*CORE_COMMANDS, ['sweep', str(QUICK_SWEEP), '--out', str(tmp_path)]]!r}\n"
        "for argv in argvs:\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        assert main(argv) == 0, argv\n"
        "bad = [m for m in ('matplotlib', 'plotly') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert any(tmp_path.iterdir())  # the sweep ran
