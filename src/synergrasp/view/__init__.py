"""Grasp views: an interactive 3D plotly figure and a static matplotlib picture.

plotly and matplotlib are imported only inside these functions, never by the numerical core.

>>> from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp
>>> from synergrasp.view import grasp_figure
>>> fig = grasp_figure(load_grasp(builtin_grasp_path("precision_sphere")), object_radius=0.012)

In a Jupyter notebook the returned figure displays inline; ``fig.write_html(path)`` saves it.
"""

from __future__ import annotations

from pathlib import Path

from ..model.grasp import Grasp
from .scene import ForceFrame, Scene, grasp_scene

__all__ = [
    "ForceFrame",
    "Scene",
    "grasp_figure",
    "grasp_png",
    "grasp_scene",
    "write_html",
]


def _scene(grasp, cost, synergies, object_radius, frames, obj=None, links=None) -> Scene:
    if frames is None and cost is not None:
        from .forces import optimal_force_frames

        frames = optimal_force_frames(grasp, cost, synergies)
    return grasp_scene(grasp, frames or (), object_radius, obj=obj, links=links)


def grasp_figure(
    grasp: Grasp,
    cost=None,
    synergies: int | None = None,
    object_radius: float | None = None,
    frames=None,
    obj=None,
    links=None,
):
    """Interactive 3D plotly ``Figure`` of a grasp (palm frame P, m).

    Shows the palm outline, finger links and joints, the object (a sphere of ``object_radius`` m,
    if given) and its centre E, the contact points with their normals (into the object) and
    friction cones (half angle ``atan(mu)``). With ``cost`` (``"f2"``, ``"finf"``, ``"tau2"``,
    ``"eta2"``) it also shows the optimal contact forces of the GFO problem (34) as arrows (N;
    magnitudes on hover) and a slider stepping through s = 1..``synergies`` engaged synergies.

    Parameters
    ----------
    grasp : Grasp
    cost : str, optional
        The GFO cost; no forces are drawn without it.
    synergies : int, optional
        The largest number of synergies the slider reaches (default: all of the grasp's).
    object_radius : float, optional
        Sphere radius (m) to draw at the object centre.
    frames : sequence of ForceFrame, optional
        Precomputed force frames to draw instead of solving for ``cost``.
    obj, links : optional
        The object (its real surface is drawn) and a link-shape source (the links' collision
        shapes are drawn); see :func:`~synergrasp.view.scene.grasp_scene`.
    """
    from .plotly_view import scene_figure

    return scene_figure(_scene(grasp, cost, synergies, object_radius, frames, obj, links))


def write_html(fig, path) -> Path:
    """Write ``fig`` as one self-contained HTML page (plotly.js inline; opens with no network)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.write_html(str(path), include_plotlyjs=True, full_html=True, auto_play=False)
    return path


def grasp_png(
    grasp: Grasp,
    path,
    cost=None,
    synergies: int | None = None,
    object_radius: float | None = None,
    frames=None,
    dpi: int = 150,
    obj=None,
    links=None,
) -> Path:
    """Static matplotlib rendering of the :func:`grasp_figure` scene, written to ``path`` (PNG).

    With ``cost``, the forces drawn are those with the most synergies engaged (s = N).
    """
    from .mpl_view import scene_axes

    scene = _scene(grasp, cost, synergies, object_radius, frames, obj, links)
    ax = scene_axes(scene, scene.frames[-1] if scene.frames else None)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ax.figure.savefig(path, dpi=dpi, bbox_inches="tight")
    return path
