"""``synergrasp reproduce --quick``: the report, its figures, results.json and the tables."""

import base64
import io
import json
import re
from contextlib import redirect_stdout

import numpy as np
import pandas as pd
import pytest

from synergrasp.cli.app import main
from synergrasp.paper.layouts import LAYOUT_NAMES, layout_path
from synergrasp.paper.report import default_claims_path
from synergrasp.paper.report.claims import RULES, claim_paths, load_claims

# the module fixture runs the whole reduced reproduce (about 100 s on a loaded machine)
pytestmark = pytest.mark.slow

PNG = b"\x89PNG\r\n\x1a\n"
PAPER_FIGURES = [f"fig{n:02d}" for n in range(5, 20)]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(["reproduce", "--out", str(out), "--quick", "--no-progress"])
    assert rc == 0
    return out, buf.getvalue()


def test_outputs_exist(run):
    out, stdout = run
    assert (out / "report.html").is_file()
    assert (out / "results.json").is_file()
    for key in PAPER_FIGURES:
        assert (out / "figures" / f"{key}.png").read_bytes().startswith(PNG)
    tables = sorted(p.stem for p in (out / "tables").glob("*.parquet"))
    for layout in LAYOUT_NAMES:
        for study in ("order", "centre", "single", "subsets_paper", "subsets_all", "barrier"):
            assert f"{layout}_{study}" in tables
    assert not list((out / "tables").glob("*.tmp"))
    assert "claims:" in stdout and "match" in stdout


def test_every_image_is_an_embedded_png(run):
    out, _ = run
    html = (out / "report.html").read_text("utf-8")
    imgs = re.findall(r"<img\b[^>]*>", html)
    results = json.loads((out / "results.json").read_text("utf-8"))
    assert len(imgs) == len(results["figures"]) >= len(PAPER_FIGURES)
    for tag in imgs:
        m = re.search(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", tag)
        assert m, tag[:80]
        assert base64.b64decode(m.group(1)).startswith(PNG)
    # nothing to fetch from a network or from other files
    assert not re.search(r"(src|href)=['\"](https?:)?//", html)
    assert "<script" not in html and "<link" not in html


def test_results_json_structure_matches_analyze(run, capsys):
    out, _ = run
    results = json.loads((out / "results.json").read_text("utf-8"))
    keys = ["c", "n", "s", "rank_G", "h", "e", "e_s", "p", "p_s"]
    for layout in LAYOUT_NAMES:
        assert main(["analyze", "--json", str(layout_path(layout))]) == 0
        analyzed = json.loads(capsys.readouterr().out)
        assert {k: results["layouts"][layout][k] for k in keys} == {k: analyzed[k] for k in keys}
    assert results["layouts"]["cherry"]["c"] == 9 and results["layouts"]["ashtray"]["h"] == 12


def test_claims_table_covers_every_claim(run):
    out, _ = run
    results = json.loads((out / "results.json").read_text("utf-8"))
    paths = [p for p, _ in claim_paths(load_claims(default_claims_path()))]
    assert [c["path"] for c in results["claims"]] == paths
    assert set(RULES) == set(paths)
    summary = results["claims_summary"]
    for section, words in (
        ("result", ("matches", "differs", "not comparable")),
        ("input", ("same", "different", "not comparable")),
    ):
        verdicts = [c["verdict"] for c in results["claims"] if c["section"] == section]
        assert set(verdicts) <= set(words)
        assert summary[section + "s"] == {v: verdicts.count(v) for v in words}
    # inputs (values, units, definitions taken from the paper) are never counted as matches
    inputs = {c["path"] for c in results["claims"] if c["section"] == "input"}
    assert {"common/units/force", "cherry/results/V_cost/params/mu", "cherry/c"} <= inputs
    assert "cherry/rank_G" not in inputs
    assert sum(summary["results"].values()) + sum(summary["inputs"].values()) == len(paths)
    _, stdout = run
    r = summary["results"]
    assert (
        f"of the paper's {sum(r.values())} result claims: {r['matches']} match, "
        f"{r['differs']} differ, {r['not comparable']} not comparable"
    ) in stdout
    assert all(c["reason"] and c["ours"] for c in results["claims"])
    html = (out / "report.html").read_text("utf-8")
    # the claims table comes first, after the reconstruction note
    assert html.index("Reconstruction.") < html.index("Claims of the paper") < html.index("<img")


def test_report_numbers_are_in_results_json(run):
    """The subset counts the report shows are those of the Parquet tables."""
    out, _ = run
    results = json.loads((out / "results.json").read_text("utf-8"))
    df = pd.read_parquet(out / "tables" / "ashtray_subsets_paper.parquet")
    d = df[df["cost"] == "f2"]
    for row in results["subsets"]["ashtray"]["without_S1_S4"]:
        g = d[d["size"] == row["size"]]
        assert row["n_subsets"] == len(g)
        assert row["n_force_closure"] == int((g["closure"] == "force_closure").sum())
    for f in results["figures"]:
        assert f["paper"] and f["ours"]
        assert (out / f["file"]).is_file()


def test_bad_out_is_one_line_exit_2(tmp_path, capsys):
    f = tmp_path / "file.txt"
    f.write_text("x")
    assert main(["reproduce", "--out", str(f), "--quick", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out: expected a directory" in err[0]


def test_claims_used_for_the_selection_are_marked(run):
    """Both reconstructions were selected on S1-alone force closure (the ashtray's from the
    contact enumeration): that claim is never a match for either layout. The candidate tables
    are in results.json, the Parquet tables and the report."""
    out, _ = run
    results = json.loads((out / "results.json").read_text("utf-8"))
    claims = {c["path"]: c for c in results["claims"]}
    c = claims["cherry/results/psi_f_inf/s=1"]
    assert c["verdict"] == "not comparable" and "used to select the reconstruction" in c["reason"]
    c = claims["cherry/results/psi_f_2norm/s=1 (S1 only)"]
    assert c["reason"].startswith("S1-alone closure was used to select the reconstruction")
    assert "the value is a test" in c["reason"]
    marked = {p.split("/")[0] for p, c in claims.items() if "used to select" in c["reason"]}
    assert marked == {"cherry", "ashtray"}
    for c in claims.values():
        if "used to select" in c["reason"]:
            assert c["verdict"] != "matches" or "is a test" in c["reason"]
    for layout, family in (("cherry", "rule"), ("ashtray", "enumerated")):
        rows = results["layout_candidates"][layout]
        assert sum(r["selected"] for r in rows) == 1
        assert all(r["criterion_met"] is True for r in rows)
        sel = next(r for r in rows if r["selected"])
        assert (sel["s1_fc"], sel["family"]) == (True, family)
        df = pd.read_parquet(out / "tables" / f"{layout}_candidates.parquet")
        assert len(df) == len(rows) and int(df["selected"].sum()) == 1
    proc = claims["common/grasp_layout_procedure"]["ours"]
    assert "cherry: alpha = 0, thumb syngrasp, CG = distal-point centroid" in proc
    assert "ashtray: limbs thumb2 thumb3 index3 middle3 ring2 little4; alpha = 0" in proc
    html = (out / "report.html").read_text("utf-8")
    assert "Candidate reconstructions and the selection" in html
    assert "no candidate met the criterion" not in html


# ---- every claim's verdict can move: each paper value perturbed in a copy of the claims file ----
_WO = "ashtray/results/without_S1_to_S4 (combinatorial search over S5..S15, 11 synergies)"
#: Text claims: (old, new) replaced in the paper's text, or the whole new value.
TEXT_PERTURBATIONS = {
    "common/hand": ("15-DoF", "20-DoF"),
    "common/synergies": ("15x15", "15x12"),
    "common/units/force": "mm",
    "common/units/length": "N",
    "common/units/stiffness_contact": "N mm/rad",
    "common/units/stiffness_joint": "N/mm",
    "common/stiffness_model": ("J Cq J^T", "J Cq J"),
    "common/table4_nominal/contact_type": "SF (soft finger, 4 components per contact)",
    "common/gfo_problem_eq34": ("we = 0", "we = 1"),
    "common/costs": ["||f||_2", "||f||_inf", "||tau||_1", "||eta||_2"],
    "common/solver_used_in_paper": "Clarabel; V(y) minimised with Nelder-Mead",
    "common/grasp_layout_procedure": ["contact point on each limb: the point nearest to CG"],
    "common/contact_frame": ("normal of the fingertip", "normal of the object"),
    "common/V_barrier/psi_friction": ("^-1/2", "^-1"),
    "common/V_barrier/psi_min": "f_ij3 - fmin",
    "common/V_barrier/psi_max": ("- fmax", "- 2 fmax"),
    "common/V_barrier/V_ij": ("b = 4/eps^3", "b = 5/eps^3"),
    "common/V_barrier/quality_index": "2/V(y*)",
    "common/V_barrier/eps_tested": ("1e-3 ... 1e-7", "1e-2 ... 1e-9"),
    "cherry/type": "power grasp",
    "cherry/contacts": ("middle", "ring"),
    "cherry/results/psi_f_2norm/s=1 (S1 only)": ("0.284 N", "0.4 N"),
    "cherry/results/psi_f_2norm/trend": ("e = 3", "e = 4"),
    "cherry/results/single_synergy_force_closure": "only S1",
    "cherry/results/psi_f_inf/s=1": "not force closure",
    "cherry/results/psi_f_inf/plateau_for_s>=3": ("0.1 N", "0.2 N"),
    "cherry/results/psi_eta": ("increases", "decreases"),
    "cherry/results/psi_tau": ("similar", "unlike"),
    "cherry/results/V_cost/trend": "V decreases for s=2..3 then constant; dominant term V_mu "
    "(friction); index contact angle theta_2 decreases most; Theta does not follow V",
    "cherry/results/V_sensitivity": ("1 -> 10 N", "1 -> 20 N"),
    "cherry/results/CG_sensitivity": ("unchanged", "changed"),
    "cherry/results/stiffness_sensitivity": "mu varied",
    "ashtray/type": "precision grasp",
    "ashtray/contacts": "thumb, index, middle",
    "ashtray/results/psi_f_2norm": ("1<=s<=2, lighter 2<s<=4", "1<=s<=4, lighter 4<s<=12"),
    "ashtray/results/single_synergy_force_closure": "only S1, S2",
    "ashtray/results/not_force_closure_at_s=1": ("kss = 25", "kss = 30"),
    "ashtray/results/CG_sensitivity": ("s < 3", "s < 1"),
    f"{_WO}/dim_1_2_3": "1 force-closure subset",
    f"{_WO}/dim_4/subset": [],
    f"{_WO}/dim_5/best": None,  # ours (see below)
    f"{_WO}/dim_6/best_as_printed": ["S5", "S7", "S9", "S11", "S13", "S15"],
    f"{_WO}/dim_6/note": ("=462", "=460"),
    "ashtray/results/V_cost/mu_sweep/result": ("s>=4", "s>=3"),
    "ashtray/results/V_cost/fmin_fmax_sweep": ("lowers", "raises"),
}


def _perturbed(path, value, row):
    """A value of the same kind as ``value`` that the claim's rule must judge differently."""
    if path in TEXT_PERTURBATIONS:
        p = TEXT_PERTURBATIONS[path]
        if p is None:  # the paper's value replaced by ours
            return row["ours"].split(", ")
        if isinstance(p, tuple):
            assert p[0] in value, (path, p[0])
            return value.replace(*p)
        return p
    if value is None:  # not published: any value of our shape is a different one
        return np.zeros_like(np.asarray(json.loads(row["ours"]), float)).tolist()
    if isinstance(value, list):
        return [value[0] + 1, *value[1:]]
    if isinstance(value, str) and value.endswith("%") and row["verdict"] == "differs":
        return row["ours"]
    assert isinstance(value, int | float), f"{path}: give a perturbation in TEXT_PERTURBATIONS"
    if row["verdict"] in ("matches", "same"):
        return type(value)(value * 1.5 + 1)
    if row["ours"] == "undefined":  # e.g. a variance of one value: only "no value" moves it
        return None
    return float(re.search(r"[-\d.]+(?:e[-+]?\d+)?", row["ours"].split(": ")[-1]).group(0))


def test_every_verdict_moves_when_its_paper_value_is_perturbed(run):
    """Every paper value is read from the claims file and every rule can come out either way:
    each claim's value perturbed in a copy of the file moves that claim's verdict."""
    import copy

    from synergrasp.paper.report import build_context
    from synergrasp.paper.report.claims import evaluate_claim

    out, _ = run
    tables = {p.stem: pd.read_parquet(p) for p in (out / "tables").glob("*.parquet")}
    ctx = build_context(tables, quick=True)
    claims = load_claims(default_claims_path())
    results = json.loads((out / "results.json").read_text("utf-8"))
    rows = {r["path"]: r for r in results["claims"]}
    stuck = []
    for path, value in claim_paths(claims):
        before = evaluate_claim(path, ctx, claims)
        assert before == rows[path]
        bad = copy.deepcopy(claims)
        node = bad
        keys = path.split("/")
        for k in keys[:-1]:
            node = node[k]
        if path == f"{_WO}/dim_4/||f||_2":  # ours is undefined for the paper's subset: ask for
            node["subset"] = rows[f"{_WO}/dim_5/best"]["ours"].split(",")  # one we have
            node[keys[-1]] = float(rows[f"{_WO}/dim_5/best_||f||_2"]["ours"].split()[0])
        else:
            node[keys[-1]] = _perturbed(path, value, before)
        after = evaluate_claim(path, ctx, bad)
        if after["verdict"] == before["verdict"]:
            stuck.append((path, before["verdict"], node[keys[-1]]))
    assert not stuck, stuck


def test_progress_is_weighted_and_full_only_at_the_end():
    """The bar counts estimated seconds: a task's units advance its weight pro rata, never past
    it (a task reporting more units than planned stays at its share), a task reporting nothing
    jumps to its share when it ends, and the bar reaches its total only with the last task."""
    from synergrasp.paper.studies import plan, run_studies, total_weight
    from synergrasp.paper.studies.run import Task

    class Bar:
        n, history = 0.0, []

        def update(self, w):
            self.n += w
            self.history.append(self.n)

        def set_postfix_str(self, s):
            pass

    def chatty(g, p):
        p(3)  # 3 of 10 units: 30% of the weight
        assert bar.n == pytest.approx(1.5)
        p(20)  # more than planned: capped at the task's weight
        assert bar.n == pytest.approx(5.0)
        return pd.DataFrame({"x": [1]})

    tasks = [
        Task("cherry_a", "cherry", 10, chatty, cost=5.0),
        Task("cherry_b", "cherry", 4, lambda g, p: pd.DataFrame({"x": [2]}), cost=1.0),
    ]
    bar = Bar()
    tables = run_studies(None, progress=bar, tasks=tasks)
    assert sorted(tables) == ["cherry_a", "cherry_b"]
    assert bar.n == pytest.approx(total_weight(tasks)) == pytest.approx(6.0)
    assert all(h < 6.0 - 1e-9 for h in bar.history[:-1])
    # the full run checks the shipped enumeration screen (a sample) instead of running it
    quick = {t.key: t for t in plan(quick=False)}
    full = {t.key: t for t in plan(quick=False, full_enumeration=True)}
    assert "ashtray_enumeration_check" in quick and "ashtray_enumeration_screen" not in quick
    assert full["ashtray_enumeration_screen"].units == 24300
    assert (
        full["ashtray_enumeration_screen"].weight > 20 * quick["ashtray_enumeration_check"].weight
    )
