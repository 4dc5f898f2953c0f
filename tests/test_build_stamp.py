"""The compiled modules were built from the tree's sources (``src/synergrasp/_stamp.h``).

The extensions are optional (setup.py): a C file that fails to compile leaves an editable
install's previous binary in place without a word, so a developer's tree tests the old code.
Each module carries the SHA-256 of the files it was built from (``SOURCE_SHA``, over
``SOURCES``); here it is recomputed from the tree, independently of setup.py's code, and every
file a source includes with ``#include "..."`` must be among the hashed ones (a header missing
from setup.py's ``depends`` would let a stale build pass)."""

from __future__ import annotations

import hashlib
import importlib
import re
import shutil
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODULES = (
    "synergrasp.forces.batch._ipm",
    "synergrasp.forces.batch._certify",
    "synergrasp.forces.batch._structured_ipm",
    "synergrasp.objects._closing",
)
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def _module(name: str):
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


def _sha(paths: list[str]) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(p.encode() + b"\0" + (ROOT / p).read_bytes() + b"\0")
    return h.hexdigest()


def _includes(path: Path, seen: set[Path]) -> set[Path]:
    """``path`` and every file it includes with quotes, recursively."""
    path = path.resolve()
    if path in seen:
        return seen
    seen.add(path)
    for inc in INCLUDE.findall(path.read_text()):
        _includes(path.parent / inc, seen)
    return seen


def _compiler() -> bool:
    cc = (sysconfig.get_config_var("CC") or "").split()
    return bool(cc) and shutil.which(cc[0]) is not None


@pytest.mark.parametrize("name", MODULES)
def test_built_from_the_trees_sources(name):
    mod = _module(name)
    if mod is None:
        assert not _compiler(), (
            f"{name} is not built although a C compiler is here: its build failed "
            "(pip install -e . prints the compiler's error with -v)"
        )
        pytest.skip("no C compiler: the optional extension is not built")
    paths = mod.SOURCES.split(";")
    assert mod.SOURCE_SHA == _sha(paths), (
        f"{name} was built from other sources than the tree's {paths}: rebuild it with "
        "pip install -e . (and read the build's output: a failed build keeps the old binary)"
    )
    hashed = {(ROOT / p).resolve() for p in paths}
    included = _includes(ROOT / paths[0], set())
    assert included <= hashed, f"{name}: setup.py's depends misses {sorted(included - hashed)}"


def test_the_stamp_covers_a_one_byte_change(tmp_path):
    """The recomputed stamp differs for one byte changed in the last hashed file (the check
    above can fail), and setup.py's stamp of the tree's files is the module's."""
    mod = _module(MODULES[0])
    if mod is None:
        pytest.skip("the compiled method is not built")
    paths = mod.SOURCES.split(";")
    data = [(ROOT / p).read_bytes() for p in paths]
    h = hashlib.sha256()
    for p, b in zip(paths, data[:-1] + [data[-1] + b" "], strict=True):
        h.update(p.encode() + b"\0" + b + b"\0")
    assert h.hexdigest() != mod.SOURCE_SHA
    spec = ROOT / "setup.py"
    text = spec.read_text()
    src = text[text.index("def source_sha") : text.index("class BuildExt")]
    ns: dict = {"hashlib": hashlib, "Path": Path, "__file__": str(spec)}
    exec(src, ns)  # setup.py's own function, without running setup()
    assert ns["source_sha"](paths) == mod.SOURCE_SHA
