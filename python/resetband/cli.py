"""The ``resetband`` command line: ``resetband study`` reproduces the paper on a built-in example,
``resetband init FILE.toml`` writes a commented configuration, ``resetband tune FILE.toml`` answers the paper's
question for the loop it describes."""

from __future__ import annotations

import argparse
import atexit
import os
import sys
import threading
import warnings
from typing import Any, NoReturn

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


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage error on one line (the usage block is ``--help``'s)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _one_line_warning(command: str) -> object:
    """``warnings.showwarning`` without ``--debug``: a warning on one line, without resetband's file and line."""

    def show(message: Warning | str, category: type[Warning], *_: object, **__: object) -> None:
        print(f"resetband {command}: warning: {category.__name__}: {' '.join(str(message).split())}", file=sys.stderr)

    return show


def _debug_option(parser: argparse.ArgumentParser, default: object) -> None:
    parser.add_argument("--debug", action="store_true", default=default, help="show the traceback of an error")


#: What ``resetband --help`` says (plain text: argparse prints it as is).
DESCRIPTION = (
    "Reset controllers with quantized sensors and reset bands. 'resetband study' reproduces the paper on a built-in "
    "example; 'resetband init FILE.toml' writes a commented configuration of your loop to edit; 'resetband tune "
    "FILE.toml' tunes its reset band and writes the report."
)

#: The Python keywords of messages shared with the API, as the command line spells them.
_CLI_TERMS = (("--force (force=True)", "--force"), ("force=True", "--force"))


def _cli_terms(message: str) -> str:
    for api, cli in _CLI_TERMS:
        message = message.replace(api, cli)
    return message


def console() -> NoReturn:
    """The ``resetband`` script and ``python -m resetband``: :func:`main`, then the end of the process as
    Python's own exit would end it (the threads' exit functions run and the other threads joined, the ``atexit``
    functions run, stdout and stderr flushed; status 120 if stdout cannot be flushed, as CPython's) but without
    its teardown of every imported module, which takes 0.2-0.4 s after SciPy, cvxpy and matplotlib
    (``os._exit``; mypy ends the same way). Under a profiler, debugger or coverage tool (``sys.getprofile()`` or
    ``sys.gettrace()`` set), which write their output at the normal exit, it exits normally; so does an exception
    (``--debug``) or a ``SystemExit`` (``--help``, a usage error)."""
    status = main()
    if sys.getprofile() is not None or sys.gettrace() is not None:
        raise SystemExit(status)
    # what the interpreter runs at its exit, in its order: the threads' exit functions (an executor's shutdown),
    # the other non-daemon threads joined, then the atexit functions (logging's flush, multiprocessing's joins)
    threading._shutdown()  # type: ignore[attr-defined]
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (``| head``) or a closed stream
            status = status or 120
    os._exit(status)


def main(argv: list[str] | None = None) -> int:
    """The command line (``argv``: the arguments after ``resetband``; None: ``sys.argv``); returns the exit
    status (:func:`console` is the script)."""
    from . import study, templates, tune

    parser = _Parser(prog="resetband", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"resetband {__version__}")
    _debug_option(parser, False)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, module, text in (
        ("study", study, "the paper's study on a built-in example"),
        ("init", templates, "write a commented configuration file (TOML) to start from"),
        ("tune", tune, "the reset band for your own loop, from a TOML file (resetband init writes one)"),
    ):
        p = sub.add_parser(name, help=text, description=f"resetband {name}: {text}.")
        module.add_arguments(p)
        _debug_option(p, argparse.SUPPRESS)  # --debug before or after the command
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    command = args.command
    with warnings.catch_warnings():
        if not args.debug:
            warnings.showwarning = _one_line_warning(command)  # type: ignore[assignment]
        return _run(args, command, study, templates, tune)


def _run(args: argparse.Namespace, command: str, study: Any, templates: Any, tune: Any) -> int:
    """The command, its errors on one line of stderr (tracebacks with ``--debug``)."""
    try:
        if command == "study":
            result = study.run_study(args.example, args.out, quick=args.quick, force=args.force)
            print(f"resetband study ({args.example}): wrote {len(result.files) + 2} files to {result.out}/ "
                  f"in {result.results['wall_time_s']:.1f} s; see {result.out / 'report.md'}")  # fmt: skip
            if args.timings:
                print(result.timings_text())
            return 0
        if command == "init":
            return templates.run(args)
        return tune.run(args)
    except (ResetbandError, OSError, RecursionError, OverflowError, MemoryError) as exc:
        if args.debug:
            raise
        message = _cli_terms(str(exc) if isinstance(exc, ResetbandError) else _failure(exc))
        print(f"resetband {command}: error: {' '.join(message.split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(f"resetband {command}: interrupted", file=sys.stderr)
        return 130
