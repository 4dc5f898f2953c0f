"""Grasp planning: the evaluation pipeline, the searches, persistence and resume, grasp files."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("coal")
pytest.importorskip("cma")
pytest.importorskip("pyarrow")

from synergrasp import force_closure
from synergrasp.cli import main
from synergrasp.errors import InputError
from synergrasp.objects import TOLERANCE, CapsuleLinks, contacts_from_geometry
from synergrasp.plan import (
    SearchSpace,
    parse_object,
    plan_grasps,
    popsize,
    read_candidates,
    reevaluate_file,
    split_budget,
)
from synergrasp.plan.planner import make_problem
from synergrasp.plan.space import rotation_matrix

#: The planner's template grasp file (examples/grasps/plan_paradigmatic.toml).
TEMPLATE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"
GRASP = TEMPLATE.read_text()
SPHERE = "sphere:r=0.035,mass=0.1"
CYLINDER = "cylinder:r=0.02,l=0.10,axis=1x0x0"
BOX = "box:size=0.04x0.04x0.04"


@pytest.fixture(scope="module")
def grasp_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("plan") / "hand.toml"
    p.write_text(GRASP)
    return p


def test_space_decodes_to_bounds_and_rotations():
    sp = SearchSpace(3, sigma_range=0.5, position_range=0.01, rotation="roll", roll_axis=(0, 0, 2))
    assert sp.dim == 7 and sp.names[-1] == "roll"
    d = sp.decode([1, -1, 0.5, 1, 0, -1, 0.5])
    np.testing.assert_allclose(d.sigma, [0.5, -0.5, 0.25])
    np.testing.assert_allclose(d.dp, [0.01, 0, -0.01])
    np.testing.assert_allclose(d.omega, [0, 0, np.pi / 4])
    # Rodrigues against the analytic rotation about z
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    np.testing.assert_allclose(
        rotation_matrix(d.omega), [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15
    )
    assert split_budget(10, 3) == [4, 3, 3] and popsize(7) == 9


def test_object_specs_and_their_errors(tmp_path):
    c = np.array([0.0, 0.07, -0.05])
    cyl = parse_object("cylinder:r=0.02,l=0.1,axis=1x0x0,at=0x0.08x-0.06", c)
    np.testing.assert_allclose(cyl.X_PO[:3, 2], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(cyl.centre, [0, 0.08, -0.06])
    np.testing.assert_allclose(cyl.geom.size, [0.02, 0.05])
    box = parse_object("box:size=0.02x0.04x0.06,mass=0.2", c)
    np.testing.assert_allclose(box.geom.size, [0.01, 0.02, 0.03])
    np.testing.assert_allclose(box.w_E(), [0, 0, 0.2 * 9.80665, 0, 0, 0])
    toml = tmp_path / "obj.toml"
    toml.write_text('[object]\nshape = "sphere"\nradius = 0.03\nposition = [0, 0.1, 0]\n')
    sph = parse_object(str(toml), c)
    assert sph.geom.size[0] == 0.03 and np.all(sph.centre == [0, 0.1, 0])
    with pytest.raises(InputError, match=r"--object cylinder: expected r, l, missing l; e\.g\."):
        parse_object("cylinder:r=0.02", c)
    with pytest.raises(InputError, match="expected a shape sphere, cylinder, capsule, box"):
        parse_object("cone:r=1", c)
    with pytest.raises(InputError, match="expected key=value with a key among"):
        parse_object("sphere:radius=0.03", c)


def test_pipeline_rejects_with_reasons_and_accepts_force_closure(grasp_file):
    problem, _, _ = make_problem(grasp_file, SPHERE, 2, "margin")
    assert problem.space.rotation == "fixed" and problem.space.dim == 5  # a sphere: no turn
    # an object out of reach; one that fills the hand
    far, _, _ = make_problem(grasp_file, "sphere:r=0.01,at=0.2x0.3x-0.3", 2, "margin")
    ev = far.evaluate(np.zeros(5))
    assert ev.status == "no_contact" and ev.reason == "no finger link touches the object"
    assert ev.loss > 1000 and np.isnan(ev.quality)
    inside, _, _ = make_problem(grasp_file, "sphere:r=0.05,at=-0.01x0.05x-0.03", 2, "margin")
    ev = inside.evaluate(np.zeros(5))
    assert ev.status in ("closing", "penetration")
    assert "penetrat" in ev.reason or "inside the object" in ev.reason
    # an accepted candidate (found by a seeded search): force-closure, contacts on the sphere
    u_ok = np.array([0.86, 0.0, -0.5, 0.83, 0.07])
    ev = problem.evaluate(u_ok)
    assert ev.status == "ok", ev.reason
    fc = force_closure(ev.grasp, first=2)
    assert fc.is_force_closure and ev.quality == pytest.approx(fc.margin, rel=1e-12)
    assert ev.rank_G == 6 and ev.e_s >= 1
    for ct in ev.contacts:
        assert np.linalg.norm(ct.p_PC - ev.grasp.p_PE) == pytest.approx(0.035, abs=1e-9)
    dec = problem.space.decode(u_ok)
    np.testing.assert_allclose(ev.grasp.p_PE, np.array([-0.01, 0.075, -0.06]) + dec.dp)
    again = contacts_from_geometry(
        CapsuleLinks(ev.grasp.hand)(ev.posture), problem.placed_object(dec.dp, dec.omega)
    )
    assert again.max_penetration <= TOLERANCE
    # the weight of the sphere is in w_E: G f = w_E with the barrier's forces
    bar, _, _ = make_problem(grasp_file, SPHERE, 2, "barrier")
    ev = bar.evaluate(u_ok)
    np.testing.assert_allclose(ev.grasp.G @ ev.f, [0, 0, 0.1 * 9.80665, 0, 0, 0], atol=1e-9)


@pytest.mark.parametrize("obj", [SPHERE, CYLINDER, BOX])
def test_planner_returns_force_closure_grasps_that_reevaluate(grasp_file, tmp_path, obj):
    res = plan_grasps(
        grasp_file, obj, 2, "barrier", budget=30, seed=0, out=tmp_path, restarts=1, n_best=2
    )
    assert res.best, res.reasons
    df = read_candidates(tmp_path)
    assert len(df) == 30 and set(df["status"]) <= {
        "ok",
        "not_closure",
        "closing",
        "penetration",
        "no_contact",
        "no_quality",
    }
    assert (df.loc[df["status"] != "ok", "reason"].str.len() > 0).all()
    assert res.best_quality == pytest.approx(
        df.loc[df["status"] == "ok", "quality"].max(), rel=1e-12
    )
    for b in res.best:
        assert force_closure(b.grasp, first=2).is_force_closure
        status, value, _ = reevaluate_file(b.path, "barrier", 2)
        assert status == "ok" and value == pytest.approx(b.quality, rel=1e-9, abs=1e-12)
    ranking = json.loads((tmp_path / "ranking.json").read_text())
    assert [g["quality"] for g in ranking["grasps"]] == [b.quality for b in res.best]
    # each file re-evaluates to the quality the search stored for its candidate (Parquet)
    for b, g in zip(res.best, ranking["grasps"], strict=True):
        assert b.path is not None and g["file"] == b.path.name
        _, value, _ = reevaluate_file(b.path, "barrier", 2)
        assert value == pytest.approx(g["stored_quality"], rel=1e-9)
    if obj == SPHERE and importlib.util.find_spec("plotly"):
        from synergrasp.view.gallery import plan_gallery

        page = plan_gallery(res).read_text()
        assert page.count("<h2>Rank ") == len(res.best) and "mesh3d" in page
        assert f"{res.best[0].quality:.9g} N^2" in page


def test_seeded_runs_repeat_and_resume_loses_nothing(grasp_file, tmp_path):
    kw = {"budget": 24, "seed": 3, "restarts": 2, "n_best": 1}
    a = plan_grasps(grasp_file, SPHERE, 2, "f2", out=tmp_path / "a", **kw)
    b = plan_grasps(grasp_file, SPHERE, 2, "f2", out=tmp_path / "b", **kw)
    da, db = read_candidates(a.out), read_candidates(b.out)
    np.testing.assert_array_equal(np.stack(da["u"]), np.stack(db["u"]))
    np.testing.assert_array_equal(da["loss"], db["loss"])
    assert a.evaluated == 24 and a.replayed == 0
    # kill: drop the last round's file (generation 1 of both restarts, 4 candidates each: the
    # budget's cut); resume evaluates exactly those
    files = sorted((a.out / "candidates").glob("round-*.parquet"))
    assert len(files) == 2
    lost = sum(len(read_candidates_file(p)) for p in files[-1:])
    assert lost == 8
    for p in files[-1:]:
        p.unlink()
    (a.out / "candidates" / ".round-000-00001.parquet.1.tmp").write_text("partial")
    with pytest.raises(InputError, match="already holds a plan; pass --resume"):
        plan_grasps(grasp_file, SPHERE, 2, "f2", out=a.out, **kw)
    c = plan_grasps(grasp_file, SPHERE, 2, "f2", out=a.out, resume=True, **kw)
    assert c.evaluated == lost and c.replayed == 24 - lost
    dc = read_candidates(c.out)
    np.testing.assert_array_equal(np.stack(dc["u"]), np.stack(da["u"]))
    # re-evaluated generations agree to the solver's precision (a reused Clarabel solver and a
    # fresh one differ in the last digits); the replayed ones are the stored numbers
    np.testing.assert_allclose(dc["loss"], da["loss"], rtol=1e-9)
    assert list(dc["status"]) == list(da["status"])
    assert c.best_quality == pytest.approx(a.best_quality, rel=1e-9)
    with pytest.raises(InputError, match=r"the plan changed since .* \(budget\)"):
        plan_grasps(grasp_file, SPHERE, 2, "f2", out=a.out, resume=True, **{**kw, "budget": 30})
    # random search: another sequence from the same seed
    r = plan_grasps(grasp_file, SPHERE, 2, "f2", out=tmp_path / "r", method="random", **kw)
    assert not np.array_equal(np.stack(read_candidates(r.out)["u"]), np.stack(da["u"]))


def test_restarts_evaluated_together_equal_restarts_one_by_one(grasp_file, tmp_path, monkeypatch):
    """The in-process search evaluates the restarts' next generations as one batch
    (``evaluate_generations``); with each generation evaluated on its own instead, the run asks
    the same candidates and gets the same losses and statuses."""
    from synergrasp.plan import cluster, evaluate

    kw = {"budget": 24, "seed": 5, "restarts": 3, "n_best": 1}
    a = plan_grasps(grasp_file, SPHERE, 2, "f2", out=tmp_path / "a", **kw)
    monkeypatch.setattr(
        cluster,
        "evaluate_generations",
        lambda problem, Us: [evaluate.evaluate_batch(problem, U) for U in Us],
    )
    b = plan_grasps(grasp_file, SPHERE, 2, "f2", out=tmp_path / "b", **kw)
    da, db = read_candidates(a.out), read_candidates(b.out)
    assert len(da) == 24 and sorted(set(da["restart"])) == [0, 1, 2]
    np.testing.assert_array_equal(np.stack(da["u"]), np.stack(db["u"]))
    np.testing.assert_allclose(da["loss"], db["loss"], rtol=1e-9)
    assert list(da["status"]) == list(db["status"])


def read_candidates_file(path):
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pandas()


def test_the_grasp_files_object_and_contact_search(tmp_path):
    """--object omitted: the file's [object] shape (with its mass and gravity) and the closing
    tolerance of [contact_search]; the written grasp file carries the object and re-evaluates."""
    p = tmp_path / "file.toml"
    p.write_text(
        GRASP.split("[[contacts]]")[0].replace(
            "[object]\ncentre = [-0.01, 0.075, -0.06]\n",
            '[object]\nshape = "sphere"\nradius = 0.035\nposition = [-0.01, 0.075, -0.06]\n'
            "mass = 0.1\ngravity = [0.0, -9.8, 0.0]\n",
        )
        + '[contact_search]\nmode = "close"\nsynergy = 1\ntolerance = 0.0008\n'
    )
    problem, _, described = make_problem(p, None, 2, "f2")
    assert problem.tolerance == 0.0008 and described["object"]["mass"] == 0.1
    res = plan_grasps(p, None, 2, "f2", budget=10, seed=2, out=tmp_path / "o", restarts=1, n_best=1)
    assert res.best, res.reasons
    b = res.best[0]
    np.testing.assert_allclose(b.grasp.w_E, [0, 0.1 * 9.8, 0, 0, 0, 0], atol=1e-15)
    from synergrasp.io.grasp_file import load_grasp_setup

    setup = load_grasp_setup(b.path)
    assert setup.object.geom.size[0] == 0.035 and setup.search is None
    np.testing.assert_array_equal(setup.grasp.w_E, b.grasp.w_E)
    status, value, _ = reevaluate_file(b.path, "f2", 2)
    assert status == "ok" and value == pytest.approx(b.quality, rel=1e-9)
    with pytest.raises(InputError, match=r"--object: expected an object spec .* got neither"):
        make_problem(_no_shape(tmp_path), None, 2, "f2")


def _no_shape(tmp_path):
    q = tmp_path / "no_shape.toml"
    q.write_text(GRASP)
    return q


def test_quality_errors(grasp_file, tmp_path):
    nofmax = tmp_path / "nofmax.toml"
    nofmax.write_text(GRASP.replace("f_max = 30.0\n", ""))
    with pytest.raises(InputError, match=r"quality barrier: expected a finite forces\.f_max"):
        plan_grasps(nofmax, SPHERE, 2, "barrier", budget=5, out=tmp_path / "b")
    with pytest.raises(InputError, match=r"synergies: expected k in 1\.\.15, got 16"):
        plan_grasps(grasp_file, SPHERE, 16, "f2", budget=5, out=tmp_path / "k")


def test_dask_restarts_give_the_in_process_candidates(grasp_file, tmp_path):
    """Five restarts on two workers: groups of three and two restarts, each group's next
    generations one task; the same candidates and losses as in this process."""
    pytest.importorskip("distributed")
    kw = {"budget": 30, "seed": 5, "restarts": 5, "n_best": 1}
    a = plan_grasps(grasp_file, SPHERE, 1, "margin", out=tmp_path / "a", **kw)
    d = plan_grasps(grasp_file, SPHERE, 1, "margin", out=tmp_path / "d", workers=2, **kw)
    da, dd = read_candidates(a.out), read_candidates(d.out)
    np.testing.assert_array_equal(np.stack(da["u"]), np.stack(dd["u"]))
    np.testing.assert_allclose(da["loss"], dd["loss"], rtol=1e-12)


def test_cli_plan_and_its_errors(grasp_file, tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(
        [
            "plan",
            str(grasp_file),
            "--object",
            SPHERE,
            "--synergies",
            "2",
            "--quality",
            "margin",
            "--budget",
            "8",
            "--restarts",
            "1",
            "--out",
            str(out),
            "--best",
            "1",
            "--no-progress",
        ]
    )
    text = capsys.readouterr().out
    assert code == 0 and "plan cma: 8 candidates (8 evaluated now, 0 read back)" in text
    assert len(read_candidates(out)) == 8
    code = main(
        [
            "plan",
            str(grasp_file),
            "--object",
            "cone:r=1",
            "--synergies",
            "2",
            "--budget",
            "8",
            "--out",
            str(tmp_path / "x"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "expected a shape sphere" in err
    shutil.rmtree(tmp_path / "x", ignore_errors=True)


def test_epsilon_quality_is_the_metrics_epsilon_of_the_returned_grasp(grasp_file, tmp_path):
    """--quality epsilon scores with synergrasp.metrics' L1 epsilon; the best grasp's file
    re-evaluates to it, and it equals ferrari_canny_linearised on that grasp computed here."""
    from synergrasp.io.grasp_file import load_grasp
    from synergrasp.metrics import ferrari_canny_linearised
    from synergrasp.metrics.indices import characteristic_length

    res = plan_grasps(grasp_file, SPHERE, 2, "epsilon", budget=12, seed=1, out=tmp_path / "e")
    assert res.best, "no force-closure grasp in 12 candidates"
    b = res.best[0]
    assert 0 < b.quality < 1
    g = load_grasp(b.path)
    pts = np.array([c.p_PC for c in g.resolved_contacts])
    eps = ferrari_canny_linearised(
        g.G,
        [c.type for c in g.resolved_contacts],
        g.mu,
        g.mu_t,
        characteristic_length(pts, g.p_PE),
        8,
        "l1",
    )
    assert eps.value == pytest.approx(b.quality, rel=1e-9)
