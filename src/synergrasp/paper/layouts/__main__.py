"""``python -m synergrasp.paper.layouts``: print the generated results log (candidates,
selections, the contact enumeration's summary); ``--write``: rewrite the shipped grasp files;
``--enumerate``: run the full contact enumeration (minutes) and rewrite its shipped screen."""

from __future__ import annotations

import sys
from pathlib import Path

from ..._data import data_path
from . import ENUMERATED, results_log, run_enumeration, write_layout_files, write_screen


def main(argv: list[str]) -> int:
    if "--enumerate" in argv:
        from tqdm import tqdm

        for name in ENUMERATED:
            with tqdm(desc=f"{name} enumeration", unit="candidate", file=sys.stderr) as bar:
                e = run_enumeration(name, progress=bar.update)
            print(write_screen(e))
            print(e.summary())
    elif "--write" in argv:
        for p in write_layout_files(Path(str(data_path("grasps")))):
            print(p)
    else:
        print(results_log())
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main(sys.argv[1:]))
