"""The geometry a grasp view draws, as plain arrays (no plotting library is imported here).

:func:`grasp_scene` collects, in the palm frame P (m), everything both renderers draw: the palm
outline, each finger's limbs and joints, the object, the contacts with their normals and friction
cones, and, optionally, contact forces for a sequence of synergy counts (one *frame* each). The
plotly page (:func:`synergrasp.view.grasp_figure`) and the static matplotlib picture
(:func:`synergrasp.view.grasp_png`) both draw this scene, so they show the same thing.

Drawing conventions: a contact force ``f_i`` is the force the finger applies to the object; its
arrow ends at the contact point (it pushes along ``+n`` into the object), and the friction cone
is drawn with its apex at the contact point, opening away from the object along ``-n`` with half
angle ``atan(mu)``, so that an arrow inside the cone is a force inside the cone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, ModelError
from ..model.contacts import ContactType
from ..model.geometry import Geom, GeomKind
from ..model.grasp import Grasp
from ..model.kinematics import joint_axes, limb_segment


@dataclass(frozen=True)
class FingerDrawing:
    """One finger: ``points`` (m + 1, 3) m, the limb chain base → tip; ``joints`` (m, 3) m."""

    name: str
    points: np.ndarray
    joints: np.ndarray


@dataclass(frozen=True)
class ContactDrawing:
    """One contact: point ``p`` (3,) m and normal ``n`` (3,) (into the object), both in P."""

    label: str
    type: ContactType
    p: np.ndarray
    n: np.ndarray
    R: np.ndarray


@dataclass(frozen=True)
class ForceFrame:
    """Contact forces with ``s`` synergies engaged.

    ``forces`` (k, 3) N are the contact forces in P (``None`` if the program had no solution);
    ``moments`` (k, 3) N·m the torsional moments ``m_n n`` of soft fingers in P (zero for other
    types); ``status`` the solver's status; ``value`` the cost at the optimum; ``label`` a
    one-line caption. :func:`synergrasp.forces.optimize.palm_forces` gives both from ``f`` (c,).
    """

    s: int
    status: str
    value: float | None
    forces: np.ndarray | None
    moments: np.ndarray | None
    label: str


@dataclass(frozen=True)
class Scene:
    """Everything a grasp view draws (palm frame P, m); see :func:`grasp_scene`."""

    title: str
    palm: np.ndarray  # (p, 3) closed polygon (first point repeated last), or (0, 3)
    fingers: tuple[FingerDrawing, ...]
    centre: np.ndarray  # (3,)
    radius: float | None
    contacts: tuple[ContactDrawing, ...]
    mu: float
    length: float  # drawing length of normals and cones (m)
    frames: tuple[ForceFrame, ...]
    force_scale: float  # m per N for the force arrows
    #: the links' collision shapes as one triangle mesh (vertices (v, 3) m in P, triangles
    #: (t, 3)), for hands whose model file gives them; None otherwise
    link_mesh: tuple[np.ndarray, np.ndarray] | None = None

    def cone_mesh(self, resolution: int = 24) -> tuple[np.ndarray, np.ndarray]:
        """Friction cones of the contacts with friction as one triangle mesh.

        Returns vertices (v, 3) m in P and triangles (t, 3) (vertex indices). Each cone has its
        apex at the contact point and its axis along ``-n``, half angle ``atan(mu)``, height
        :attr:`length`.
        """
        verts, tris = [], []
        phi = np.linspace(0.0, 2.0 * np.pi, resolution, endpoint=False)
        for c in self.contacts:
            if c.type is ContactType.FRICTIONLESS:
                continue
            t1, t2 = c.R[:, 0], c.R[:, 1]
            h = self.length
            r = h * self.mu
            base = len(verts)
            verts.append(c.p)
            ring = c.p - h * c.n + r * (np.outer(np.cos(phi), t1) + np.outer(np.sin(phi), t2))
            verts.extend(ring)
            for j in range(resolution):
                tris.append((base, base + 1 + j, base + 1 + (j + 1) % resolution))
        if not verts:
            return np.zeros((0, 3)), np.zeros((0, 3), dtype=int)
        return np.array(verts), np.array(tris, dtype=int)

    def sphere(self, resolution: int = 24) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The object sphere as three (r, r) coordinate grids (m), or ``None`` without a radius."""
        if self.radius is None:
            return None
        u = np.linspace(0.0, 2.0 * np.pi, resolution)
        v = np.linspace(0.0, np.pi, resolution)
        x = self.centre[0] + self.radius * np.outer(np.cos(u), np.sin(v))
        y = self.centre[1] + self.radius * np.outer(np.sin(u), np.sin(v))
        z = self.centre[2] + self.radius * np.outer(np.ones_like(u), np.cos(v))
        return x, y, z

    def arrows(self, frame: ForceFrame) -> tuple[np.ndarray, np.ndarray]:
        """Tails and heads (k, 3) m of the force arrows of ``frame`` (heads at the contacts)."""
        heads = np.array([c.p for c in self.contacts])
        if frame.forces is None:
            return heads.copy(), heads
        return heads - self.force_scale * frame.forces, heads


def _palm_outline(points: np.ndarray) -> np.ndarray:
    """Convex outline (closed polygon) of ``points`` (p, 3) in their best-fit plane."""
    pts = np.unique(np.round(points, 12), axis=0)
    if len(pts) < 3:
        return pts if len(pts) < 2 else np.vstack([pts, pts[:1]])
    centroid = pts.mean(axis=0)
    _, sv, Vt = np.linalg.svd(pts - centroid)
    if sv[1] <= 1e-9 * max(sv[0], 1e-300):  # collinear: a line, not a polygon
        order = np.argsort((pts - centroid) @ Vt[0])
        return pts[order]
    uv = (pts - centroid) @ Vt[:2].T
    from scipy.spatial import ConvexHull

    hull = ConvexHull(uv).vertices  # counter-clockwise in 2-D
    return np.vstack([pts[hull], pts[hull[:1]]])


def _finger_drawing(grasp: Grasp, name: str, T_P: np.ndarray) -> FingerDrawing:
    f = grasp.hand.finger(name)
    pts = [limb_segment(f, T_P, 1)[0]]
    pts += [limb_segment(f, T_P, link)[1] for link in range(1, f.n_joints + 1)]
    _, o = joint_axes(f, T_P)
    return FingerDrawing(name, np.array(pts), o)


def geom_mesh(g: Geom) -> tuple[np.ndarray, np.ndarray]:
    """A collision shape as a triangle mesh in the frame it is attached to: vertices (v, 3) m
    and triangles (t, 3); primitives tessellated by ``trimesh.creation``."""
    import trimesh.creation as tc

    if g.kind is GeomKind.MESH:
        V, F = g.vertices, g.faces
    else:
        r = g.size[0]
        m = {
            GeomKind.SPHERE: lambda: tc.icosphere(subdivisions=2, radius=r),
            GeomKind.CAPSULE: lambda: tc.capsule(height=2 * g.size[1], radius=r, count=[12, 12]),
            GeomKind.CYLINDER: lambda: tc.cylinder(radius=r, height=2 * g.size[1], sections=16),
            GeomKind.BOX: lambda: tc.box(extents=2 * g.size),
        }[g.kind]()
        V, F = np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)
    return V @ g.X_FG[:3, :3].T + g.X_FG[:3, 3], F


def _link_mesh(grasp: Grasp) -> tuple[np.ndarray, np.ndarray] | None:
    hand = grasp.hand
    if not any(hand.link_geoms.values()):
        return None
    try:
        import trimesh.creation  # noqa: F401  (the hands extra)
    except ImportError:
        return None
    verts, tris, n = [], [], 0
    for name, X in hand.link_poses(grasp.posture).items():
        for g in hand.link_geoms[name]:
            V, F = geom_mesh(g)
            verts.append(V @ X[:3, :3].T + X[:3, 3])
            tris.append(F + n)
            n += len(V)
    return np.vstack(verts), np.vstack(tris)


def _tree_drawings(grasp: Grasp) -> tuple[FingerDrawing, ...]:
    """A model-file hand as sticks: one polyline per root-to-leaf path of link origins (ending
    at the leaf's limb end), with the joints on the path."""
    hand = grasp.hand
    tree = hand.tree
    kin = tree.kinematics(hand.joint_angles(grasp.posture))
    out = []
    for chain, links in hand.chains.items():
        for leaf in (lk for lk in links if not tree.children(lk)):
            path = []
            i = tree.link_index(leaf)
            while i > 0:
                path.append(i)
                i = tree.parent_index(i)
            pts = [kin.X_PL[0, :3, 3]] + [kin.X_PL[k, :3, 3] for k in reversed(path)]
            try:
                pts.append(hand.limb_segment(grasp.posture, "", leaf)[1])
            except ModelError:
                pass
            o = kin.o[tree.moving_joints(leaf)]
            out.append(FingerDrawing(leaf if len(links) > 1 else chain, np.array(pts), o))
    return tuple(out)


def grasp_scene(
    grasp: Grasp,
    frames: Sequence[ForceFrame] = (),
    object_radius: float | None = None,
    title: str | None = None,
) -> Scene:
    """The :class:`Scene` of ``grasp`` with optional force ``frames`` (palm frame, m).

    Parameters
    ----------
    grasp : Grasp
    frames : sequence of ForceFrame
        Contact forces to draw, one frame per synergy count; see
        :func:`synergrasp.view.forces.optimal_force_frames`.
    object_radius : float, optional
        Radius (m) of the sphere drawn at the object centre; none is drawn without it.
    title : str, optional
    """
    if object_radius is not None and not (np.isfinite(object_radius) and object_radius > 0):
        raise InputError(f"object radius: expected a number > 0 (m), got {object_radius}")
    if grasp.hand.fingers:
        frames_P = grasp.hand.finger_frames(grasp.posture)
        fingers = tuple(_finger_drawing(grasp, nm, T) for nm, T in frames_P.items())
    else:
        fingers = _tree_drawings(grasp)
    bases = [fd.points[0] for fd in fingers] + [np.zeros(3)]
    palm = _palm_outline(np.array(bases))
    contacts = tuple(
        ContactDrawing(c.label, c.type, c.p_PC, c.normal, c.R_PC) for c in grasp.resolved_contacts
    )
    all_pts = np.vstack([fd.points for fd in fingers] + [grasp.p_PE[None]])
    extent = float(np.max(np.ptp(all_pts, axis=0)))
    length = 0.25 * (object_radius if object_radius else 0.1 * max(extent, 1e-3)) + 0.1 * extent
    f_max = max(
        (
            float(np.max(np.linalg.norm(fr.forces, axis=1)))
            for fr in frames
            if fr.forces is not None
        ),
        default=0.0,
    )
    force_scale = 0.3 * extent / f_max if f_max > 0 else 0.0
    return Scene(
        title=title or grasp.name,
        palm=palm,
        fingers=fingers,
        centre=grasp.p_PE,
        radius=object_radius,
        contacts=contacts,
        mu=grasp.mu,
        length=length,
        frames=tuple(frames),
        force_scale=force_scale,
        link_mesh=None if grasp.hand.fingers else _link_mesh(grasp),
    )
