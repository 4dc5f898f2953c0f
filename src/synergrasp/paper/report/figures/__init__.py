"""The paper's Figures 4-19, redrawn from our study tables (matplotlib, Agg backend).

Each :class:`FigureSpec` names the paper figure, says what the paper found (from its text) and
draws our version; its ``draw`` returns one sentence on what *we* found, computed from the data.
"""

from __future__ import annotations

import io
import textwrap

from .common import FigureSpec, _centre_f2, _cost_vs_s, _plt
from .extra import _extra_eps, _extra_reverse, _extra_single, _extra_subsets, _extra_tau
from .paper import _fig04, _fig09, _fig10, _fig11, _v_groups


def _ctx_for(ctx, layout):
    return ctx.with_layout(layout)


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(
        "fig04_cherry",
        "4a",
        "cherry",
        "Hand posture, CG and contacts (cherry)",
        "posture, CG and contact points shown only in the figure (values not published)",
        _fig04,
    ),
    FigureSpec(
        "fig04_ashtray",
        "4b",
        "ashtray",
        "Hand posture, CG and contacts (ashtray)",
        "posture, CG and contact points shown only in the figure (values not published)",
        _fig04,
    ),
    FigureSpec(
        "fig05",
        "5",
        "cherry",
        "The cherry. Norm of the optimal contact force f w.r.t. the cost ||f||_2, with increasing number of synergies",
        "force-closure with S1 alone, ||f||_2 = 0.284 N; decreases with s and plateaus once e_s = e = 3; trends robust to k_ss (a) and k_stru (b)",
        _cost_vs_s("f2"),
    ),
    FigureSpec(
        "fig06",
        "6",
        "cherry",
        "The cherry. ||f||_2 with increasing number of synergies — sensitivity to CG displacement (+-5 mm in x, y, z)",
        "curve trends consistent under +-5 mm centre displacements",
        _centre_f2,
    ),
    FigureSpec(
        "fig07",
        "7",
        "cherry",
        "The cherry. Infinity norm of the optimal contact force w.r.t. the cost ||f||_inf",
        "force-closure with S1 alone; plateau once e_s = e, with ||f||_inf = 0.1 N = f_min for s >= 3",
        _cost_vs_s("finf"),
    ),
    FigureSpec(
        "fig08",
        "8",
        "cherry",
        "The cherry. Norm of the optimal synergistic force eta = S^T tau w.r.t. the cost ||eta||_2",
        "adding more synergies than needed (beyond e_s = e) increases ||eta||_2",
        _cost_vs_s("eta2"),
    ),
    FigureSpec(
        "fig09",
        "9",
        "cherry",
        "The cherry. Results of V(y) minimisation against the engaged synergies (mu = 0.5, f_min = 1 N, f_max = 30 N)",
        "V decreases for s = 1..3, then constant; the friction part V_mu dominates; theta_2 (index) decreases most; Theta follows V",
        _fig09,
    ),
    FigureSpec(
        "fig10",
        "10",
        "cherry",
        "The cherry. Contact points (red stars), normals (blue arrows) and V-optimal contact forces (black arrows), xy projection, S1 and S1..S3",
        "with S1..S3 the index force turns towards its normal compared with S1 alone",
        _fig10,
    ),
    FigureSpec(
        "fig11",
        "11",
        "cherry",
        "The cherry. psi values against the number of engaged synergies",
        "friction constraints are the most critical (sum of psi_f nearest to zero); psi_2,f (index) decreases for s = 1..3",
        _fig11,
    ),
    FigureSpec(
        "fig12",
        "12",
        "cherry",
        "The cherry. V sensitivity to mu (a), f_min (b) and f_max (c) for different numbers of synergies",
        "lower mu, higher f_min, lower f_max raise V; V decreases for s = 1..3 then stays constant; eps 1e-3..1e-7 N gives substantially the same results",
        _v_groups(("mu", "f_min", "f_max")),
    ),
    FigureSpec(
        "fig13",
        "13",
        "cherry",
        "The cherry. V sensitivity to CG displacement",
        "V trends consistent under small centre displacements",
        _v_groups(("centre",)),
    ),
    FigureSpec(
        "fig14",
        "14",
        "ashtray",
        "The ashtray. Norm of the optimal contact force w.r.t. ||f||_2, with increasing number of synergies",
        "force-closure with S1 at nominal stiffness (not for k_ss 25, 50 or k_stru 5, 10: adding S2, S3 fixes it); monotone decrease until s = e; rapid for s <= 2, lighter to s = 4, then ~flat",
        _cost_vs_s("f2"),
    ),
    FigureSpec(
        "fig15",
        "15",
        "ashtray",
        "The ashtray. ||f||_2 — sensitivity to CG displacement",
        "trends robust; with +z displacement not force-closure for s < 3",
        _centre_f2,
    ),
    FigureSpec(
        "fig16",
        "16",
        "ashtray",
        "The ashtray. Infinity norm of the optimal contact force w.r.t. ||f||_inf",
        "trends similar to Fig. 14",
        _cost_vs_s("finf"),
    ),
    FigureSpec(
        "fig17",
        "17",
        "ashtray",
        "The ashtray. Norm of the optimal synergistic force w.r.t. ||eta||_2",
        "trends shown only in the figure",
        _cost_vs_s("eta2"),
    ),
    FigureSpec(
        "fig18",
        "18",
        "ashtray",
        "The ashtray. V sensitivity to mu (f_min = 5 N, f_max = 30 N) (a), f_min (b) and f_max (c)",
        "mu = 1.0, 0.8 feasible for all s; mu = 0.6 needs s >= 4; mu = 0.4 needs s >= 5; relaxing f_min/f_max lowers V (printed with mu = 0.1, taken as 1.0)",
        _v_groups(("mu", "f_min", "f_max")),
    ),
    FigureSpec(
        "fig19",
        "19",
        "ashtray",
        "The ashtray. V sensitivity to CG displacement (the paper's caption says 'cherry')",
        "V trends robust to small centre displacements",
        _v_groups(("centre",)),
    ),
    FigureSpec(
        "extra_reverse_order",
        "extra",
        "both",
        "Synergies engaged in reverse order S15..S1 against S1..S15 (||f||_2, nominal stiffness)",
        "engaged backwards the trend is completely different (no figure in the paper)",
        _extra_reverse,
    ),
    FigureSpec(
        "extra_tau2",
        "extra",
        "both",
        "||tau||_2 with increasing number of synergies (omitted in the paper)",
        "trends similar to Fig. 5 (text only)",
        _extra_tau,
    ),
    FigureSpec(
        "extra_single_synergy",
        "extra",
        "both",
        "One synergy at a time: closure margin of each synergy alone",
        "cherry: only S1, S3, S4; ashtray: only S1",
        _extra_single,
    ),
    FigureSpec(
        "extra_subsets",
        "extra",
        "both",
        "Fraction of force-closure subsets by size: S5..S15 (paper's study) and all of S1..S15 (beyond the paper)",
        "ashtray without S1..S4: none of size 1-3, 1/330 of size 4, 11/462 of size 5, 55/462 of size 6",
        _extra_subsets,
    ),
    FigureSpec(
        "extra_eps",
        "extra",
        "both",
        "V against s for eps = 1e-3 .. 1e-7 N (mu = 0.5, f_min = 1 N, f_max = 30 N)",
        "results substantially the same for eps from 1e-3 to 1e-7 N",
        _extra_eps,
    ),
)


def render(spec: FigureSpec, ctx) -> tuple[bytes, str]:
    """Draw ``spec``; returns the PNG bytes and what we found (one sentence)."""
    plt = _plt()
    wide = spec.key in ("fig12", "fig18")
    fig = plt.figure(figsize=(13, 4.2) if wide else (10, 4.2))
    sub = ctx if spec.layout == "both" else _ctx_for(ctx, spec.layout)
    try:
        ours = spec.draw(sub, fig)
        title = f"Fig. {spec.number}" if spec.number != "extra" else "Extra"
        fig.suptitle(
            textwrap.fill(f"{title} (ours, reconstruction): {spec.caption}", 120), fontsize=9
        )
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
    finally:
        plt.close(fig)
    return buf.getvalue(), ours
