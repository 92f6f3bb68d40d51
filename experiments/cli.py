"""The ``social-affect`` command line.

This module stays light to import (argparse and the standard library only): every heavy
import (numpy, pandas, matplotlib, the commands themselves) happens inside :func:`main`'s
interrupt guard, so Ctrl-C at any moment prints one line and exits 130 instead of a traceback
from deep inside a library.

Each subcommand lives in its own module and exposes ``command(args) -> int``. A command
signals bad input by raising :class:`experiments.UsageError`; it is printed as one line and
the process exits 2. A bad argument (``--seeds two``, an unknown command) is the same: one
line ``social-affect run: error: --seeds: invalid int value: 'two' (see social-affect run
--help)``, without argparse's usage block, and exit 2.
"""

from __future__ import annotations

import os
import signal
import sys

PROG = "social-affect"
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
INTERRUPTED = f"{PROG}: interrupted"


def _exit_quietly(signum, frame) -> None:
    """Ctrl-C before :func:`main`'s guard is up (or after it is down): one line, exit 130."""
    os.write(2, (INTERRUPTED + "\n").encode())
    os._exit(EXIT_INTERRUPTED)


# Run as the program (the console script or ``python -m experiments.cli``), Ctrl-C must be
# quiet from the first line on, imports included; imported by other code, leave SIGINT alone.
_AS_PROGRAM = __name__ == "__main__" or os.path.basename(sys.argv[0] or "").startswith(PROG)
if _AS_PROGRAM and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    signal.signal(signal.SIGINT, _exit_quietly)

import argparse  # noqa: E402  (after the handler, so Ctrl-C during these is quiet too)
import importlib  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from typing import NoReturn  # noqa: E402

from experiments import UsageError  # noqa: E402
from experiments.flags import add_external_arguments, add_fit_command  # noqa: E402

COMMAND_MODULES: dict[str, str] = {
    "paper": "experiments.paper",
    "run": "experiments.run_command",
    "analyse": "experiments.analyse",
    "sweep": "experiments.sweep",
    "fit": "experiments.fit",
}
"""Subcommand → module holding its ``command(args)``."""


class ArgumentError(Exception):
    """A bad command-line argument, as argparse words it, and the parser that met it."""

    def __init__(self, prog: str, message: str) -> None:
        super().__init__(message)
        self.prog = prog
        self.message = message

    def line(self) -> str:
        """The one line printed: ``<prog>: error: <message> (see <prog> --help)``."""
        return f"{self.prog}: error: {self.message} (see {self.prog} --help)"


class _Parser(argparse.ArgumentParser):
    """argparse's parser, with errors raised as :class:`ArgumentError` for :func:`main` to
    print as one line, like every other usage error (argparse prints the usage block first)."""

    def error(self, message: str) -> NoReturn:
        raise ArgumentError(self.prog, message.removeprefix("argument "))


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("social-affect")
    except PackageNotFoundError:  # running from a source tree that was never installed
        return "unknown (not installed)"


def _output_arguments(command: argparse.ArgumentParser, default: str | None, shown: str) -> None:
    """``--out`` (default ``default``, described as ``shown``) and ``--force``."""
    command.add_argument("--out", default=default, help=f"output folder (default {shown})")
    command.add_argument(
        "--force",
        action="store_true",
        help="write into a non-empty folder that no earlier run of this command made",
    )


def _figure_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--format",
        default="png",
        metavar="FORMATS",
        help="figure formats, comma-separated, of png, svg, pdf (default png)",
    )
    parser.add_argument(
        "--dpi", type=int, default=100, help="figure resolution, 20..1200 (default 100)"
    )


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=PROG,
        description="Active-inference search agents with a circumplex emotion readout.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {_version()}")
    commands = parser.add_subparsers(dest="command", required=True)

    paper = commands.add_parser(
        "paper", help="reproduce the paper's five scenarios (traces, report, figures)"
    )
    paper.add_argument(
        "--seeds", type=int, default=10, help="number of seeds, run as 0..N-1 (default 10)"
    )
    paper.add_argument("--horizon", type=int, default=4, help="planning horizon H >= 1 (default 4)")
    _figure_arguments(paper)
    _output_arguments(paper, "outputs/paper", "outputs/paper")

    run = commands.add_parser(
        "run", help="run a multi-agent experiment (a preset name or a TOML file)"
    )
    run.add_argument("experiment", metavar="PRESET_OR_FILE", help="preset name or TOML file")
    run.add_argument(
        "--agents", type=int, default=None, help="override agents.count (1..1,000,000)"
    )
    run.add_argument(
        "--seeds",
        type=int,
        default=None,
        help="number of seeds, run as 0..N-1 (default 10, at most 100,000)",
    )
    run.add_argument(
        "--conditions", default=None, help="comma-separated conditions to run (default: all)"
    )
    _output_arguments(run, None, "outputs/<name>")

    analyse = commands.add_parser(
        "analyse", help="collective-emotion metrics, figures and an HTML report from traces"
    )
    analyse.add_argument(
        "paths", nargs="+", metavar="PATH", help="a traces file, a run folder or a sweep folder"
    )
    analyse.add_argument(
        "--reference",
        default=None,
        metavar="CONDITION",
        help="compare every condition with this one (default: baseline, else the first)",
    )
    analyse.add_argument(
        "--per-cell",
        action="store_true",
        help="also draw each sweep cell's or source's own figures and the animated GIFs",
    )
    _figure_arguments(analyse)
    _output_arguments(analyse, None, "PATH/analysis")
    add_external_arguments(analyse)

    sweep = commands.add_parser(
        "sweep", help="run a grid of experiments on a local pool or a Dask cluster"
    )
    sweep.add_argument(
        "sweep", metavar="SWEEP_FILE_OR_PRESET", help="sweep preset name or TOML file"
    )
    sweep.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a dask.distributed scheduler (tcp://HOST:PORT); default: a local process pool",
    )
    sweep.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local pool size (default: the CPU count); with --scheduler, wait for N workers",
    )
    _output_arguments(sweep, None, "outputs/<sweep name>")
    add_fit_command(commands, _output_arguments)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit status.

    Inside the guard Ctrl-C raises KeyboardInterrupt, so commands clean up (staged outputs
    are removed, the output folder is left as it was); it then prints one line and returns
    130. Run as the program, Ctrl-C before and after the guard exits 130 at once.
    """
    try:
        if signal.getsignal(signal.SIGINT) is _exit_quietly:
            signal.signal(signal.SIGINT, signal.default_int_handler)
        args = _parser().parse_args(argv)
        # the library chooses no matplotlib backend; the CLI draws files only, so it wants Agg
        # (a backend the user asks for by MPLBACKEND still wins)
        os.environ.setdefault("MPLBACKEND", "Agg")
        module = importlib.import_module(COMMAND_MODULES[args.command])
        return int(module.command(args))
    except UsageError as error:
        print(f"{PROG} {_command_of(argv)}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except ArgumentError as error:
        print(error.line(), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(INTERRUPTED, file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if _AS_PROGRAM:
            signal.signal(signal.SIGINT, _exit_quietly)


def _command_of(argv: Sequence[str] | None) -> str:
    words = list(sys.argv[1:] if argv is None else argv)
    return next((w for w in words if w in COMMAND_MODULES), "")


if __name__ == "__main__":
    raise SystemExit(main())
