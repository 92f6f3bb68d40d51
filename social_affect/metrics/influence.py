"""Per run: contagion as excess adoption (against the baseline), empathic accuracy."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .index import (
    CHANCE,
    K,
    NotApplicable,
    _Index,
    _lists,
    _not_applicable_runs,
    _origin_note,
    _run_keys,
)
from .intervals import summarise

BASELINE: str = "baseline"


def contagion(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Contagion as excess adoption of a seen label, per run, pooled over labels.

    Agent i adopts ℓ at t when its felt label at t is ℓ and ℓ is among its ``seen_labels``
    at t (the senders' displays from t − 1). Over all (agent, t, ℓ) of a run,
    ``p_seen = P(label = ℓ | ℓ seen)`` and ``p_unseen = P(label = ℓ | ℓ not seen)`` and the
    excess is ``p_seen − p_unseen`` (a label seen by several senders counts once per row;
    rows where nothing was seen add 8 unseen labels). Under "copy one seen label with
    probability s, else a uniform label", with d distinct labels seen in every row, the
    excess is exactly s/d (s when one label is seen). Independent labels give 0 — up to a
    common cause (everyone alert while no one has found anything), which is why
    :func:`contagion_vs_baseline` pairs it with the baseline condition. Runs where no label
    was ever seen are left out (``attrs["not_applicable"]``).

    Reference: excess (relative) adoption over baseline exposure, as in Christakis & Fowler
    2007, "The spread of obesity in a large social network over 32 years", NEJM 357:370-379,
    and Aral, Muchnik & Sundararajan 2009, "Distinguishing influence-based contagion from
    homophily-driven diffusion in dynamic networks", PNAS 106:21544-21549.

    Returns
    -------
    DataFrame per run: ``condition``, ``run_id`` (``scenario``, ``cell``, ``seed`` where
    present), ``rows``, ``seen`` (row-label pairs seen), ``adopted_seen``, ``unseen``,
    ``adopted_unseen``, ``p_seen``, ``p_unseen``, ``excess``.
    """
    ix = _Index(traces, "contagion")
    ix.need_agents(2)
    label = ix.label
    lengths, seen = _lists(traces, "seen_labels", "contagion", np.int64)
    if len(seen) and (seen.min() < 0 or seen.max() >= K):
        bad = seen[(seen < 0) | (seen >= K)][0]
        raise ValueError(f"contagion: seen_labels holds {bad}; label indices are 0..{K - 1}")
    bits = np.zeros(ix.rows, dtype=np.int64)  # bit l set: label l seen in this row
    nonempty = lengths > 0
    if len(seen):
        starts = (np.cumsum(lengths) - lengths)[nonempty]
        np.left_shift(1, seen, out=seen)
        bits[nonempty] = np.bitwise_or.reduceat(seen, starts)
    distinct = np.bitwise_count(bits).astype(np.int64)
    adopted = (np.right_shift(bits, label) & 1).astype(np.int64)
    r, m = ix.run_code, ix.num_runs
    count = np.bincount(r, minlength=m)
    n_seen = np.bincount(r, weights=distinct, minlength=m)
    a_seen = np.bincount(r, weights=adopted, minlength=m)
    n_unseen = K * count - n_seen
    a_unseen = count - a_seen
    frame = _run_keys(ix)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_seen, p_unseen = a_seen / n_seen, a_unseen / n_unseen
    frame = frame.assign(
        rows=count,
        seen=n_seen.astype(np.int64),
        adopted_seen=a_seen.astype(np.int64),
        unseen=n_unseen.astype(np.int64),
        adopted_unseen=a_unseen.astype(np.int64),
        p_seen=p_seen,
        p_unseen=p_unseen,
        excess=p_seen - p_unseen,
    )
    frame = _not_applicable_runs(frame, n_seen > 0, "contagion", "seen labels (seen_labels)")
    return _origin_note(frame, traces)


def contagion_paired(traces: pd.DataFrame, baseline: str = BASELINE) -> pd.DataFrame:
    r"""Excess adoption of each condition minus the baseline condition's, seed by seed.

    ``Δ_s = excess(condition, s) − excess(baseline, s)`` for every seed s run under both, in
    the same experiment (``scenario``, and ``cell`` in a sweep). Common causes that align
    labels without anyone reading anyone (the baseline sees labels but ignores them) cancel
    in Δ; what remains is contagion.

    Reference: the paired (matched) design of a treatment/control comparison at equal random
    seeds (common random numbers): Law 2015, "Simulation Modeling and Analysis", 5th ed.,
    McGraw-Hill, §11.2.

    Returns
    -------
    DataFrame per (condition, seed): ``condition``, ``baseline``, ``scenario``, [``cell``],
    ``seed``, ``run_id``, ``baseline_run_id``, ``excess``, ``baseline_excess``,
    ``difference``.
    """
    per_run = contagion(traces)
    if "seed" not in per_run.columns:
        raise NotApplicable("contagion_paired needs the 'seed' column to pair runs")
    conditions = per_run["condition"].unique().tolist()
    if baseline not in conditions:
        raise NotApplicable(
            f"contagion_paired needs a {baseline!r} condition; the table has {conditions}"
        )
    keys = [c for c in ("scenario", "cell", "seed") if c in per_run.columns]
    base = per_run[per_run["condition"] == baseline][[*keys, "run_id", "excess"]]
    if base.duplicated(keys).any():
        raise ValueError(f"contagion_paired: more than one {baseline!r} run for some {keys}")
    base = base.rename(columns={"run_id": "baseline_run_id", "excess": "baseline_excess"})
    others = per_run[per_run["condition"] != baseline][["condition", *keys, "run_id", "excess"]]
    if others.empty:
        raise NotApplicable(f"contagion_paired needs a condition besides {baseline!r}")
    paired = others.merge(base, on=keys, how="inner")
    if paired.empty:
        raise NotApplicable(
            f"contagion_paired: no seed was run under both {baseline!r} and another condition"
        )
    paired.insert(1, "baseline", baseline)
    paired["difference"] = paired["excess"] - paired["baseline_excess"]
    unmatched = len(others) - len(paired)
    if unmatched:
        paired.attrs["not_applicable"] = {
            "unpaired runs": f"{unmatched} runs have no {baseline!r} run at the same seed"
        }
    columns = [
        "condition",
        "baseline",
        *keys,
        "run_id",
        "baseline_run_id",
        "excess",
        "baseline_excess",
        "difference",
    ]
    return paired[columns].reset_index(drop=True)


def contagion_vs_baseline(traces: pd.DataFrame, baseline: str = BASELINE) -> pd.DataFrame:
    r"""Contagion beyond a common cause: the mean paired difference with a 95% t interval.

    ``mean_s Δ_s ± t_{0.975, n−1} sd(Δ) / sqrt(n)`` over the n seeds of
    :func:`contagion_paired`; also the conditions' own mean excesses.

    Reference: Student 1908, Biometrika 6:1-25 (paired t interval).

    Returns
    -------
    DataFrame per condition (and cell): ``condition``, ``baseline``, [``cell``], ``measure``
    (``difference``, ``excess``, ``baseline_excess``), ``n``, ``mean``, ``sd``, ``ci_low``,
    ``ci_high``.
    """
    paired = contagion_paired(traces, baseline)
    by = [c for c in ("condition", "baseline", "cell") if c in paired.columns]
    return summarise(paired, ["difference", "excess", "baseline_excess"], by=by)


def empathic_accuracy(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Empathic accuracy of theory-of-mind agents: how well they predicted the labels seen.

    Over every label an agent saw in a run, with ``p`` its predicted probability of that
    label before the update (``seen_label_prob``):
    ``accuracy = mean p`` against chance ``1/K = 1/8`` (``excess_accuracy = accuracy − 1/8``)
    and the mean log score ``mean ln p`` against ``ln(1/8)``. Entries that are NaN (observer
    without ToM) are skipped; runs with none left are not applicable (``attrs``).

    Reference: Ickes 1997, "Empathic Accuracy", Guilford (the construct); the logarithmic
    scoring rule: Good 1952, "Rational decisions", J. Royal Statistical Society B 14:107-114;
    Gneiting & Raftery 2007, "Strictly proper scoring rules, prediction, and estimation",
    JASA 102:359-378.

    Returns
    -------
    DataFrame per run: ``condition``, ``run_id`` (``scenario``, ``cell``, ``seed`` where
    present), ``labels_scored``, ``accuracy``, ``chance``, ``excess_accuracy``,
    ``log_score``, ``chance_log_score``.
    """
    ix = _Index(traces, "empathic_accuracy")
    ix.need_agents(2)
    lengths, prob = _lists(traces, "seen_label_prob", "empathic_accuracy", np.float64)
    scored = np.isfinite(prob)
    everything = bool(scored.all())  # skip the masked copies in the usual all-ToM case
    p = prob if everything else prob[scored]
    if len(p) and (p.min() < 0 or p.max() > 1):
        raise ValueError("empathic_accuracy: seen_label_prob must lie in [0, 1]")
    m = ix.num_runs
    run = np.repeat(ix.run_code, lengths)
    run = run if everything else run[scored]
    n = np.bincount(run, minlength=m)
    with np.errstate(divide="ignore", invalid="ignore"):
        accuracy = np.bincount(run, weights=p, minlength=m) / n
        log_score = np.bincount(run, weights=np.log(p), minlength=m) / n
    frame = _run_keys(ix).assign(
        labels_scored=n,
        accuracy=accuracy,
        chance=CHANCE,
        excess_accuracy=accuracy - CHANCE,
        log_score=log_score,
        chance_log_score=math.log(CHANCE),
    )
    return _not_applicable_runs(
        frame, n > 0, "empathic_accuracy", "theory-of-mind predictions (seen_label_prob)"
    )
