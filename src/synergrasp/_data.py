"""Access to the data files shipped inside the package (see ``data/PROVENANCE.md``)."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources


@cache
def load_json(name: str) -> dict:
    """The parsed JSON data file ``synergrasp/data/<name>``."""
    return json.loads(
        resources.files("synergrasp").joinpath("data").joinpath(name).read_text("utf-8")
    )


def data_path(*parts: str):
    """A traversable path inside ``synergrasp/data``."""
    return resources.files("synergrasp").joinpath("data", *parts)
