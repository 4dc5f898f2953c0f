"""The grasp model of every (object offset, contact stiffness, joint stiffness) of a sweep.

:func:`sweep_models` is the one place a sweep builds its models: ``G``, ``J``, ``K`` and the
shared maps of :class:`~synergrasp.forces.batch.bases.SharedModel` (``G_K^R``, ``F`` (13)) for
each key, built for all the offsets of one stiffness pair at once by the stacked builder
:func:`~synergrasp.model.batch.build_offsets` (what ``dataclasses.replace(grasp, p_PE=...)``
gives for each centre, equal to it to round-off: ``tests/test_model_batch.py``), cached per
sweep.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from ..errors import SynergraspWarning
from ..forces.batch.bases import SharedModel, shared_model
from ..io.sweep_file import Sweep
from ..model.batch import build_offsets
from ..model.grasp import Grasp

_CACHE: dict = {}
#: Most models kept between chunks (a chunk of a large grid needs many).
CACHE_SIZE = 4096


def sweep_grasp(sweep: Sweep, i_off: int, i_stru: int, i_ss: int) -> Grasp:
    """The sweep's grasp with offset ``i_off`` added to the object centre and the stiffness
    values ``i_stru`` (N/m) and ``i_ss`` (N·m/rad)."""
    g = _stiffness_grasp(sweep, i_stru, i_ss)
    return dataclasses.replace(g, p_PE=g.p_PE + np.array(sweep.offsets[i_off]))


def _stiffness_grasp(sweep: Sweep, i_stru: int, i_ss: int) -> Grasp:
    """The sweep's grasp with the stiffness values ``i_stru`` and ``i_ss`` (its own centre)."""
    g = sweep.grasp
    with warnings.catch_warnings():  # load_sweep checked the axes' values once
        warnings.simplefilter("ignore", SynergraspWarning)
        return dataclasses.replace(g, k_stru=sweep.k_stru[i_stru], k_ss=sweep.k_ss[i_ss])


def sweep_models(sweep: Sweep, keys: np.ndarray) -> list[tuple[Grasp, SharedModel]]:
    """``(grasp, SharedModel)`` of every row ``(i_off, i_stru, i_ss)`` of ``keys`` (K, 3).

    Everything the solver side reads of a model is the returned :class:`SharedModel` (``G``
    (6, c), ``J`` (c, n), ``K`` (c, c), ``G_KR``, ``F``, ``rank_G``, for the key's object
    centre) and, of the returned grasp, what no offset changes: its contact types, ``mu_t``,
    ``w_E``, ``S_full`` and ``tau_max``. That grasp is the sweep's grasp with the key's
    stiffness at the sweep grasp's own centre (the offset is in the model only: a ``Grasp`` per
    offset is what the stacked build saves); :func:`sweep_grasp` gives the offset grasp.
    """
    keys = np.asarray(keys, dtype=int).reshape(-1, 3)
    missing: dict[tuple[int, int], list[int]] = {}
    for i_off, i_stru, i_ss in map(tuple, keys.tolist()):
        if (sweep.digest, i_off, i_stru, i_ss) not in _CACHE:
            offs = missing.setdefault((i_stru, i_ss), [])
            if i_off not in offs:
                offs.append(i_off)
    for (i_stru, i_ss), offs in missing.items():
        grasp = _stiffness_grasp(sweep, i_stru, i_ss)
        batch = build_offsets(grasp, grasp.p_PE + np.asarray([sweep.offsets[i] for i in offs]))
        if len(_CACHE) + len(offs) > CACHE_SIZE:
            _CACHE.clear()
        for b, i_off in enumerate(offs):
            model = shared_model(batch.G[b], batch.J[b], batch.K[b])
            _CACHE[(sweep.digest, i_off, i_stru, i_ss)] = (grasp, model)
    return [_CACHE[(sweep.digest, *k)] for k in map(tuple, keys.tolist())]
