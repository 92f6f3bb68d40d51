"""Maximum-likelihood estimates of an agent's parameters, with intervals.

The log-likelihood (:class:`social_affect.fit.likelihood.Likelihood`) is maximised on each
parameter's optimiser scale (:mod:`social_affect.fit.params`) by bounded L-BFGS-B
(:func:`scipy.optimize.minimize`) from several starts: the paper's values, then draws within
the bounds (log-uniform for γ and α, uniform on the natural scale for the others); the starts
stop once two of them agree on the maximum (:data:`AGREE`). With recorded labels the label
term counts matches, a step function of the parameters, so the search is Powell's
derivative-free method instead. A local search on a step function stops on the first flat
terrace it finds (started from the choices-only maximum alone it ended below the likelihood
of the true values for 21 of 50 simulated agents), so it starts from a coarse grid as well:
the log-likelihood is evaluated at every point of a grid over the whole parameter box
(:data:`GRID_POINTS` points at most, evenly spaced on each parameter's optimiser scale, the
logit ones evenly on the natural scale) and Powell refines the :data:`GRID_KEEP` best
points, the choices-only maximum and the random starts.
Intervals at level c are Wald intervals on that scale,
``z ± Φ⁻¹((1 + c) / 2) · se``, with se from the inverse of the observed information (the
negative Hessian of the log-likelihood by central differences), mapped back, so they lie
inside the bounds. Where the Hessian is not negative definite or an estimate sits on a
bound (Wald intervals mean nothing there), and always with ``intervals="profile"``, a
parameter's interval is its profile-likelihood interval instead: the values whose profile
log-likelihood is within ``χ²₁(c) / 2`` of the maximum (Pawitan 2001, *In All Likelihood*,
§2.6 and §3.4), found by :func:`scipy.optimize.brentq`; it ends at the bound where the
profile never drops that far.

The label noise ε of ``labels`` has a closed-form maximum; its interval is the likelihood
interval of ε with the other parameters held at their estimates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from .likelihood import Likelihood, best_label_noise, label_log_likelihood
from .params import PARAMETERS, SOCIAL, Parameter

INTERVALS = ("hessian", "profile")
_STEP = 1e-3  # central-difference step on the optimiser's scale
_AT_BOUND = 1e-3
PROFILE_FALLBACK = 2
"""Up to this many estimated parameters a failed Hessian falls back to profile intervals;
beyond, each profile point is itself a fit and the fallback would cost minutes per agent, so
the interval is left empty (NaN) and its method says why (ask for ``intervals="profile"``)."""


@dataclass(frozen=True)
class FitResult:
    """One trajectory's fit.

    Attributes
    ----------
    params : tuple of str
        The estimated parameters.
    estimates : dict
        name → estimate (``label_noise`` too with labels).
    intervals : dict
        name → (low, high) at ``level``.
    methods : dict
        name → "hessian", "profile" or "closed form" (how its interval was found).
    log_likelihood : float
    num_choices, num_labels : int
        The recorded choices and labels the likelihood counted.
    level : float
    """

    params: tuple[str, ...]
    estimates: dict[str, float]
    intervals: dict[str, tuple[float, float]]
    methods: dict[str, str]
    log_likelihood: float
    num_choices: int
    num_labels: int
    level: float

    @property
    def num_parameters(self) -> int:
        """k: the estimated parameters, ε included."""
        return len(self.params) + int(self.num_labels > 0)

    @property
    def num_observations(self) -> int:
        """n: the recorded choices plus labels."""
        return self.num_choices + self.num_labels

    @property
    def aic(self) -> float:
        """``2k - 2 ln L``."""
        return 2.0 * self.num_parameters - 2.0 * self.log_likelihood

    @property
    def bic(self) -> float:
        """``k ln n - 2 ln L``."""
        return self.num_parameters * np.log(max(self.num_observations, 1)) - 2.0 * (
            self.log_likelihood
        )


class _Objective:
    """``-ln L`` on the optimiser's scale of the estimated parameters."""

    def __init__(self, likelihood: Likelihood, params: Sequence[Parameter]) -> None:
        self.likelihood = likelihood
        self.params = tuple(params)

    def values(self, z: np.ndarray) -> dict[str, float]:
        return self.values_of(self.params, z)

    @staticmethod
    def values_of(params: Sequence[Parameter], z: np.ndarray) -> dict[str, float]:
        return {p.name: p.from_z(float(v)) for p, v in zip(params, z, strict=True)}

    def __call__(self, z: np.ndarray) -> float:
        value = -self.likelihood(self.values(z))
        return value if np.isfinite(value) else 1e300


def fit_trajectory(
    likelihood: Likelihood,
    params: Sequence[str],
    rng: np.random.Generator,
    *,
    starts: int = 4,
    intervals: str = "hessian",
    level: float = 0.95,
) -> FitResult:
    """Estimate ``params`` by maximum likelihood, with intervals at ``level``.

    Parameters
    ----------
    likelihood : Likelihood
    params : sequence of str
        Names in :data:`social_affect.fit.params.PARAMETERS`.
    rng : np.random.Generator
        Draws the starts after the first (the paper's values, clipped into the bounds).
    starts : int
        Number of starts, >= 1.
    intervals : {"hessian", "profile"}
    level : float
        In (0, 1).
    """
    if intervals not in INTERVALS:
        raise ValueError(f"intervals must be one of {INTERVALS}, got {intervals!r}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    if starts < 1:
        raise ValueError(f"starts must be >= 1, got {starts!r}")
    chosen = [PARAMETERS[name] for name in params]
    social = [name for name in params if name in SOCIAL]
    if social and not hasattr(likelihood, "seen"):
        raise ValueError(f"{social[0]} needs a social recording (what the agent saw)")
    if "tom_noise" in params and not likelihood.problem.tom:
        raise ValueError("tom_noise needs an agent that reads others' labels (tom)")
    if "contagion" in params and not likelihood.labels:
        raise ValueError(
            "contagion moves only the felt label, not the choices: fit it with the labels"
        )
    if "prior_precision" in params and likelihood.problem.remembered is None:
        raise ValueError("prior_precision needs a remembered node (a uniform D has none)")
    objective = _Objective(likelihood, chosen)
    bounds = [p.z_bounds for p in chosen]
    z0 = _starts(chosen, likelihood, rng, starts)
    method = "L-BFGS-B"
    if likelihood.labels:
        # the label term counts matches: a step function of the parameters, flat between
        # steps, where finite-difference gradients are zero; search without gradients, and
        # start from the choices' own maximum as well
        method = "Powell"
        plain = _Objective(type(likelihood)(**_without_labels(likelihood)), chosen)
        grid = labelled_starts(likelihood, objective, chosen)
        z0 = [*grid, _maximise(plain, bounds, z0, "L-BFGS-B")[0], *z0]
    z_hat, best = _maximise(objective, bounds, z0, method)
    if likelihood.labels:
        z_hat, best = _polish(objective, bounds, z_hat, best)
    estimates = objective.values(z_hat)
    found, methods = _intervals(objective, z_hat, best, bounds, intervals, level)
    if likelihood.labels:
        estimates["label_noise"], found["label_noise"] = _label_noise(likelihood, estimates, level)
        methods["label_noise"] = "closed form"
    return FitResult(
        params=tuple(params),
        estimates=estimates,
        intervals=found,
        methods=methods,
        log_likelihood=-best,
        num_choices=likelihood.num_choices,
        num_labels=likelihood.num_labels,
        level=level,
    )


def _starts(
    chosen: Sequence[Parameter], likelihood: Likelihood, rng: np.random.Generator, count: int
) -> list[np.ndarray]:
    defaults = likelihood.problem.values({})
    lows, highs = np.array([p.z_bounds for p in chosen]).T
    first = np.clip([p.to_z(defaults[p.name]) for p in chosen], lows, highs)
    # later starts: log-uniform for the log-scale parameters, uniform on the natural scale for
    # the others (uniform on a logit scale would put nearly every start at a bound)
    out = [first]
    for _ in range(count - 1):
        z = [
            rng.uniform(lo, hi) if p.scale == "log" else p.to_z(rng.uniform(p.low, p.high))
            for p, lo, hi in zip(chosen, lows, highs, strict=True)
        ]
        out.append(np.clip(z, lows, highs))
    return out


GRID_POINTS = 625
"""At most this many points in the coarse grid of a labelled fit: 5 per parameter for 4."""
GRID_KEEP = 3
"""The best grid points a labelled fit refines."""


def grid_axis(p: Parameter, count: int) -> np.ndarray:
    """``count`` values of ``p`` on its optimiser scale, evenly inside its bounds (a logit
    parameter evenly on its natural scale, so the ends are not crowded at the bounds)."""
    lo, hi = p.z_bounds
    if p.scale == "logit":
        margin = (p.high - p.low) / (2 * count)
        return np.array([p.to_z(x) for x in np.linspace(p.low + margin, p.high - margin, count)])
    margin = (hi - lo) / (2 * count)
    return np.linspace(lo + margin, hi - margin, count)


def grid_starts(objective, chosen: Sequence[Parameter]) -> list[np.ndarray]:
    """The :data:`GRID_KEEP` best points of a coarse grid over the box (see the module).

    The grid holds ``m^k <= GRID_POINTS`` points for k parameters (m >= 2 per axis), its
    cells centred in each parameter's range. Points are visited with the last parameter
    fastest, so a likelihood that caches its beliefs by the belief parameters (detection,
    prior precision) recomputes them once per outer point.
    """
    k = len(chosen)
    per_axis = max(2, int(np.floor(GRID_POINTS ** (1.0 / k) + 1e-9)))
    axes = [grid_axis(p, per_axis) for p in chosen]
    # the belief parameters outermost: their values change least often
    order = sorted(range(k), key=lambda i: chosen[i].name in ("gamma", "alpha"))
    points = np.array(np.meshgrid(*[axes[i] for i in order], indexing="ij")).reshape(k, -1).T
    points = points[:, np.argsort(order)]
    values = np.array([objective(z) for z in points])
    return [points[i] for i in np.argsort(values, kind="stable")[:GRID_KEEP]]


BELIEF_POINTS = 576
"""Points of the fine grid over the belief parameters of a labelled fit (24 x 24 for two)."""
BELIEF_KEEP = 8
"""Belief points of best label likelihood whose (γ, α) grid a labelled fit evaluates."""
REFINE = 7
"""Per axis, points of the finer grid around each of the best coarse belief points."""
_BELIEF = ("prior_precision", "detection")


def labelled_starts(likelihood: Likelihood, objective, chosen: Sequence[Parameter]) -> list:
    """Starts of a labelled fit, from the structure of the likelihood.

    ``ln L = ln P(choices | γ, α, beliefs) + ln P(labels | beliefs)``, and the readout reads
    the beliefs only, so the label term depends on (detection, prior precision) alone and is
    the step function. It is evaluated on a fine grid over those two (:data:`BELIEF_POINTS`,
    cheap: no planning), and at the :data:`BELIEF_KEEP` best points the whole
    log-likelihood on a coarse grid over the other parameters; the :data:`GRID_KEEP` best
    points overall are returned. Social likelihoods (whose beliefs are a replay) and fits
    without a belief parameter use :func:`grid_starts`.
    """
    beliefs = [i for i, p in enumerate(chosen) if p.name in _BELIEF]
    others = [i for i in range(len(chosen)) if i not in beliefs]
    if hasattr(likelihood, "seen") or not beliefs:
        return grid_starts(objective, chosen)
    params = [chosen[i] for i in beliefs]
    defaults = likelihood.problem.values({})

    def label_term(points: np.ndarray) -> np.ndarray:
        out = []
        for z in points:
            matches, count = likelihood.label_matches(
                {**defaults, **objective.values_of(params, z)}
            )
            out.append(label_log_likelihood(matches, count, best_label_noise(matches, count)))
        return np.array(out)

    # coarse, then a finer grid of one coarse cell around each of the best points: the
    # all-match terrace can be a thin band (a 0.02 wide band in detection was seen)
    coarse_grid = _grid(params, BELIEF_POINTS)
    coarse_ll = label_term(coarse_grid)
    cell = np.array([np.ptp(np.unique(coarse_grid[:, j])) for j in range(len(params))])
    cell /= max(2, int(np.floor(BELIEF_POINTS ** (1.0 / len(params)) + 1e-9))) - 1
    offsets = (
        np.array(np.meshgrid(*[np.linspace(-c, c, REFINE) for c in cell], indexing="ij"))
        .reshape(len(params), -1)
        .T
    )
    local = [coarse_grid[i] + offsets for i in np.argsort(-coarse_ll, kind="stable")[:BELIEF_KEEP]]
    lows, highs = np.array([p.z_bounds for p in params]).T
    local = np.clip(np.concatenate(local), lows, highs)
    candidates = np.concatenate([coarse_grid, local])
    label_ll = np.concatenate([coarse_ll, label_term(local)])
    best_beliefs = candidates[np.argsort(-label_ll, kind="stable")[:BELIEF_KEEP]]
    coarse = _grid([chosen[i] for i in others], GRID_POINTS // BELIEF_KEEP) if others else None
    points = []
    for zb in best_beliefs:
        for zo in coarse if coarse is not None else [np.zeros(0)]:
            z = np.empty(len(chosen))
            z[beliefs], z[others] = zb, zo
            points.append(z)
    values = np.array([objective(z) for z in points])
    return [points[i] for i in np.argsort(values, kind="stable")[:GRID_KEEP]]


def _grid(params: Sequence[Parameter], total: int) -> np.ndarray:
    """A grid of at most ``total`` points (>= 2 per axis), shape (points, k)."""
    k = len(params)
    per_axis = max(2, int(np.floor(total ** (1.0 / k) + 1e-9)))
    axes = [grid_axis(p, per_axis) for p in params]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(k, -1).T


AGREE = 1e-3
"""Starts stop early once two of them reach the same best ``-ln L`` (within this, in nats)."""


def _without_labels(likelihood: Likelihood) -> dict:
    fields = {"problem": likelihood.problem, "trajectory": likelihood.trajectory}
    if hasattr(likelihood, "seen"):
        fields["seen"] = likelihood.seen
    return fields


def _polish(objective, bounds, z_hat, best) -> tuple[np.ndarray, float]:
    """Refine the parameters the label term does not read (γ, α, ...) by L-BFGS-B with the
    belief parameters held: the labels are constant there, so the objective is smooth."""
    free = [i for i, p in enumerate(objective.params) if p.name not in _BELIEF]
    if not free or len(free) == len(objective.params):
        return z_hat, best

    def partial(zf: np.ndarray) -> float:
        z = z_hat.copy()
        z[free] = zf
        return objective(z)

    result = optimize.minimize(
        partial, z_hat[free], method="L-BFGS-B", bounds=[bounds[i] for i in free]
    )
    if result.fun < best:
        z = z_hat.copy()
        z[free] = result.x
        return z, float(result.fun)
    return z_hat, best


def _maximise(objective, bounds, starts, method="L-BFGS-B") -> tuple[np.ndarray, float]:
    best_z, best, agreed = None, np.inf, False
    for z0 in starts:
        if agreed:
            break
        result = optimize.minimize(objective, z0, method=method, bounds=bounds)
        z, fun = np.asarray(result.x, dtype=float), float(result.fun)
        start = objective(np.asarray(z0, dtype=float))
        if start < fun:  # bounded Powell on a step function can end above its start
            z, fun = np.asarray(z0, dtype=float), start
        agreed = abs(fun - best) < AGREE
        if fun < best:
            best_z, best = z, fun
    return best_z, best


def hessian(f, z: np.ndarray, step: float = _STEP) -> np.ndarray:
    """The Hessian of ``f`` at ``z`` by central differences, shape (k, k)."""
    k = z.size
    out = np.empty((k, k))
    f0 = f(z)
    unit = np.eye(k) * step
    for i in range(k):
        out[i, i] = (f(z + unit[i]) - 2.0 * f0 + f(z - unit[i])) / step**2
        for j in range(i):
            out[i, j] = out[j, i] = (
                f(z + unit[i] + unit[j])
                - f(z + unit[i] - unit[j])
                - f(z - unit[i] + unit[j])
                + f(z - unit[i] - unit[j])
            ) / (4.0 * step**2)
    return out


def _intervals(objective, z_hat, best, bounds, method, level):
    params = objective.params
    found, methods = {}, {}
    at_bound = [min(z - lo, hi - z) < _AT_BOUND for z, (lo, hi) in zip(z_hat, bounds, strict=True)]
    se = None
    if method == "hessian" and not any(at_bound):
        information = hessian(objective, z_hat)  # of -ln L: the observed information
        if np.all(np.isfinite(information)) and np.all(np.linalg.eigvalsh(information) > 0):
            se = np.sqrt(np.diag(np.linalg.inv(information)))
    z_crit = stats.norm.ppf(0.5 + level / 2.0)
    for i, p in enumerate(params):
        if se is not None:
            lo, hi = bounds[i]
            ends = np.clip([z_hat[i] - z_crit * se[i], z_hat[i] + z_crit * se[i]], lo, hi)
            found[p.name] = (p.from_z(ends[0]), p.from_z(ends[1]))
            methods[p.name] = "hessian"
        elif method == "profile" or len(params) <= PROFILE_FALLBACK:
            ends = _profile_interval(objective, z_hat, best, bounds, i, level)
            found[p.name] = (p.from_z(ends[0]), p.from_z(ends[1]))
            methods[p.name] = "profile"
        else:
            found[p.name] = (np.nan, np.nan)
            methods[p.name] = "none: at a bound" if any(at_bound) else "none: flat likelihood"
    return found, methods


def _profile_interval(objective, z_hat, best, bounds, i, level) -> tuple[float, float]:
    """The ends on the optimiser's scale where the profile drops by ``χ²₁(level) / 2``."""
    drop = stats.chi2.ppf(level, 1) / 2.0
    others = [j for j in range(z_hat.size) if j != i]

    def profile_excess(c: float) -> float:
        if not others:
            z = z_hat.copy()
            z[i] = c
            return objective(z) - best - drop

        def partial(zo):
            z = z_hat.copy()
            z[i] = c
            z[others] = zo
            return objective(z)

        result = optimize.minimize(
            partial,
            z_hat[others],
            method="L-BFGS-B",
            bounds=[bounds[j] for j in others],
            options={"ftol": 1e-8},
        )
        return min(float(result.fun), partial(z_hat[others])) - best - drop

    ends = []
    for end in bounds[i]:
        if abs(end - z_hat[i]) < 1e-12 or profile_excess(end) <= 0.0:
            ends.append(end)
        else:
            ends.append(optimize.brentq(profile_excess, z_hat[i], end, xtol=1e-3))
    return ends[0], ends[1]


def _label_noise(likelihood: Likelihood, estimates, level) -> tuple[float, tuple[float, float]]:
    matches, count = likelihood.label_matches(estimates)
    eps = best_label_noise(matches, count)
    top = label_log_likelihood(matches, count, eps)
    drop = stats.chi2.ppf(level, 1) / 2.0

    def excess(e: float) -> float:
        return top - label_log_likelihood(matches, count, e) - drop

    tiny = 1e-12
    low = tiny if eps <= tiny or excess(tiny) <= 0 else optimize.brentq(excess, tiny, eps)
    high = 1.0 if eps >= 1.0 or excess(1.0) <= 0 else optimize.brentq(excess, eps, 1.0)
    return eps, (float(low), float(high))
