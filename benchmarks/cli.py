"""The ``ycbgap`` command line: one console script, one module per subcommand.

Each subcommand module exposes ``register(subparsers)``, which adds its parser and sets
``func`` (called with the parsed namespace, returns an exit code). Add a module name to
``COMMANDS`` to add a subcommand.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import select
import sys

COMMANDS = (
    "benchmarks.commands.objects",
    "benchmarks.commands.scene",
    "benchmarks.commands.demo",
    "benchmarks.commands.fetch_ycb",
    "benchmarks.commands.recognize",
    "benchmarks.commands.study",
    "benchmarks.commands.dataset",
    "benchmarks.commands.evaluate",
    "benchmarks.commands.realism",
    "benchmarks.commands.twin",
    "benchmarks.commands.sensorise",
    "benchmarks.bench",
)


class UsageError(Exception):
    """A user mistake on the command line: printed as one line, exit status 2."""


#: What a command raises for bad input (a bad file, type or value, an OS error on a path the
#: user named, a refused model): printed as one line, exit status 2. Input is validated where
#: it is parsed, so these name the file or option; anything else is a bug and keeps its
#: traceback.
INPUT_ERRORS = (UsageError, ValueError, TypeError, OSError, RuntimeError)


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, like every other input error."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def one_line(exc: BaseException) -> str:
    """The message of an input error as one line (an OSError names its path)."""
    if isinstance(exc, OSError) and exc.strerror and exc.filename is not None:
        text = f"{exc.filename}: {exc.strerror}"
        if exc.filename2 is not None:
            text += f" (and {exc.filename2})"
    else:
        text = str(exc) or type(exc).__name__
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return " ".join(lines[:1] + ["; ".join(lines[1:])] if len(lines) > 1 else lines)


def build_parser() -> argparse.ArgumentParser:
    """Return the ``ycbgap`` parser with every subcommand registered."""
    parser = Parser(
        prog="ycbgap",
        description="Measure how much an RGB-D object recogniser loses when the camera changes.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(name).register(subparsers)
    return parser


def _input_error(args, exc: BaseException) -> int:
    """Print an input error as one line and return exit status 2 (``-v``: re-raise it)."""
    if args.verbose:
        raise exc
    print(f"ycbgap {args.command}: error: {one_line(exc)}", file=sys.stderr)
    return 2


def _stdout_closed() -> bool:
    """Whether stdout is a pipe or socket whose reader has gone (poll reports an error on
    it), so that a BrokenPipeError came from writing to it and not from another pipe."""
    try:
        fd = sys.stdout.fileno()
        poller = select.poll()
    except (AttributeError, OSError, ValueError):  # no file descriptor (a test's capture)
        return False
    poller.register(fd, select.POLLOUT)
    return any(events & select.POLLERR for _, events in poller.poll(0))


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError as exc:
        if not _stdout_closed():
            return _input_error(args, exc)
        # the reader of stdout has gone (`ycbgap objects | head`): end quietly, as Unix tools
        # do; stdout goes to devnull so that flushing it at exit does not fail once more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except INPUT_ERRORS as exc:
        return _input_error(args, exc)
    except KeyboardInterrupt:
        print(f"ycbgap {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
