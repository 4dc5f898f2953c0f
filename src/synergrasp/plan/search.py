"""The search: CMA-ES (the ``cma`` package) or random search, restarts run side by side.

The budget ``N`` (candidate evaluations) is split over ``restarts`` independent restarts (the
first ``N mod R`` get one more). Each restart asks its optimiser for a generation, the
generation is evaluated, handed to the store (:mod:`.store`: written on a background thread)
and told back. In this process the restarts' next generations are evaluated as one batch
(their closings in one lockstep); on a Dask cluster the restarts are dealt into one group per
worker thread, and a task advances a group a few rounds (evaluate its generations as one
batch, tell, ask: :mod:`.cluster`), so the groups run in parallel while this process alone
writes the files (workers need no shared disk). Either way each candidate's evaluation reads no
other's: statuses and reasons are those of one generation at a time, and losses agree with
them to round-off (stacked model builds sum in another order; ``tests/test_plan_batch.py``,
1e-9), so a run's candidates depend on its restarts and workers only through that round-off;
``--resume`` replays the stored losses exactly.

``"cma"``: :class:`cma.CMAEvolutionStrategy` in the box ``[-1, 1]^d`` (option ``bounds``:
pycma's ``BoundTransform``, every asked candidate lies in the box). Settings and why:

- start ``u0`` uniform in ``[-U0, U0]^d = [-0.5, 0.5]^d`` and step ``SIGMA0 = 0.4`` (a fifth
  of the box's width, inside Hansen's advice of a quarter to a sixth of the range): the
  first generation spreads over the box's central part, where the template puts the object
  within reach. Tried on the seeds 0..9 below and dropped: every run from the box's centre
  (step 0.4 or 0.5: better on the sphere, worse on the cylinder, even on the box); a step of
  0.6 (no consistent gain: mean best log-quality 1.738, 2.175, 2.117 without elitism, against
  1.734, 2.151, 2.083 at 0.4); a start from the best of a first random generation of 20 or 40
  candidates with step 0.3 (it lost the cylinder on 6 and 7 of 10 seeds against random
  search: the best of a few random grasps is often in a poor basin);
- population ``4 + floor(3 ln d)`` (cma's default; 8 for d = 5, 10 for d = 8): at 200
  evaluations that is 20 to 25 generations; twice that population (10 to 12 generations)
  lost more paired seeds against random search on the cylinder and the box (4/10, 6/10);
- **elitism in the last quarter of a restart's budget** (pycma's ``CMA_elitist``, switched on
  from evaluation ``ceil(ELITIST_FROM * N_r)`` of a restart of ``N_r``, :data:`ELITIST_FROM`
  = 0.75; :attr:`Restart.elitist_from`): from the first generation whose first candidate is
  at or after it, pycma prepends the run's best solution to the generation it recombines (at
  no extra evaluation); before it the selection is comma selection. The evaluation is
  deterministic (no noise to be fooled by), and the comma selection loses a good grasp
  whenever the next generation falls mostly into the infeasible region (55 to 85 % of the
  candidates are rejected on the paradigmatic hand, about 70 % on the Shadow hand) and the
  mean drifts away from it; but an elite from the start pins the mean to the first grasps
  found and the step collapses around them. The Shadow hand's two seeds lost to random
  search with elitism from the start (k = 4, budget 300: seed 0 1.979 N against random
  search's 1.840, seed 2 3.785 against 2.525) show it: seed 0 found one grasp (3.25 N) in
  generation 2, the elite held the mean there and the step fell from 0.36 to 0.09 by
  generation 17 and 0.04 at the end; seed 2 found its first grasps after 15 generations of
  rejections and converged around them (step 0.20 -> 0.06). The comma selection kept its
  step at 0.22 to 0.36 throughout and found its best (1.426 N, 2.367 N) late (seed 2: in the
  last generation). So the run explores with comma selection for three quarters of its
  budget and keeps and refines its best grasp in the last quarter. Measured (one restart,
  seeds 0..9 at a budget of 200 on the paradigmatic hand: CMA-ES's wins against random
  search for the sphere, the cylinder and the box, and the geometric mean of the best
  barrier quality, N^2; random search 5.22, 7.93, 6.28):

  none (comma selection): 9, 6, 7 wins, 5.66, 8.59, 8.03; Shadow 6 of 6 won;
  from the start: 8, 8, 7, 6.58, 9.36, 8.31; Shadow 4 of 6;
  from half the budget: 8, 7, 9, 5.78, 8.60, 8.61; Shadow seed 2 lost;
  **from three quarters** (chosen): 9, 7, 8, 5.70, 9.13, 8.67; Shadow 5 of 6 (seed 0 won
  with 1.747 N, seed 2 lost with 2.822 N against 2.525), geometric mean 1.57 N (from the
  start 1.58, none 1.53, random search 2.65); but Shadow k = 3 (seeds 0..2 at 300) 2 of 3,
  seed 1 without a grasp (from the start: 3 of 3): while every candidate is rejected the
  elite is the one nearest to force closure, and keeping it climbs the closure margin into
  the rare force-closure region; elitism until the run's first grasp, then comma selection,
  then elitism in the last quarter (screened only): 9, 6, 8, 5.70, 8.95, 8.67; Shadow k = 4
  seed 2 won (1.229 N), seed 0 lost (2.162 N); k = 3 seed 1 a grasp (2.639 N);
  the elite only in the kappa generations after the one it was found in (the
  (mu, kappa, lambda) ES of Schwefel and Rudolph, 1995): kappa = 1: 9, 7, 7, 6.12, 8.57,
  7.88; kappa = 2: 9, 7, 8, 6.10, 9.86, 8.27; kappa = 3: 9, 7, 8, 6.40, 9.33, 8.33, Shadow
  seeds 0 and 2 lost; kappa = 5: 9, 7, 8, 6.42, 9.15, 8.50;
  from the start, but only a grasp as the elite (never a rejected candidate): 8, 8, 7,
  6.58, 9.24, 8.31; Shadow seed 0 lost;
  from the start, with pycma's ``tolx = 0.1`` (a new IPOP run once the steps are below a
  twentieth of the box): 9, 8, 7, 6.40, 9.35, 8.12; Shadow seed 0 lost.

  (Shadow: k = 4, budget 300, seeds 0..5 against random search; "seed 2 lost": the variant
  was screened on seeds 0 and 2, the two that elitism from the start lost: from half the budget
  1.568 and 3.936 N, kappa = 3 3.252 and 4.419 N, a grasp as the elite 1.925 N on seed 0,
  ``tolx`` 2.191 N on seed 0.) No variant wins every seed: the contact set, and with it the
  quality, changes by jumps, and with 20 to 30 generations a lost seed is a run that
  settled on a poorer family of grasps;
- **IPOP restarts** within a restart (Auger and Hansen, CEC 2005): when pycma's own
  termination criteria fire (``es.stop()``: the step or the function values stop changing,
  stagnation, an ill-conditioned covariance), a new run starts from a new ``u0`` with twice the
  population (:data:`IPOP_FACTOR`), so a long budget is not spent at a vanished step size
  and later runs search more globally. A generation of rejected candidates only, with equal
  losses (every closing failed: they all cost ``1000 + 5``), is a plateau, not convergence:
  there pycma's criteria on function values (``tolfun``, ``tolflatfitness``, ...) do not end
  the run (:func:`converged`) and the run goes on as before. On the paradigmatic hand at a
  budget of 200 no run stops (a restart is one run); a run that stops after a count of its own
  generations was tried (6, 8 or 10 generations without improvement) and was no better;
- rejected candidates are not resampled (a resample costs a full evaluation): their graded
  penalty (:mod:`.evaluate`: ``1000 + stage + grade``) ranks them below every grasp and
  among themselves by how far they are from feasible; CMA-ES uses only the ranking;
- the normal samples come from the restart's own generator (option ``randn``; also the
  elitist's rescaling draws from it), NumPy's global state untouched (``seed = nan``), so a
  restart is reproducible whatever runs beside it.

``"random"``: the baseline, ``u`` uniform in ``[-1, 1]^d`` (the same box, decoded and
evaluated by the same pipeline), in generations of ``popsize(d)``, the same budget.

Restart ``r`` of seed ``s`` draws from ``numpy.random.default_rng([s, r])``. A generation that
would exceed the restart's budget is cut to fit (CMA-ES is not told a cut generation: it is the
last one). Every draw happens in the order of the asks and tells, so a replay that tells the
stored losses asks the stored candidates again (``--resume``).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .cluster import Round, dask_client, evaluate_round, run_groups
from .evaluate import REJECT, PlanProblem
from .store import GenerationWriter, Stored, Tally

METHODS = ("cma", "random")
#: CMA-ES's initial step in the box [-1, 1]^d (a fifth of its width).
SIGMA0 = 0.4
#: Half-width of the box the start point of a CMA-ES run is drawn from.
U0 = 0.5
#: pycma's ``CMA_elitist``: the best-ever solution joins the recombination (not re-evaluated).
ELITIST = True
#: Elitism is on from this fraction of a restart's budget (0: from the start, 1: never).
ELITIST_FROM = 0.75
#: pycma's stops on function values: no convergence when the generation is all penalties.
VALUE_STOPS = frozenset({"tolfun", "tolfunhist", "tolfunrel", "tolflatfitness"})
#: IPOP: each new run of a restart has IPOP_FACTOR times the previous run's population.
IPOP_FACTOR = 2


def popsize(dim: int) -> int:
    """CMA-ES's default population ``4 + floor(3 ln d)``."""
    return 4 + math.floor(3 * math.log(dim))


def split_budget(budget: int, restarts: int) -> list[int]:
    """Evaluations per restart: ``budget // restarts``, the first ``budget % restarts`` get +1."""
    q, r = divmod(budget, restarts)
    return [q + (i < r) for i in range(restarts)]


class Restart:
    """One restart's optimiser: :meth:`ask` a generation ``U`` (m, d), :meth:`tell` its losses.

    For ``"cma"`` the restart is a sequence of CMA-ES *runs* (IPOP, module docstring): a run
    that cma stops (``es.stop()``: converged or stagnated) is followed by a fresh one with
    twice the population, while the restart's budget lasts; ``runs`` lists each run's first
    generation and population. Every draw (start points, normal samples) comes from the
    restart's generator in the order of the asks and tells, so replaying the same losses
    replays the same candidates (``--resume``).
    """

    def __init__(self, method: str, dim: int, seed: int, restart: int, budget: int):
        self.method, self.dim, self.restart, self.budget = method, dim, restart, budget
        self.rng = np.random.default_rng([seed, restart])
        self.used = 0
        self.generation = 0
        self.pop = popsize(dim)
        self.es = None
        self.run = -1  # the CMA-ES run (IPOP) within this restart
        self.runs: list[tuple[int, int]] = []  # (first generation, population) of each run
        #: the evaluation from which the told generations are recombined elitist
        self.elitist_from = math.ceil(ELITIST_FROM * budget) if ELITIST else budget + 1
        if method == "cma":
            self._new_run()

    def _new_run(self) -> None:
        """Start CMA-ES run ``run + 1``: start point uniform in ``[-U0, U0]^d``, step
        :data:`SIGMA0`, population ``popsize(d) * IPOP_FACTOR**run``."""
        import cma

        self.run += 1
        self.pop = popsize(self.dim) * IPOP_FACTOR**self.run
        self.runs.append((self.generation, self.pop))
        u0 = self.rng.uniform(-U0, U0, self.dim)
        opts = {
            "bounds": [-1.0, 1.0],
            "popsize": self.pop,
            "CMA_elitist": self.elitist,
            "seed": np.nan,
            "verbose": -9,  # pycma's display and data logging off (verb_disp = verb_log = 0)
            # no options file: pycma's stop() otherwise stats (and reads, if present) a
            # cma_signals.in in the working directory after every tell
            "signals_filename": "",
            "randn": _Normal(self.rng),
        }
        self.es = cma.CMAEvolutionStrategy(u0, SIGMA0, opts)

    @property
    def elitist(self) -> bool:
        """Whether the generation asked next is recombined elitist: its first candidate is
        evaluation ``used`` (0-based) of the restart, at or after :attr:`elitist_from`."""
        return self.used >= self.elitist_from

    @property
    def done(self) -> bool:
        return self.used >= self.budget

    def ask(self) -> np.ndarray:
        m = min(self.pop, self.budget - self.used)
        if self.es is not None:
            return np.array(self.es.ask(), float)[:m]
        return self.rng.uniform(-1.0, 1.0, (m, self.dim))

    def tell(self, U: np.ndarray, losses: np.ndarray) -> None:
        if self.es is not None:
            self.es.opts["CMA_elitist"] = self.elitist  # pycma reads it in every tell
        self.used += len(U)
        self.generation += 1
        if self.es is None or len(U) != self.pop:  # random search, or the cut last generation
            return
        self.es.tell(list(U), [float(v) for v in losses])
        if not self.done and converged(self.es.stop(), losses):
            self._new_run()


class _Normal:
    """pycma's ``randn``: ``lam`` standard normal samples in ``n`` dimensions (lam, n) from
    the restart's generator (a class, not a closure: a restart is pickled to Dask workers)."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def __call__(self, lam: int, n: int) -> np.ndarray:
        return self.rng.standard_normal((lam, n))


def converged(stop, losses) -> bool:
    """Whether pycma's termination ``stop`` (``es.stop()``, criterion -> value; None, as pycma
    types it, is no criterion) ends a run whose last generation had ``losses`` (m,): any
    criterion, except that a generation of
    rejected candidates only (every loss >= REJECT) is a plateau of penalties: equal or nearly
    equal losses there (every closing failed) say nothing about convergence, so the criteria
    on function values (:data:`VALUE_STOPS`) do not end the run."""
    stop = stop or {}
    if min(losses) >= REJECT:
        return any(k not in VALUE_STOPS for k in stop)
    return bool(stop)


@dataclass(frozen=True)
class SearchReport:
    """What :func:`run_search` did: evaluations now / replayed from disk; ``seconds`` the
    search's time (asks, evaluations, tells, the files' writes), ``setup_seconds`` the set-up
    before it (the optimisers, with cma's import, the store's writer with pyarrow's); ``tally``
    every candidate's status and the accepted ones' ranking columns (:class:`~.store.Tally`)."""

    evaluated: int
    replayed: int
    seconds: float
    setup_seconds: float = 0.0
    tally: Tally | None = None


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
) -> SearchReport:
    """Run (or replay and continue) the search into ``out`` (see the module docstring)."""
    import time

    from tqdm import tqdm

    if method not in METHODS:
        raise InputError(f"--method: expected one of {', '.join(METHODS)}, got {method!r}")
    t_setup = time.perf_counter()
    states = [
        Restart(method, problem.space.dim, seed, r, b)
        for r, b in enumerate(split_budget(budget, restarts))
    ]
    disk = Stored(out)
    stored = disk.keys
    tally = Tally()
    writer = GenerationWriter(out)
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

    def replay(st: Restart, ask: bool = True):
        """Tell stored generations while the next one is on disk; then the candidates of the
        next one to evaluate (``ask``; None when the restart is done or not ``ask``)."""
        while not st.done and (st.restart, st.generation) in stored:
            U = st.ask()
            U_s, loss = disk.generation(st.restart, st.generation)
            if U_s.shape != U.shape or not np.allclose(U_s, U, rtol=0, atol=1e-12):
                raise InputError(
                    f"--resume: restart {st.restart} generation {st.generation} on disk is not "
                    "what the seeded optimiser asks now (another cma version?); start a new "
                    "output directory"
                )
            tally.add(st.restart, st.generation, *disk.summary(st.restart, st.generation))
            st.tell(U_s, loss)
            counts["replayed"] += len(U_s)
            bar.update(len(U_s))
        return None if st.done or not ask else st.ask()

    def record(done: Round) -> None:
        """Queue a round's file (written while the search goes on) and tally it."""
        writer.submit_tables([(*done.keys[0], done.table)])
        for (r, g), e in zip(done.keys, done.generations, strict=True):
            tally.add(r, g, e.statuses, e.ok)
            counts["evaluated"] += len(e.losses)
            bar.update(len(e.losses))

    own = None
    try:
        if client is None:
            client, own = dask_client(workers, scheduler)
            t0 = time.perf_counter()  # a cluster's start is set-up, not search
        if client is None:
            # the restarts' next generations evaluated as one batch (their closings in one
            # lockstep): each restart has its own generator and each candidate's evaluation
            # reads no other's (losses to round-off, module doc)
            while asks := [(st, U) for st in states if (U := replay(st)) is not None]:
                keys = [(st.restart, st.generation) for st, _ in asks]
                done = evaluate_round(problem, [U for _, U in asks], method, keys)
                for (st, U), e in zip(asks, done.generations, strict=True):
                    st.tell(U, e.losses)
                record(done)
        else:
            run_groups(client, problem, states, method, stored, replay, record)
    except BaseException as exc:  # the search's own error stays the one raised
        bar.close()
        try:
            writer.close()
        except Exception as w:  # a write error too: a note on the search's
            exc.add_note(f"also, writing the candidate files failed: {type(w).__name__}: {w}")
        finally:
            _close(own, client)
        raise
    bar.close()
    try:
        writer.close()  # every generation on disk before the search returns
    finally:
        _close(own, client)
    return SearchReport(
        counts["evaluated"],
        counts["replayed"],
        time.perf_counter() - t0,
        t0 - t_setup,
        tally,
    )


def _close(own, client) -> None:
    """Close the Dask client and cluster if the search made them (``own``)."""
    if own is not None and client is not None:
        client.close()
        own.close()
