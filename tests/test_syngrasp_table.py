"""docs/coming-from-syngrasp.md: every SynGrasp 2.2 function is listed, and every synergrasp
name given as an equivalent exists and is exercised by a test."""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import synergrasp
from synergrasp.cli.app import COMMANDS

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "coming-from-syngrasp.md"

#: SynGrasp 2.2's functions, by folder (modeling, samplehands, grasp_definition, analysis,
#: grasp_quality, graphics, graspplanner, utils).
SYNGRASP = """
SGactivateSynergies SGblockJoints SGcontactStiffness SGdefineSynergies SGfingertips
SGjointStiffness SGmakeFinger SGmakehand SGmakeObject SGmoveHand SGsynergyStiffness
SGunblockjoints SGwristStiffness
SG3Fingered SGDLRHandII SGhuman24DoF SGmodularHand SGparadigmatic SGunderActuated1
SGaddContact SGaddFtipContact SGaddPalmContact SGcontact SGgraspMatrix SGjacobianMatrix
SGremoveContact SGselectionMatrix
SGVcost SGcheckFriction SGforceManipulability SGgraspAnalysis SGgraspStiffness
SGkinManipulability SGquasistatic SGquasistaticHsolution SGquasistaticMaps SGrbMotions SGslide
SGdistSingularConfiguration SGgraspIsotropyIndex SGmanipEllipsoidVolume SGminSVG SGunifTransf
SGhandFrames SGplotBase SGplotContactForces SGplotContactPoints SGplotHand SGplotLink
SGplotObject SGplotPalm SGplotSyn SGplotframe SGplotjoint
SGcloseHand SGevaluateOffset SGgraspPlanner
SGCFtau SGDHMatrix SGcheckAngle SGcontactDetection SGcube SGcylinder SGdrawCube
SGdrawCylinder SGdrawPen SGdrawSphere SGfaceDetector SGgTildeMatrix SGgenerateCloud SGhMatrix
SGindexReduction SGintSegCube SGintSegCyl SGintSegSph SGisFinger SGisHand SGisMatrix
SGisObject SGisSeg SGisVector SGjoints SGlinkIntersection SGplotCube SGplotCylinder SGplotSeg
SGplotSolid SGplotSphere SGpointInCube SGpointInCylinder SGpointInSphere SGrotx SGroty SGrotz
SGsantelloSynergies SGsegment SGskew SGsphere SGtransl
""".split()
EXTERNAL = {"dataclasses", "numpy", "scipy"}


def _rows():
    out = []
    for line in PAGE.read_text().splitlines():
        if not line.startswith("| ") or line.startswith("| SynGrasp") or line.startswith("|---"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        assert len(cells) == 2, line
        out.append((cells[0], cells[1]))
    return out


def _symbols() -> dict[str, object]:
    table: dict[str, object] = {}
    for info in pkgutil.walk_packages(synergrasp.__path__, "synergrasp."):
        if info.name.endswith("__main__"):
            continue
        mod = importlib.import_module(info.name)
        for k, v in vars(mod).items():
            if not k.startswith("_"):
                table.setdefault(k, v)
    return table


def _has(obj, attr: str) -> bool:
    if dataclasses.is_dataclass(obj) and attr in {f.name for f in dataclasses.fields(obj)}:
        return True
    return hasattr(obj, attr)


def test_every_syngrasp_function_is_listed():
    listed = {n for left, _ in _rows() for n in re.findall(r"`(SG\w+)`", left)}
    missing = sorted(set(SYNGRASP) - listed)
    assert not missing, f"SynGrasp functions missing from the table: {missing}"
    assert len(SYNGRASP) == len(set(SYNGRASP)) == 99


def _equivalents():
    for left, right in _rows():
        if right.startswith("not yet"):
            continue
        for tok in re.findall(r"`([^`]+)`", right):
            yield left, tok


def test_every_equivalent_exists_and_is_tested():
    symbols = _symbols()
    tests = "\n".join(
        p.read_text() for p in (ROOT / "tests").glob("test_*.py") if p.name != Path(__file__).name
    )
    checked, problems = 0, []
    for left, tok in _equivalents():
        if tok.startswith("synergrasp "):
            if tok.split()[1] not in COMMANDS:
                problems.append(f"{left}: no command {tok!r}")
            continue
        m = re.match(r"[A-Za-z_][\w.]*", tok)
        if not m or tok.startswith("[") or "=" in tok.split("(")[0]:
            continue  # grasp-file syntax or an attribute continuation (".q_mean")
        dotted = m.group(0).rstrip(".")
        if "(" not in tok and not (
            "." in dotted and (dotted[0].isupper() or dotted.startswith("synergrasp."))
        ):
            continue  # a field name (`fraction`, `E_s`, `posture.synergies`), not code
        head, *rest = dotted.split(".")
        if head in EXTERNAL:
            continue
        if head == "synergrasp":
            obj = importlib.import_module(".".join([head, *rest[:-1]]))
            obj, rest = getattr(obj, rest[-1], None), []
            name = dotted.split(".")[-1]
        else:
            obj, name = symbols.get(head), head
        for a in rest:
            obj = getattr(obj, a, None) if obj is not None and _has(obj, a) else None
            if obj is None and dataclasses.is_dataclass(symbols.get(head)):
                obj = True  # a dataclass field: exists, no class attribute
        if obj is None:
            problems.append(f"{left}: {dotted!r} does not exist in synergrasp")
        elif not re.search(rf"\b{re.escape(name)}\b", tests):
            problems.append(f"{left}: {name!r} is not exercised by any test")
        checked += 1
    assert not problems, "\n".join(problems)
    assert checked >= 60


def test_the_checker_can_fail(monkeypatch):
    # a made-up equivalent is caught
    rows = [*_rows(), ("`SGfake`", "`no_such_function(x)`")]
    import sys

    monkeypatch.setattr(sys.modules[__name__], "_rows", lambda: rows)
    with pytest.raises(AssertionError, match="no_such_function"):
        test_every_equivalent_exists_and_is_tested()
