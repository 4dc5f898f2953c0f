"""The planner's optimisers (plan/search.py) on analytic losses: IPOP restarts, elitism,
the flat-fitness plateau, reproducibility and the random baseline's box and budget."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("cma")

from synergrasp.plan.evaluate import REJECT
from synergrasp.plan.search import IPOP_FACTOR, Restart, converged, popsize

C = np.array([0.3, -0.2, 0.7, 0.1, -0.5])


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
        assert "tolfun" in st.es.stop()
    assert st.runs == [(0, popsize(8))] and st.run == 0
    st.tell(st.ask(), np.full(10, -2.0))
    assert st.runs == [(0, 10), (7, 20)]
    assert converged({"tolx": 1e-11}, [REJECT + 5.0]) and not converged({}, [-2.0])


def test_elitism_keeps_the_best_grasp_against_a_generation_of_rejections():
    """A generation with one good candidate, then one of rejections: the elitist mean stays
    nearer the good candidate than the comma-selection mean does (same seed, same samples)."""
    means = {}
    for elitist in (True, False):
        st = Restart("cma", 5, 4, 0, 1000)
        st.es.opts["CMA_elitist"] = elitist
        U = st.ask()
        loss = np.full(len(U), 1005.0)
        loss[0] = -2.0  # the one accepted grasp
        st.tell(U, loss)
        good = U[0]
        V = st.ask()
        st.tell(V, np.full(len(V), 1002.0 + np.linspace(0, 0.5, len(V))))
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
