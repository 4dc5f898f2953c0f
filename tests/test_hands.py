"""Hands from model files: the real Shadow hand (MJCF, gymnasium-robotics wheel) and the real
Allegro hand (URDF, example-robot-data wheel) against MuJoCo's own kinematics.

Forward kinematics of every link and the point Jacobians at contact points equal MuJoCo's
(``mj_kinematics``; ``mj_comPos`` + ``mj_jac``) to 1e-10 relative at 24 seeded random postures
within the limits, and the coordinate Jacobian equals the joint Jacobian times C.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from synergrasp.hands.model_file import compile_model, load_hand, resolve_model_path  # noqa: E402
from synergrasp.model.contacts import Contact, contact_frame  # noqa: E402
from synergrasp.model.hand_jacobian import hand_jacobian, joint_jacobian  # noqa: E402

SHADOW = "pkg://gymnasium-robotics/gymnasium_robotics/envs/assets/hand/reach.xml"
ALLEGRO = (
    "pkg://example-robot-data/cmeel.prefix/share/example-robot-data/robots/"
    "allegro_hand_description/urdf/allegro_right_hand.urdf"
)
N_POSTURES = 24
RTOL = 1e-10


def random_posture(hand, rng):
    lim = hand.coordinate_limits
    return rng.uniform(lim[:, 0], lim[:, 1])


def mj_state(model, hand, x, rng):
    """MjData at the hand's joint values; joints outside the hand (the wrist) random."""
    data = mujoco.MjData(model)
    for j in range(model.njnt):
        lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-1.0, 1.0)
        data.qpos[model.jnt_qposadr[j]] = rng.uniform(lo, hi)
    for name, q in zip(hand.joint_names, hand.joint_angles(x), strict=True):
        data.qpos[model.joint(name).qposadr[0]] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    return data


def pose_W(data, b):
    X = np.eye(4)
    X[:3, :3] = data.xmat[b].reshape(3, 3)
    X[:3, 3] = data.xpos[b]
    return X


def close(a, b):
    scale = max(1.0, float(np.max(np.abs(b))))
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=RTOL * scale)


@pytest.fixture(
    scope="module",
    params=[
        ("shadow", SHADOW, "robot0:palm"),
        ("shadow-mount", SHADOW, None),
        ("allegro", ALLEGRO, None),
    ],
    ids=["shadow", "shadow-default-root", "allegro"],
)
def model_and_hand(request):
    _, file, root = request.param
    model = compile_model(resolve_model_path(file))
    return model, load_hand(file, root=root)


def test_real_hands_have_the_expected_structure(model_and_hand):
    hand = model_and_hand[1]
    if hand.tree.root == "robot0:palm":
        assert (hand.n_joints, hand.n) == (22, 18)
        # the four coupled distal joints J0 = (0.00805 / 0.00705) J1 of the fixed tendons
        assert [c.joint for c in hand.info.couplings] == [f"robot0:{f}FJ0" for f in "FMRL"]
        for c in hand.info.couplings:
            assert c.multiplier == pytest.approx(0.00805 / 0.00705, rel=1e-12)
        assert hand.finger_names == tuple(
            f"robot0:{n}" for n in ("ffknuckle", "mfknuckle", "rfknuckle", "lfmetacarpal", "thbase")
        )
        j = hand.joint_names.index("robot0:LFJ4")
        assert np.allclose(
            hand.tree.joints[j].axis, np.array([0.571, 0, 0.821]) / np.hypot(0.571, 0.821)
        )
        # kp = 1 N·m/rad position actuators on every coordinate -> K = C^T K_q C = I
        np.testing.assert_allclose(hand.joint_stiffness, np.eye(18), atol=1e-15)
        assert hand.effort_limits[hand.coordinate_names.index("robot0:FFJ1")] == 0.7245
    elif hand.tree.root == "robot0:hand mount":  # the default: the one moving top-level body
        assert (hand.n_joints, hand.n) == (24, 20)
        assert hand.joint_names[:2] == ("robot0:WRJ1", "robot0:WRJ0")
        assert hand.finger_names == ("robot0:forearm",)
    else:
        assert (hand.n_joints, hand.n) == (16, 16)
        assert hand.joint_stiffness is None
        np.testing.assert_array_equal(hand.effort_limits, np.full(16, 15.0))
        assert "link_3.0_tip" in hand.link_names  # fixed-joint links kept


def test_forward_kinematics_equals_mujoco(model_and_hand):
    model, hand = model_and_hand
    rng = np.random.default_rng(11)
    r = model.body(hand.tree.root).id
    for _ in range(N_POSTURES):
        x = random_posture(hand, rng)
        assert hand.limit_violations(x) == []
        data = mj_state(model, hand, x, rng)
        X_WP_inv = np.linalg.inv(pose_W(data, r))
        poses = hand.link_poses(x)
        assert len(poses) == len(hand.link_names)
        for name, X_PL in poses.items():
            close(X_PL, X_WP_inv @ pose_W(data, model.body(name).id))


def test_jacobians_equal_mujoco_and_couplings_are_J_times_C(model_and_hand):
    model, hand = model_and_hand
    rng = np.random.default_rng(12)
    r = model.body(hand.tree.root).id
    dofs = [model.joint(n).dofadr[0] for n in hand.joint_names]
    links = [n for n in hand.link_names if n != hand.tree.root]
    for _ in range(N_POSTURES):
        x = random_posture(hand, rng)
        data = mj_state(model, hand, x, rng)
        R_WP = data.xmat[r].reshape(3, 3)
        X_WP = pose_W(data, r)
        kin = hand.tree.kinematics(hand.joint_angles(x))
        poses = hand.link_poses(x)
        contacts, rows = [], []
        for name in rng.choice(links, 6, replace=False):
            p_L = rng.uniform(-0.02, 0.02, 3)
            p_P = poses[name][:3, :3] @ p_L + poses[name][:3, 3]
            p_W = X_WP[:3, :3] @ p_P + X_WP[:3, 3]
            jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
            mujoco.mj_jac(model, data, jacp, jacr, p_W, model.body(name).id)
            Jv_mj, Jw_mj = R_WP.T @ jacp[:, dofs], R_WP.T @ jacr[:, dofs]
            Jv, Jw = hand.tree.point_jacobian(kin, name, p_P)
            close(Jv, Jv_mj)
            close(Jw, Jw_mj)
            n = rng.normal(size=3)
            R = contact_frame(n / np.linalg.norm(n))
            contacts.append(Contact("", str(name), p_P, R))
            rows.append(R.T @ Jv_mj)
        Jq_mj = np.vstack(rows)
        close(joint_jacobian(hand, x, contacts), Jq_mj)
        close(hand_jacobian(hand, x, contacts), Jq_mj @ hand.coupling)


def test_fingers_keeps_only_the_named_chains(capsys):
    from synergrasp.cli import main

    keep = ["robot0:ffknuckle", "robot0:thbase"]
    full = load_hand(SHADOW, root="robot0:palm")
    hand = load_hand(SHADOW, root="robot0:palm", fingers=keep)
    assert hand.finger_names == tuple(keep)
    assert hand.joint_names == tuple(
        f"robot0:{j}"
        for j in ("FFJ3", "FFJ2", "FFJ1", "FFJ0", "THJ4", "THJ3", "THJ2", "THJ1", "THJ0")
    )
    assert hand.n == 8 and [c.joint for c in hand.info.couplings] == ["robot0:FFJ0"]
    x_full = np.linspace(0.1, 0.5, full.n)
    x = x_full[[full.coordinate_names.index(c) for c in hand.coordinate_names]]
    for name, X in hand.link_poses(x).items():
        np.testing.assert_array_equal(X, full.link_poses(x_full)[name])
    with pytest.raises(
        Exception, match=r"hand.fingers: expected chains of 'robot0:palm' \('robot0:ffknuckle'"
    ):
        load_hand(SHADOW, root="robot0:palm", fingers=["robot0:ffdistal"])
    assert (
        main(["hand", SHADOW, "--root", "robot0:palm", "--fingers", ",".join(keep), "--json"]) == 0
    )
    assert "robot0:mfknuckle" not in capsys.readouterr().out


def test_enumeration_values_used_by_the_loader_are_mujocos():
    """hands/_mj.py reads the compiled model by enumeration value (it imports no mujoco)."""
    assert [int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)] == [0, 1]
    assert [int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)] == [2, 3]
    from synergrasp.hands._mj import _GEOM_KINDS

    names = {2: "SPHERE", 3: "CAPSULE", 5: "CYLINDER", 6: "BOX"}
    for value, kind in _GEOM_KINDS.items():
        assert int(getattr(mujoco.mjtGeom, f"mjGEOM_{names[value]}")) == value
        assert kind.value == names[value].lower()
    assert int(mujoco.mjtGeom.mjGEOM_MESH) == 7
    assert [int(mujoco.mjtEq.mjEQ_CONNECT), int(mujoco.mjtEq.mjEQ_WELD)] == [0, 1]
    assert int(mujoco.mjtEq.mjEQ_JOINT) == 2 and int(mujoco.mjtWrap.mjWRAP_JOINT) == 1
    assert [int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_TENDON)] == [0, 3]
    assert int(mujoco.mjtBias.mjBIAS_AFFINE) == 1


def test_hand_command_on_the_shadow_hand(capsys):
    from synergrasp.cli import main

    assert main(["hand", SHADOW, "--root", "robot0:palm"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    lines = out.splitlines()
    assert lines[0].startswith("hand reach (reach.xml): 23 links, 22 joints, 18 coordinates;")
    assert "  robot0:FFJ0 = 1.14184 · robot0:FFJ1 + 0   from fixed tendon 'robot0:T_FFJ1c'" in lines
    assert (
        "      joint robot0:LFJ4: revolute axis [0.571 0.    0.821] limits [0.    0.785] effort 0.9"
        in lines
    )
    assert "note: 36 fixed tendons are length limits, not couplings; not modelled" in lines


def test_effort_limits_become_the_grasps_torque_limits(tmp_path):
    """The model file's effort limits are the grasp's tau_max unless [forces] tau_max is given;
    a limit too small for f_min makes the optimisation infeasible (a status, not an error)."""
    import tomllib

    import tomli_w

    import synergrasp as sg

    src = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "shadow_precision.toml"
    g = sg.load_grasp(src)
    np.testing.assert_array_equal(g.tau_max, g.hand.effort_limits)
    assert g.tau_max[g.hand.coordinate_names.index("robot0:FFJ1")] == pytest.approx(0.7245)
    opt = sg.optimize_forces(g, "f2")
    assert opt.status is sg.GFOStatus.OPTIMAL and opt.torque_excess < 0  # slack: unchanged
    doc = tomllib.loads(src.read_text())
    doc.setdefault("forces", {})["tau_max"] = 1e-5
    hand = doc["hand"]
    if not str(hand["file"]).startswith("pkg://"):
        hand["file"] = str((src.parent / hand["file"]).resolve())
    p = tmp_path / "tight.toml"
    p.write_text(tomli_w.dumps(doc))
    tight = sg.load_grasp(p)
    np.testing.assert_array_equal(tight.tau_max, np.full(tight.hand.n, 1e-5))
    assert sg.optimize_forces(tight, "f2").status is sg.GFOStatus.INFEASIBLE
