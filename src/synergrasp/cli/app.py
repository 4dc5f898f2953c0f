"""The ``synergrasp`` command line.

Each sub-command lives in its own module under :mod:`synergrasp.cli` and exposes
``register(subparsers)``; the module's parser sets ``func(args) -> int``. Every error raised on
purpose (:class:`~synergrasp.errors.SynergraspError`), and every bad argument, ends the program
with one line on stderr and exit code 2; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings

from .. import errors
from .._version import __version__
from ..errors import SynergraspError
from . import _common

#: Sub-command modules, in the order ``--help`` lists them.
COMMANDS = (
    "analyze",
    "closure",
    "optimize",
    "sweep",
    "plan",
    "reproduce",
    "view",
    "hand",
    "synergies",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, as for every other input error
        raise SystemExit(_fail(f"{self.prog}: {message}"))


def _one_line_warning(message, category, *args, **kwargs) -> str:
    return f"synergrasp: warning: {message}\n".replace("\n", " ").rstrip() + "\n"


def _fail(message: str) -> int:
    _common.flush_warnings()
    print(f"synergrasp: error: {message}".replace("\n", " "), file=sys.stderr)
    return 2


#: The warning classes ``--ignore-warning`` accepts, by name.
WARNINGS = {
    c.__name__: c
    for c in (
        errors.SynergraspWarning,
        errors.UnitsWarning,
        errors.PlausibilityWarning,
        errors.ContactGeometryWarning,
    )
}


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="synergrasp",
        description="Grasp analysis of hands driven by postural synergies (SI units).",
    )
    parser.add_argument("--version", action="version", version=f"synergrasp {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    parser.add_argument(
        "--ignore-warning",
        action="append",
        default=[],
        choices=sorted(WARNINGS),
        metavar="NAME",
        help=f"silence a sanity warning ({', '.join(sorted(WARNINGS))})",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"synergrasp.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 success, 2 bad input).

    Sanity warnings (:class:`~synergrasp.errors.SynergraspWarning`) go to stderr, one line
    each, and into ``--json`` output under ``warnings``; other warnings are shown as Python
    shows them.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    caught: list = []
    _common.SHOWN.clear()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", errors.SynergraspWarning)
            _common.CAUGHT = caught
            return _main(argv)
    finally:
        _common.flush_warnings()
        _common.CAUGHT = []
        for w in caught:
            if not issubclass(w.category, errors.SynergraspWarning):
                warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def _main(argv: list[str]) -> int:
    debug = "--debug" in argv
    previous, warnings.formatwarning = warnings.formatwarning, _one_line_warning
    try:
        return _run(argv, debug)
    finally:  # a caller running main() in its own process keeps its warning format
        warnings.formatwarning = previous


def _with_notes(text: str, exc: BaseException) -> str:
    """``text`` and the error's notes (e.g. which Dask task of a plan failed) on one line."""
    return "; ".join([text, *getattr(exc, "__notes__", ())])


def _run(argv: list[str], debug: bool) -> int:
    try:
        args = build_parser().parse_args(argv)
        for name in args.ignore_warning:
            warnings.simplefilter("ignore", WARNINGS[name])
        return int(args.func(args) or 0)
    except SystemExit as exc:
        return int(exc.code or 0) if isinstance(exc.code, int) else _fail(str(exc.code))
    except SynergraspError as exc:
        if debug:
            raise
        return _fail(_with_notes(str(exc), exc))
    except BrokenPipeError:  # the reader went away (e.g. `| head`): not an error to report
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except (OSError, ValueError) as exc:
        if debug:
            raise
        return _fail(_with_notes(f"{type(exc).__name__}: {exc}", exc))
    except KeyboardInterrupt:
        return _fail("interrupted")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
