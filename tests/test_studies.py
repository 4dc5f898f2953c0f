"""The Section 5 studies on the reconstructed layouts, checked against independent recomputations."""

import math

import numpy as np
import pandas as pd
import pytest

from synergrasp.model.subspaces import internal_force_map
from synergrasp.paper.layouts import load_layout
from synergrasp.paper.studies import (
    CaseModel,
    barrier_sweep,
    centre_sweep,
    engagement,
    order_sweep,
    single_synergy_study,
    subset_study,
    subset_summary,
)
from tests._cvx_reference import cvx_gfo, cvx_margin

FC = "force_closure"


@pytest.fixture(scope="module")
def grasps():
    return {n: load_layout(n) for n in ("cherry", "ashtray")}


@pytest.fixture(scope="module")
def orders(grasps):
    variants = {"nominal": {}, "k_ss = 25 N·mm/rad": {"k_ss": 0.025}}
    return {n: order_sweep(g, variants=variants) for n, g in grasps.items()}


def _curve(df, cost, variant="nominal", order="forward"):
    d = df[(df.cost == cost) & (df.variant == variant) & (df.order == order)]
    return d.set_index("s").sort_index()


@pytest.mark.parametrize("name", ["cherry", "ashtray"])
def test_e_s_is_rank_of_F_S(name, grasps, orders):
    """e_s in the table equals rank(F S) computed here from F (13) by an SVD."""
    g = grasps[name]
    F = internal_force_map(g.G, g.J, g.K)
    d = _curve(orders[name], "f2")
    for s, e_s in d["e_s"].items():
        sv = np.linalg.svd(F @ g.S_full[:, :s], compute_uv=False)
        assert e_s == int(np.sum(sv > 1e-9 * sv[0]))


@pytest.mark.parametrize("name", ["cherry", "ashtray"])
@pytest.mark.parametrize("cost", ["f2", "finf", "tau2"])
def test_curves_plateau_exactly_where_e_s_reaches_e(name, cost, grasps, orders):
    g = grasps[name]
    e = g.internal_forces().e
    d = _curve(orders[name], cost)
    reach = int(d.index[d["e_s"] >= e][0])
    plateau = d.loc[reach:, "value"].to_numpy()
    assert np.all(np.isfinite(plateau))
    np.testing.assert_allclose(plateau, plateau[0], rtol=1e-6)
    before = d["value"].get(reach - 1, math.nan)
    if not math.isnan(before):  # strictly above the plateau just before e_s reaches e ...
        if cost == "finf" and plateau[0] == pytest.approx(g.f_min, rel=1e-7):
            assert before >= plateau[0] * (1 - 1e-7)  # ... unless held at its floor f_min
        else:
            assert before > plateau[0] * (1 + 1e-4)
    # while e_s < e the grasp has fewer internal forces: never better than the plateau
    earlier = d.loc[: reach - 1, "value"].dropna().to_numpy()
    assert np.all(earlier >= plateau[0] * (1 - 1e-6))
    # the plateau is the fully actuated optimum (S = I), solved independently with ECOS
    model = g.internal_forces(S=np.eye(g.n))
    st, val, _ = cvx_gfo(
        model.E_s, np.zeros(g.c), g.contact_types, g.mu, g.mu_t, g.f_min, math.inf, cost, J=g.J
    )
    assert st == "optimal"
    assert plateau[0] == pytest.approx(val, rel=1e-5)


@pytest.mark.slow
def test_finf_equals_f_min_where_the_report_says_so(grasps, orders):
    """The report's claim evaluator says at which s ||f||_inf = f_min; re-solve each with ECOS."""
    from synergrasp.paper.report import build_context, default_claims_path
    from synergrasp.paper.report.claims import evaluate_claim, load_claims

    g = grasps["cherry"]
    tables = {"cherry_order": orders["cherry"]}
    ctx = build_context(tables, quick=True)
    row = evaluate_claim(
        "cherry/results/psi_f_inf/plateau_for_s>=3", ctx, load_claims(default_claims_path())
    )
    ours, verdict = row["ours"], row["verdict"]
    assert ours.startswith("||f||_inf = f_min = 0.1 N at s = ")
    lo, hi = (int(v) for v in ours.rsplit("= ", 1)[1].split(".."))
    d = _curve(orders["cherry"], "finf")
    for s in range(1, 16):
        v = d["value"].get(s, math.nan)
        if lo <= s <= hi:
            m = g.internal_forces(first=s)
            st, ref, _ = cvx_gfo(
                m.E_s, np.zeros(g.c), g.contact_types, g.mu, g.mu_t, g.f_min, math.inf, "finf"
            )
            assert st == "optimal" and ref == pytest.approx(g.f_min, rel=1e-6)
            assert v == pytest.approx(g.f_min, rel=1e-6)
        else:
            assert math.isnan(v) or v > g.f_min * (1 + 1e-6)
    assert verdict == ("matches" if lo == 3 and hi == 15 else "differs")


def test_finf_never_below_f_min(orders):
    for df in orders.values():
        v = df[df.cost == "finf"]["value"].dropna()
        assert np.all(v >= 0.1 * (1 - 1e-7))
        nmin = df[df.status == "optimal"]["f_n_min"]
        assert np.all(nmin >= 0.1 * (1 - 1e-6))


@pytest.mark.slow
def test_subset_counts_equal_a_brute_force_recount(grasps):
    """Force closure of every subset re-decided with ECOS on F S (no basis, no shared cones)."""
    g = grasps["cherry"]
    pool, sizes = range(5, 16), (1, 2)
    df = subset_study(g, pool, sizes)
    F = internal_force_map(g.G, g.J, g.K)
    import itertools

    fc_ref = {}
    values_ref = {}
    for k in sizes:
        for sub in itertools.combinations(pool, k):
            FS = F @ g.S_full[:, [i - 1 for i in sub]]
            st, t = cvx_margin(FS, g.contact_types, g.mu, g.mu_t)
            label = ",".join(f"S{i}" for i in sub)
            fc_ref[label] = st.startswith("optimal") and t > 1e-6  # ECOS: "optimal_inaccurate" too
            if fc_ref[label]:
                m = g.internal_forces(subset=list(sub))
                _, val, _ = cvx_gfo(
                    m.E_s, np.zeros(g.c), g.contact_types, g.mu, g.mu_t, g.f_min, math.inf, "f2"
                )
                values_ref[label] = val
    ours = dict(zip(df["synergies"], df["closure"] == FC, strict=True))
    assert ours == fc_ref
    summary = subset_summary(df).set_index("size")
    for k in sizes:
        labels = [lab for lab in fc_ref if lab.count("S") == k]
        n_fc = sum(fc_ref[lab] for lab in labels)
        assert summary.loc[k, "n_subsets"] == math.comb(11, k) == len(labels)
        assert summary.loc[k, "n_force_closure"] == n_fc
        vals = np.array([values_ref[lab] for lab in labels if fc_ref[lab]])
        if n_fc:
            assert summary.loc[k, "mean"] == pytest.approx(vals.mean(), rel=1e-5)
            best = min(values_ref[lab] for lab in labels if fc_ref[lab])
            ties = [lab for lab in labels if fc_ref[lab] and values_ref[lab] <= best * (1 + 1e-6)]
            assert summary.loc[k, "best"] == ties[0]  # first in enumeration order
        if n_fc > 1:
            assert summary.loc[k, "variance"] == pytest.approx(vals.var(ddof=1), rel=1e-4)
    assert sum(fc_ref.values()) > 0  # the recount is not vacuous


@pytest.mark.parametrize("name", ["cherry", "ashtray"])
def test_reverse_and_single_consistent_with_sweep(name, grasps, orders):
    g = grasps[name]
    df = orders[name]
    single = single_synergy_study(g).set_index("synergy")
    fwd, rev = _curve(df, "f2"), _curve(df, "f2", order="reverse")
    # one synergy: forward s = 1 is S1 alone, reverse s = 1 is S15 alone
    for row, i in ((fwd.loc[1], 1), (rev.loc[1], 15)):
        assert row["closure"] == single.loc[i, "closure"]
        assert row["margin"] == pytest.approx(single.loc[i, "margin"], rel=1e-9, abs=1e-12)
        assert (math.isnan(row["value"]) and math.isnan(single.loc[i, "value"])) or row[
            "value"
        ] == pytest.approx(single.loc[i, "value"], rel=1e-7)
    # all fifteen, either order: the same subspace, the same optimum
    assert rev.loc[15, "e_s"] == fwd.loc[15, "e_s"]
    assert rev.loc[15, "value"] == pytest.approx(fwd.loc[15, "value"], rel=1e-6)
    # the reverse order engages S15, S14, ...: the labels say so
    assert rev.loc[2, "synergies"] == "S15,S14"
    # single-synergy statuses are the size-1 subsets of all fifteen
    sub1 = subset_study(g, range(1, 16), [1]).set_index("synergies")
    for i in range(1, 16):
        assert sub1.loc[f"S{i}", "closure"] == single.loc[i, "closure"]


def test_engagement_orders():
    assert engagement("forward", 4) == [[1], [1, 2], [1, 2, 3], [1, 2, 3, 4]]
    assert engagement("reverse", 3) == [[3], [3, 2], [3, 2, 1]]


def test_centre_sweep_recomputes_contacts(grasps):
    g = grasps["cherry"]
    df = centre_sweep(g, costs=("f2",))
    assert set(df["variant"]) == {
        "nominal",
        "x+5 mm",
        "x-5 mm",
        "y+5 mm",
        "y-5 mm",
        "z+5 mm",
        "z-5 mm",
    }
    nominal = df[df.variant == "nominal"].set_index("s")["value"]
    ref = CaseModel.of(g).evaluate([1, 2, 3], ("f2",))[0]["value"]
    assert nominal[3] == pytest.approx(ref, rel=1e-9)
    moved = CaseModel.of(g, p_PE=g.p_PE + np.array([0.005, 0.0, 0.0])).grasp
    for c0, c1 in zip(g.resolved_contacts, moved.resolved_contacts, strict=True):
        # the normal follows the centre (a fingertip-end contact point may stay where it is)
        assert np.linalg.norm(c1.normal - c0.normal) > 1e-3
        d = moved.p_PE - c1.p_PC
        np.testing.assert_allclose(c1.normal, d / np.linalg.norm(d), atol=1e-12)


def test_barrier_rows_are_the_barrier_results(grasps):
    """The barrier table is synergrasp.forces.barrier's result at the grasp level, and adds up."""
    import dataclasses

    from synergrasp.forces.barrier import barrier_quality

    g = grasps["cherry"]
    df = barrier_sweep(g, [{"group": "nominal", "label": "nominal"}], s_max=4)
    ok = df[df["status"] == "optimal"]
    assert len(ok) >= 1
    g2 = dataclasses.replace(g, mu=0.5, f_min=1.0, f_max=30.0)
    for _, row in ok.iterrows():
        ref = barrier_quality(g2, first=int(row["s"]), eps=1e-5)
        assert row["V"] == pytest.approx(ref.V, rel=1e-8)
        assert row["V_f"] + row["V_m"] + row["V_M"] == pytest.approx(row["V"], rel=1e-12)
        th = [row[f"theta_{i}"] for i in (1, 2, 3)]
        assert row["Theta"] == pytest.approx(sum(th), rel=1e-12)
        assert max(row[f"psi_{k}_{i}"] for k in "fmM" for i in (1, 2, 3)) < 0.0
        assert row["quality"] == pytest.approx(1.0 / row["V"])


def test_barrier_infeasible_is_a_status(grasps):
    g = grasps["ashtray"]
    df = barrier_sweep(g, [{"group": "mu", "label": "mu = 0.4", "mu": 0.4, "f_min": 5.0}], s_max=3)
    assert set(df["status"]) == {"no_strictly_feasible_start"}
    assert df["V"].isna().all()


def test_order_sweep_table_columns(orders):
    df = orders["cherry"]
    assert isinstance(df, pd.DataFrame)
    for col in (
        "layout",
        "variant",
        "k_ss",
        "k_stru",
        "order",
        "s",
        "synergies",
        "e_s",
        "closure",
        "margin",
        "cost",
        "status",
        "value",
    ):
        assert col in df.columns
    assert set(df["k_ss"]) == {0.1, 0.025}


def test_cherry_s1_alone_reference(grasps, orders):
    """The shipped cherry (Santello mean posture): S1 alone force-closure, ||f||_2 = 0.289 N
    (paper 0.284 N), re-solved with ECOS; ||f||_inf at s = 1 too."""
    g = grasps["cherry"]
    m = g.internal_forces(first=1)
    for cost in ("f2", "finf"):
        d = _curve(orders["cherry"], cost)
        assert d.loc[1, "closure"] == FC
        st, ref, _ = cvx_gfo(
            m.E_s, np.zeros(g.c), g.contact_types, g.mu, g.mu_t, g.f_min, math.inf, cost
        )
        assert st == "optimal" and d.loc[1, "value"] == pytest.approx(ref, rel=1e-5)
    assert _curve(orders["cherry"], "f2").loc[1, "value"] == pytest.approx(0.2892, abs=5e-4)
    # the ashtray (selected from the contact enumeration on S1-alone closure) is force-closure
    # with S1 alone; its ||f||_2 there re-solved with ECOS
    a = grasps["ashtray"]
    d = _curve(orders["ashtray"], "f2")
    assert d.loc[1, "closure"] == FC
    ma = a.internal_forces(first=1)
    st, ref, _ = cvx_gfo(
        ma.E_s, np.zeros(a.c), a.contact_types, a.mu, a.mu_t, a.f_min, math.inf, "f2"
    )
    assert st == "optimal" and d.loc[1, "value"] == pytest.approx(ref, rel=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("layout", ["cherry", "ashtray"])
def test_batched_subset_study_equals_the_single_problem_path(grasps, layout):
    """subset_study (batched path) gives CaseModel.evaluate's rows (Clarabel path), subset by subset:
    same e_s and statuses, margins and optima to 1e-6 relative."""
    g = grasps[layout]
    pool, sizes = range(1, 16), (1, 2, 14, 15)
    costs = ("f2", "finf", "eta2")
    df = subset_study(g, pool, sizes, costs)
    case = CaseModel.of(g)
    import itertools

    n_fc = 0
    for k in sizes:
        for sub in itertools.combinations(pool, k):
            ref = case.evaluate(sub, costs)
            got = df[df["synergies"] == ",".join(f"S{i}" for i in sub)].set_index("cost")
            for r in ref:
                row = got.loc[r["cost"]]
                assert (row["e_s"], row["closure"], row["status"]) == (
                    r["e_s"],
                    r["closure"],
                    r["status"],
                )
                if not math.isnan(r["margin"]):
                    assert row["margin"] == pytest.approx(r["margin"], rel=1e-6, abs=1e-8)
                if not math.isnan(r["value"]):
                    n_fc += 1
                    assert row["value"] == pytest.approx(r["value"], rel=1e-6)
                    assert row["f_n_min"] == pytest.approx(r["f_n_min"], rel=1e-5, abs=1e-7)
    assert n_fc > 20  # the comparison covers optima, not only statuses
