"""Static 3D grasp picture with matplotlib (imported here only)."""

from __future__ import annotations

import numpy as np

from .scene import ForceFrame, Scene


def scene_axes(scene: Scene, frame: ForceFrame | None = None, ax=None):
    """Draw ``scene`` (with the forces of ``frame``, if any) on a 3D axes; returns the axes."""
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if ax is None:  # a bare Figure: no pyplot state, no GUI backend, works headless
        ax = Figure(figsize=(7, 6)).add_subplot(projection="3d")
    if len(scene.palm):
        ax.plot(*scene.palm.T, color="grey", lw=1.5, label="palm")
    for i, fd in enumerate(scene.fingers):
        ax.plot(*fd.points.T, color="royalblue", lw=3, label="finger links" if i == 0 else None)
    J = np.vstack([fd.joints for fd in scene.fingers])
    ax.scatter(*J.T, color="navy", s=10, label="joints")
    sphere = scene.sphere(16)
    if sphere is not None:
        ax.plot_surface(*sphere, color="gold", alpha=0.3, linewidth=0)
    for mesh, colour, alpha in (
        (scene.surface, "gold", 0.35),
        (scene.link_surface, "steelblue", 0.15),
    ):
        if mesh is not None:
            V, T = mesh
            ax.add_collection3d(
                Poly3DCollection(V[T], facecolor=colour, alpha=alpha, edgecolor="none")
            )
    ax.scatter(*scene.centre, color="darkorange", marker="x", s=30, label="object centre E")
    P = np.array([c.p for c in scene.contacts])
    ax.scatter(*P.T, color="black", s=25, label="contacts")
    N = np.array([c.n for c in scene.contacts])
    ax.quiver(*P.T, *(scene.length * N).T, color="green", lw=1.5, label="normals (into object)")
    V, T = scene.cone_mesh(16)
    if len(T):
        ax.add_collection3d(
            Poly3DCollection(V[T], facecolor="seagreen", alpha=0.2, edgecolor="none")
        )
    if frame is not None and frame.forces is not None:
        tails, heads = scene.arrows(frame)
        ax.quiver(*tails.T, *(heads - tails).T, color="crimson", lw=2.5, label="contact forces")
        for c, f in zip(scene.contacts, frame.forces, strict=True):
            ax.text(
                c.p[0], c.p[1], c.p[2], f"{np.linalg.norm(f):.3g} N", fontsize=7, color="crimson"
            )
    pts = np.vstack(
        [fd.points for fd in scene.fingers]
        + [scene.centre[None]]
        + ([scene.surface[0]] if scene.surface is not None else [])
    )
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    half = 0.55 * float(np.max(hi - lo))
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    title = scene.title if frame is None else f"{scene.title}: {frame.label}"
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", fontsize=7)
    return ax
