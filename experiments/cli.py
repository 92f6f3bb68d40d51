"""The ``social-affect`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from experiments import paper


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="social-affect",
        description="Active-inference search agents with a circumplex emotion readout.",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    reproduce = commands.add_parser(
        "paper", help="reproduce the paper's five scenarios (traces, report, figures)"
    )
    reproduce.add_argument(
        "--seeds", type=int, default=10, help="number of seeds, run as 0..N-1 (default 10)"
    )
    reproduce.add_argument(
        "--horizon", type=int, default=4, help="planning horizon H >= 1 (default 4)"
    )
    reproduce.add_argument(
        "--out", default=str(paper.DEFAULT_OUT), help="output folder (default outputs/paper)"
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    args = _parser().parse_args(argv)
    if args.command == "paper":
        try:
            paper.check_inputs(args.seeds, args.horizon)
        except ValueError as error:
            print(f"social-affect paper: error: {error}", file=sys.stderr)
            return 2
        try:
            paper.prepare_out(args.out)
        except ValueError as error:
            print(f"social-affect paper: error: --out: {error}", file=sys.stderr)
            return 2
        outputs = paper.reproduce(seeds=args.seeds, horizon=args.horizon, out=args.out)
        print(f"wrote {len(outputs)} files to {args.out}:")
        for path in outputs.values():
            print(f"  {path}")
        print(f"see {outputs['report']} for the reproduction report")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
