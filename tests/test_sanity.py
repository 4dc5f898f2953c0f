"""Sanity checks (issue 10): each triggered by a grasp or sweep file with one likely mistake,
each silent on every shipped example (no warning at all while loading and analysing)."""

from __future__ import annotations

import dataclasses
import json
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import synergrasp
from synergrasp import (
    ContactGeometryWarning,
    GraspFileError,
    PlausibilityWarning,
    SynergraspWarning,
    UnitsWarning,
    force_closure,
    load_grasp,
    optimize_forces,
)
from synergrasp.cli.app import main
from synergrasp.io.sweep_file import load_sweep
from synergrasp.model import sanity
from synergrasp.model.kinematics import limb_segment

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "examples" / "grasps").glob("*.toml")) + sorted(
    (ROOT / "src" / "synergrasp" / "data" / "grasps").glob("*.toml")
)
SPHERE = ROOT / "examples" / "grasps" / "precision_sphere.toml"
CUSTOM = ROOT / "examples" / "grasps" / "custom_three_finger.toml"


def _doc(path: Path) -> dict:
    return tomllib.loads(path.read_text("utf-8"))


def _write(tmp_path: Path, doc: dict, name: str = "g.toml") -> Path:
    p = tmp_path / name
    p.write_text(tomli_w.dumps(doc), "utf-8")
    return p


def _caught(fn) -> list[warnings.WarningMessage]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fn()
    return list(caught)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_silent_on_every_shipped_example(path):
    def analyse():
        g = load_grasp(path)
        g.internal_forces(first=3)
        assert force_closure(g, first=3).status is not None
        assert optimize_forces(g, first=3).status is not None

    assert [str(w.message) for w in _caught(analyse)] == []


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_cli_json_has_empty_warnings_on_shipped_examples(path, capsys):
    assert main(["analyze", "--json", str(path)]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["warnings"] == []
    assert out.err == ""


def _one(caught, category) -> str:
    ours = [w for w in caught if issubclass(w.category, SynergraspWarning)]
    assert [w.category for w in ours] == [category], [str(w.message) for w in ours]
    return str(ours[0].message)


def test_centre_in_mm(tmp_path):
    doc = _doc(SPHERE)
    doc["object"]["centre"] = [1000 * v for v in doc["object"]["centre"]]
    p = _write(tmp_path, doc)
    msg = _one(_caught(lambda: load_grasp(p)), UnitsWarning)
    assert msg.startswith("g.toml: object centre: [-26.486, 79.993, -58.113] is 102.4 m from the ")
    assert "looks like mm; give metres (divide by 1000)" in msg
    assert "--ignore-warning UnitsWarning" in msg


def test_posture_in_degrees(tmp_path):
    doc = _doc(CUSTOM)
    doc["posture"]["values"] = [float(np.degrees(v)) for v in doc["posture"]["values"]]
    p = _write(tmp_path, doc)
    msg = _one(_caught(lambda: load_grasp(p)), UnitsWarning)
    assert (
        "posture: B1 = 68.75, C1 = 57.3, B2 = 68.75, C2 = 57.3 and 2 more rad is beyond 2 pi" in msg
    )
    assert "looks like degrees" in msg


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("k_stru", 1.0, "k_stru: 1 N/m is outside the plausible range 10..1e+07 N/m: is it N/mm?"),
        ("k_ss", 100.0, "k_ss: 100 N·m/rad is outside the plausible range 0.0001..50 N·m/rad"),
    ],
)
def test_stiffness_in_wrong_units(tmp_path, field, value, words):
    doc = _doc(SPHERE)
    doc["stiffness"][field] = value
    p = _write(tmp_path, doc)
    assert words in _one(_caught(lambda: load_grasp(p)), UnitsWarning)


def test_joint_compliance_in_wrong_units(tmp_path):
    doc = _doc(SPHERE)
    doc["stiffness"]["C_q"] = [[1e-3 if i == j else 0.0 for j in range(15)] for i in range(15)]
    p = _write(tmp_path, doc)
    msg = _one(_caught(lambda: load_grasp(p)), UnitsWarning)
    assert "1 / diag(C_q): 1000 N·m/rad is outside the plausible range" in msg


def test_mu_above_5(tmp_path):
    doc = _doc(SPHERE)
    doc["forces"]["mu"] = 80.0
    p = _write(tmp_path, doc)
    msg = _one(_caught(lambda: load_grasp(p)), PlausibilityWarning)
    assert msg.startswith("g.toml: mu: 80 is above 5")


def _tip_contact(path=SPHERE, finger="index", link=4):
    """An explicit contact at the far end of a limb, normal towards the object centre."""
    g = load_grasp(path)
    _, b = limb_segment(g.hand.finger(finger), g.hand.finger_frames(g.posture)[finger], link)
    n = g.p_PE - b
    return g, b, n / np.linalg.norm(n)


def test_contact_far_from_its_link_is_an_error(tmp_path):
    _, b, n = _tip_contact()
    doc = _doc(SPHERE)
    far = (b + np.array([0.0, 0.0, -0.3])).tolist()
    doc["contacts"][1] = {"finger": "index", "link": 4, "point": far, "normal": n.tolist()}
    p = _write(tmp_path, doc)
    with pytest.raises(GraspFileError) as err:
        load_grasp(p)
    msg = str(err.value)
    assert msg.startswith("g.toml: contact on 'index' link 4: the point [")
    assert "m is 0.3 m from the limb (segment [" in msg
    assert f"nearest limb point {np.round(b, 6).tolist()} m), farther than 0.025 m" in msg
    # on the limb, within the tolerance: accepted, no warning
    doc["contacts"][1]["point"] = (b + 0.01 * n).tolist()
    p = _write(tmp_path, doc)
    assert _caught(lambda: load_grasp(p)) == []


def test_contact_far_from_palm_but_on_its_link():
    """A hand placed 0.6 m from its palm frame: the contact lies on its link, but the point is
    farther than 0.5 m from the palm (the units warning, no error)."""
    g, b, n = _tip_contact()
    T = np.eye(4)
    T[:3, 3] = [0.6, 0.0, 0.0]
    fingers = tuple(dataclasses.replace(f, base=T @ f.base) for f in g.hand.fingers)
    hand = dataclasses.replace(g.hand, fingers=fingers)
    spec = synergrasp.ContactSpec("index", 4, "hard_finger", b + T[:3, 3], normal=n)
    caught = _caught(
        lambda: dataclasses.replace(g, hand=hand, p_PE=g.p_PE + T[:3, 3], contacts=(spec,))
    )
    msgs = [str(w.message) for w in caught]
    assert [w.category for w in caught] == [UnitsWarning, UnitsWarning], msgs
    assert msgs[0].startswith("object centre: ")
    assert msgs[1].startswith("contact on 'index' link 4 point: ")


def test_normal_pointing_away_from_the_centre(tmp_path):
    _, b, n = _tip_contact()
    doc = _doc(SPHERE)
    doc["contacts"][1] = {
        "finger": "index",
        "link": 4,
        "point": b.tolist(),
        "normal": (-n).tolist(),
    }
    p = _write(tmp_path, doc)
    msg = _one(_caught(lambda: load_grasp(p)), ContactGeometryWarning)
    assert "contact on 'index' link 4: the normal [" in msg
    assert "points away from the object centre (180 deg from the direction to it)" in msg
    # the same normal as a frame (third column) gives the same warning
    R = synergrasp.contact_frame(-n)
    doc["contacts"][1] = {"finger": "index", "link": 4, "point": b.tolist(), "frame": R.tolist()}
    p = _write(tmp_path, doc)
    assert "points away" in _one(_caught(lambda: load_grasp(p)), ContactGeometryWarning)


def test_sweep_axes_are_checked(tmp_path):
    (tmp_path / "grasp.toml").write_text(SPHERE.read_text("utf-8"), "utf-8")
    sweep = {
        "grasp": "grasp.toml",
        "subsets": {"mode": "first", "k": [1]},
        "axes": {"mu": [0.5, 80.0], "k_stru": [1.0], "offsets": [[0.0, 0.0, 0.0], [1.0, 0, 0]]},
    }
    p = _write(tmp_path, sweep, "sweep.toml")
    caught = _caught(lambda: load_sweep(p))
    msgs = [str(w.message) for w in caught]
    assert [w.category for w in caught] == [PlausibilityWarning, UnitsWarning, UnitsWarning], msgs
    assert msgs[0].startswith("sweep.toml: axes.mu: 80 is above 5")
    assert msgs[1].startswith("sweep.toml: axes.k_stru: 1 N/m is outside the plausible range")
    far = load_grasp(tmp_path / "grasp.toml").p_PE + [1.0, 0.0, 0.0]
    assert msgs[2].startswith(
        "sweep.toml: object centre + axes.offsets: 1 of 2 points are farther than 0.5 m from the "
        f"palm origin (the farthest, number 1, {np.round(far, 6).tolist()}, is "
        f"{np.linalg.norm(far):.4g} m): it looks like mm; give metres (divide by 1000)"
    )


def test_an_offset_grid_in_mm_warns_once(tmp_path):
    (tmp_path / "grasp.toml").write_text(SPHERE.read_text("utf-8"), "utf-8")
    sweep = {
        "grasp": "grasp.toml",
        "subsets": {"mode": "first", "k": [1]},
        "axes": {"offsets": {"x": [-10.0, 10.0, 21], "z": [-10.0, 10.0, 21]}},
    }
    caught = _caught(lambda: load_sweep(_write(tmp_path, sweep, "sweep.toml")))
    assert [w.category for w in caught] == [UnitsWarning]
    msg = str(caught[0].message)
    # offsets typed in mm (+-10 "m" in steps of 1 "m"): every point but the centre's own is
    # farther than 0.5 m, and one warning counts them
    c = load_grasp(tmp_path / "grasp.toml").p_PE
    g = np.stack(np.meshgrid(np.linspace(-10, 10, 21), np.linspace(-10, 10, 21), indexing="ij"))
    P = np.column_stack([g[0].ravel() + c[0], np.full(441, c[1]), g[1].ravel() + c[2]])
    n_far = int((np.linalg.norm(P, axis=1) > 0.5).sum())
    assert n_far == 440
    assert msg.startswith(
        f"sweep.toml: object centre + axes.offsets: {n_far} of 441 points are farther than 0.5 m"
    ), msg


def test_cli_shows_each_warning_once_on_stderr_and_in_json(tmp_path, capsys):
    doc = _doc(SPHERE)
    doc["object"]["centre"] = [1000 * v for v in doc["object"]["centre"]]
    doc["forces"]["mu"] = 80.0
    p = _write(tmp_path, doc)
    for cmd in ("analyze", "closure", "optimize"):
        assert main([cmd, "--json", str(p)]) == 0
        out = capsys.readouterr()
        got = json.loads(out.out)["warnings"]
        assert [w["category"] for w in got] == ["UnitsWarning", "PlausibilityWarning"]
        lines = out.err.splitlines()
        assert len(lines) == 2, out.err
        assert lines[0] == f"synergrasp: warning: {got[0]['message']} [UnitsWarning]"
        assert lines[1] == f"synergrasp: warning: {got[1]['message']} [PlausibilityWarning]"
        assert "Traceback" not in out.err
    # --mu on the command line is checked too (the grasp is rebuilt with it)
    assert main(["closure", "--json", "--mu", "50", str(SPHERE)]) == 0
    out = capsys.readouterr()
    assert [w["category"] for w in json.loads(out.out)["warnings"]] == ["PlausibilityWarning"]
    assert out.err.startswith("synergrasp: warning: mu: 50 is above 5")


def test_cli_ignore_warning(tmp_path, capsys):
    doc = _doc(SPHERE)
    doc["object"]["centre"] = [1000 * v for v in doc["object"]["centre"]]
    doc["forces"]["mu"] = 80.0
    p = _write(tmp_path, doc)
    assert main(["--ignore-warning", "UnitsWarning", "analyze", "--json", str(p)]) == 0
    out = capsys.readouterr()
    assert [w["category"] for w in json.loads(out.out)["warnings"]] == ["PlausibilityWarning"]
    assert len(out.err.splitlines()) == 1
    argv = ["--ignore-warning", "SynergraspWarning", "analyze", "--json", str(p)]
    assert main(argv) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["warnings"] == [] and out.err == ""
    assert main(["--ignore-warning", "Nope", "analyze", str(p)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "invalid choice: 'Nope'" in err[0]


def test_warnings_come_before_an_error_line(tmp_path, capsys):
    _, b, n = _tip_contact()
    doc = _doc(SPHERE)
    doc["forces"]["mu"] = 80.0
    doc["contacts"][1] = {
        "finger": "index",
        "link": 4,
        "point": (b + 1.0).tolist(),
        "normal": n.tolist(),
    }
    p = _write(tmp_path, doc)
    assert main(["analyze", str(p)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3, err  # mu, the contact point's reach, then the error
    assert err[0].startswith("synergrasp: warning: ") and err[1].startswith("synergrasp: warning: ")
    assert err[2].startswith("synergrasp: error: g.toml: contact on 'index' link 4: the point")


def test_thresholds_are_the_documented_ones():
    assert sanity.PALM_REACH == 0.5 and sanity.MU_MAX == 5.0
    assert sanity.ANGLE_LIMIT == pytest.approx(2 * np.pi)
    assert (
        sanity.K_STRU_RANGE[0] < synergrasp.model.stiffness.K_STRU_NOMINAL < sanity.K_STRU_RANGE[1]
    )
    assert sanity.K_SS_RANGE[0] < synergrasp.model.stiffness.K_SS_NOMINAL < sanity.K_SS_RANGE[1]


def test_torque_limit_in_n_mm_is_a_units_warning():
    """tau_max = 700 (N·mm typed as N·m) warns; a finger-sized 0.7 N·m and inf do not."""
    g = load_grasp(SPHERE)
    assert _caught(lambda: dataclasses.replace(g, tau_max=np.full(g.hand.n, 0.7))) == []
    assert _caught(lambda: dataclasses.replace(g, tau_max=np.full(g.hand.n, np.inf))) == []
    caught = _caught(lambda: dataclasses.replace(g, tau_max=np.full(g.hand.n, 700.0)))
    assert [w.category for w in caught] == [UnitsWarning]
    assert str(caught[0].message).startswith(
        "tau_max: 700 N·m at coordinate 0 is above 100 N·m, far beyond a finger joint: it looks "
        "like N·mm; give N·m (divide by 1000)"
    )


def test_object_sized_in_mm_is_a_units_warning():
    """A 35 mm ball typed as radius 35 (or a mesh read in mm) warns; radius 0.035 does not."""
    from synergrasp.objects import sphere

    assert _caught(lambda: sphere(0.035, [0.0, 0.07, -0.06])) == []
    caught = _caught(lambda: sphere(35.0, [0.0, 0.07, -0.06]))
    assert [w.category for w in caught] == [UnitsWarning]
    assert str(caught[0].message).startswith(
        "object 'sphere': its largest extent is 70 m, more than 0.5 m: it looks like mm; give "
        "metres (for a mesh file in mm set mesh_scale = 0.001)"
    )
