"""Results as JSON-ready Python values (shared by the CLI, the sweep manifest and the report)."""

from __future__ import annotations

from typing import Any

import numpy as np


def to_jsonable(obj) -> Any:
    """Arrays → nested lists, numpy scalars → Python numbers, inf/nan → strings."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float) and not np.isfinite(obj):
        return "inf" if obj > 0 else "-inf" if obj < 0 else "nan"
    return obj
