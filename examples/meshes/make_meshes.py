"""Generate the example meshes of examples/grasps (run from anywhere; writes beside this file).

``ellipsoid.stl``: trimesh's icosphere (subdivision 3, 642 vertices, 1280 triangles) of unit
radius scaled to semi-axes 36 x 30 x 30 mm along x, y, z, written in millimetres (binary STL),
so the grasp file reads it with ``mesh_scale = 0.001``.
"""

from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent


def ellipsoid() -> trimesh.Trimesh:
    m = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    m.apply_scale(np.array([36.0, 30.0, 30.0]))  # mm
    return m


if __name__ == "__main__":
    out = HERE / "ellipsoid.stl"
    ellipsoid().export(out)
    print(f"wrote {out}")
