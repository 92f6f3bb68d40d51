"""The summary's quantiles equal scipy.stats' bit for bit, and the command does not import it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from scipy import stats

from social_affect.metrics.quantiles import logistic_cdf, norm_ppf, t_ppf

Q = np.array([0.0, 1e-300, 1e-12, 0.025, 0.5, 0.8, 0.95, 0.975, 0.995, 1 - 1e-12, 1.0])
BAD_Q = np.array([-0.1, 1.1, np.nan, -np.inf, np.inf])
DF = np.array([np.nan, -1.0, 0.0, 1e-3, 0.5, 1.0, 2.0, 4.0, 9.0, 29.0, 1e6, np.inf])


def _same(ours, theirs) -> None:
    assert type(ours) is type(theirs)
    assert np.shape(ours) == np.shape(theirs)
    assert_array_equal(np.asarray(ours), np.asarray(theirs), strict=True)
    # equal bits, so also the sign of a zero
    assert_array_equal(np.signbit(ours), np.signbit(theirs))


def test_t_ppf_is_scipy_stats_t_ppf_bit_for_bit():
    q = np.concatenate([Q, BAD_Q])
    grid_q, grid_df = np.meshgrid(q, DF)
    _same(t_ppf(grid_q, grid_df), stats.t.ppf(grid_q, grid_df))
    _same(t_ppf(q[:, None], DF[None, :]), stats.t.ppf(q[:, None], DF[None, :]))  # broadcast
    for value in (0.975, 0.5, 0.0, 1.0, 2.0):  # scalars: a numpy float, as scipy gives
        for df in (1, 9, 0, -2, np.nan, np.inf):
            _same(t_ppf(value, df), stats.t.ppf(value, df))
    n = np.arange(0, 40)  # the summary's own call: df = n - 1, n < 2 invalid
    _same(t_ppf(0.975, n - 1), stats.t.ppf(0.975, n - 1))


def test_norm_ppf_and_logistic_cdf_are_scipy_stats_bit_for_bit():
    q = np.concatenate([Q, BAD_Q])
    _same(norm_ppf(q), stats.norm.ppf(q))
    for value in (0.975, 0.5, 0.0, 1.0, -1.0, np.nan):
        _same(norm_ppf(value), stats.norm.ppf(value))
    x = np.concatenate(
        [np.linspace(-800, 800, 161), [-0.0, 0.0, 1e-300, -np.inf, np.inf, np.nan, 36.7, 37.0]]
    )
    _same(logistic_cdf(x), stats.logistic.cdf(x))
    _same(logistic_cdf(x.reshape(-1, 1)[:5]), stats.logistic.cdf(x.reshape(-1, 1)[:5]))
    for value in (0.3, -2.0, np.inf, np.nan, 5):
        _same(logistic_cdf(value), stats.logistic.cdf(value))


@pytest.mark.parametrize("shift", [0.0, 1e-9])
def test_t_ppf_tracks_its_argument(shift):
    """Not a constant: a moved q moves the quantile exactly as scipy's does."""
    q = 0.975 - shift
    assert t_ppf(q, 4) == stats.t.ppf(q, 4)
    assert (t_ppf(q, 4) == t_ppf(0.975, 4)) == (shift == 0.0)


def test_the_metrics_do_not_import_scipy_stats():
    """The summary of ``social-affect run`` imports only these (the command imports them late)."""
    code = (
        "import sys, social_affect.metrics; "
        "print(sorted(m for m in sys.modules if m.startswith('scipy.stats')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
