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

from .._version import __version__
from ..errors import SynergraspError

#: Sub-command modules, in the order ``--help`` lists them.
COMMANDS = ("analyze", "closure", "optimize", "sweep", "plan", "reproduce", "view")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, as for every other input error
        raise SystemExit(_fail(f"{self.prog}: {message}"))


def _fail(message: str) -> int:
    print(f"synergrasp: error: {message}".replace("\n", " "), file=sys.stderr)
    return 2


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="synergrasp",
        description="Grasp analysis of hands driven by postural synergies (SI units).",
    )
    parser.add_argument("--version", action="version", version=f"synergrasp {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"synergrasp.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 success, 2 bad input)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args) or 0)
    except SystemExit as exc:
        return int(exc.code or 0) if isinstance(exc.code, int) else _fail(str(exc.code))
    except SynergraspError as exc:
        if debug:
            raise
        return _fail(str(exc))
    except (OSError, ValueError) as exc:
        if debug:
            raise
        return _fail(f"{type(exc).__name__}: {exc}")
    except KeyboardInterrupt:
        return _fail("interrupted")
    except BrokenPipeError:  # the reader went away (e.g. `| head`): not an error to report
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
