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

The Shadow hand is not benchmarked yet: its model-file loader (with link geometry) is another
branch's work; ``ModelLinks`` plugs it in. Times are wall-clock on this machine, measured in the
same run; the ratios are what to compare.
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
    close_hand,
    contacts_from_geometry,
    cylinder,
    mesh_geom,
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


if __name__ == "__main__":
    main()
