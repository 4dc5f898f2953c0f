"""Planning on the Shadow hand: Santello's synergies mapped onto it, pre-shapes inside its joint
limits, the template's model equal to the written files', and force-closure grasps of a cylinder.

examples/grasps/plan_shadow.toml is the template (the MJCF in the gymnasium-robotics wheel,
examples/grasps/shadow_santello_synergies.csv written by synergrasp.hands.shadow).
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("coal")
pytest.importorskip("cma")
pytest.importorskip("pyarrow")

from synergrasp.cli import main
from synergrasp.errors import InputError
from synergrasp.hands.paradigmatic import paradigmatic_hand
from synergrasp.hands.shadow import (
    SANTELLO_TABLE,
    santello_table_matrix,
    shadow_santello_synergies,
    synergy_csv,
)
from synergrasp.io.grasp_file import build_hand, load_grasp, load_grasp_file
from synergrasp.io.synergy_file import load_synergy_file
from synergrasp.model.synergies import SANTELLO_COORDINATES, santello_synergies
from synergrasp.model.synergy_mapping import fingertips
from synergrasp.plan import read_candidates, reevaluate_file
from synergrasp.plan.evaluate import PlanProblem
from synergrasp.plan.planner import make_problem
from synergrasp.plan.store import rows_of, write_generation

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "grasps"
TEMPLATE = EXAMPLES / "plan_shadow.toml"
CSV = EXAMPLES / "shadow_santello_synergies.csv"
CYLINDER = "cylinder:r=0.02,l=0.08,axis=1x0x0,mass=0.1"
#: The hands' common anatomical frame (towards the thumb side, out of the palm's face, along the
#: fingers) in each palm frame: rows t, n, d of a rotation applied to P vectors.
A_HUMAN = np.array([[-1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
A_SHADOW = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]])
TIPS = ("th", "ff", "mf", "rf", "lf")


@pytest.fixture(scope="module")
def shadow():
    try:
        return build_hand(load_grasp_file(TEMPLATE).hand)
    except Exception as exc:  # the wheel with the model file is not installed
        if "gymnasium" in str(exc):
            pytest.skip(str(exc))
        raise


def shadow_tips(hand, x) -> np.ndarray:
    """(5, 3) m in P: the far end of each distal link's capsule (thumb, index ... little)."""
    poses = hand.link_poses(x)
    out = []
    for f in TIPS:
        g = hand.link_geoms[f"robot0:{f}distal"][0]
        X = poses[f"robot0:{f}distal"] @ g.X_FG
        out.append(X[:3, 3] + X[:3, 2] * g.size[1])
    return np.array(out)


def human_tips(x) -> np.ndarray:
    h = paradigmatic_hand()
    return fingertips(h, x, h.finger_names)


def test_the_anatomical_frames_fit_both_open_hands(shadow):
    """In both open hands the fingers point along d and the index lies thumb-side of the little
    finger (t), and flexing the index knuckle moves its tip out of the palm's face (n)."""
    for A, tips, flex in (
        (A_HUMAN, human_tips, SANTELLO_COORDINATES.index("IM")),
        (A_SHADOW, lambda x: shadow_tips(shadow, x), 1),
    ):
        n = 15 if A is A_HUMAN else 18
        T = tips(np.zeros(n)) @ A.T
        assert T[2, 2] > 0.15 and T[1, 0] - T[4, 0] > 0.04
        e = np.zeros(n)
        e[flex] = 1e-3
        assert (tips(e) @ A.T)[1, 1] - T[1, 1] > 0


def test_finger_gains_reproduce_the_fingertip_motion_of_each_pair(shadow):
    """Every finger pair of the table moves its fingertip the same way in the two open hands:
    fingertip-velocity cosine +1 (to 1e-5) in the anatomical frame, by central differences."""
    names = [n.split(":")[1] for n in shadow.coordinate_names]
    lim = shadow.coordinate_limits
    x_r = np.where(lim[:, 0] >= 0, 1e-3, np.where(lim[:, 1] <= 0, -1e-3, 0.0))  # inside
    h = 1e-6
    checked = 0
    for name, pairs in SANTELLO_TABLE.items():
        if name.startswith("TH") or not pairs:
            continue
        tip = TIPS.index(name[:2].lower())
        j = names.index(name)
        e = np.zeros(18)
        e[j] = h
        v_r = A_SHADOW @ (shadow_tips(shadow, x_r + e)[tip] - shadow_tips(shadow, x_r - e)[tip])
        human, gain = pairs[-1]  # LFJ3 = RA + LA: LA moves the little fingertip alone
        i = SANTELLO_COORDINATES.index(human)
        e = np.zeros(15)
        e[i] = h
        v_h = A_HUMAN @ (human_tips(e)[tip] - human_tips(-e)[tip])
        cos = gain * v_r @ v_h / np.linalg.norm(v_r) / np.linalg.norm(v_h)
        assert cos == pytest.approx(1.0, abs=1e-5), name  # x_r: 1 mrad off flat, 1 - O(1e-6)
        checked += 1
    assert checked == 11  # MFJ3, LFJ4: no counterpart


def test_thumb_signs_put_the_thumb_tip_nearest_the_humans(shadow):
    """Of the four sign choices of THJ4 (TR) and THJ1 (TM), the table's puts the Shadow's thumb
    tip at the mapped mean nearest the human mean's, both scaled by the hand's length."""
    qm = santello_synergies().q_mean
    human = A_HUMAN @ human_tips(qm)[0] / np.linalg.norm(human_tips(np.zeros(15))[2])
    scale = np.linalg.norm(shadow_tips(shadow, np.zeros(18))[2])
    M = santello_table_matrix(shadow.coordinate_names)
    names = [n.split(":")[1] for n in shadow.coordinate_names]
    r4, r1 = names.index("THJ4"), names.index("THJ1")
    c_tr, c_tm = SANTELLO_COORDINATES.index("TR"), SANTELLO_COORDINATES.index("TM")
    lim = shadow.coordinate_limits
    dist = {}
    for s4, s1 in itertools.product((1.0, -1.0), repeat=2):
        Ms = M.copy()
        Ms[r4, c_tr], Ms[r1, c_tm] = s4, s1
        x = np.clip(Ms @ qm, lim[:, 0], lim[:, 1])
        dist[s4, s1] = np.linalg.norm(A_SHADOW @ shadow_tips(shadow, x)[0] / scale - human)
    assert (M[r4, c_tr], M[r1, c_tm]) == (-1.0, -1.0)
    assert min(dist, key=dist.__getitem__) == (-1.0, -1.0)
    assert dist[-1.0, -1.0] == pytest.approx(0.27, abs=0.01)


def test_shadow_synergies_are_orthonormal_and_span_the_mapped_ones(shadow):
    b = shadow_santello_synergies(shadow)
    M = santello_table_matrix(shadow.coordinate_names)
    S_h = santello_synergies()
    assert b.S.shape == (18, 15)
    np.testing.assert_allclose(b.S.T @ b.S, np.eye(15), atol=1e-13)
    mapped = M @ S_h.S
    for k in range(1, 16):  # span(S[:, :k]) = span(M S_h[:, :k]) for every k
        Q = b.S[:, :k]
        resid = mapped[:, :k] - Q @ (Q.T @ mapped[:, :k])
        assert np.max(np.abs(resid)) < 1e-12
    # S1's new part along the mapped S1 (diag R > 0): here S1 is the mapped S1 normalised
    np.testing.assert_allclose(b.S[:, 0], mapped[:, 0] / np.linalg.norm(mapped[:, 0]), atol=1e-14)
    # no synergy moves the joints without a human counterpart
    for name in ("MFJ3", "LFJ4", "THJ2"):
        i = [n.split(":")[1] for n in shadow.coordinate_names].index(name)
        assert np.all(b.S[i] == 0.0)
    lim = shadow.coordinate_limits
    assert np.all(b.q_mean >= lim[:, 0]) and np.all(b.q_mean <= lim[:, 1])
    raw = M @ S_h.q_mean
    inside = (raw >= lim[:, 0]) & (raw <= lim[:, 1])
    np.testing.assert_array_equal(b.q_mean[inside], raw[inside])
    th3 = list(shadow.coordinate_names).index("robot0:THJ3")
    assert raw[th3] == pytest.approx(1.7595678201068148) and b.q_mean[th3] == 1.222
    with pytest.raises(InputError, match=r"Shadow hand coordinates: expected FFJ3, FFJ2"):
        santello_table_matrix(["a", "b"])


def test_the_shipped_csv_is_the_functions_output(shadow):
    b = shadow_santello_synergies(shadow)
    sf = load_synergy_file(CSV)
    np.testing.assert_array_equal(sf.S, b.S)
    np.testing.assert_array_equal(sf.q_mean, b.q_mean)
    assert sf.coordinate_names == tuple(shadow.coordinate_names)
    body = [ln for ln in CSV.read_text().splitlines() if not ln.startswith("#")]
    assert body == synergy_csv(b).splitlines()


def test_pre_shapes_stay_inside_the_joint_limits(shadow):
    problem, _, _ = make_problem(TEMPLATE, CYLINDER, 4, "f2")
    lim = shadow.coordinate_limits
    rng = np.random.default_rng(7)
    outside = 0
    for sigma in rng.uniform(-1, 1, (20, 4)):
        raw = PlanProblem.pre_shape(problem, sigma)
        x0 = problem.pre_shape(sigma)
        outside += int(np.any((raw < lim[:, 0]) | (raw > lim[:, 1])))
        np.testing.assert_array_equal(x0, np.clip(raw, lim[:, 0], lim[:, 1]))
    assert outside >= 10  # the open base: half the activations extend a finger past 0
    # a hand without limits (the paradigmatic DH hand): the pre-shape is unchanged
    para = EXAMPLES / "plan_paradigmatic.toml"
    p2, _, _ = make_problem(para, "sphere:r=0.035", 2, "f2")
    s = np.array([0.9, -0.8])
    np.testing.assert_array_equal(p2.pre_shape(s), PlanProblem.pre_shape(p2, s))


def test_the_template_is_the_model_the_written_file_loads(shadow):
    """The template grasp carries the file's torque limits (the MJCF's effort limits) and joint
    stiffness (the actuators' kp: no k_ss given), as build_grasp does."""
    problem, _, _ = make_problem(TEMPLATE, CYLINDER, 4, "f2")
    t = problem.template
    np.testing.assert_array_equal(t.tau_max, shadow.effort_limits)
    assert t.C_q is not None
    np.testing.assert_allclose(t.C_q, np.linalg.inv(shadow.joint_stiffness), rtol=1e-15)


def test_a_generation_without_postures_reads_back(tmp_path):
    """Every closing of a generation failed (no posture): its file has the others' schema."""
    problem, _, _ = make_problem(EXAMPLES / "plan_paradigmatic.toml", "sphere:r=0.01", 2, "f2")
    (tmp_path / "candidates").mkdir()
    far = problem.evaluate(np.zeros(5))  # closes: a posture
    write_generation(tmp_path, 0, 0, rows_of([far], problem, "cma", 0, 0))
    bad = type(far)(**{**far.__dict__, "posture": None, "status": "closing"})
    write_generation(tmp_path, 0, 1, rows_of([bad], problem, "cma", 0, 1))
    df = read_candidates(tmp_path)
    assert list(df["status"]) == [far.status, "closing"] and df["posture"][1] is None
    np.testing.assert_array_equal(df["posture"][0], far.posture)


@pytest.mark.slow
def test_planning_the_shadow_hand_on_a_cylinder_returns_force_closure_grasps(
    shadow, tmp_path, capsys
):
    """`synergrasp plan` on the Shadow template, k = 4, f2, budget 40, seed 1: force-closure
    grasps, inside the joint limits, each file re-evaluating to its quality to 1e-9."""
    out = tmp_path / "plan"
    args = ["plan", str(TEMPLATE), "--object", CYLINDER, "--synergies", "4", "--quality", "f2"]
    code = main([*args, "--budget", "40", "--seed", "1", "--out", str(out), "--no-progress"])
    text = capsys.readouterr().out
    assert code == 0 and "plan cma: 40 candidates (40 evaluated now" in text
    df = read_candidates(out)
    ok = df[df["status"] == "ok"]
    assert len(df) == 40 and len(ok) >= 1
    files = sorted(out.glob("grasp-*.toml"))
    assert len(files) == min(5, len(ok))
    for path in files:
        g = load_grasp(path)
        assert shadow.limit_violations(g.posture) == []
        status, value, reason = reevaluate_file(path, "f2", 4)
        stored = float(path.read_text().split("f2 = ")[1].split(" N")[0])
        assert status == "ok", reason
        assert value == pytest.approx(stored, rel=1e-9)
    assert float(ok["quality"].min()) == pytest.approx(
        float(files[0].read_text().split("f2 = ")[1].split(" N")[0]), rel=1e-9
    )
    # and to the quality the search stored for its candidate (the Parquet table)
    ranking = json.loads((out / "ranking.json").read_text())["grasps"]
    assert [g["file"] for g in ranking] == [p.name for p in files]
    for g in ranking:
        _, value, _ = reevaluate_file(out / g["file"], "f2", 4)
        assert value == pytest.approx(g["stored_quality"], rel=1e-9)
