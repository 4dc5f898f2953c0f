"""``synergrasp reproduce --quick``: the report, its figures, results.json and the tables."""

import base64
import io
import json
import re
from contextlib import redirect_stdout

import pandas as pd
import pytest

from synergrasp.cli.app import main
from synergrasp.paper.layouts import LAYOUT_NAMES, layout_path
from synergrasp.paper.report import default_claims_path
from synergrasp.paper.report.claims import EVALUATORS, claim_paths, load_claims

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
    assert set(EVALUATORS) == set(paths)
    verdicts = [c["verdict"] for c in results["claims"]]
    assert set(verdicts) <= {"matches", "differs", "not comparable"}
    assert results["claims_summary"] == {v: verdicts.count(v) for v in results["claims_summary"]}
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
