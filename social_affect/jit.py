"""The one way this package compiles a kernel: numba's ``njit``, configured for this code.

Kernels are the hot loops of the batched step, written row by row where numpy would need many
passes over (agents, states) arrays. Every kernel keeps a numpy (or plain per-agent) reference
that the tests compare it with.

The configuration, and why:

* ``cache=True``: compiled code is kept in ``__pycache__`` beside the module, so only the first
  process on a machine pays the compilation;
* ``error_model="numpy"``: a float division by zero gives inf or nan, as numpy's does, instead
  of raising;
* ``fastmath=False``: IEEE arithmetic, no reassociation, so a kernel's sums run in the order
  its loops say;
* no ``parallel``: one thread per process, as the population step already runs with one BLAS
  thread; parallelism is across runs (a pool or Dask), and results do not depend on it;
* lazy: numba is imported, and the kernel compiled (or loaded from the cache), at the first
  call, so importing the package stays quick for what never runs a kernel.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable

__all__ = ["kernel"]

_LOCK = threading.Lock()


def kernel(function: Callable) -> Callable:
    """``function`` compiled by numba with this package's settings (see the module docstring),
    at its first call; ``.py_func`` is the plain Python function (a slow reference)."""
    compiled: list[Callable] = []

    @functools.wraps(function)
    def call(*args):
        if not compiled:
            with _LOCK:
                if not compiled:
                    import numba

                    options = {"cache": True, "error_model": "numpy", "fastmath": False}
                    compiled.append(numba.njit(**options)(function))
        return compiled[0](*args)

    call.py_func = function
    return call
