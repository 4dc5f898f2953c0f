"""An HTML gallery of a grasp plan's best grasps: 3D views, their forces and metrics.

It reads a :class:`synergrasp.plan.PlanResult` (``best``, ``problem``, ``quality``, ...) by its
attributes: the view layer sits beside the planner, not above it.

One self-contained page (plotly.js inline once): for each ranked grasp, the
:func:`synergrasp.view.grasp_figure` scene (hand, contacts, friction cones, the optimal ``f2``
forces with a slider over s = 1..k synergies, the object's real surface), and a table of its quality,
closure data and contact forces. plotly is imported here only, when the gallery is written.
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from ..forces.closure import force_closure
from ..forces.optimize import optimize_forces


def _table(rows) -> str:
    body = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in rows)
    return f"<table>{body}</table>"


def plan_gallery(result, path=None) -> Path:
    """Write ``gallery.html`` of a :class:`~.planner.PlanResult` (into its ``out``); returns it."""
    from . import grasp_figure

    path = Path(path) if path is not None else result.out / "gallery.html"
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>synergrasp plan</title>",
        "<style>body{font-family:sans-serif;margin:2em} table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:2px 8px;text-align:left}</style></head><body>",
        f"<h1>synergrasp plan: {html.escape(result.method)}, quality {html.escape(result.quality)}"
        f" ({html.escape(result.unit)}), k = {result.k}</h1>",
        f"<p>{result.budget} candidates; statuses: "
        f"{html.escape(', '.join(f'{k} {v}' for k, v in sorted(result.reasons.items())))}</p>",
    ]
    for i, b in enumerate(result.best):
        g, ev = b.grasp, b.evaluation
        dec = result.problem.space.decode(b.u)
        obj = result.problem.placed_object(dec.dp, dec.omega)
        fig = grasp_figure(g, cost="f2", synergies=result.k, obj=obj)
        fig.update_layout(title=f"rank {b.rank}: {result.quality} = {b.quality:.6g} {result.unit}")
        fc = force_closure(g, first=result.k)
        fo = optimize_forces(g, "f2", first=result.k)
        rows = [
            ("file", b.path.name if b.path else "-"),
            (result.quality, f"{b.quality:.9g} {result.unit}"),
            ("contacts", ", ".join(f"{c.finger} link {c.link}" for c in g.resolved_contacts)),
            ("rank G, e_s", f"{fc.rank_G}, {fc.e_s}"),
            ("closure margin t*", f"{fc.margin:.4g}" if fc.margin is not None else "-"),
            ("||f*||_2 (f2 optimum)", f"{fo.value:.4g} N" if fo.value is not None else "-"),
            ("max penetration", f"{ev.max_penetration * 1e3:.3g} mm"),
            ("object pose X_PO", str(np.round(ev.X_PO, 4).tolist())),
        ]
        if fo.f_palm is not None:
            for c, f in zip(g.resolved_contacts, fo.f_palm, strict=True):
                rows.append((f"f {c.finger} {c.link} (P, N)", str(np.round(f, 4).tolist())))
        parts.append(f"<h2>Rank {b.rank}</h2>")
        parts.append(fig.to_html(full_html=False, include_plotlyjs=(i == 0)))
        parts.append(_table(rows))
    parts.append("</body></html>")
    path.write_text("\n".join(parts), "utf-8")
    return path
