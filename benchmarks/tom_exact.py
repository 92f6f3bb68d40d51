"""How far the theory-of-mind readers are from the exact posterior, on random small worlds.

The exact reference is tests/tom_exact.py (its module notes give the model): 3–6 nodes, 2–3
agents, 3–8 steps, the reader at a random walk, the senders level-1 searchers moving
uniformly over their allowed moves. With ``observe_others = "radius"`` (radius 1 here) the
reader misses some of the senders' steps; the exact posterior sums over the unseen nodes
under that uniform move model (the process the cases are drawn from), and over the senders'
outcome sequences.

For each case: KL(exact || reader) in nats, for the like-me reader (stand-in = its own prior),
the tracked reader as the population runs it (with its finder's action model, η =
``FINDER_LEAVES``), and the tracked reader at η = 1 (``tracked_eta1``: the labels alone, no
model of the finder's moves, which is these senders' action model: they move uniformly
whatever they saw), and the tracked reader with the senders' unseen paths marginalised
(``tracked_paths``, :mod:`social_affect.tracked_paths` at the senders' own η, 1 for uniform
movers: a forward filter over each sender's node and looks at x under their move model,
restricted to where the reader could not see it; a reference, not yet in the population
step). Rows, each over the same
``--cases`` random cases:

* ``world``: outcomes as the project's world gives them (visible iff on the object), the
  agents' detection uniform in [0.8, 0.99] (the presets use 0.95);
* ``model``: outcomes drawn from the agents' own model (a look at the object fails with
  probability 1 - p), the process the exact posterior is the Bayes posterior of;
* ``everyone``: no gaps, world outcomes; ``p = 1``: detection 1 with no gaps, where the
  tracked reader at η = 1 claims exactness (its largest |tracked_eta1 - exact| is printed
  on every row).

Then the same four rows with senders whose moves are those of the population's searchers
(``..., finders stay``): a sender on the object's node stays there with probability 1 - η,
η = ``FINDER_LEAVES`` (tests/tom_exact.py's notes; on ``empathy_grid`` a searcher that has
just seen the object stays on it at every one of its next steps). The exact posterior then
also reads the senders' moves; ``tracked_paths`` takes the same η, and is the reader exact
at p = 1 with every step seen there (its largest |tracked_paths - exact| is printed). The
last row, world outcomes with gaps and finders who stay, is the headline: the senders the
population's readers meet.

Run: ``python benchmarks/tom_exact.py [--cases 200] [--seed 0]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import tom_exact as te  # the reference lives with the tests

from social_affect.tracked import FINDER_LEAVES

UNIFORM_ROWS = {
    "model": {"radius": 1, "detection": (0.8, 0.99)},
    "everyone": {"radius": None, "detection": (0.8, 0.99), "world_detection": 1.0},
    "p = 1": {"radius": None, "detection": 1.0},
    "world": {"radius": 1, "detection": (0.8, 0.99), "world_detection": 1.0},
}
# the same rows with senders who stay on the object (η = FINDER_LEAVES), as the population's do
FINDER = {"finder_leaves": FINDER_LEAVES}
ROWS = {
    **UNIFORM_ROWS,
    **{f"{name}, finders stay": {**options, **FINDER} for name, options in UNIFORM_ROWS.items()},
}
# the reader exact at p = 1 with every step seen, per senders' move model
EXACT_READER = {False: "tracked_eta1", True: "tracked_paths"}


def measure(cases: int, seed: int, options: dict) -> tuple[dict[str, np.ndarray], float]:
    """KL(exact || reader) per reader over ``cases`` random cases, and max |reader - exact|
    for the reader that claims exactness at p = 1 with every step seen under these senders'
    moves (:data:`EXACT_READER`)."""
    rng = np.random.default_rng(seed)
    kl: dict[str, list[float]] = {name: [] for name in te.READERS}
    exact_reader = EXACT_READER["finder_leaves" in options]
    largest = 0.0
    for _ in range(cases):
        case = te.random_case(rng, **options).case
        exact = te.exact_posterior(case)
        for name, reader in te.READERS.items():
            posterior = reader(case)
            kl[name].append(te.kl_divergence(exact, posterior))
            if name == exact_reader:
                largest = max(largest, float(np.abs(posterior - exact).max()))
    return {name: np.array(values) for name, values in kl.items()}, largest


def summary(kl: dict[str, np.ndarray]) -> str:
    """``like_me mean X p95 Y; tracked mean Z p95 W; tracked_eta1 ...``."""
    return "; ".join(
        f"{name} mean {values.mean():.4f} p95 {np.percentile(values, 95):.4f}"
        for name, values in kl.items()
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=200, help="random cases per row (>= 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the cases")
    args = parser.parse_args(argv)
    if args.cases < 1:
        parser.error(f"--cases must be >= 1, got {args.cases}")
    last = ""
    for row, options in ROWS.items():
        start = time.perf_counter()
        kl, largest = measure(args.cases, args.seed, options)
        worse = int((kl["tracked"] > kl["like_me"] + 1e-12).sum())
        paths_worse = int((kl["tracked_paths"] > kl["like_me"] + 1e-12).sum())
        print(
            f"{row:>22}: {summary(kl)}; worse than like_me in: tracked {worse}, "
            f"tracked_paths {paths_worse} of {args.cases}; "
            f"max |{EXACT_READER['finder_leaves' in options]} - exact| {largest:.2e} "
            f"({time.perf_counter() - start:.0f} s)",
            flush=True,
        )
        last = summary(kl)
    print(f"KL to the exact posterior over {args.cases} cases (world row, finders stay): {last}")


if __name__ == "__main__":
    main()
