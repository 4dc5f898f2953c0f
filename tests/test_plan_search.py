"""The planner's optimisers (plan/search.py) on analytic losses: IPOP restarts, elitism and
the evaluation it starts at, the flat-fitness plateau, reproducibility, resume and the random
baseline's box and budget."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cma")

from synergrasp.plan import search
from synergrasp.plan.evaluate import REJECT
from synergrasp.plan.search import IPOP_FACTOR, Restart, converged, popsize

C = np.array([0.3, -0.2, 0.7, 0.1, -0.5])
#: The planner's template grasp file for the paradigmatic hand.
TEMPLATE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "plan_paradigmatic.toml"


def drive(st: Restart, loss) -> np.ndarray:
    """Ask and tell until the restart's budget is spent; every candidate asked, (N, d)."""
    asked = []
    while not st.done:
        U = st.ask()
        asked.append(U)
        st.tell(U, loss(U))
    return np.concatenate(asked)


def distance(U):
    return np.linalg.norm(U - C, axis=1)


def test_a_converged_run_is_followed_by_one_with_twice_the_population():
    """||u - c|| in d = 5: the first run converges to c (cma's tolfun/tolx stop), the next
    starts at a new point with 2 * popsize(5) = 16 and converges again; bit for bit repeatable."""
    st = Restart("cma", 5, 1, 0, 3000)
    U = drive(st, distance)
    assert len(U) == 3000 and np.all(np.abs(U) <= 1.0)
    assert len(st.runs) >= 2 and st.runs[0] == (0, popsize(5)) == (0, 8)
    first_gen, pop = st.runs[1]
    assert pop == IPOP_FACTOR * 8 == 16
    # the first run's generations are of 8, the second's of 16
    assert first_gen * 8 == sum(len(u) for u in np.split(U, np.cumsum([8] * first_gen))[:-1])
    d_first = distance(U[: first_gen * 8])
    assert d_first.min() < 1e-6  # the first run found c before it stopped
    assert distance(U[first_gen * 8 : first_gen * 8 + 16]).min() > 1e-3  # a fresh start
    assert distance(U[first_gen * 8 :]).min() < 1e-6
    again = drive(Restart("cma", 5, 1, 0, 3000), distance)
    np.testing.assert_array_equal(again, U)
    other = drive(Restart("cma", 5, 2, 0, 3000), distance)
    assert not np.array_equal(other, U)


def test_a_plateau_of_equal_penalties_does_not_end_the_run():
    """Generations whose every candidate costs the same penalty (as when every closing fails)
    make pycma stop on its function-value criteria (tolfun); that is no convergence, the run
    goes on. The same flat losses on accepted grasps (below REJECT) do end it."""
    st = Restart("cma", 8, 0, 0, 10_000)
    for _ in range(6):
        U = st.ask()
        st.tell(U, np.full(len(U), REJECT + 5.0))
        assert st.es is not None and "tolfun" in (st.es.stop() or {})
    assert st.runs == [(0, popsize(8))] and st.run == 0
    st.tell(st.ask(), np.full(10, -2.0))
    assert st.runs == [(0, 10), (7, 20)]
    assert converged({"tolx": 1e-11}, [REJECT + 5.0]) and not converged({}, [-2.0])


def test_elitism_keeps_the_best_grasp_against_a_generation_of_rejections(monkeypatch):
    """A generation with one good candidate, then one of rejections: the elitist mean stays
    nearer the good candidate than the comma-selection mean does (same seed, same samples)."""
    means = {}
    for elitist in (True, False):
        monkeypatch.setattr(search, "ELITIST_FROM", 0.0 if elitist else 1.0)
        st = Restart("cma", 5, 4, 0, 1000)
        U = st.ask()
        loss = np.full(len(U), 1005.0)
        loss[0] = -2.0  # the one accepted grasp
        st.tell(U, loss)
        good = U[0]
        V = st.ask()
        st.tell(V, np.full(len(V), 1002.0 + np.linspace(0, 0.5, len(V))))
        assert st.es is not None
        means[elitist] = np.linalg.norm(st.es.mean - good)
    assert means[True] < means[False]


def test_random_search_samples_the_same_box_and_budget_in_generations_of_popsize():
    st = Restart("random", 8, 3, 0, 205)
    sizes = []
    U = []
    while not st.done:
        u = st.ask()
        sizes.append(len(u))
        U.append(u)
        st.tell(u, np.zeros(len(u)))
    U = np.concatenate(U)
    assert sizes == [10] * 20 + [5] and popsize(8) == 10
    assert U.shape == (205, 8) and U.min() >= -1.0 and U.max() <= 1.0
    # uniform in the whole box: the mean and the variance of U(-1, 1) (1/3), 4 sigma bounds
    assert abs(U.mean()) < 4 * np.sqrt(1 / 3 / U.size)
    assert U.var() == pytest.approx(1 / 3, abs=0.04)
    np.testing.assert_array_equal(U[:10], np.random.default_rng([3, 0]).uniform(-1, 1, (10, 8)))


G0 = 4  # the generation in which the elitism tests' one grasp is found


def elite_loss(U: np.ndarray, gen: int) -> np.ndarray:
    """Generation ``gen``'s losses: rejected candidates improving generation by generation
    before G0 (each generation holds the run's best: nothing to prepend), a grasp in
    generation G0, rejected candidates only after it (the grasp found in G0 beats every later
    generation: pycma prepends it to each generation told elitist)."""
    d = 1e-4 * distance(U)
    if gen < G0:
        return REJECT + 5.0 - 0.01 * gen + d
    if gen == G0:
        return -2.0 + d
    return REJECT + 2.0 + d


def drive_elite(st: Restart, gens: int) -> tuple[list[np.ndarray], list[int]]:
    """``gens`` generations of :func:`elite_loss`: the asked candidates and the generations
    whose recombination pycma prepended the run's best to (``pop_sorted`` one longer)."""
    asked, prepended = [], []
    for gen in range(gens):
        U = st.ask()
        st.tell(U, elite_loss(U, gen))
        asked.append(U)
        assert st.es is not None and st.es.pop_sorted is not None
        if len(st.es.pop_sorted) == st.pop + 1:
            prepended.append(gen)
    return asked, prepended


@pytest.mark.parametrize(("elitist_from", "first"), [(80, 10), (81, 11), (88, 11), (89, 12)])
def test_elitism_starts_with_the_first_generation_at_or_after_its_evaluation(
    monkeypatch, elitist_from, first
):
    """Budget 160, d = 5 (generations of 8): with ELITIST_FROM = e / 160 elitism starts at
    evaluation e, i.e. with the first generation whose first candidate is evaluation >= e
    (0-based): the grasp found in generation G0 is prepended from that generation's tell on,
    not before. Until that generation's candidates the run is the never-elitist run, bit for
    bit; the always-elitist run leaves it after G0 + 1's tell."""
    gens, runs = first + 3, {}
    for name, frac in (("late", elitist_from / 160), ("never", 1.0), ("always", 0.0)):
        monkeypatch.setattr(search, "ELITIST_FROM", frac)
        st = Restart("cma", 5, 7, 0, 160)
        runs[name] = drive_elite(st, gens)
        assert st.elitist_from == {"late": elitist_from, "never": 160, "always": 0}[name]
    asked, prepended = runs["late"]
    assert prepended == list(range(first, gens))
    assert runs["never"][1] == [] and runs["always"][1] == list(range(G0 + 1, gens))
    for g in range(gens):
        assert np.array_equal(asked[g], runs["never"][0][g]) == (g <= first), g
        assert np.array_equal(asked[g], runs["always"][0][g]) == (g <= G0 + 1), g
    again = drive_elite(Restart("cma", 5, 7, 0, 160), gens)  # ELITIST_FROM = 0: always
    for a, b in zip(again[0], runs["always"][0], strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_replay_of_the_stored_losses_asks_the_same_candidates_across_the_switch():
    """--resume tells a fresh restart the stored losses: it asks the stored candidates again
    through the switch to elitism (search.ELITIST_FROM, evaluation 150 of 200: generation 19
    for d = 5), then goes on as the uninterrupted run (whether a tell is elitist depends only
    on the evaluations told before it)."""
    first = Restart("cma", 5, 11, 0, 200)
    assert first.elitist_from == math.ceil(search.ELITIST_FROM * 200)
    asked, told = [], []
    while not first.done:
        U = first.ask()
        asked.append(U)
        told.append(distance(U) + 1000.0 * (len(told) % 3 == 1))  # every third all rejected
        first.tell(U, told[-1])
    stop = first.elitist_from // 8 - 1  # the generations on disk end before the switch
    replay = Restart("cma", 5, 11, 0, 200)
    for gen in range(len(asked)):
        U = replay.ask()
        np.testing.assert_array_equal(U, asked[gen])
        loss = told[gen] if gen < stop else distance(U) + 1000.0 * (gen % 3 == 1)
        replay.tell(U, loss)
    assert replay.done and replay.used == 200


def test_resume_across_the_switch_to_elitism_loses_nothing(tmp_path, monkeypatch):
    """The paradigmatic hand and a sphere, one restart of 64 (d = 5, generations of 8):
    elitism starts at evaluation 48 (ELITIST_FROM = 0.75), generation 6. The last three
    generations' files deleted (5, 6 and 7: across the switch), --resume evaluates exactly
    those and asks the same candidates. The never-elitist run asks the same candidates up
    to generation 6 and others in generation 7 (the run's best was prepended in 6's tell)."""
    from synergrasp.plan import plan_grasps
    from synergrasp.plan.store import read_candidates

    monkeypatch.setattr(search, "ELITIST_FROM", 0.75)
    kw: dict = {"budget": 64, "seed": 0, "restarts": 1, "n_best": 1}
    a = plan_grasps(TEMPLATE, "sphere:r=0.035", 2, "barrier", out=tmp_path / "a", **kw)
    da = read_candidates(a.out)
    files = sorted((a.out / "candidates").glob("round-000-*.parquet"))
    assert len(files) == 8
    for p in files[-3:]:
        p.unlink()
    c = plan_grasps(TEMPLATE, "sphere:r=0.035", 2, "barrier", out=a.out, resume=True, **kw)
    assert c.evaluated == 24 and c.replayed == 40
    dc = read_candidates(c.out)
    np.testing.assert_array_equal(np.stack(dc["u"]), np.stack(da["u"]))
    np.testing.assert_allclose(dc["loss"], da["loss"], rtol=1e-9)
    assert c.best_quality == pytest.approx(a.best_quality, rel=1e-9)
    monkeypatch.setattr(search, "ELITIST_FROM", 1.0)
    n = plan_grasps(TEMPLATE, "sphere:r=0.035", 2, "barrier", out=tmp_path / "n", **kw)
    un, ua = np.stack(read_candidates(n.out)["u"]), np.stack(da["u"])
    gen = da["generation"].to_numpy()
    np.testing.assert_array_equal(un[gen <= 6], ua[gen <= 6])
    assert not np.array_equal(un[gen == 7], ua[gen == 7])
