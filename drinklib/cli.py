"""The ``drinklib`` console script.

Each sub-command lives in its own module under :mod:`drinklib.commands` and defines
``add_parser(subparsers)`` (which registers its arguments and sets ``func``) so the commands stay
independent of each other. Nothing in the library calls :func:`main`: commands that run others
(``demo``) call the library functions.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import traceback
from pathlib import Path

from drinklib import __version__
from drinklib.commands import (crossval, demo, evaluate, figures, generate, headroom, metrics,
                               preprocess, retarget, synth, train)
from drinklib.errors import DataError, SafetyError
from drinklib.fileio import TERMINATION_REQUESTED, request_termination

COMMANDS = (demo, synth, preprocess, train, evaluate, generate, crossval, headroom, retarget,
            metrics, figures)


class DefaultsHelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows each option's default, except where there is none to show (required options, flags
    that are off, and ``None`` defaults, whose meaning the help text states)."""

    def _get_help_string(self, action):
        if action.required or action.default is None or action.default is False \
                or action.default == []:
            return action.help
        return super()._get_help_string(action)


class CommandParser(argparse.ArgumentParser):
    """An ArgumentParser whose help shows every option's default (``--help`` of each command)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    parser = CommandParser(
        prog="drinklib", description="Learn human-like robot drinking motion from human "
        "demonstrations (IMU or mocap), generate it with an autoregressive STS-GCN and retarget "
        "it to a UR5e.")
    parser.add_argument("--version", action="version", version=f"drinklib {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the Python traceback of an error (before the command: "
                             "drinklib --debug COMMAND ...)")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                       parser_class=CommandParser)
    for command in COMMANDS:
        command.add_parser(subparsers)
    return parser


EXIT_CODES = ((DataError, 2), (SafetyError, 3), (OSError, 4))
"""Exit code per error class: bad input 2, refused robot motion 3, a file-system fault (disk full,
permission denied) 4; anything else is a bug, exit 1. Argparse's own usage errors also exit 2."""


def _interrupt(signum, frame):
    request_termination()
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run one command; an error ends as one line on stderr and its :data:`EXIT_CODES` code.

    SIGTERM (``kill``, a job scheduler's time limit) is handled as Ctrl-C: the command unwinds,
    so an output set being written (:class:`drinklib.fileio.FileSet`) removes its temporaries.
    """
    args = build_parser().parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _interrupt) if main_thread else None
    if main_thread:
        # A parent may have started us with SIGTERM blocked (the mask survives exec): unblock it,
        # or a `kill` would stay pending until the command had finished.
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
    TERMINATION_REQUESTED.clear()
    try:
        code = int(args.func(args) or 0)
        if TERMINATION_REQUESTED.is_set():   # the interrupt was swallowed before it reached us
            raise KeyboardInterrupt
        return code
    except KeyboardInterrupt:
        print(f"drinklib {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # one line per error class; --debug for the traceback
        if args.debug:
            traceback.print_exc()
        code = next((c for cls, c in EXIT_CODES if isinstance(exc, cls)), 1)
        if code == 4:
            where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            text = f"{where}{exc.strerror or exc}"
            if isinstance(exc, FileExistsError) and exc.filename \
                    and not Path(exc.filename).is_dir():   # mkdir onto a file
                text = f"{exc.filename}: is a file; expected a folder"
        elif code == 1:
            text = (f"internal error {type(exc).__name__}: {exc} (a bug: rerun with "
                    "drinklib --debug and report the traceback)")
        else:
            text = str(exc)
        print(f"drinklib {args.command}: {text}", file=sys.stderr)
        return code
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
