"""``social-affect sweep``: the command line's sweep command."""

from __future__ import annotations

import os
import sys
from typing import Any

from experiments import UsageError
from experiments.sweep.folder import LOG
from experiments.sweep.run import run_sweep
from experiments.sweep.spec import load_sweep
from experiments.sweep.summary import markdown_table, summary_rows
from experiments.sweep.values import count_text


def command(args: Any) -> int:
    """``social-affect sweep SWEEP_FILE_OR_PRESET [--scheduler ADDRESS] [--workers N] [--out DIR]
    [--force]``.

    Returns 0 when every run succeeded, 1 when some failed (listed at the end).
    """
    try:
        sweep = load_sweep(args.sweep)
    except ValueError as error:
        raise UsageError(str(error)) from None
    out = args.out if args.out is not None else os.path.join("outputs", sweep.name)
    result = run_sweep(
        sweep, out, scheduler=args.scheduler, workers=args.workers, force=bool(args.force)
    )
    print(markdown_table(summary_rows(result.summary)))
    ran = f"{result.ran} run now, {result.skipped} done earlier"
    print(
        f"{count_text(result.total, 'run')} ({ran}) in {result.seconds:.1f} s; wrote {result.out}"
    )
    if result.failures:
        print(f"{len(result.failures)} of {result.total} runs FAILED:", file=sys.stderr)
        for failure in result.failures:
            print(
                f"  cell {failure['cell']}, condition {failure['condition']}, "
                f"seed {failure['seed']}: {failure['error']}",
                file=sys.stderr,
            )
        print(
            f"their tracebacks are in {result.out / LOG}; rerun the same command to retry them",
            file=sys.stderr,
        )
        return 1
    return 0
