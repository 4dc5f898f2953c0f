"""Contacts from geometry and closing the hand, per grasp, against the nearest-point rule.

    PYTHONPATH=src python benchmarks/bench_contacts.py [--repeat N]

For the paradigmatic hand (15 limbs, 15 capsules of 9 mm) and four objects in front of the palm
(the 35 mm ball of examples/grasps/close_sphere.toml, a 50 mm cube, a 25 mm-radius cylinder
across the palm, the STL ellipsoid of examples/meshes), the script times, per grasp (the least
of ``--repeat`` runs: the machine is shared, and the least time is the one others disturbed
least):

  (a) ``contacts_from_geometry`` at the closed posture: coal's signed distance of every limb
      capsule to the object (the contact search at one posture), against the baseline of the
      same run: the paper's nearest-point rule (``contact_nearest_to_centre``) for the touching
      limbs, which needs no geometry and knows nothing of penetration;
  (b) ``close_hand`` along S1 from Santello's mean posture (opening first, then closing until
      every finger touches), with the number of postures it evaluated and the time per posture
      evaluation, against (a) (one posture evaluation) as the baseline.

  (c) the choice of collision library: coal (used) against python-fcl (if installed; not a
      dependency) on 200 seeded capsule-sphere and capsule-icosphere queries, 2 mm inside to
      4 mm apart: time per query (best of 5) and the largest error against the exact distance.

  (d) the Shadow hand (MJCF of the gymnasium-robotics wheel, if installed; 22 links, its own
      boxes and capsules through ``ModelLinks`` with palm contacts) on the 40 mm bar of
      examples/grasps/shadow_cylinder_power.toml: the same (a) and (b) columns, closing along
      that file's direction from the open hand, beside the paradigmatic hand's rows above.

Times are wall-clock on this machine, measured in the same run; the ratios are what to compare.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from synergrasp.hands.paradigmatic import paradigmatic_hand
from synergrasp.model.contacts import contact_nearest_to_centre
from synergrasp.model.synergies import santello_synergies
from synergrasp.objects import (
    CapsuleLinks,
    GraspObject,
    box,
    capsule_between,
    close_hand,
    contacts_from_geometry,
    cylinder,
    mesh_geom,
    proximity,
    shapes,
    sphere,
)

ROOT = Path(__file__).resolve().parents[1]
CENTRE = np.array([-0.010, 0.075, -0.060])  # m, in P


def objects() -> dict[str, GraspObject]:
    across = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # axis along x of P
    ellipsoid = mesh_geom(ROOT / "examples" / "meshes" / "ellipsoid.stl", 1e-3, shapes.pose(CENTRE))
    return {
        "ball r35": sphere(0.035, CENTRE),
        "cube 50": box([0.05] * 3, CENTRE),
        "cylinder r25": cylinder(0.025, 0.2, [-0.01, 0.07, -0.05], across),
        "STL ellipsoid": GraspObject(ellipsoid),
    }


def _best(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    hand, syn = paradigmatic_hand(), santello_synergies()
    links = CapsuleLinks(hand)
    print(
        f"paradigmatic hand: {len(links(syn.q_mean))} limb capsules of 9 mm; best of {args.repeat}"
    )
    head = (
        f"{'object':<14} {'contacts':>8} {'geometry ms':>11} {'nearest ms':>10} {'ratio':>6}"
        f" | {'close ms':>9} {'postures':>8} {'ms/posture':>10} {'vs (a)':>7} {'max pen mm':>10}"
    )
    print(head)
    print("-" * len(head))
    for name, obj in objects().items():
        t_close, res = _best(
            lambda obj=obj: close_hand(hand, links, obj, syn.q_mean, syn.S[:, 0]), args.repeat
        )
        x = res.posture
        t_geo, found = _best(
            lambda obj=obj, x=x: contacts_from_geometry(links(x), obj), args.repeat
        )
        touching = [(c.finger, c.link) for c in found.contacts]
        t_near, _ = _best(
            lambda obj=obj, x=x, touching=touching: [
                contact_nearest_to_centre(hand, x, f, k, obj.centre) for f, k in touching
            ],
            args.repeat,
        )
        per = t_close / res.evaluations
        print(
            f"{name:<14} {len(touching):>8} {1e3 * t_geo:>11.3f} {1e3 * t_near:>10.3f}"
            f" {t_geo / t_near:>6.1f} | {1e3 * t_close:>9.1f} {res.evaluations:>8}"
            f" {1e3 * per:>10.3f} {per / t_geo:>7.2f} {1e3 * res.contacts.max_penetration:>10.3f}"
        )
    shadow_row(args.repeat, head)
    compare_libraries()


def shadow_row(repeat: int, head: str) -> None:
    """(d): the Shadow hand's power grasp, the columns of (a) and (b)."""
    try:
        from synergrasp.io.grasp_file import load_grasp_setup

        setup = load_grasp_setup(ROOT / "examples" / "grasps" / "shadow_cylinder_power.toml")
    except Exception as exc:  # the wheel with the model file is not installed
        print(f"(d) Shadow hand skipped: {exc}")
        return
    from synergrasp.objects import ModelLinks

    g, obj = setup.grasp, setup.object
    hand, links = g.hand, ModelLinks(g.hand, palm_contacts=True)
    x0 = np.zeros(hand.n)
    d = np.array([0, 1, 1, 0, 1, 1, 0, 1, 1, 0, 0, 1, 1, 0.5, 1, 0, 0.5, -1], float)
    t_close, res = _best(lambda: close_hand(hand, links, obj, x0, d, sign=1), repeat)
    x = res.posture
    t_geo, found = _best(lambda: contacts_from_geometry(links(x), obj), repeat)
    touching = [c.link for c in found.contacts]
    t_near, _ = _best(
        lambda: [contact_nearest_to_centre(hand, x, "", k, obj.centre) for k in touching], repeat
    )
    per = t_close / res.evaluations
    print(f"(d) Shadow hand: {len(links(x))} link shapes (MJCF boxes and capsules)")
    print(head)
    print(
        f"{'bar r20':<14} {len(touching):>8} {1e3 * t_geo:>11.3f} {1e3 * t_near:>10.3f}"
        f" {t_geo / t_near:>6.1f} | {1e3 * t_close:>9.1f} {res.evaluations:>8}"
        f" {1e3 * per:>10.3f} {per / t_geo:>7.2f} {1e3 * res.contacts.max_penetration:>10.3f}"
    )


def _library_cases(rng, R, r):
    cases = []
    for _ in range(200):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        gap = rng.uniform(-0.002, 0.004)
        t = np.cross(u, rng.normal(size=3))
        t /= np.linalg.norm(t)
        mid = u * (R + r + gap)
        cases.append((capsule_between(mid - 0.01 * t, mid + 0.01 * t, r), gap))
    return cases


def compare_libraries() -> None:
    """(c): coal against python-fcl on the same queries (exact answer: the analytic sphere)."""
    import trimesh

    from synergrasp.model.geometry import Geom, GeomKind
    from synergrasp.objects.collision import coal_shape

    R, r = 0.035, 0.009
    cases = _library_cases(np.random.default_rng(0), R, r)
    ico = trimesh.creation.icosphere(subdivisions=3, radius=R)
    V, F = np.asarray(ico.vertices), np.asarray(ico.faces)
    ball, mesh = sphere(R).geom, Geom(GeomKind.MESH, [], np.eye(4), V, F)
    c_mesh = coal_shape(mesh)
    runs = {
        "coal sphere": lambda L: proximity(L, ball).distance,
        "coal icosphere": lambda L: proximity(L, mesh, shape_B=c_mesh).distance,
    }
    try:
        import fcl
    except ImportError:
        print("(c) python-fcl is not installed: coal only")
    else:
        f_bvh = fcl.BVHModel()
        f_bvh.beginModel(len(V), len(F))
        f_bvh.addSubModel(V, F)
        f_bvh.endModel()

        def fcl_distance(L, other):
            req = fcl.DistanceRequest(enable_nearest_points=True, enable_signed_distance=True)
            X = L.X_FG
            link = fcl.CollisionObject(
                fcl.Capsule(L.size[0], 2 * L.size[1]), fcl.Transform(X[:3, :3], X[:3, 3])
            )
            obj = fcl.CollisionObject(other, fcl.Transform())
            return fcl.distance(link, obj, req, fcl.DistanceResult())

        f_ball = fcl.Sphere(R)
        runs["fcl sphere"] = lambda L: fcl_distance(L, f_ball)
        runs["fcl icosphere"] = lambda L: fcl_distance(L, f_bvh)
    gap = np.array([g for _, g in cases])
    print(f"(c) {'library, object':<16} {'us/query':>9} {'max err apart mm':>17} {'inside mm':>10}")
    for name, fn in runs.items():
        per, d = _best(lambda fn=fn: np.array([fn(L) for L, _ in cases]), 5)
        per /= len(cases)
        err = np.abs(d - gap)
        print(
            f"    {name:<16} {1e6 * per:>9.1f} {1e3 * err[gap > 0].max():>17.4f}"
            f" {1e3 * err[gap < 0].max():>10.4f}"
        )


if __name__ == "__main__":
    main()
