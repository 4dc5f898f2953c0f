"""Dask clusters for the parallel runners (:mod:`.sweep.run`, :mod:`.plan.search`).

One place for how a run reaches its workers: a :func:`local_cluster` of single-threaded
processes started for the run, or a running scheduler's address (:func:`dask_client`). Dask
is imported inside the functions only: it is an optional extra, and nothing here is imported
by the numerical core.
"""

from __future__ import annotations

from .errors import InputError


def local_cluster(workers: int):
    """A Dask LocalCluster of ``workers`` single-threaded processes (no dashboard) whose
    workers keep glibc's own heap trimming: Dask's nanny sets ``MALLOC_TRIM_THRESHOLD_ =
    65536`` in every worker it spawns (``distributed.nanny.pre-spawn-environ``, so that a
    long-lived worker hands freed memory back to the system), and with it the evaluation's
    many small NumPy arrays cost 1.15 to 1.3 times the processor time they cost in this
    process (measured on the paradigmatic hand: 64 candidates per batch, 640 in all, 0.94 s
    against 0.72 s in a worker; 0.65 s without the setting: the planner's measurement; a
    sweep's chunks were not measured apart, they are the same small-array work). A planner's
    or a sweep's worker holds a few MB, so the trimming buys nothing here; a value the
    environment sets is still passed on."""
    import dask.config
    from dask.distributed import LocalCluster

    key = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
    with dask.config.set({key: None}):  # None: not set in the workers (nanny's rule)
        return LocalCluster(
            n_workers=int(workers),
            threads_per_worker=1,
            processes=True,
            # dask documents None: no dashboard (its annotation says str)
            dashboard_address=None,  # pyright: ignore[reportArgumentType]
        )


def check_workers(workers: int | None) -> None:
    """Refuse a number of worker processes below 1 (None: none asked for)."""
    if workers is not None and workers < 1:
        raise InputError(f"--workers: expected a number of processes >= 1, got {workers}")


def dask_client(workers: int | None, scheduler: str | None):
    """A Dask client and the local cluster it started (None, None to run in this process).

    ``scheduler``: the address of a running scheduler; ``workers``: a :func:`local_cluster` of
    that many single-threaded processes (0 is refused, not taken for "in this process").
    """
    check_workers(workers)
    if scheduler is None:
        if workers is None:
            return None, None
        from dask.distributed import Client

        cluster = local_cluster(workers)
        return Client(cluster), cluster
    from dask.distributed import Client

    try:
        return Client(scheduler, timeout="20s"), None
    except (OSError, ValueError, TimeoutError) as exc:
        raise InputError(
            f"--scheduler {scheduler!r}: cannot connect to a Dask scheduler ({exc}); give the "
            "address a running scheduler prints, e.g. tcp://10.0.0.5:8786"
        ) from None
