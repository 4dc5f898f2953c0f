"""What every grasp-file schema model shares: the strict frozen base model, 3-vectors, matrices
and the finiteness check (imported by :mod:`.grasp_schema` and :mod:`.object_schema`)."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Mat = list[list[float]]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _finite(v: Any, name: str = ""):
    arr = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        where = "" if arr.ndim == 0 else f" at index {list(map(int, bad))}"
        head = f"{name}: " if name else ""
        raise ValueError(
            f"{head}expected finite numbers, got {arr[tuple(bad)]}{where}; remove NaN/inf"
        )
    return v
