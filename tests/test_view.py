"""The grasp view: scene geometry against the kinematics, forces against G, the plotly figure's
structure, the self-contained page, the PNG, and that plotting stays out of the core."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pytest

from synergrasp.cli.app import main
from synergrasp.forces.optimize import palm_forces
from synergrasp.io.grasp_file import load_grasp
from synergrasp.model.contacts import ContactType
from synergrasp.model.kinematics import forward_kinematics, joint_axes
from synergrasp.model.random import random_grasp
from synergrasp.view import ForceFrame, grasp_figure, grasp_png, write_html
from synergrasp.view.forces import synergy_counts
from synergrasp.view.plotly_view import FORCE_HEADS, FORCE_SHAFTS
from synergrasp.view.scene import grasp_scene

ROOT = Path(__file__).resolve().parents[1]
SPHERE = ROOT / "examples" / "grasps" / "precision_sphere.toml"
TYPES = [ContactType.HARD_FINGER, ContactType.SOFT_FINGER, ContactType.FRICTIONLESS]


def _grasp(seed=0):
    return random_grasp(np.random.default_rng(seed), n_contacts=3, types=TYPES, n_synergies=4)


def _frames(grasp, seed=1):
    """Arbitrary (not optimal) contact forces per synergy count, for drawing tests."""
    rng = np.random.default_rng(seed)
    out = []
    for s in range(1, 4):
        F, M = palm_forces(grasp.resolved_contacts, rng.normal(size=grasp.c))
        out.append(ForceFrame(s, "test", float(s), F, M, f"s = {s}"))
    return out


def test_fingers_follow_the_kinematics():
    g = _grasp()
    scene = grasp_scene(g)
    q = g.hand.joint_angles(g.posture)
    for fd, f in zip(scene.fingers, g.hand.fingers, strict=True):
        T = forward_kinematics(f, q[g.hand.joint_slice(f.name)])
        np.testing.assert_allclose(fd.points[0], T[0, :3, 3], atol=1e-15)
        np.testing.assert_allclose(fd.points[-1], T[-1, :3, :3] @ f.tip + T[-1, :3, 3], atol=1e-15)
        np.testing.assert_allclose(fd.joints, joint_axes(f, T)[1], atol=1e-15)
        assert len(fd.points) == f.n_joints + 1


def test_cones_open_at_atan_mu_away_from_the_object():
    g = _grasp(3)
    scene = grasp_scene(g, object_radius=0.01)
    V, T = scene.cone_mesh(resolution=12)
    with_friction = [c for c in scene.contacts if c.type is not ContactType.FRICTIONLESS]
    assert V.shape == (13 * len(with_friction), 3) and T.shape == (12 * len(with_friction), 3)
    for k, c in enumerate(with_friction):
        apex, ring = V[13 * k], V[13 * k + 1 : 13 * (k + 1)]
        np.testing.assert_allclose(apex, c.p)
        d = ring - apex
        along = d @ -c.n
        np.testing.assert_allclose(along, scene.length, rtol=1e-12)
        radial = np.linalg.norm(d - np.outer(along, -c.n), axis=1)
        np.testing.assert_allclose(np.arctan2(radial, along), np.arctan(g.mu), rtol=1e-12)


def test_arrows_end_at_contacts_with_one_scale():
    g = _grasp()
    frames = _frames(g)
    scene = grasp_scene(g, frames)
    biggest = max(np.linalg.norm(fr.forces, axis=1).max() for fr in frames)
    for fr in frames:
        tails, heads = scene.arrows(fr)
        np.testing.assert_allclose(heads, [c.p for c in scene.contacts])
        np.testing.assert_allclose(heads - tails, scene.force_scale * fr.forces)
    assert scene.force_scale * biggest == pytest.approx(0.3 * _extent(scene))


def _extent(scene):
    pts = np.vstack([fd.points for fd in scene.fingers] + [scene.centre[None]])
    return float(np.max(np.ptp(pts, axis=0)))


def test_figure_has_the_scene_and_a_synergy_slider():
    g = _grasp()
    frames = _frames(g)
    fig = grasp_figure(g, object_radius=0.01, frames=frames)
    names = [t.name for t in fig.data]
    for want in ("finger links", "joints", "object", "contacts", "normals (into object)"):
        assert want in names
    assert f"friction cones (mu = {g.mu:g})" in names
    assert names[-2:] == [FORCE_SHAFTS, FORCE_HEADS]
    steps = fig.layout.sliders[0].steps
    assert [s.label for s in steps] == ["1", "2", "3"]
    assert [fr.name for fr in fig.frames] == ["1", "2", "3"]
    for fr, src in zip(fig.frames, frames, strict=True):
        _shafts, heads = fr.data
        assert list(fr.traces) == [len(names) - 2, len(names) - 1]
        assert f"|f| = {np.linalg.norm(src.forces[0]):.4g} N" in heads.text[0]
        assert fr.layout.title.text.endswith(src.label)
    # the initial picture is the last frame (all synergies engaged)
    np.testing.assert_allclose(np.array(fig.data[-1].u), np.array(fig.frames[-1].data[1].u), atol=0)
    # no cost, no frames: no forces, no slider
    bare = grasp_figure(g)
    assert FORCE_SHAFTS not in [t.name for t in bare.data] and not bare.layout.sliders
    assert "object" not in [t.name for t in bare.data]  # no radius, no sphere


def test_page_is_self_contained(tmp_path):
    g = load_grasp(SPHERE)
    out = write_html(grasp_figure(g, object_radius=0.012), tmp_path / "g.html")
    html = out.read_text()
    assert len(html) > 1_000_000  # plotly.js is inside
    # no tag loads anything from elsewhere (the browser test also watches the network)
    assert not re.findall(r"<(?:script|link|img)[^>]*(?:src|href)=", html)


def test_png_is_a_picture(tmp_path):
    from matplotlib.image import imread

    g = _grasp()
    p = grasp_png(g, tmp_path / "g.png", object_radius=0.01, frames=_frames(g))
    img = imread(io.BytesIO(p.read_bytes()))
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300
    assert float(img[..., :3].std()) > 0.05  # not blank


def test_synergy_counts():
    g = load_grasp(SPHERE)
    assert synergy_counts(g, None) == list(range(1, 16))
    assert synergy_counts(g, 4) == [1, 2, 3, 4]
    for bad in (0, 16, -1):
        with pytest.raises(ValueError, match=rf"expected a number of synergies 1\.\.15, got {bad}"):
            synergy_counts(g, bad)
    with pytest.raises(ValueError, match=r"expected a whole number 1\.\.15"):
        synergy_counts(g, 2.5)


@pytest.mark.slow
def test_cli_view_writes_page_and_png(tmp_path, capsys):
    html, png = tmp_path / "g.html", tmp_path / "g.png"
    assert main(["view", str(SPHERE), "--out", str(html), "--png", str(png)]) == 0
    assert capsys.readouterr().out == f"wrote {html}\nwrote {png}\n"
    assert html.stat().st_size > 1_000_000 and png.stat().st_size > 10_000


def test_cost_frames_are_the_gfo_optima():
    """grasp_figure(cost=...) draws exactly optimize_forces' palm-frame forces for s = 1..N."""
    from synergrasp.forces.optimize import Cost, optimize_forces
    from synergrasp.view.forces import optimal_force_frames

    g = load_grasp(SPHERE)
    frames = optimal_force_frames(g, "tau2", 3)
    assert [fr.s for fr in frames] == [1, 2, 3]
    for fr in frames:
        ref = optimize_forces(g, Cost.TAU2, first=fr.s)
        np.testing.assert_allclose(fr.forces, ref.f_palm, atol=1e-12)
        assert fr.value == pytest.approx(ref.value, rel=1e-12)
        assert fr.label == f"s = {fr.s}, tau2 = {ref.value:.4g} N·m (optimal)"
    fig = grasp_figure(g, cost="tau2", synergies=3)
    assert [f.name for f in fig.frames] == ["1", "2", "3"]
    heads = fig.frames[0].data[1]
    assert f"|f| = {np.linalg.norm(frames[0].forces[0]):.4g} N" in heads.text[0]


def test_frames_without_a_solution_draw_no_arrows():
    """A grasp that is not force-closure: every frame says why and has no force."""
    import dataclasses

    from synergrasp.view.forces import optimal_force_frames

    g = load_grasp(SPHERE)
    pinch = dataclasses.replace(g, contacts=g.contacts[:2])  # rank G = 5
    frames = optimal_force_frames(pinch, "f2", 2)
    for fr in frames:
        assert fr.forces is None and fr.status == "not_force_closure"
        assert fr.label.startswith(f"s = {fr.s}: not_force_closure (rank G = 5 < 6")
    scene = grasp_scene(pinch, frames)
    assert scene.force_scale == 0.0
    tails, heads = scene.arrows(frames[0])
    np.testing.assert_array_equal(tails, heads)
    fig = grasp_figure(pinch, frames=frames)
    assert "no force (not_force_closure)" in fig.frames[0].data[1].text[0]
