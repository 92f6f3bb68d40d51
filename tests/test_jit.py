"""social_affect.jit: kernels compile lazily, keep numpy's float semantics, and match Python."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from social_affect.jit import kernel


@kernel
def _reciprocal_sum(x):
    total = 0.0
    for i in range(x.shape[0]):
        total += 1.0 / x[i]
    return total


def test_a_kernel_equals_its_python_function_and_divides_as_numpy_does():
    x = np.array([0.5, 4.0, 0.25])
    assert _reciprocal_sum(x) == _reciprocal_sum.py_func(x) == 2.0 + 0.25 + 4.0
    # error_model="numpy": 1/0 is inf, not ZeroDivisionError
    assert _reciprocal_sum(np.array([1.0, 0.0])) == np.inf
    assert np.isnan(_reciprocal_sum(np.array([0.0, -0.0])))


def test_importing_the_package_does_not_import_numba():
    code = "import social_affect.jit, social_affect.population, sys; print('numba' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
