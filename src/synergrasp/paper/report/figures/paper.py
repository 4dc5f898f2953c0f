"""The paper's barrier figures (9-13, 18, 19), the contact-force picture (10) and the layouts (4)."""

from __future__ import annotations

import numpy as np

from .common import _barrier_tab, _finish, _first_defined, _s_axis


def _fig09(ctx, fig):
    d = _barrier_tab(ctx, "nominal").set_index("s").sort_index()
    a, b = fig.subplots(1, 2)
    for col, lab in (("V", "V"), ("V_f", "V_mu (friction)"), ("V_m", "V_min"), ("V_M", "V_max")):
        a.semilogy(d.index, d[col], marker="o", ms=3, label=lab)
    a.set_ylabel("V (1/N²; the paper: dimensionless)")
    a.set_title("(a) V and its parts", fontsize=9)
    _s_axis(a)
    a.legend(fontsize=7)
    k = ctx.k
    names = [c.finger for c in ctx.grasps[ctx.layout].resolved_contacts]
    for i in range(1, k + 1):
        b.plot(d.index, d[f"theta_{i}"], marker="o", ms=3, label=f"theta_{i} ({names[i - 1]})")
    b.plot(d.index, d["Theta"], "k-", marker="s", ms=3, label="Theta = sum theta_i")
    b.set_ylabel("angle from the normal (rad)")
    b.set_title("(b) contact angles", fontsize=9)
    _s_axis(b)
    b.legend(fontsize=7)
    ok = d[d["status"] == "optimal"]
    if ok.empty:
        return "V is not defined for any s (no strictly feasible force)."
    dom = ok[["V_f", "V_m", "V_M"]].iloc[-1].idxmax()
    th = ok[[f"theta_{i}" for i in range(1, k + 1)]]
    most = int(np.argmax(th.iloc[0].to_numpy() - th.iloc[-1].to_numpy())) + 1
    return (
        f"V defined from s = {int(ok.index[0])} ({ok['V'].iloc[0]:.3g}) to {ok['V'].iloc[-1]:.3g} "
        f"at s = 15; the largest part at s = 15 is {dom}; the angle that decreases most is "
        f"theta_{most} ({names[most - 1]}); Theta from {ok['Theta'].iloc[0]:.3g} to "
        f"{ok['Theta'].iloc[-1]:.3g} rad."
    )


def _arrows(ax, d, u, v, **style) -> None:
    """Arrows (u, v) in mm on the plot, from the contact points of the rows ``d`` (p_x, p_y, m)."""
    ax.quiver(d["p_x"] * 1e3, d["p_y"] * 1e3, u, v, angles="xy", scale_units="xy", scale=1, **style)


def _fig10(ctx, fig):
    tab = ctx.tables[f"{ctx.layout}_forces"]
    svals = sorted(tab["s"].unique())
    axes = np.atleast_1d(fig.subplots(1, len(svals)))
    out = []
    p_E = ctx.grasps[ctx.layout].p_PE
    for ax, s, tag in zip(axes, svals, "abcd", strict=False):
        d = tab[tab["s"] == s]
        ax.plot(d["p_x"] * 1e3, d["p_y"] * 1e3, "r*", ms=10, label="contact points")
        L = 8.0
        _arrows(ax, d, d["n_x"] * L, d["n_y"] * L, color="b", width=0.006, label="normals")
        if d["f_x"].notna().all():
            fmax = float(np.sqrt(d["f_x"] ** 2 + d["f_y"] ** 2).max()) or 1.0
            sc = 15.0 / fmax
            _arrows(
                ax,
                d,
                d["f_x"] * sc,
                d["f_y"] * sc,
                color="k",
                width=0.004,
                label=f"forces (15 mm = {fmax:.3g} N)",
            )
            out.append(f"s = {s}: forces shown")
        else:
            ax.text(
                0.5,
                0.02,
                "no strictly feasible force:\nV not defined",
                ha="center",
                transform=ax.transAxes,
                fontsize=8,
            )
            out.append(f"s = {s}: no strictly feasible force")
        for _, r in d.iterrows():
            ax.annotate(
                f" {int(r['contact'])}-{r['finger']}", (r["p_x"] * 1e3, r["p_y"] * 1e3), fontsize=7
            )
        ax.plot(p_E[0] * 1e3, p_E[1] * 1e3, "g+", ms=10, label="CG")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x_P (mm)")
        ax.set_ylabel("y_P (mm)")
        ax.set_title(f"({tag}) S1..S{s} engaged", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6, loc="upper left")
    return "; ".join(out) + "."


def _fig11(ctx, fig):
    d = _barrier_tab(ctx, "nominal").set_index("s").sort_index()
    k = ctx.k
    a, b = fig.subplots(1, 2)
    for kind, lab in (
        ("f", "sum psi_f (friction)"),
        ("m", "sum psi_m (min)"),
        ("M", "sum psi_M (max)"),
    ):
        a.plot(
            d.index,
            d[[f"psi_{kind}_{i}" for i in range(1, k + 1)]].sum(axis=1, min_count=k),
            marker="o",
            ms=3,
            label=lab,
        )
    a.axhline(0.0, color="k", lw=0.8)
    a.set_ylabel("psi (N)")
    a.set_title("(a) sum of psi per constraint type", fontsize=9)
    _s_axis(a)
    a.legend(fontsize=7)
    names = [c.finger for c in ctx.grasps[ctx.layout].resolved_contacts]
    for i in range(1, k + 1):
        b.plot(d.index, d[f"psi_f_{i}"], marker="o", ms=3, label=f"psi_{i},f ({names[i - 1]})")
    b.axhline(0.0, color="k", lw=0.8)
    b.set_ylabel("psi_i,f (N)")
    b.set_title("(b) friction psi per contact", fontsize=9)
    _s_axis(b)
    b.legend(fontsize=7)
    ok = d[d["status"] == "optimal"]
    if ok.empty:
        return "no strictly feasible force for any s."
    sums = {
        kind: ok[[f"psi_{kind}_{i}" for i in range(1, k + 1)]].sum(axis=1).iloc[-1]
        for kind in "fmM"
    }
    closest = max(sums, key=lambda kind: sums[kind])
    return (
        f"at s = 15 the constraint type nearest to zero is psi_{closest} (sums: "
        + ", ".join(f"{kk} {v:.3g} N" for kk, v in sums.items())
        + ")."
    )


def _v_groups(groups):
    def draw(ctx, fig):
        axes = np.atleast_1d(fig.subplots(1, len(groups)))
        notes = []
        for ax, grp, tag in zip(axes, groups, "abc", strict=False):
            d = _barrier_tab(ctx, grp)
            for label, g in d.groupby("label", sort=False):
                g = g.set_index("s").sort_index()
                ax.semilogy(g.index, g["V"], marker="o", ms=3, label=label)
                first = _first_defined(g["V"])
                notes.append(f"{label}: {'from s = ' + str(first) if first else 'never defined'}")
            _finish(
                ax,
                "V at its minimum",
                f"({tag}) {grp} varied" if grp != "centre" else "centre moved",
                6,
            )
        return "V defined — " + "; ".join(notes) + "."

    return draw


def _fig04(ctx, fig):
    from ....model.kinematics import limb_segment

    grasp = ctx.grasps[ctx.layout]
    ax = fig.add_subplot(projection="3d")
    frames = grasp.hand.finger_frames(grasp.posture)
    for f in grasp.hand.fingers:
        pts = [limb_segment(f, frames[f.name], 1)[0]]
        pts += [limb_segment(f, frames[f.name], l)[1] for l in range(1, f.n_joints + 1)]
        P = np.array(pts) * 1e3
        ax.plot(P[:, 0], P[:, 1], P[:, 2], "-o", ms=2, label=f.name)
    for c in grasp.resolved_contacts:
        p = c.p_PC * 1e3
        ax.scatter(*p, color="r", marker="*", s=60)
        ax.quiver(*p, *(c.normal * 8), color="b")
    E = grasp.p_PE * 1e3
    ax.scatter(*E, color="g", marker="+", s=80)
    ax.set_xlabel("x_P (mm)")
    ax.set_ylabel("y_P (mm)")
    ax.set_zlabel("z_P (mm)")
    ax.legend(fontsize=7)
    ax.view_init(elev=20, azim=-120)
    return (
        f"reconstructed layout: centre {np.round(E, 1).tolist()} mm, contacts on "
        + ", ".join(f"{c.finger} {c.link}" for c in grasp.resolved_contacts)
        + "."
    )
