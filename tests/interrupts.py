"""Children a test interrupts: SIGINT at its default in the child, whatever it is in the suite.

A process started with SIGINT ignored (any background job of a non-interactive shell, or
``nohup``) hands the ignored disposition on through fork and exec, and a Python started
that way installs no KeyboardInterrupt handler. Its SIGINT then does nothing, so a test that
sends one either fails (the child never stops) or, where finishing first is allowed, passes
without testing anything. Every test that interrupts a child starts it through
:func:`interruptible`.

The disposition is reset by a small Python that then execs the command, not by
``preexec_fn``, which is unsafe in a process with threads (the Dask tests run a cluster in
the test process). ``exec`` keeps the process id, so the test signals the command itself.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

_RESET_AND_EXEC = (
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
    "os.execvp(sys.argv[1], sys.argv[1:])"
)


def interruptible(argv: Sequence[str]) -> list[str]:
    """``argv`` run with SIGINT at its default disposition (so Python makes it Ctrl-C)."""
    return [sys.executable, "-c", _RESET_AND_EXEC, *argv]
