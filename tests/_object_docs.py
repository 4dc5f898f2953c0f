"""Valid grasp documents with object shapes and [contact_search] (shared by the grasp-file tests
and the broken-file corpus of test_cli_errors)."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

from synergrasp.model.synergies import santello_synergies

ROOT = Path(__file__).resolve().parents[1]
GRASPS = ROOT / "examples" / "grasps"
ELLIPSOID = ROOT / "examples" / "meshes" / "ellipsoid.stl"


def object_docs() -> dict[str, dict]:
    """name -> a valid document: closing on a ball (every [contact_search] key), a box closed
    along a given direction, a cylinder across the palm, the STL ellipsoid, and a 'geometry'
    search at the closed posture."""
    ball = tomllib.loads((GRASPS / "close_sphere.toml").read_text())
    closed = copy.deepcopy(ball)
    closed["contact_search"].update(sign=-1, max_travel=1.5, palm_contacts=False)
    closed["object"].update(
        centre_of_mass=[0.0, 0.0, 0.001],
        gravity=[0.0, 0.0, -9.81],
        rotation=[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    )
    boxed = copy.deepcopy(ball)
    del boxed["object"]["radius"]
    boxed["object"].update(shape="box", size=[0.05, 0.05, 0.05])
    del boxed["contact_search"]["synergy"]
    boxed["contact_search"]["direction"] = [float(v) for v in santello_synergies().S[:, 0]]
    cyl = copy.deepcopy(ball)
    cyl["object"].update(
        shape="cylinder",
        radius=0.025,
        length=0.20,
        position=[-0.01, 0.07, -0.05],
        rotation=[[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]],  # axis along x of P
    )
    meshed = tomllib.loads((GRASPS / "mesh_ellipsoid.toml").read_text())
    meshed["object"]["mesh"] = str(ELLIPSOID)
    return {"closed": closed, "boxed": boxed, "cylinder": cyl, "meshed": meshed}


def geometry_doc(posture) -> dict:
    """close_sphere.toml searched at ``posture`` (n,) (rad) with mode 'geometry'."""
    doc = tomllib.loads((GRASPS / "close_sphere.toml").read_text())
    doc["posture"] = {"values": [float(v) for v in posture]}
    doc["contact_search"] = {"mode": "geometry", "tolerance": 6e-4}
    return doc
