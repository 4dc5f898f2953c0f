"""The search: CMA-ES (the ``cma`` package) or random search, restarts run side by side.

The budget ``N`` (candidate evaluations) is split over ``restarts`` independent restarts (the
first ``N mod R`` get one more). Each restart asks its optimiser for a generation, the
generation is evaluated (in this process, or as one task on a Dask cluster), written to disk
(:mod:`.store`) and told back; on Dask every restart keeps one generation in flight, so the
restarts run in parallel while this process alone writes files (workers need no shared disk).

- ``"cma"``: :class:`cma.CMAEvolutionStrategy` in the box ``[-1, 1]^d`` (option ``bounds``),
  start ``u0`` uniform in ``[-0.5, 0.5]^d`` and step ``sigma0 = 0.4`` (a fifth of the box),
  population ``4 + floor(3 ln d)`` (cma's default); its normal samples come from the restart's
  own generator (option ``randn``, NumPy's global state untouched: ``seed = nan``), so a restart
  is reproducible whatever runs beside it.
- ``"random"``: the baseline, ``u`` uniform in ``[-1, 1]^d``, in generations of the same size.

Restart ``r`` of seed ``s`` draws from ``numpy.random.default_rng([s, r])``. A generation that
would exceed the restart's budget is cut to fit (CMA-ES is not told a cut generation: it is the
last one).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .evaluate import PlanProblem, evaluate_batch
from .store import read_generation, rows_of, stored_generations, write_generation

METHODS = ("cma", "random")
SIGMA0 = 0.4


def popsize(dim: int) -> int:
    """CMA-ES's default population ``4 + floor(3 ln d)``."""
    return 4 + math.floor(3 * math.log(dim))


def split_budget(budget: int, restarts: int) -> list[int]:
    """Evaluations per restart: ``budget // restarts``, the first ``budget % restarts`` get +1."""
    q, r = divmod(budget, restarts)
    return [q + (i < r) for i in range(restarts)]


class Restart:
    """One restart's optimiser: :meth:`ask` a generation ``U`` (m, d), :meth:`tell` its losses."""

    def __init__(self, method: str, dim: int, seed: int, restart: int, budget: int):
        self.method, self.dim, self.restart, self.budget = method, dim, restart, budget
        self.rng = np.random.default_rng([seed, restart])
        self.used = 0
        self.generation = 0
        self.pop = popsize(dim)
        self.es = None
        if method == "cma":
            import cma

            u0 = self.rng.uniform(-0.5, 0.5, dim)
            rng = self.rng
            opts = {
                "bounds": [-1.0, 1.0],
                "popsize": self.pop,
                "seed": np.nan,
                "verbose": -9,
                "randn": lambda lam, n: rng.standard_normal((lam, n)),
            }
            self.es = cma.CMAEvolutionStrategy(u0, SIGMA0, opts)

    @property
    def done(self) -> bool:
        return self.used >= self.budget

    def ask(self) -> np.ndarray:
        m = min(self.pop, self.budget - self.used)
        if self.es is not None:
            return np.array(self.es.ask(), float)[:m]
        return self.rng.uniform(-1.0, 1.0, (m, self.dim))

    def tell(self, U: np.ndarray, losses: np.ndarray) -> None:
        self.used += len(U)
        self.generation += 1
        if self.es is not None and len(U) == self.pop:
            self.es.tell(list(U), [float(v) for v in losses])


@dataclass(frozen=True)
class SearchReport:
    """What :func:`run_search` did: evaluations now / replayed from disk, time (s)."""

    evaluated: int
    replayed: int
    seconds: float


def dask_client(workers: int | None, scheduler: str | None):
    """A Dask client and the local cluster it started (None, None to run in this process).

    ``scheduler``: the address of a running scheduler; ``workers``: a LocalCluster of that many
    single-threaded processes (as ``synergrasp sweep`` does).
    """
    if scheduler is None and not workers:
        return None, None
    from dask.distributed import Client, LocalCluster

    if scheduler is None:
        if workers is None or workers < 1:
            raise InputError(f"--workers: expected a number of processes >= 1, got {workers}")
        cluster = LocalCluster(
            n_workers=int(workers),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,  # pyright: ignore[reportArgumentType]  # dask documents None: no dashboard
        )
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout="20s"), None
    except (OSError, ValueError, TimeoutError) as exc:
        raise InputError(
            f"--scheduler {scheduler!r}: cannot connect to a Dask scheduler ({exc}); give the "
            "address the running scheduler prints, e.g. tcp://10.0.0.5:8786"
        ) from None


def run_search(
    problem: PlanProblem,
    out,
    method: str,
    budget: int,
    restarts: int,
    seed: int,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    client=None,
    on_generation: Callable | None = None,
) -> SearchReport:
    """Run (or replay and continue) the search into ``out`` (see the module docstring)."""
    import time

    from tqdm import tqdm

    if method not in METHODS:
        raise InputError(f"--method: expected one of {', '.join(METHODS)}, got {method!r}")
    states = [
        Restart(method, problem.space.dim, seed, r, b)
        for r, b in enumerate(split_budget(budget, restarts))
    ]
    stored = stored_generations(out)
    bar = tqdm(
        total=budget,
        unit="cand",
        disable=not progress,
        file=sys.stderr,
        desc=f"plan {method}",
        dynamic_ncols=True,
        smoothing=0.1,
    )
    t0 = time.perf_counter()
    counts = {"evaluated": 0, "replayed": 0}

    def replay(st: Restart):
        """Tell stored generations until one must be evaluated; its candidates, or None."""
        while not st.done:
            U = st.ask()
            if (st.restart, st.generation) not in stored:
                return U
            U_s, loss = read_generation(out, st.restart, st.generation)
            if U_s.shape != U.shape or not np.allclose(U_s, U, rtol=0, atol=1e-12):
                raise InputError(
                    f"--resume: restart {st.restart} generation {st.generation} on disk is not "
                    "what the seeded optimiser asks now (another cma version?); start a new "
                    "output directory"
                )
            st.tell(U_s, loss)
            counts["replayed"] += len(U_s)
            bar.update(len(U_s))
        return None

    def finish(st: Restart, U, evs):
        write_generation(
            out, st.restart, st.generation, rows_of(evs, problem, method, st.restart, st.generation)
        )
        st.tell(U, np.array([ev.loss for ev in evs]))
        counts["evaluated"] += len(evs)
        bar.update(len(evs))
        if on_generation is not None:
            on_generation(st, evs)

    own = None
    try:
        if client is None:
            client, own = dask_client(workers, scheduler)
        if client is None:
            for st in states:
                while (U := replay(st)) is not None:
                    finish(st, U, evaluate_batch(problem, U))
        else:
            from dask.distributed import as_completed

            prob_f = client.scatter(problem, broadcast=True)
            futures = {}

            def submit(st):
                U = replay(st)
                if U is not None:
                    fut = client.submit(evaluate_batch, prob_f, U, pure=False)
                    futures[fut] = (st, U)
                    ac.add(fut)

            ac = as_completed()
            for st in states:
                submit(st)
            for fut in ac:
                st, U = futures.pop(fut)
                finish(st, U, fut.result())
                fut.release()
                submit(st)
    finally:
        bar.close()
        if own is not None and client is not None:  # own: the client was made here
            client.close()
            own.close()
    return SearchReport(counts["evaluated"], counts["replayed"], time.perf_counter() - t0)
