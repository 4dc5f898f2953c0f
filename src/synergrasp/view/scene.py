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
from typing import cast

import numpy as np

from ..errors import InputError, ModelError
from ..model.contacts import ContactType
from ..model.grasp import Grasp
from ..model.kinematics import joint_axes, limb_segment
from ..model.tree import KinematicTree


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
    surface: tuple[np.ndarray, np.ndarray] | None = None  # object triangles: (V, 3) m, (T, 3)
    link_surface: tuple[np.ndarray, np.ndarray] | None = None  # the links' shapes, one mesh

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


def _tree_drawings(grasp: Grasp) -> tuple[FingerDrawing, ...]:
    """A model-file hand as sticks: one polyline per root-to-leaf path of link origins (ending
    at the leaf's limb end), with the joints on the path."""
    hand = grasp.hand
    tree = cast(KinematicTree, hand.tree)  # set by Hand.__post_init__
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


def _merged(meshes) -> tuple[np.ndarray, np.ndarray] | None:
    """One triangle mesh from several (V, F) pairs, or None for none."""
    meshes = list(meshes)
    if not meshes:
        return None
    offsets = np.cumsum([0] + [len(V) for V, _ in meshes[:-1]])
    return (
        np.vstack([V for V, _ in meshes]),
        np.vstack([F + o for (_, F), o in zip(meshes, offsets, strict=True)]),
    )


def grasp_scene(
    grasp: Grasp,
    frames: Sequence[ForceFrame] = (),
    object_radius: float | None = None,
    title: str | None = None,
    obj=None,
    links=None,
) -> Scene:
    """The :class:`Scene` of ``grasp`` with optional force ``frames`` (palm frame, m).

    Parameters
    ----------
    grasp : Grasp
    frames : sequence of ForceFrame
        Contact forces to draw, one frame per synergy count; see
        :func:`synergrasp.view.forces.optimal_force_frames`.
    object_radius : float, optional
        Radius (m) of the sphere drawn at the object centre; none is drawn without it (nor with
        ``obj``, whose real surface is drawn instead).
    title : str, optional
    obj : GraspObject, optional
        The object (:mod:`synergrasp.objects`): its surface is drawn.
    links : callable, optional
        A link-shape source (``links(x) -> LinkShape, ...``, e.g.
        :class:`~synergrasp.objects.CapsuleLinks`): the links' collision shapes are drawn.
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
    from ..objects.shapes import geom_surface

    surface = None if obj is None else obj.surface()
    link_surface = None
    if links is not None:
        link_surface = _merged(geom_surface(s.geom, 2) for s in links(grasp.posture))
    elif any(grasp.hand.link_geoms.values()):  # a model-file hand's own collision shapes
        poses = grasp.hand.link_poses(grasp.posture)
        link_surface = _merged(
            geom_surface(g.placed(poses[name]), 2)
            for name, geoms in grasp.hand.link_geoms.items()
            for g in geoms
        )
    return Scene(
        title=title or grasp.name,
        palm=palm,
        fingers=fingers,
        centre=grasp.p_PE,
        radius=None if obj is not None else object_radius,
        contacts=contacts,
        mu=grasp.mu,
        length=length,
        frames=tuple(frames),
        force_scale=force_scale,
        surface=surface,
        link_surface=link_surface,
    )
