"""Grasp files: the examples load, errors name the file and the field; the analyze command."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from synergrasp.cli.app import main
from synergrasp.errors import GraspFileError
from synergrasp.io.grasp_file import load_grasp, parse_grasp_file

from .conftest import EXAMPLES, ROOT


def test_custom_dh_hand_example():
    g = load_grasp(EXAMPLES / "custom_three_finger.toml")
    assert g.hand.n == 9 and g.c == 12
    assert g.contact_types[0].value == "soft_finger"
    r = g.internal_forces().ranks()
    assert (r["rank_G"], r["h"]) == (6, 6)
    # symmetric fingers at 120 degrees: the contact points are one rotation apart
    p = np.array([c.p_PC for c in g.resolved_contacts])
    c120, s120 = np.cos(2 * np.pi / 3), np.sin(2 * np.pi / 3)
    Rz = np.array([[c120, -s120, 0], [s120, c120, 0], [0, 0, 1]])
    np.testing.assert_allclose(Rz @ p[0], p[1], atol=1e-5)


def _base():
    return {
        "hand": {"builtin": "paradigmatic"},
        "posture": {"base": "synergy_mean"},
        "object": {"centre": [-0.0265, 0.08, -0.058]},
        "contacts": [{"finger": "thumb", "link": 4}, {"finger": "index", "link": 4}],
    }


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("hand"), "g.toml: hand: required field is missing"),
        (
            lambda d: d["hand"].update(builtin="robotiq"),
            "g.toml: hand.builtin: expected one of 'paradigmatic', got 'robotiq'",
        ),
        (
            lambda d: d["object"].update(centre=[0, 0]),
            "g.toml: object.centre: expected at least 3 items, got 2",
        ),
        (
            lambda d: d["object"].update(centre=[0, "x", 0]),
            r"g.toml: object.centre\[1\]: expected a number, got 'x'",
        ),
        (
            lambda d: d["object"].update(centre=[0, float("nan"), 0]),
            r"g.toml: object.centre: expected finite numbers, got nan at index \[1\]; remove NaN/inf",
        ),
        (lambda d: d.update(forces={"mu": 0}), "g.toml: forces.mu: expected a number > 0.0, got 0"),
        (
            lambda d: d.update(forces={"f_min": 3, "f_max": 1}),
            "g.toml: forces: expected f_min <= f_max, got f_min = 3.0 > f_max = 1.0",
        ),
        (
            lambda d: d["contacts"][1].update(link=0),
            r"g.toml: contacts\[1\].link: expected a number >= 1, got 0",
        ),
        (
            lambda d: d["contacts"][1].update(lnk=2),
            r"g.toml: contacts\[1\].lnk: unknown field; check its spelling",
        ),
        (
            lambda d: d["contacts"][0].update(point=[0, 0, 0]),
            r"g.toml: contacts\[0\]: an explicit contact needs exactly one of 'normal' or 'frame'",
        ),
        (lambda d: d.update(contacts=[]), "g.toml: contacts: expected at least 1 item, got 0"),
    ],
)
def test_schema_errors_name_the_field(edit, message):
    d = _base()
    edit(d)
    with pytest.raises(GraspFileError, match=message):
        parse_grasp_file(d, "g.toml")


def _write(tmp_path, text):
    p = tmp_path / "g.toml"
    p.write_text(text)
    return p


def test_build_errors_name_the_field(tmp_path):
    base = (EXAMPLES / "precision_sphere.toml").read_text()
    cases = [
        (
            base.replace('finger = "middle"', 'finger = "pinky"'),
            r"g.toml: contacts\[2\].finger: unknown finger 'pinky'; expected one of thumb, index, middle, ring, little",
        ),
        (
            base.replace('finger = "middle"\nlink = 4', 'finger = "middle"\nlink = 7'),
            r"g.toml: contacts\[2\].link: expected a link 1..4 of finger 'middle', got 7",
        ),
        (
            base.replace('base = "synergy_mean"', 'base = "synergy_mean"\nadjust = { XX = 0.1 }'),
            r"g.toml: posture.adjust: unknown coordinate 'XX'; expected one of TR, TA",
        ),
        (
            base.replace('base = "synergy_mean"', "values = [0.0, 1.0]"),
            r"g.toml: posture.values: expected 15 angles \(one per coordinate TR, TA",
        ),
        (
            base.replace("centre = [", "centre = [[").replace("-0.058113]", "-0.058113]]"),
            r"g.toml: object.centre\[0\]: expected a number, got \[-0.026486, 0.079993, -0.058113\]",
        ),
        (base + "\n[[contacts\n", r"g.toml: malformed TOML"),
    ]
    for text, message in cases:
        with pytest.raises(GraspFileError, match=message):
            load_grasp(_write(tmp_path, text))


def test_centre_on_limb_in_a_file(tmp_path):
    g = load_grasp(EXAMPLES / "precision_sphere.toml")
    tip = g.hand.finger_frames(g.posture)["thumb"][-1, :3, 3]
    text = (EXAMPLES / "precision_sphere.toml").read_text()
    text = text.replace("centre = [-0.026486, 0.079993, -0.058113]", f"centre = {tip.tolist()}")
    with pytest.raises(
        GraspFileError, match=r"g.toml: contact on 'thumb' link 4: the object centre"
    ):
        load_grasp(_write(tmp_path, text))


def test_synergy_csv(tmp_path):
    # an older numbers-only CSV has no mean posture: accepted with the posture written out
    S = np.linalg.qr(np.random.default_rng(0).normal(size=(15, 15)))[0][:, :5]
    np.savetxt(tmp_path / "S.csv", S, delimiter=",")
    text = (
        (EXAMPLES / "precision_sphere.toml")
        .read_text()
        .replace('builtin = "santello"', 'csv = "S.csv"')
        .replace('base = "synergy_mean"', 'base = "zero"')
    )
    g = load_grasp(_write(tmp_path, text))
    np.testing.assert_allclose(g.S_full, S)
    np.savetxt(tmp_path / "S.csv", S[:14], delimiter=",")
    with pytest.raises(
        GraspFileError,
        match=r"g.toml: synergies: expected a matrix with 15 rows \(one per hand coordinate\), got 14 rows",
    ):
        load_grasp(_write(tmp_path, text))


def test_analyze_json(capsys):
    assert (
        main(["analyze", str(EXAMPLES / "precision_sphere.toml"), "--json", "--synergies", "2"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert {k: out[k] for k in ("c", "n", "s", "rank_G", "h", "e", "e_s", "p", "p_s")} == {
        "c": 9,
        "n": 15,
        "s": 2,
        "rank_G": 6,
        "h": 3,
        "e": 3,
        "e_s": 2,
        "p": 0,
        "p_s": 1,
    }
    assert np.array(out["G"]).shape == (6, 9)
    assert np.array(out["J"]).shape == (9, 15)
    assert np.array(out["K"]).shape == (9, 9)
    assert np.array(out["E_s"]).shape == (9, 2)
    assert np.array(out["P_s"]).shape == (9, 1)
    np.testing.assert_allclose(np.array(out["G"]) @ np.array(out["E_s"]), 0, atol=1e-12)


def test_analyze_text_and_subset(capsys):
    assert main(["analyze", str(EXAMPLES / "precision_sphere.toml"), "--subset", "1,3"]) == 0
    text = capsys.readouterr().out
    assert "2 synergies" in text and "e_s   =   2" in text and "holds" in text


@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["analyze", "missing.toml"], "synergrasp: error: missing.toml: file not found"),
        (
            ["analyze", "EX", "--subset", "1,x"],
            "synergrasp: error: --subset: expected comma-separated synergy numbers like 1,3,4, got '1,x'",
        ),
        (
            ["analyze", "EX", "--synergies", "16"],
            "synergrasp: error: synergies: expected a number of synergies 1..15, got 16",
        ),
        (
            ["analyze", "EX", "--synergies", "2", "--subset", "1"],
            "synergrasp: error: synergrasp analyze: argument --subset: not allowed with argument --synergies",
        ),
        (
            ["frobnicate"],
            "synergrasp: error: synergrasp: argument COMMAND: invalid choice: 'frobnicate'",
        ),
    ],
)
def test_cli_errors_are_one_line_exit_2(args, message):
    args = [str(EXAMPLES / "precision_sphere.toml") if a == "EX" else a for a in args]
    proc = subprocess.run(
        [sys.executable, "-m", "synergrasp", *args], capture_output=True, text=True, cwd=ROOT
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(message), lines[0]
    assert "Traceback" not in proc.stderr
