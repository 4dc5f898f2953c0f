"""Grasp files with object shapes and [contact_search]: built grasps, the found contacts, errors."""

from __future__ import annotations

import copy
import re

import numpy as np
import pytest

pytest.importorskip("coal")
pytest.importorskip("trimesh")

from synergrasp import force_closure, optimize_forces
from synergrasp.errors import GraspFileError
from synergrasp.io.grasp_file import build_grasp_setup, load_grasp_setup, parse_grasp_file
from synergrasp.objects import TOLERANCE

from ._object_docs import GRASPS, geometry_doc, object_docs

G0 = 9.80665


def _build(doc):
    return build_grasp_setup(parse_grasp_file(doc, "t.toml"), GRASPS, "t.toml")


@pytest.fixture(scope="module")
def ball():
    return load_grasp_setup(GRASPS / "close_sphere.toml")


def test_example_ball_closes_with_fingertips_and_is_force_closure(ball):
    g, obj, found = ball.grasp, ball.object, ball.search.result
    tips = [c for c in g.resolved_contacts if c.link == g.hand.finger(c.finger).n_joints]
    assert len(tips) >= 3 and found.contacts.max_penetration <= TOLERANCE
    for c in g.resolved_contacts:
        np.testing.assert_allclose(np.linalg.norm(c.p_PC - obj.centre), 0.035, atol=1e-9)
        np.testing.assert_allclose(c.normal, (obj.centre - c.p_PC) / 0.035, atol=1e-7)
    np.testing.assert_allclose(g.p_PE, [-0.010, 0.075, -0.060])
    np.testing.assert_allclose(g.w_E, [0, 0, 0.1 * G0, 0, 0, 0])  # holds the ball's weight
    fc = force_closure(g)
    fo = optimize_forces(g, "f2")
    assert fc.is_force_closure and fc.rank_G == 6 and fc.e_s == 9
    np.testing.assert_allclose(g.G @ fo.f, g.w_E, atol=1e-6)
    assert fo.value == pytest.approx(np.linalg.norm(fo.f), rel=1e-9)  # Psi_f2 = ||f||_2


def test_geometry_mode_at_the_closed_posture_finds_the_same_contacts(ball):
    again = _build(geometry_doc(ball.grasp.posture))
    a, b = ball.grasp.resolved_contacts, again.grasp.resolved_contacts
    assert [(c.finger, c.link) for c in a] == [(c.finger, c.link) for c in b]
    for ca, cb in zip(a, b, strict=True):
        np.testing.assert_allclose(ca.p_PC, cb.p_PC, atol=1e-12)


@pytest.mark.parametrize("name", ["closed", "boxed", "cylinder", "meshed"])
def test_object_documents_build_force_closure_grasps(name):
    s = _build(object_docs()[name])
    res = s.search.result
    assert len(res.contacts.contacts) >= 3 and res.contacts.max_penetration <= TOLERANCE
    assert force_closure(s.grasp).is_force_closure
    if name == "cylinder":  # normals perpendicular to the cylinder's axis (x of P)
        assert all(abs(c.normal[0]) < 1e-8 for c in s.grasp.resolved_contacts)
    if name == "meshed":  # E is the mesh's volume centroid: the ellipsoid's centre
        np.testing.assert_allclose(s.grasp.p_PE, [-0.010, 0.075, -0.060], atol=1e-9)


def test_penetration_and_missed_objects_are_errors(ball):
    doc = geometry_doc(ball.grasp.posture)
    doc["object"]["radius"] = 0.038  # 3 mm larger: every fingertip inside
    with pytest.raises(
        GraspFileError,
        match=r"t\.toml: contact_search: links penetrate the "
        r"object beyond the tolerance of 0\.6 mm: thumb link 4 by [23]\.\d+ mm",
    ):
        _build(doc)
    doc["object"]["radius"] = 0.02
    with pytest.raises(
        GraspFileError,
        match=r"no link touches the object \(nearest: \w+ link "
        r"\d, 1\d\.\d+ mm away\); move the object or use mode = 'close'",
    ):
        _build(doc)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["object"].pop("radius"), r"object: a sphere needs radius"),
        (lambda d: d["object"].update(size=[0.1] * 3), r"object: a sphere takes no size"),
        (lambda d: d["object"].pop("shape"), r"object: expected 'centre' \(or a 'shape'"),
        (
            lambda d: d.update(object={"centre": [0, 0.07, -0.06]}),
            r"\[contact_search\] needs the object's shape: add object.shape",
        ),
        (lambda d: d.update(contacts=[{"finger": "thumb", "link": 4}]), r"not both"),
        (lambda d: d["contact_search"].update(direction=[0.0] * 15), r"exactly one of"),
        (
            lambda d: d["contact_search"].update(mode="geometry"),
            r"mode 'geometry' takes no max_travel, sign, synergy",
        ),
        (lambda d: d["contact_search"].update(synergy=16), r"synergy: expected 1\.\.15, got 16"),
    ],
)
def test_bad_object_and_search_tables(edit, message):
    doc = copy.deepcopy(object_docs()["closed"])
    edit(doc)
    with pytest.raises(GraspFileError, match=message):
        _build(doc)


def test_files_without_a_shape_keep_working():
    doc = {
        "hand": {"builtin": "paradigmatic"},
        "object": {"centre": [0.0, 0.08, -0.05], "mass": 0.2},
        "contacts": [{"finger": "thumb", "link": 4}],
    }
    s = _build(doc)
    assert s.object is None and s.search is None
    np.testing.assert_allclose(s.grasp.w_E, [0, 0, 0.2 * G0, 0, 0, 0])
    doc["object"]["position"] = [0.0, 0.0, 0.0]
    with pytest.raises(GraspFileError, match=r"object: position need a 'shape'"):
        _build(doc)


def test_view_draws_the_object_surface_and_link_shapes_the_contacts_lie_on(ball, tmp_path):
    pytest.importorskip("plotly")
    from synergrasp.objects import CapsuleLinks
    from synergrasp.view import grasp_figure
    from synergrasp.view.scene import grasp_scene

    g, obj = ball.grasp, ball.object
    scene = grasp_scene(g, obj=obj, links=CapsuleLinks(g.hand))
    V, T = scene.surface
    assert len(T) == 1280 and scene.radius is None  # the icosphere, not the decorative sphere
    np.testing.assert_allclose(np.linalg.norm(V - obj.centre, axis=1), 0.035, atol=1e-12)
    LV, _ = scene.link_surface
    for c in scene.contacts:  # on the object's surface, and on a link's capsule (its tessellation)
        assert np.linalg.norm(c.p - obj.centre) == pytest.approx(0.035, abs=1e-9)
        assert np.min(np.linalg.norm(LV - c.p, axis=1)) < 0.004
    names = {tr.name for tr in grasp_figure(g, obj=obj, links=CapsuleLinks(g.hand)).data}
    assert {"object", "link shapes", "contacts"} <= names


def test_cli_view_of_a_searched_grasp(tmp_path, capsys):
    pytest.importorskip("plotly")
    from synergrasp.cli.app import main

    assert (
        main(["view", str(GRASPS / "mesh_ellipsoid.toml"), "--out", str(tmp_path / "v.html")]) == 0
    )
    html = (tmp_path / "v.html").read_text()
    assert '"name":"object"' in html and '"name":"link shapes"' in html


def test_cli_analyze_reports_the_search(capsys):
    import json

    from synergrasp.cli.app import main

    path = str(GRASPS / "close_sphere.toml")
    assert main(["analyze", path]) == 0
    out = capsys.readouterr().out
    assert "contacts from geometry (closing the hand): 5 links touch: " in out
    assert re.search(r"deepest penetration 0\.\d+ mm \(tolerance 0\.5 mm\)", out)
    assert main(["analyze", path, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["contact_search"]
    assert d["mode"] == "close" and d["sign"] in (1, -1) and len(d["posture"]) == 15
    assert sorted(d["touched"]) == sorted(
        f"{f} link 4" for f in ("thumb", "index", "middle", "ring", "little")
    )
    assert all(abs(d["distances"][n]) <= d["tolerance"] for n in d["touched"])
    assert "limit" not in d["stopped_by"] and d["max_penetration"] <= d["tolerance"]
