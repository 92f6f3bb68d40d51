"""Runners, the paper reproduction, multi-agent experiments, sweeps and the command line.

Kept free of heavy imports: ``experiments.cli`` imports this package before its interrupt
guard is in place.
"""


class UsageError(ValueError):
    """Bad command-line input, found before any work starts (printed as one line, exit 2)."""
