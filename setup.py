"""The compiled interior-point method (``synergrasp.forces.batch._ipm``, C99), the single-solve
certificates (``synergrasp.forces.batch._certify``, C99) and the closing of a DH hand's capsules
(``synergrasp.objects._closing``, C99), built at install.

Everything else is configured in pyproject.toml. The extension is optional: without a C compiler
the install still succeeds and the batched path sends every instance to the Clarabel path with
one warning saying how to fix it (:mod:`synergrasp.forces.batch.ipm`).

Flags (GCC/Clang): ``-O3`` (the method's loops are tiny and hot), ``-ffp-contract=off`` (no fused
multiply-add, so the result does not depend on the machine the wheel is built for),
``-fno-math-errno`` (``sqrt`` is one instruction; the method never reads ``errno``), ``-pthread``
(the batch is split over threads); no ``-march=native``, so a wheel runs on any x86-64.

Every module is stamped with the SHA-256 of the files it is built from (its sources and
``depends``: ``src/synergrasp/_stamp.h``), which tests/test_build_stamp.py recomputes from the
tree: an optional extension whose C no longer compiles keeps an editable install's previous
binary without a word, and that test then fails instead of the tree testing old code.
"""

import hashlib
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

UNIX_FLAGS = ["-O3", "-ffp-contract=off", "-fno-math-errno", "-pthread"]
STAMP = "src/synergrasp/_stamp.h"


def source_sha(paths):
    """SHA-256 (hex) of the files ``paths`` (relative to this directory), each as its path, a
    NUL, its bytes and a NUL, in the given order: the build stamp (``src/synergrasp/_stamp.h``),
    recomputed by tests/test_build_stamp.py."""
    h = hashlib.sha256()
    for p in paths:
        h.update(p.encode() + b"\0" + (Path(__file__).parent / p).read_bytes() + b"\0")
    return h.hexdigest()


class BuildExt(build_ext):
    def build_extensions(self):
        for ext in self.extensions:
            paths = [*ext.sources, *ext.depends]
            ext.define_macros = [
                ("SG_SOURCE_SHA", f'"{source_sha(paths)}"'),
                ("SG_SOURCES", f'"{";".join(paths)}"'),
            ]
            if self.compiler.compiler_type == "unix":
                ext.extra_compile_args = UNIX_FLAGS
                ext.extra_link_args = ["-pthread"]
        super().build_extensions()


setup(
    ext_modules=[
        Extension(
            "synergrasp.forces.batch._ipm",
            sources=["src/synergrasp/forces/batch/_ipm.c"],
            depends=[
                "src/synergrasp/forces/batch/_certify_core.h",
                "src/synergrasp/forces/batch/_farkas_ray.h",
                "src/synergrasp/forces/batch/_buffers.h",
                STAMP,
            ],
            optional=True,
        ),
        Extension(  # the single-solve fast path's certificates (forces.batch.single)
            "synergrasp.forces.batch._certify",
            sources=["src/synergrasp/forces/batch/_certify.c"],
            depends=[
                "src/synergrasp/forces/batch/_certify_core.h",
                "src/synergrasp/forces/batch/_buffers.h",
                STAMP,
            ],
            optional=True,
        ),
        Extension(  # the block-arrow f2 program of one solve (forces.batch.structured_ipm)
            "synergrasp.forces.batch._structured_ipm",
            sources=["src/synergrasp/forces/batch/_structured_ipm.c"],
            depends=[
                "src/synergrasp/forces/batch/_ipm.c",
                "src/synergrasp/forces/batch/_farkas_ray.h",
                "src/synergrasp/forces/batch/_certify_core.h",
                "src/synergrasp/forces/batch/_buffers.h",
                STAMP,
            ],
            optional=True,
        ),
        Extension(  # the closing of a DH hand's capsules (objects.closing_compiled)
            "synergrasp.objects._closing",
            sources=["src/synergrasp/objects/_closing.c"],
            depends=[STAMP],
            optional=True,
        ),
    ],
    cmdclass={"build_ext": BuildExt},
)
