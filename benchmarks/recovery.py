"""Parameter recovery: simulate searchers with known parameters, fit them, compare.

Agents search the paper's graph (13 nodes, start at node 0) for T = 30 rows with the object
absent from the world and no "absent" state in their model (paper scenario 5's "definitely
here": they keep searching, so every step is a search decision), a remembered prior at node
6, horizon 4 and stochastic selection. Each agent's parameters are drawn
independently from the stated range:

* γ log-uniform in [1, 16], α log-uniform in [1, 16] (the paper's value is the top;
  ``--gamma LOW HIGH`` and ``--alpha LOW HIGH`` change them);
* prior precision uniform in [0, 6];
* detection uniform in [0.7, 0.99].

Each agent is fitted alone by :func:`social_affect.fit.fit_trajectory`, all four parameters
jointly (``--starts`` starts, stopping early where two agree), twice: from the actions only
(the main configuration, the last line's), and from the actions and the recorded labels.
Per parameter the script prints the Pearson correlation of true and fitted values (of their
logarithms for γ and α), the median absolute error, how many intervals held the truth and how
many estimates sit on a bound; also the correlation for ln(γ α). Two diagnostics follow each
table: how many agents' maxima lie below the likelihood at the true values (a search failure,
not a property of the data), and for how many the likelihood along the ridge γα = const
through the truth, γ from a quarter to four times its value, stays within 2 nats of the truth
(the data cannot tell γ from α there), and a third, the profile likelihood of γ with α
re-fitted (the other two at their estimates): for how many agents its 95% interval holds γ
halved and doubled, or quartered and quadrupled. At horizon 1 the marginal is
softmax(−γ g), so P(a) = softmax(−αγ g) and only the product is identified at all
(tests/test_fit.py); at H = 4 the paths a first action leads to shape the marginal beyond its
scale, weakly. The labels cannot separate γ from α: the readout reads
the beliefs only (valence against the prior predictive, arousal from the posterior entropy),
never q(π), so a label depends on detection and prior precision, not on γ or α. A second
table fits each parameter on its own, the other three at their true values, and a third γ
and α jointly with precision and detection at their true values (the most any fit of the
two could get, were the beliefs known).

Model comparison: ``--confusion`` agents are simulated from each of two models, "uses its
memory" (precision uniform in [2, 6]) and "ignores it" (precision 0, a uniform prior), with
γ, α as above and detection 0.95 known; both models are fitted to every agent (γ, α and,
for the first, the precision) and the one with the lower AIC is chosen.

Social (``--social`` groups of 4 per model, T = 30, the object absent, a uniform prior with
the absent state, everyone seeing everyone's last label): groups that read each other's
labels (like-me theory of mind, ``tom_noise`` uniform in [0.05, 0.5], ``contagion`` uniform
in [0, 1]) and groups that ignore them; γ, α log-uniform in [1, 16] per agent and known.
ε is fitted on a grid (:func:`social_affect.fit.profile_social`) from the actions alone and
with the labels, λ from the labels (it moves only the felt label); "reads" (ε fitted) is
compared with "ignores" (no theory of mind) by AIC on the same data.

Run: ``python benchmarks/recovery.py [--agents 50] [--confusion 20] [--social 3] [--starts 3]
[--seed 0]`` (``--agents 8 --confusion 2 --social 1`` is a quick run).
The last line reads ``parameter recovery over N agents: gamma r=X, alpha r=Y,
prior_precision r=Z``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from social_affect.fit import (
    PARAMETERS,
    FitProblem,
    Likelihood,
    SocialLikelihood,
    fit_trajectory,
    profile_social,
    simulate_searches,
    simulate_social,
)
from social_affect.worlds import paper_world

T = 30
REMEMBERED = 6
PARAMS = ("gamma", "alpha", "prior_precision", "detection")
SOCIAL_GROUP = 4


RANGES = {"gamma": (1.0, 16.0), "alpha": (1.0, 16.0)}
"""γ and α are drawn log-uniformly in these (``--gamma``, ``--alpha`` change them)."""


def draw(rng: np.random.Generator, count: int, precision=(0.0, 6.0), detection=(0.7, 0.99)):
    """``count`` parameter sets from the stated range."""
    out = []
    (g_lo, g_hi), (a_lo, a_hi) = RANGES["gamma"], RANGES["alpha"]
    for _ in range(count):
        out.append(
            {
                "gamma": float(np.exp(rng.uniform(np.log(g_lo), np.log(g_hi)))),
                "alpha": float(np.exp(rng.uniform(np.log(a_lo), np.log(a_hi)))),
                "prior_precision": float(rng.uniform(*precision)),
                "detection": float(rng.uniform(*detection)),
            }
        )
    return out


def _r(name: str, true: np.ndarray, fitted: np.ndarray) -> float:
    """Pearson r (of the logarithms for γ and α, which live on a log scale)."""
    if name in ("gamma", "alpha"):
        true, fitted = np.log(true), np.log(fitted)
    return float(np.corrcoef(true, fitted)[0, 1])


def recovery(
    truths, recordings, starts: int, rng: np.random.Generator, labels: bool
) -> dict[str, float]:
    """Fit the four parameters jointly to each recording; print the table; the correlations."""
    world = paper_world()
    problem = FitProblem(world, remembered=REMEMBERED, absent_state=False)
    likelihoods = [Likelihood(problem, tr, labels=labels) for tr in recordings]
    fits = [fit_trajectory(lk, PARAMS, rng, starts=starts) for lk in likelihoods]
    print(f"{'parameter':<18}{'r':>8}{'median |error|':>17}{'covered':>10}{'at a bound':>12}")
    correlations = {}
    for name in PARAMS:
        true = np.array([v[name] for v in truths])
        fitted = np.array([f.estimates[name] for f in fits])
        lows = np.array([f.intervals[name][0] for f in fits])
        highs = np.array([f.intervals[name][1] for f in fits])
        found = ~np.isnan(lows)
        covered = ((lows <= true) & (true <= highs))[found]
        p = PARAMETERS[name]
        bound = np.isclose(fitted, p.low, rtol=1e-3) | np.isclose(fitted, p.high, rtol=1e-3)
        correlations[name] = _r(name, true, fitted)
        print(
            f"{name:<18}{correlations[name]:>8.3f}{np.median(np.abs(true - fitted)):>17.3f}"
            f"{f'{covered.sum()}/{found.sum()}':>10}{bound.sum():>12}"
        )
    product_true = np.log([v["gamma"] * v["alpha"] for v in truths])
    product_fit = np.log([f.estimates["gamma"] * f.estimates["alpha"] for f in fits])
    print(f"{'ln(gamma alpha)':<18}{np.corrcoef(product_true, product_fit)[0, 1]:>8.3f}")
    # optimiser check: a maximum below the likelihood at the truth is a search failure
    at_truth = np.array([lk(v) for lk, v in zip(likelihoods, truths, strict=True)])
    best = np.array([f.log_likelihood for f in fits])
    print(
        f"optimiser: ln L(fit) < ln L(truth) - 0.01 for {(best < at_truth - 0.01).sum()} of "
        f"{len(fits)} agents (search failures); median ln L(fit) - ln L(truth) = "
        f"{np.median(best - at_truth):.2f}"
    )
    # identifiability: ln L along the ridge γα = const through the truth, γ from /4 to ×4
    drops = []
    for lk, v in zip(likelihoods, truths, strict=True):
        product = v["gamma"] * v["alpha"]
        ridge = [lk({**v, "gamma": v["gamma"] * f, "alpha": product / (v["gamma"] * f)})
                 for f in (0.25, 0.5, 2.0, 4.0)]  # fmt: skip
        drops.append(at_truth[len(drops)] - max(ridge))
    print(
        "ridge gamma*alpha = true product, gamma x1/4..x4: the best point of the ridge is "
        f"within 2 nats of ln L(truth) for {(np.array(drops) < 2.0).sum()} of {len(fits)} agents"
    )
    profile_widths(likelihoods, fits)
    return correlations


def profile_widths(likelihoods, fits) -> None:
    """The profile likelihood of γ with α free (the other parameters at their estimates):
    how far γ can move from its estimate, by a factor of 2 or 4 either way, before the
    profile drops by chi2(0.95, 1) / 2 = 1.92 nats."""
    from scipy import optimize

    alpha = PARAMETERS["alpha"]
    inside = {2.0: 0, 4.0: 0}
    for lk, f in zip(likelihoods, fits, strict=True):
        est = {k: v for k, v in f.estimates.items() if k != "label_noise"}
        top = lk(est)
        for factor in inside:
            drops = []
            for g in (est["gamma"] / factor, est["gamma"] * factor):
                res = optimize.minimize_scalar(
                    lambda z, g=g, lk=lk, est=est: (
                        -lk({**est, "gamma": g, "alpha": float(np.exp(z))})
                    ),
                    bounds=(np.log(alpha.low), np.log(alpha.high)),
                    method="bounded",
                )
                drops.append(top + res.fun)
            inside[factor] += int(max(drops) < 1.92)
    print(
        "profile of gamma (alpha re-fitted): the 95% profile interval contains gamma x1/2 and "
        f"x2 for {inside[2.0]} of {len(fits)} agents, x1/4 and x4 for {inside[4.0]}"
    )


def alone(truths, recordings, rng: np.random.Generator) -> None:
    """Each parameter on its own, the other three at their true values."""
    world = paper_world()
    print("each parameter alone, the others at their true values (actions only):")
    for name in PARAMS:
        fits = []
        for truth, tr in zip(truths, recordings, strict=True):
            rest = {k: v for k, v in truth.items() if k != name}
            known = FitProblem(world, remembered=REMEMBERED, absent_state=False, fixed=rest)
            fits.append(fit_trajectory(Likelihood(known, tr), (name,), rng, starts=1))
        true = np.array([v[name] for v in truths])
        fitted = np.array([f.estimates[name] for f in fits])
        print(f"{name:<18}{_r(name, true, fitted):>8.3f}{np.median(np.abs(true - fitted)):>17.3f}")


def pair(truths, recordings, starts: int, rng: np.random.Generator) -> None:
    """γ and α jointly, prior precision and detection at their true values: the best a fit
    of the two could do, were the beliefs known exactly (the labels recover both)."""
    world = paper_world()
    print("gamma and alpha jointly, precision and detection at their true values (actions only):")
    fits = []
    for truth, tr in zip(truths, recordings, strict=True):
        rest = {k: v for k, v in truth.items() if k not in ("gamma", "alpha")}
        known = FitProblem(world, remembered=REMEMBERED, absent_state=False, fixed=rest)
        fits.append(fit_trajectory(Likelihood(known, tr), ("gamma", "alpha"), rng, starts=starts))
    for name in ("gamma", "alpha"):
        true = np.array([v[name] for v in truths])
        fitted = np.array([f.estimates[name] for f in fits])
        print(f"{name:<18}{_r(name, true, fitted):>8.3f}{np.median(np.abs(true - fitted)):>17.3f}")


def confusion(agents: int, starts: int, rng: np.random.Generator) -> np.ndarray:
    """Rows: the simulating model; columns: the model AIC chose. Printed and returned."""
    world = paper_world()
    known = {"remembered": REMEMBERED, "absent_state": False}
    memory = FitProblem(world, **known, fixed={"detection": 0.95})
    plain = FitProblem(world, **known, fixed={"detection": 0.95, "prior_precision": 0.0})
    table = np.zeros((2, 2), dtype=int)
    for row, precision in enumerate([(2.0, 6.0), (0.0, 0.0)]):
        truths = draw(rng, agents, precision=precision, detection=(0.95, 0.95))
        recordings = simulate_searches(world, [memory.spec(v) for v in truths], T, rng)
        for tr in recordings:
            with_memory = fit_trajectory(
                Likelihood(memory, tr), ("gamma", "alpha", "prior_precision"), rng, starts=starts
            )
            without = fit_trajectory(Likelihood(plain, tr), ("gamma", "alpha"), rng, starts=starts)
            table[row, int(without.aic < with_memory.aic)] += 1
    print("AIC model comparison (rows: simulated from; columns: chosen)")
    print(f"{'':<18}{'uses memory':>14}{'ignores it':>12}")
    for name, counts in zip(("uses memory", "ignores it"), table, strict=True):
        print(f"{name:<18}{counts[0]:>14}{counts[1]:>12}")
    return table


def social(groups: int, rng: np.random.Generator) -> None:
    """Social fits: ε and λ recovery, and "reads others' emotions" against "ignores them"."""
    world = paper_world()
    reads, ignores = FitProblem(world, tom=True, tom_model="like_me"), FitProblem(world)
    table = {False: np.zeros((2, 2), dtype=int), True: np.zeros((2, 2), dtype=int)}
    eps = {False: [], True: []}
    lam = []
    for row, tom in enumerate((True, False)):
        for _ in range(groups):
            truths = [
                reads.values(
                    {
                        "gamma": float(np.exp(rng.uniform(0.0, np.log(16.0)))),
                        "alpha": float(np.exp(rng.uniform(0.0, np.log(16.0)))),
                        "tom_noise": float(rng.uniform(0.05, 0.5)),
                        "contagion": float(rng.uniform(0.0, 1.0)) if tom else 0.0,
                    }
                )
                for _ in range(SOCIAL_GROUP)
            ]
            model = reads if tom else ignores
            runs, seen, _ = simulate_social(world, [model.spec(v) for v in truths], T, rng)
            for truth, tr, sr in zip(truths, runs, seen, strict=True):
                for labels in (False, True):
                    known = truth if labels else {**truth, "contagion": 0.0}
                    lk = SocialLikelihood(reads, tr, labels=labels, seen=sr)
                    fit = profile_social(lk, "tom_noise", known)
                    plain = Likelihood(ignores, tr, labels=labels)(known)
                    table[labels][row, int(-2.0 * plain < 2.0 - 2.0 * fit.log_likelihood)] += 1
                    if tom:
                        eps[labels].append((truth["tom_noise"], fit.estimate, *fit.interval))
                if tom:
                    lk = SocialLikelihood(reads, tr, labels=True, seen=sr)
                    fit = profile_social(lk, "contagion", truth)
                    lam.append((truth["contagion"], fit.estimate, *fit.interval))
    print(
        f"social: {groups} groups of {SOCIAL_GROUP} per model, T = {T}, object absent, everyone "
        "sees everyone; gamma, alpha ~ logU[1, 16] known; tom_noise ~ U[0.05, 0.5], "
        "contagion ~ U[0, 1]"
    )
    for labels in (False, True):
        e = np.array(eps[labels])
        covered = ((e[:, 2] <= e[:, 0]) & (e[:, 0] <= e[:, 3])).sum()
        print(
            f"tom_noise ({'actions and labels' if labels else 'actions only'}): "
            f"r={np.corrcoef(e[:, 0], e[:, 1])[0, 1]:.3f}, median |error| "
            f"{np.median(np.abs(e[:, 0] - e[:, 1])):.3f}, covered {covered}/{len(e)}"
        )
    c = np.array(lam)
    covered = ((c[:, 2] <= c[:, 0]) & (c[:, 0] <= c[:, 3])).sum()
    print(
        f"contagion (labels; choices cannot inform it): r={np.corrcoef(c[:, 0], c[:, 1])[0, 1]:.3f}"
        f", median |error| {np.median(np.abs(c[:, 0] - c[:, 1])):.3f}, covered {covered}/{len(c)}"
    )
    for labels in (False, True):
        print(
            "AIC model comparison, reads others' emotions (tom_noise fitted) against ignores "
            f"them, {'actions and labels' if labels else 'actions only'} "
            "(rows: simulated from; columns: chosen)"
        )
        print(f"{'':<18}{'reads':>10}{'ignores':>10}")
        for name, counts in zip(("reads", "ignores"), table[labels], strict=True):
            print(f"{name:<18}{counts[0]:>10}{counts[1]:>10}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=50)
    parser.add_argument("--confusion", type=int, default=20, help="agents per model")
    parser.add_argument("--social", type=int, default=3, help="groups of 4 per model")
    parser.add_argument("--starts", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    for name, (low, high) in RANGES.items():
        parser.add_argument(f"--{name}", type=float, nargs=2, default=(low, high))
    args = parser.parse_args()
    RANGES.update(gamma=tuple(args.gamma), alpha=tuple(args.alpha))
    rng = np.random.default_rng(args.seed)
    started = time.perf_counter()
    print(
        f"{args.agents} agents, T = {T}, paper graph, object absent (no absent state), "
        f"remembered node {REMEMBERED}; gamma ~ logU[{args.gamma[0]:g}, {args.gamma[1]:g}], "
        f"alpha ~ logU[{args.alpha[0]:g}, {args.alpha[1]:g}], precision ~ U[0, 6], "
        "detection ~ U[0.7, 0.99]"
    )
    world = paper_world()
    problem = FitProblem(world, remembered=REMEMBERED, absent_state=False)
    truths = draw(rng, args.agents)
    recordings = simulate_searches(world, [problem.spec(v) for v in truths], T, rng)
    print("joint fit from the actions only (the main configuration):")
    correlations = recovery(truths, recordings, args.starts, rng, labels=False)
    print("joint fit from the actions and the recorded labels:")
    recovery(truths, recordings, args.starts, rng, labels=True)
    alone(truths, recordings, rng)
    pair(truths, recordings, args.starts, rng)
    if args.confusion:
        confusion(args.confusion, args.starts, rng)
    if args.social:
        social(args.social, rng)
    print(f"({time.perf_counter() - started:.0f} s)")
    print(
        f"parameter recovery over {args.agents} agents: gamma r={correlations['gamma']:.2f}, "
        f"alpha r={correlations['alpha']:.2f}, "
        f"prior_precision r={correlations['prior_precision']:.2f}"
    )


if __name__ == "__main__":
    main()
