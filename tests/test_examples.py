"""The examples gallery runs headless (MPLBACKEND=Agg) and its answers agree with the library
computed independently."""

from __future__ import annotations

import csv
import itertools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synergrasp.forces.closure import force_closure
from synergrasp.forces.optimize import Cost, optimize_forces
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp
from synergrasp.model.kinematics import point_jacobian

# every example runs as a script in a fresh interpreter (2 to 4 s each)
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.py") if not p.name.startswith("_"))
OUTPUTS = {
    "synergy_motion.py": ["synergy_motion.csv", "synergy_motion.png"],
    "closure_by_synergies.py": ["closure_by_synergies.csv", "closure_by_synergies.png"],
    "joint_stiffness.py": ["joint_stiffness.csv", "joint_stiffness.png"],
    "cost_vs_synergies.py": ["cost_vs_synergies.csv", "cost_vs_synergies.png", "grasp.html"],
}


def _run(script: Path, out: Path, *args, env_out: bool = False):
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    argv = [sys.executable, str(script), *args]
    if env_out:
        env["SYNERGRASP_EXAMPLES_OUT"] = str(out)
    else:
        argv += ["--out", str(out)]
    r = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


def _rows(path: Path) -> list[dict]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_every_example_is_covered():
    assert {p.name for p in EXAMPLES} == set(OUTPUTS)


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs_headless(tmp_path, script):
    _run(script, tmp_path)
    for name in OUTPUTS[script.name]:
        assert (tmp_path / name).stat().st_size > 1000, name


def test_output_directory_from_the_environment(tmp_path):
    _run(ROOT / "examples" / "synergy_motion.py", tmp_path, env_out=True)
    assert (tmp_path / "synergy_motion.csv").is_file()


def test_synergy_motion_matches_the_jacobian(tmp_path):
    """The example differentiates the kinematics numerically; compare with point_jacobian."""
    _run(ROOT / "examples" / "synergy_motion.py", tmp_path, "--synergies", "3")
    rows = _rows(tmp_path / "synergy_motion.csv")
    assert len(rows) == 3 * 5
    g = load_grasp(builtin_grasp_path("precision_sphere"))
    q = g.hand.joint_angles(g.posture)
    frames = g.hand.finger_frames(g.posture)
    for r in rows:
        f = g.hand.finger(r["finger"])
        sl = g.hand.joint_slice(f.name)
        tip = frames[f.name][-1, :3, 3]
        Jv, _ = point_jacobian(f, q[sl], f.n_joints, tip)
        v = Jv @ (g.hand.coupling[sl] @ g.S_full[:, int(r["synergy"]) - 1])
        got = np.array([float(r["vx_m"]), float(r["vy_m"]), float(r["vz_m"])])
        np.testing.assert_allclose(got, v, atol=1e-7)


def test_closure_by_synergies_agrees_with_force_closure(tmp_path):
    out = _run(ROOT / "examples" / "closure_by_synergies.py", tmp_path)
    rows = _rows(tmp_path / "closure_by_synergies.csv")
    g = load_grasp(builtin_grasp_path("precision_sphere"))
    for i in (1, 2, 7):
        (row,) = [r for r in rows if r["selection"] == "alone" and r["synergies"] == f"S{i}"]
        assert row["status"] == force_closure(g, subset=[i]).status.value
    alone = [
        r["synergies"] for r in rows if r["selection"] == "alone" and r["status"] == "force_closure"
    ]
    assert f"force-closure with one synergy alone: {', '.join(alone) or 'none'}" in out


def test_joint_stiffness_at_the_nominal_value(tmp_path):
    _run(ROOT / "examples" / "joint_stiffness.py", tmp_path)
    rows = _rows(tmp_path / "joint_stiffness.csv")
    g = load_grasp(builtin_grasp_path("precision_sphere"))
    (row,) = [r for r in rows if abs(float(r["k_ss_Nm_per_rad"]) - 0.1) < 1e-12 and r["s"] == "2"]
    assert float(row["f2_N"]) == pytest.approx(optimize_forces(g, Cost.F2, first=2).value, rel=1e-6)


def test_cost_against_synergies_never_rises_for_f2(tmp_path):
    _run(ROOT / "examples" / "cost_vs_synergies.py", tmp_path)
    rows = _rows(tmp_path / "cost_vs_synergies.csv")
    f2 = [float(r["f2_value"]) for r in rows]
    assert len(f2) == 15
    assert all(b <= a + 1e-7 for a, b in itertools.pairwise(f2))
