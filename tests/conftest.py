"""Suite-wide test configuration.

Hypothesis runs derandomised everywhere (locally and under ``.ci/run``): each property test
draws the same examples on every run, so a failure is reproducible and a mutant cannot
survive by luck of the draw. ``HYPOTHESIS_PROFILE=explore`` draws fresh examples instead, for
hunting new counterexamples by hand.

Matplotlib draws with the Agg backend whatever the shell's ``MPLBACKEND``: the library chooses
no backend itself (a notebook keeps its own), so the tests choose one, as the CLI does.
"""

from __future__ import annotations

import os

import matplotlib
from hypothesis import settings

matplotlib.use("Agg")

settings.register_profile("derandomized", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "derandomized"))
