"""The ``resetband`` command line: ``resetband study`` reproduces the paper on a built-in example,
``resetband tune CONFIG.toml`` answers it for a user's own loop."""

from __future__ import annotations

import argparse
import sys

from . import __version__
from .errors import ResetbandError


def _failure(exc: BaseException) -> str:
    """One line for an error that is not resetband's own (no traceback without ``--debug``)."""
    if isinstance(exc, OSError):
        where = f": {exc.filename}" if exc.filename is not None else ""
        return f"{exc.strerror or exc}{where}"
    if isinstance(exc, RecursionError):
        return "input nested too deeply (maximum recursion depth exceeded)"
    if isinstance(exc, MemoryError):
        return f"out of memory{f': {exc}' if str(exc) else ''}"
    return f"{type(exc).__name__}: {exc}"


def _debug_option(parser: argparse.ArgumentParser, default: object) -> None:
    parser.add_argument("--debug", action="store_true", default=default, help="show the traceback of an error")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``resetband``; returns the exit status."""
    from . import study, tune

    parser = argparse.ArgumentParser(prog="resetband", description=__doc__)
    parser.add_argument("--version", action="version", version=f"resetband {__version__}")
    _debug_option(parser, False)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, module, text in (
        ("study", study, "the paper's study on a built-in example"),
        ("tune", tune, "the reset band for your own loop, from a TOML file"),
    ):
        p = sub.add_parser(name, help=text)
        module.add_arguments(p)
        _debug_option(p, argparse.SUPPRESS)  # --debug before or after the command
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    command = args.command
    try:
        if command == "study":
            result = study.run_study(args.example, args.out, quick=args.quick, force=args.force)
            print(f"resetband study ({args.example}): wrote {len(result.files) + 2} files to {result.out}/ "
                  f"in {result.results['wall_time_s']:.1f} s; see {result.out / 'report.md'}")  # fmt: skip
            if args.timings:
                print(result.timings_text())
            return 0
        return tune.run(args)
    except (ResetbandError, OSError, RecursionError, OverflowError, MemoryError) as exc:
        if args.debug:
            raise
        message = str(exc) if isinstance(exc, ResetbandError) else _failure(exc)
        print(f"resetband {command}: error: {' '.join(message.split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(f"resetband {command}: interrupted", file=sys.stderr)
        return 130
