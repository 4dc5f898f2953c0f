"""Model files written here, using every construct the loaders read, analysed end to end; and
bad model / grasp files, one clear line each (exit 2).

``tri.urdf``: rpy origins, a fixed joint, a prismatic joint, a mimic with offset, a branching
chain. ``tri.xml`` (MJCF): ``<compiler angle="degree">``, a default class giving joint axes,
``quat`` / ``axisangle`` / ``euler`` origins, a slide joint, a fixed body and a joint equality
with an offset. Both are checked against MuJoCo's kinematics, and each grasp (with a palm
contact) goes through ``analyze``, ``closure``, ``optimize --cost f2`` and ``view``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import synergrasp

mujoco = pytest.importorskip("mujoco")

from synergrasp import load_grasp, load_hand  # noqa: E402
from synergrasp.cli import main  # noqa: E402
from synergrasp.errors import InputError  # noqa: E402

EXAMPLES = Path(__file__).parents[1] / "examples" / "grasps"

FINGER_URDF = """
  <link name="{f}_base"><collision><geometry><box size="0.02 0.02 0.01"/></geometry></collision></link>
  <link name="{f}_prox"><collision><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.008" length="0.05"/></geometry></collision></link>
  <link name="{f}_dist"><collision><origin xyz="0 0 0.015"/><geometry><cylinder radius="0.007" length="0.03"/></geometry></collision></link>
  <joint name="{f}_mount" type="fixed"><parent link="palm"/><child link="{f}_base"/>
    <origin xyz="{x} {y} 0.01" rpy="0 0 {yaw}"/></joint>
  <joint name="{f}_J1" type="revolute"><parent link="{f}_base"/><child link="{f}_prox"/>
    <origin xyz="0 0 0.005" rpy="0.1 -0.3 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="2.5" velocity="1"/></joint>
  <joint name="{f}_J2" type="revolute"><parent link="{f}_prox"/><child link="{f}_dist"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1.5" velocity="1"/>
    <mimic joint="{f}_J1" multiplier="0.8" offset="0.1"/></joint>
"""

URDF = (
    """<robot name="tri">
  <link name="palm"><collision><origin xyz="0 0 0"/><geometry><box size="0.08 0.08 0.02"/></geometry></collision></link>
"""
    + FINGER_URDF.format(f="a", x=0.035, y=0.0, yaw=3.14159265358979)
    + FINGER_URDF.format(f="b", x=-0.035, y=0.02, yaw=0.0)
    + """
  <link name="t_slider"/>
  <link name="t_prox"><collision><origin xyz="0 0 0.02"/><geometry><sphere radius="0.009"/></geometry></collision></link>
  <link name="t_side"><collision><geometry><sphere radius="0.005"/></geometry></collision></link>
  <joint name="t_slide" type="prismatic"><parent link="palm"/><child link="t_slider"/>
    <origin xyz="-0.03 -0.03 0.01" rpy="0.2 0 0.4"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.02" effort="20" velocity="1"/></joint>
  <joint name="t_J1" type="revolute"><parent link="t_slider"/><child link="t_prox"/>
    <origin xyz="0 0 0.01" rpy="0 0.5 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="3" velocity="1"/></joint>
  <joint name="t_J2" type="continuous"><parent link="t_slider"/><child link="t_side"/>
    <origin xyz="0.01 0 0.01"/><axis xyz="0 0.6 0.8"/></joint>
</robot>
"""
)

MJCF = """<mujoco model="tri-mjcf">
  <compiler angle="degree"/>
  <default><joint axis="0 1 0" limited="true" range="-80 80"/><geom contype="1"/></default>
  <worldbody>
    <body name="palm">
      <geom type="box" size="0.04 0.04 0.01"/>
      <body name="a_prox" pos="0.035 0 0.015" quat="0.9659258 0 -0.2588190 0">
        <joint name="a_J1"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.05" size="0.008"/>
        <body name="a_dist" pos="0 0 0.05" axisangle="0 1 0 -15">
          <joint name="a_J2" pos="0 0 0.001"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.03" size="0.007"/>
          <body name="a_pad" pos="0 0 0.03"><geom type="sphere" size="0.006"/></body>
        </body>
      </body>
      <body name="b_prox" pos="-0.035 0 0.015" euler="0 20 0">
        <joint name="b_J1"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.05" size="0.008"/>
        <body name="b_slide" pos="0 0 0.05">
          <joint name="b_S" type="slide" axis="0 0 1" range="-0.01 0.01"/>
          <geom type="cylinder" size="0.006 0.01" pos="0 0 0.01"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality><joint joint1="a_J2" joint2="a_J1" polycoef="0.05 0.7 0 0 0"/></equality>
  <actuator><position joint="a_J1" kp="2"/><position joint="b_J1" kp="3" gear="2"/></actuator>
</mujoco>
"""

GRASP_URDF = """
name = "tri-urdf"
[hand]
file = "tri.urdf"
[posture]
adjust = {{ "a_J1" = 0.6, "b_J1" = 0.6, "t_slide" = 0.01, "t_J1" = 0.3 }}
[object]
centre = [0.0, 0.0, 0.075]
radius = 0.02
[synergies]
builtin = "identity"
[forces]
mu = 0.8
{contacts}
"""

CONTACTS_URDF = """
[[contacts]]
link = "palm"
point = [0.0, 0.0, 0.01]
normal = [0.0, 0.0, 1.0]
[[contacts]]
link = "a_dist"
[[contacts]]
link = "b_dist"
[[contacts]]
link = "t_prox"
"""

GRASP_MJCF = """
name = "tri-mjcf"
[hand]
file = "tri.xml"
[posture]
values = [0.5, 0.4, 0.0]
[object]
centre = [0.0, 0.0, 0.075]
[synergies]
builtin = "identity"
[[contacts]]
link = "palm"
point = [0.0, 0.0, 0.01]
normal = [0.0, 0.0, 1.0]
[[contacts]]
link = "a_pad"
[[contacts]]
link = "b_slide"
[[contacts]]
link = "a_prox"
"""


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("hand_files")
    (d / "tri.urdf").write_text(URDF)
    (d / "tri.xml").write_text(MJCF)
    (d / "tri_urdf.toml").write_text(GRASP_URDF.format(contacts=CONTACTS_URDF))
    (d / "tri_mjcf.toml").write_text(GRASP_MJCF)
    return d


def test_urdf_constructs(files):
    h = load_hand(files / "tri.urdf")
    assert h.tree.root == "palm"
    assert h.finger_names == ("a_base", "b_base", "t_slider")  # the branching thumb is one chain
    assert h.chains["t_slider"] == ("t_slider", "t_prox", "t_side")
    assert h.joint_names == ("a_J1", "a_J2", "b_J1", "b_J2", "t_slide", "t_J1", "t_J2")
    assert h.coordinate_names == ("a_J1", "b_J1", "t_slide", "t_J1", "t_J2")
    x = np.array([0.3, -0.2, 0.01, 0.5, 1.0])
    q = h.joint_angles(x)
    np.testing.assert_allclose(q[[1, 3]], 0.8 * x[:2] + 0.1, rtol=0, atol=1e-15)  # mimic + offset
    assert h.tree.joints[4].type.value == "prismatic"
    np.testing.assert_array_equal(h.effort_limits, [2.5, 2.5, 20.0, 3.0, np.inf])
    assert [g.kind.value for g in h.link_geoms["a_prox"]] == ["cylinder"]
    assert h.link_geoms["a_prox"][0].size.tolist() == [0.008, 0.025]


def test_mjcf_constructs(files):
    h = load_hand(files / "tri.xml")
    assert h.name == "tri-mjcf"
    assert h.coordinate_names == ("a_J1", "b_J1", "b_S")
    (c,) = h.info.couplings
    assert (c.joint, c.of, c.multiplier, c.offset) == ("a_J2", "a_J1", 0.7, 0.05)
    np.testing.assert_allclose(h.tree.joints[0].limits, np.deg2rad([-80, 80]))
    # K = C^T diag(kp gear^2) C: a_J1 2, b_J1 3 * 2^2; b_S has no actuator -> no file stiffness
    assert h.joint_stiffness is None
    assert "1 coordinates without stiffness (b_S)" in h.info.stiffness_source


@pytest.mark.parametrize("name", ["tri.urdf", "tri.xml"])
def test_written_models_match_mujoco(files, name):
    from synergrasp.hands.model_file import compile_model

    model = compile_model(files / name)
    h = load_hand(files / name)
    rng = np.random.default_rng(5)
    data = mujoco.MjData(model)
    lim = np.clip(h.coordinate_limits, -3, 3)
    for _ in range(20):
        x = rng.uniform(lim[:, 0], lim[:, 1])
        for jn, q in zip(h.joint_names, h.joint_angles(x), strict=True):
            data.qpos[model.joint(jn).qposadr[0]] = q
        mujoco.mj_kinematics(model, data)
        for ln, X in h.link_poses(x).items():
            b = model.body(ln).id
            np.testing.assert_allclose(X[:3, 3], data.xpos[b], atol=1e-12)  # root at the origin
            np.testing.assert_allclose(X[:3, :3], data.xmat[b].reshape(3, 3), atol=1e-12)


@pytest.mark.parametrize("grasp", ["tri_urdf.toml", "tri_mjcf.toml"])
def test_end_to_end(files, grasp, capsys, tmp_path):
    path = str(files / grasp)
    g = load_grasp(path)
    assert g.resolved_contacts[0].label == "palm"
    assert not g.J[:3].any()  # a palm contact moves with no joint
    assert main(["analyze", path, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(np.array(out["J"]), g.J, rtol=1e-12, atol=1e-15)
    assert out["rank_G"] == 6
    assert main(["closure", path, "--json"]) == 0
    closure = json.loads(capsys.readouterr().out)
    assert closure["status"] in ("force_closure", "not_force_closure")
    assert main(["optimize", path, "--cost", "f2", "--json"]) == 0
    opt = json.loads(capsys.readouterr().out)
    assert "status" in opt
    assert main(["view", path, "--out", str(tmp_path / "v.html")]) == 0
    assert (tmp_path / "v.html").stat().st_size > 1000


def test_hand_command(files, capsys):
    assert main(["hand", str(files / "tri.urdf")]) == 0
    text = capsys.readouterr().out
    assert "a_J2 = 0.8 · a_J1 + 0.1   from equality" in text
    assert main(["hand", str(files / "tri.xml"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["coordinates"] == ["a_J1", "b_J1", "b_S"]
    assert d["links"][1]["joints"][0]["limits"] == pytest.approx(np.deg2rad([-80, 80]).tolist())


@pytest.mark.parametrize("example", ["shadow_precision.toml", "allegro_power.toml"])
def test_examples_are_force_closure(example, capsys):
    assert main(["closure", str(EXAMPLES / example), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "force_closure"


BAD_MODELS = {
    "missing mesh": (
        URDF.replace('<sphere radius="0.009"/>', '<mesh filename="no_such.stl"/>'),
        "tri.urdf: MuJoCo cannot compile the model: Error opening file 'no_such.stl'",
    ),
    "floating joint": (
        URDF.replace('type="prismatic"', 'type="floating"'),
        "tri.urdf: joint 't_slide': type 'floating' is not supported",
    ),
    "planar joint": (
        URDF.replace('type="prismatic"', 'type="planar"'),
        "tri.urdf: joint 't_slide': type 'planar' is not supported",
    ),
    "mimic cycle": (
        URDF.replace(
            '<axis xyz="1 0 0"/>', '<axis xyz="1 0 0"/><mimic joint="t_J2" multiplier="1"/>'
        ).replace('<axis xyz="0 0.6 0.8"/>', '<axis xyz="0 0.6 0.8"/><mimic joint="t_J1"/>'),
        "tri.urdf: couplings form a cycle (t_J1 -> t_J2 -> t_J1)",
    ),
}


@pytest.mark.parametrize("case", list(BAD_MODELS), ids=list(BAD_MODELS))
def test_bad_model_files_one_line_exit_2(tmp_path, capsys, case):
    text, message = BAD_MODELS[case]
    (tmp_path / "tri.urdf").write_text(text)
    (tmp_path / "g.toml").write_text(GRASP_URDF.format(contacts=CONTACTS_URDF))
    assert main(["analyze", str(tmp_path / "g.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"g.toml: hand.file: {message}" in err
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_hand(tmp_path / "tri.urdf")


def test_bad_mjcf_and_grasp_files(tmp_path, capsys, files):
    nonlinear = MJCF.replace('polycoef="0.05 0.7 0 0 0"', 'polycoef="0 0.7 0.2 0 0"')
    (tmp_path / "tri.xml").write_text(nonlinear)
    (tmp_path / "g.toml").write_text(GRASP_MJCF)
    assert main(["analyze", str(tmp_path / "g.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert (
        "g.toml: hand.file: tri.xml: equality 'equality0': joint 'a_J2' is a polynomial of "
        "degree 2 of 'a_J1' (polycoef [0.0, 0.7, 0.2, 0.0, 0.0]); expected a linear coupling"
    ) in err
    bad = GRASP_URDF.format(contacts=CONTACTS_URDF.replace('"b_dist"', '"b_distal"'))
    (files / "bad_link.toml").write_text(bad)
    assert main(["analyze", str(files / "bad_link.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert (
        "bad_link.toml: contacts[2].link: unknown link 'b_distal' of hand 'tri'; expected one of 'palm'"
        in err
    )


def test_posture_outside_the_limits_is_a_warning(files, capsys):
    text = GRASP_URDF.format(contacts=CONTACTS_URDF).replace('"a_J1" = 0.6', '"a_J1" = 1.7')
    (files / "outside.toml").write_text(text)
    assert main(["analyze", str(files / "outside.toml")]) == 0
    err = capsys.readouterr().err
    assert err == (
        "synergrasp: warning: outside.toml: posture: joint 'a_J1' at 1.7 is outside its limits "
        "[-1.5, 1.5]; give a posture within the model file's joint limits (synergrasp hand FILE "
        "lists them) (to silence: warnings.simplefilter('ignore', synergrasp.PlausibilityWarning) "
        "or synergrasp --ignore-warning PlausibilityWarning) [PlausibilityWarning]\n"
    )
    # the same check in Python: a PlausibilityWarning at Grasp construction
    with pytest.warns(synergrasp.PlausibilityWarning, match="'a_J1' at 1.7 is outside"):
        load_grasp(files / "outside.toml")


def test_view_draws_link_shapes(files):
    from synergrasp.view.scene import grasp_scene

    g = load_grasp(files / "tri_urdf.toml")
    V, T = grasp_scene(g).link_surface
    assert T.max() == len(V) - 1
    X = g.hand.link_poses(g.posture)["t_prox"]
    centre = X[:3, :3] @ [0, 0, 0.02] + X[:3, 3]  # the sphere of radius 9 mm on t_prox
    on_sphere = np.isclose(np.linalg.norm(V - centre, axis=1), 0.009, rtol=0, atol=1e-12)
    assert on_sphere.sum() == 162  # trimesh's icosphere, 2 subdivisions


def test_urdf_package_mesh_read_as_mujoco_compiles_it(tmp_path):
    """A collision mesh named package://NAME/... (the ROS layout), off its own centre: MuJoCo
    re-centres compiled meshes and moves the geom's pose instead, so the vertices placed by
    X_LG must be the file's own vertices in the link frame, as trimesh reads them."""
    trimesh = pytest.importorskip("trimesh")
    pkg = tmp_path / "share" / "my_hand_description"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    box = trimesh.creation.box(extents=[0.01, 0.02, 0.03])
    box.apply_translation([0.01, 0.0, 0.02])
    box.export(pkg / "meshes" / "pad.stl")
    mesh = '<mesh filename="package://my_hand_description/meshes/pad.stl"/>'
    text = URDF.replace('<sphere radius="0.009"/>', mesh).replace(
        '<origin xyz="0 0 0.02"/><geometry>' + mesh,
        '<origin xyz="0 0 0.02" rpy="0.3 0 0"/><geometry>' + mesh,
    )
    (pkg / "urdf" / "tri.urdf").write_text(text)
    (g,) = load_hand(pkg / "urdf" / "tri.urdf").link_geoms["t_prox"]
    assert g.kind.value == "mesh"
    placed = g.vertices @ g.X_FG[:3, :3].T + g.X_FG[:3, 3]
    R = np.array([[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    expected = trimesh.load(pkg / "meshes" / "pad.stl").vertices @ R.T + [0, 0, 0.02]
    assert len(placed) == len(expected) == 8
    d = np.linalg.norm(placed[:, None] - expected[None], axis=2)
    assert d.min(axis=1).max() < 1e-6  # STL stores float32
    missing = text.replace("my_hand_description/meshes", "other_description/meshes")
    (pkg / "urdf" / "tri.urdf").write_text(missing)
    with pytest.raises(
        InputError, match=r"tri.urdf: mesh 'package://other_description/meshes/pad.stl' not found"
    ):
        load_hand(pkg / "urdf" / "tri.urdf")


def test_actuator_stiffness_becomes_the_grasp_compliance(tmp_path, capsys):
    """K = C^T (sum kp a a^T) C: a_J1 kp 2; a_J2 = 0.7 a_J1 + 0.05 unactuated; b_J1 kp 3 with
    gear 2 (3 · 2^2 = 12); b_S kp 5 -> diag(2, 12, 5) N·m/rad, and C_q = K^-1 in the grasp."""
    text = MJCF.replace("</actuator>", '<position joint="b_S" kp="5"/></actuator>')
    (tmp_path / "tri.xml").write_text(text)
    (tmp_path / "g.toml").write_text(GRASP_MJCF)
    g = load_grasp(tmp_path / "g.toml")
    np.testing.assert_allclose(g.hand.joint_stiffness, np.diag([2.0, 12.0, 5.0]), atol=1e-14)
    np.testing.assert_allclose(g.C_q_matrix, np.diag([0.5, 1 / 12, 0.2]), atol=1e-15)
    assert main(["hand", str(tmp_path / "g.toml")]) == 0
    assert (
        "grasp stiffness used: the model file's: position-actuator gains" in capsys.readouterr().out
    )
    (tmp_path / "g.toml").write_text(GRASP_MJCF + "[stiffness]\nk_ss = 0.5\n")
    np.testing.assert_allclose(load_grasp(tmp_path / "g.toml").C_q_matrix, np.eye(3) / 0.5)
    assert main(["hand", str(tmp_path / "g.toml")]) == 0
    assert capsys.readouterr().out.endswith(
        "grasp stiffness used: k_ss = 0.5 N·m/rad on every coordinate (the grasp file's stiffness.k_ss)\n"
    )
