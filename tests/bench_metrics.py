"""``benchmarks/metrics.py`` loaded as a module, for the tests that use its synthetic traces."""

from __future__ import annotations

import importlib.util
from pathlib import Path

_SPEC = importlib.util.spec_from_file_location(
    "bench_metrics", Path(__file__).parents[1] / "benchmarks" / "metrics.py"
)
bench = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(bench)
