"""Model build of a model-file hand: synergrasp's tree kinematics beside MuJoCo's in one run.

    PYTHONPATH=src python benchmarks/bench_hands.py [--repeat N]

For the Shadow hand (the MJCF inside the gymnasium-robotics wheel, palm ``robot0:palm``, 22
joints, 18 coordinates) at one posture of the example precision grasp
(``examples/grasps/shadow_precision.toml``, 3 fingertip contacts), the script times, as
wall-clock medians over ``N`` repetitions in µs:

  (a) synergrasp: forward kinematics of every link (``tree.kinematics``), FK + the hand
      Jacobian J at the contacts (coordinates, with the coupling), and the whole model build
      G, J, K, E_s (a ``Grasp`` from the file's values: contacts placed by the nearest-point
      rule, ``internal_forces``), each with its own forward kinematics;
  (b) MuJoCo: ``mj_kinematics`` + ``mj_comPos`` and one ``mj_jac`` per contact (the joint
      Jacobians at the same points), on the compiled model of the same file.

MuJoCo is compiled C; (a)/(b) is the price of the numpy tree for the same Jacobians. The
Jacobians are checked equal (to 1e-10) before timing.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

import mujoco
import numpy as np

from synergrasp.hands.model_file import compile_model, resolve_model_path
from synergrasp.io.grasp_file import load_grasp
from synergrasp.model.hand_jacobian import hand_jacobian, joint_jacobian

GRASP = Path(__file__).parents[1] / "examples" / "grasps" / "shadow_precision.toml"
SHADOW = "pkg://gymnasium-robotics/gymnasium_robotics/envs/assets/hand/reach.xml"


def median_us(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200)
    args = ap.parse_args()
    grasp = load_grasp(GRASP)
    hand, x = grasp.hand, grasp.posture
    contacts = grasp.resolved_contacts
    model = compile_model(resolve_model_path(SHADOW))
    data = mujoco.MjData(model)
    for name, q in zip(hand.joint_names, hand.joint_angles(x), strict=True):
        data.qpos[model.joint(name).qposadr[0]] = q
    r = model.body(hand.tree.root).id
    dofs = [model.joint(n).dofadr[0] for n in hand.joint_names]
    bodies = [model.body(c.link).id for c in contacts]
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))

    def mj_jacobians():
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        R_WP = data.xmat[r].reshape(3, 3)
        X_WP = (R_WP, data.xpos[r])
        rows = []
        for c, b in zip(contacts, bodies, strict=True):
            mujoco.mj_jac(model, data, jacp, jacr, X_WP[0] @ c.p_PC + X_WP[1], b)
            rows.append(c.R_PC.T @ R_WP.T @ jacp[:, dofs])
        return np.vstack(rows)

    Jq = joint_jacobian(hand, x, contacts)
    assert np.allclose(Jq, mj_jacobians(), rtol=1e-10, atol=1e-12), "Jacobians differ"

    # two postures 1e-12 rad apart, alternated, so that the hand's one-posture kinematics
    # cache never serves a repetition: every figure below includes its forward kinematics
    xs = [x, x + 1e-12]
    state = {"k": 0}

    def next_x():
        state["k"] ^= 1
        return xs[state["k"]]

    def build():  # a fresh Grasp: contacts placed (nearest rule), G, J, K, E_s computed
        return dataclasses.replace(grasp, posture=next_x()).internal_forces().E_s

    rows = [
        (
            "FK, all 23 links",
            median_us(lambda: hand.tree.kinematics(hand.joint_angles(next_x())), args.repeat),
        ),
        (
            "FK + J at 3 contacts",
            median_us(lambda: hand_jacobian(hand, next_x(), contacts), args.repeat),
        ),
        ("model build G, J, K, E_s", median_us(build, args.repeat)),
    ]
    t_mj = median_us(mj_jacobians, args.repeat)
    print(
        f"Shadow hand ({hand.n_joints} joints, {hand.n} coordinates), {len(contacts)} contacts, "
        f"median of {args.repeat} (µs)"
    )
    print(f"  MuJoCo mj_kinematics + mj_comPos + 3 x mj_jac: {t_mj:9.1f} µs  (baseline)")
    for label, t in rows:
        print(f"  synergrasp {label:32s} {t:9.1f} µs  ratio {t / t_mj:6.1f} x MuJoCo")


if __name__ == "__main__":
    main()
