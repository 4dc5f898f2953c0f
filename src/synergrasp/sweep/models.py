"""The grasp model of every (object offset, contact stiffness, joint stiffness) of a sweep.

:func:`sweep_models` is the one place a sweep builds its models: ``G``, ``J``, ``K`` and the
shared maps of :class:`~synergrasp.forces.batch.bases.SharedModel` (``G_K^R``, ``F`` (13)) for
each key. Today it builds them one by one with the grasp's own API (a grasp per offset and
stiffness, :func:`~synergrasp.forces.batch.bases.shared_model`), cached per sweep; a builder
stacked over offsets can replace the loop here without touching the solver side.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from ..errors import SynergraspWarning
from ..forces.batch.bases import SharedModel, shared_model
from ..io.sweep_file import Sweep
from ..model.grasp import Grasp

_CACHE: dict = {}
#: Most models kept between chunks (a chunk of a large grid needs many).
CACHE_SIZE = 4096


def sweep_grasp(sweep: Sweep, i_off: int, i_stru: int, i_ss: int) -> Grasp:
    """The sweep's grasp with offset ``i_off`` added to the object centre and the stiffness
    values ``i_stru`` (N/m) and ``i_ss`` (N·m/rad)."""
    g = sweep.grasp
    with warnings.catch_warnings():  # load_sweep checked the axes' values once
        warnings.simplefilter("ignore", SynergraspWarning)
        return dataclasses.replace(
            g,
            p_PE=g.p_PE + np.array(sweep.offsets[i_off]),
            k_stru=sweep.k_stru[i_stru],
            k_ss=sweep.k_ss[i_ss],
        )


def sweep_models(sweep: Sweep, keys: np.ndarray) -> list[tuple[Grasp, SharedModel]]:
    """``(grasp, SharedModel)`` of every row ``(i_off, i_stru, i_ss)`` of ``keys`` (K, 3).

    The stacked model builder's place: everything the solver side reads of a model is the
    returned :class:`SharedModel` (``G`` (6, c), ``J`` (c, n), ``K`` (c, c), ``G_KR``, ``F``,
    ``rank_G``) and the grasp's contact types, ``mu_t``, ``w_E``, ``S_full`` and ``tau_max``.
    """
    out = []
    for key in np.asarray(keys, dtype=int).reshape(-1, 3):
        k = (sweep.digest, *map(int, key))
        if k not in _CACHE:
            grasp = sweep_grasp(sweep, *map(int, key))
            if len(_CACHE) >= CACHE_SIZE:
                _CACHE.clear()
            _CACHE[k] = (grasp, shared_model(grasp.G, grasp.J, grasp.K))
        out.append(_CACHE[k])
    return out
