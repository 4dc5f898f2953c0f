"""Interactive 3D grasp view with plotly (imported here only)."""

from __future__ import annotations

import numpy as np

from .scene import ForceFrame, Scene

#: Names of the traces the synergy control changes (the browser test looks for them).
FORCE_SHAFTS = "contact forces"
FORCE_HEADS = "force heads"


def _lines(segments) -> tuple[list, list, list]:
    """x, y, z lists of several polylines separated by ``None`` (one plotly trace)."""
    xs, ys, zs = [], [], []
    for seg in segments:
        seg = np.asarray(seg)
        xs += [*seg[:, 0].tolist(), None]
        ys += [*seg[:, 1].tolist(), None]
        zs += [*seg[:, 2].tolist(), None]
    return xs, ys, zs


def _force_hover(scene: Scene, frame: ForceFrame) -> list[str]:
    out = []
    for i, c in enumerate(scene.contacts):
        if frame.forces is None:
            out.append(f"{c.label}: no force ({frame.status})")
            continue
        f = frame.forces[i]
        fn = float(f @ c.n)
        ft = float(np.linalg.norm(f - fn * c.n))
        txt = (
            f"{c.label}<br>|f| = {np.linalg.norm(f):.4g} N<br>f_n = {fn:.4g} N, "
            f"|f_t| = {ft:.4g} N<br>f (P) = [{f[0]:.4g}, {f[1]:.4g}, {f[2]:.4g}] N"
        )
        if frame.moments is not None and np.any(frame.moments[i] != 0.0):
            txt += f"<br>m_n = {float(frame.moments[i] @ c.n):.4g} N·m (torsion)"
        out.append(txt)
    return out


def _force_traces(go, scene: Scene, frame: ForceFrame) -> list:
    tails, heads = scene.arrows(frame)
    xs, ys, zs = _lines(np.stack([tails, heads], axis=1))
    hover = _force_hover(scene, frame)
    shafts = go.Scatter3d(
        x=xs,
        y=ys,
        z=zs,
        mode="lines",
        line={"color": "crimson", "width": 7},
        name=FORCE_SHAFTS,
        text=[h for h in hover for _ in range(3)],
        hoverinfo="text",
    )
    d = heads - tails
    heads_tr = go.Cone(
        x=heads[:, 0] - 0.2 * d[:, 0],
        y=heads[:, 1] - 0.2 * d[:, 1],
        z=heads[:, 2] - 0.2 * d[:, 2],
        u=d[:, 0],
        v=d[:, 1],
        w=d[:, 2],
        anchor="tail",
        sizemode="absolute",
        sizeref=max(scene.length * 0.3, 1e-6),
        colorscale=[[0, "crimson"], [1, "crimson"]],
        showscale=False,
        name=FORCE_HEADS,
        text=hover,
        hoverinfo="text",
    )
    return [shafts, heads_tr]


def scene_figure(scene: Scene):
    """A plotly ``Figure`` of ``scene``; with force frames, a slider steps through them."""
    import plotly.graph_objects as go

    def points(P, name, marker, text=None):
        P = np.asarray(P, dtype=float).reshape(-1, 3)
        return go.Scatter3d(
            x=P[:, 0],
            y=P[:, 1],
            z=P[:, 2],
            mode="markers",
            marker=marker,
            name=name,
            text=text,
            hoverinfo="text" if text is not None else "name",
        )

    def lines(polylines, name, colour, width, text=None):
        xs, ys, zs = _lines(polylines)
        return go.Scatter3d(
            x=xs,
            y=ys,
            z=zs,
            mode="lines",
            line={"color": colour, "width": width},
            name=name,
            text=text,
            hoverinfo="text" if text is not None else "name",
        )

    def mesh_trace(V, T, name, colour, opacity):
        return go.Mesh3d(
            x=V[:, 0],
            y=V[:, 1],
            z=V[:, 2],
            i=T[:, 0],
            j=T[:, 1],
            k=T[:, 2],
            color=colour,
            opacity=opacity,
            name=name,
            showlegend=True,
            hoverinfo="name",
        )

    traces = []
    if len(scene.palm):
        traces.append(lines([scene.palm], "palm", "grey", 4))
    traces.append(
        lines(
            [fd.points for fd in scene.fingers],
            "finger links",
            "royalblue",
            8,
            [fd.name for fd in scene.fingers for _ in range(len(fd.points) + 1)],
        )
    )
    traces.append(
        points(
            np.vstack([fd.joints for fd in scene.fingers]),
            "joints",
            {"size": 4, "color": "navy"},
            [f"{fd.name} joint {j + 1}" for fd in scene.fingers for j in range(len(fd.joints))],
        )
    )
    sphere = scene.sphere()
    if sphere is not None:
        traces.append(
            go.Surface(
                x=sphere[0],
                y=sphere[1],
                z=sphere[2],
                opacity=0.35,
                colorscale=[[0, "gold"], [1, "gold"]],
                showscale=False,
                name="object",
                hoverinfo="name",
            )
        )
    for mesh, name, colour, opacity in (
        (scene.surface, "object", "gold", 0.45),
        (scene.link_surface, "link shapes", "lightsteelblue", 0.3),
    ):
        if mesh is not None:
            traces.append(mesh_trace(*mesh, name, colour, opacity))
    traces.append(
        points(scene.centre, "object centre E", {"size": 4, "color": "darkorange", "symbol": "x"})
    )
    traces.append(
        points(
            [c.p for c in scene.contacts],
            "contacts",
            {"size": 6, "color": "black"},
            [f"{c.label} ({c.type.value})" for c in scene.contacts],
        )
    )
    traces.append(
        lines(
            [np.stack([c.p, c.p + scene.length * c.n]) for c in scene.contacts],
            "normals (into object)",
            "green",
            4,
        )
    )
    V, T = scene.cone_mesh()
    if len(T):
        traces.append(mesh_trace(V, T, f"friction cones (mu = {scene.mu:g})", "seagreen", 0.25))
    layout = {
        "title": {"text": scene.title},
        "scene": {
            "aspectmode": "data",
            "xaxis": {"title": {"text": "x (m)"}},
            "yaxis": {"title": {"text": "y (m)"}},
            "zaxis": {"title": {"text": "z (m)"}},
        },
        "legend": {"x": 0.0, "y": 1.0},
        "margin": {"l": 0, "r": 0, "t": 40, "b": 0},
    }
    fig = go.Figure(data=traces, layout=layout)
    if not scene.frames:
        return fig
    n_static = len(traces)
    last = scene.frames[-1]
    for tr in _force_traces(go, scene, last):
        fig.add_trace(tr)
    idx = [n_static, n_static + 1]
    fig.frames = [
        go.Frame(
            name=str(fr.s),
            data=_force_traces(go, scene, fr),
            traces=idx,
            layout={"title": {"text": f"{scene.title}: {fr.label}"}},
        )
        for fr in scene.frames
    ]
    fig.update_layout(
        title={"text": f"{scene.title}: {last.label}"},
        sliders=[
            {
                "active": len(scene.frames) - 1,
                "currentvalue": {"prefix": "synergies engaged: "},
                "pad": {"t": 10, "b": 10},
                "steps": [
                    {
                        "label": str(fr.s),
                        "method": "animate",
                        "args": [
                            [str(fr.s)],
                            {
                                "mode": "immediate",
                                "frame": {"duration": 0, "redraw": True},
                                "transition": {"duration": 0},
                            },
                        ],
                    }
                    for fr in scene.frames
                ],
            }
        ],
    )
    return fig
