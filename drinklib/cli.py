"""The ``drinklib`` console script.

Each sub-command lives in its own module under :mod:`drinklib.commands` and defines
``add_parser(subparsers)`` (which registers its arguments and sets ``func``) so the commands stay
independent of each other. Nothing in the library calls :func:`main`: commands that run others
(``demo``) call the library functions.

Start-up imports only the command that runs: ``drinklib --help`` imports no command module (the
list of commands comes from :data:`COMMANDS`, whose one-line help tests/test_packaging.py checks
against each module's own), and ``drinklib retarget ...`` imports
:mod:`drinklib.commands.retarget` alone.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
import traceback
from pathlib import Path

from drinklib import __version__
from drinklib.errors import DataError, SafetyError
from drinklib.fileio import TERMINATION_REQUESTED, request_termination

COMMANDS = {
    "demo": "end-to-end demo on the embedded SYNTHETIC protocol (no download)",
    "synth": "write the SYNTHETIC 5 x 6 x 10 drinking protocol as MetaMotion CSVs",
    "preprocess": "reconstruct, segment and time-normalise a directory of recordings",
    "train": "train a drinking generator (STS-GCN, siMLPe, or the landmark generator) on a "
    "dataset NPZ",
    "evaluate": "evaluate a trained run against the baselines",
    "generate": "generate the drink of every trial of a dataset with a trained run",
    "personalise": "fit a trained run's personalisation prior (for generate / retarget --demos, "
    "--style-seed)",
    "crossval": "cross-validate the default model, the paper config, the siMLPe peer and every "
    "baseline on held-out participants",
    "headroom": "oracles and a participant learning curve: how far any generator can get on "
    "people it never saw",
    "retarget": "retarget a drinking trajectory onto the UR5e",
    "metrics": "smoothness / path-shape metrics of a trajectory CSV",
    "figures": "regenerate the paper's figures (PNG + SVG + HTML) and figures/README.md",
}
"""Every sub-command (module ``drinklib.commands.<name>``) in ``--help`` order, with the one-line
help its module registers; listed here so that ``--help`` and start-up import no command module."""


def command_module(name: str):
    """The module ``drinklib.commands.<name>`` (imported on first use)."""
    return importlib.import_module(f"drinklib.commands.{name}")


class DefaultsHelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows each option's default, except where there is none to show (required options, flags
    that are off, and ``None`` defaults, whose meaning the help text states)."""

    def _get_help_string(self, action):
        if (
            action.required
            or action.default is None
            or action.default is False
            or action.default == []
        ):
            return action.help
        return super()._get_help_string(action)


class CommandParser(argparse.ArgumentParser):
    """An ArgumentParser whose help shows every option's default (``--help`` of each command)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole command line; with ``only``, the full parser of that command alone and a
    one-line entry (name and help, no options) for every other, so that only its module is
    imported."""
    parser = CommandParser(
        prog="drinklib",
        description="Learn human-like robot drinking motion from human "
        "demonstrations (IMU or mocap), generate it with a one-shot STS-GCN and retarget "
        "it to a UR5e.",
    )
    parser.add_argument("--version", action="version", version=f"drinklib {__version__}")
    parser.add_argument(
        "--debug",
        action="store_true",
        help="show the Python traceback of an error (before the command: "
        "drinklib --debug COMMAND ...)",
    )
    subparsers = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=CommandParser
    )
    for name, text in COMMANDS.items():
        if only is None or name == only:
            command_module(name).add_parser(subparsers)
        else:
            subparsers.add_parser(name, help=text, add_help=False)
    return parser


def _command_word(argv: list[str]) -> str:
    """The sub-command named on the command line (the first word that is not a top-level
    option); "" when there is none or it names no command (argparse then says so)."""
    word = next((a for a in argv if not a.startswith("-")), "")
    return word if word in COMMANDS else ""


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
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(only=_command_word(argv)).parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _interrupt) if main_thread else None
    if main_thread:
        # A parent may have started us with SIGTERM blocked (the mask survives exec): unblock it,
        # or a `kill` would stay pending until the command had finished.
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
    TERMINATION_REQUESTED.clear()
    try:
        code = int(args.func(args) or 0)
        if TERMINATION_REQUESTED.is_set():  # the interrupt was swallowed before it reached us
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
            if (
                isinstance(exc, FileExistsError)
                and exc.filename
                and not Path(exc.filename).is_dir()
            ):  # mkdir onto a file
                text = f"{exc.filename}: is a file; expected a folder"
        elif code == 1:
            text = (
                f"internal error {type(exc).__name__}: {exc} (a bug: rerun with "
                "drinklib --debug and report the traceback)"
            )
        else:
            text = str(exc)
        print(f"drinklib {args.command}: {text}", file=sys.stderr)
        return code
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
