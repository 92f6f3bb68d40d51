"""Per run: contagion as excess adoption (against a reference condition), empathic accuracy;
and the pairing of any per-run value with a reference run at the same seed."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from .index import (
    CHANCE,
    K,
    NotApplicable,
    _entry_blocks,
    _Index,
    _not_applicable_runs,
    _origin_note,
    _run_keys,
    reused,
)
from .intervals import summarise

BASELINE: str = "baseline"
"""The reference condition's name when none is given and a condition has it."""


@reused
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
    :func:`contagion_paired` pairs it with a reference condition. Runs where no label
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
    # per row, shared with any table holding the same label and seen_labels columns
    distinct, adopted = ix.by_columns(
        "contagion_rows", ("label", "seen_labels"), lambda: _seen_and_adopted(ix)
    )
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


def _seen_and_adopted(ix: _Index) -> tuple[np.ndarray, np.ndarray]:
    """Per row: how many distinct labels were seen, and whether the felt one was among them."""
    label = ix.label
    lengths, seen = ix.lists("seen_labels", np.int64, copy=False)  # read only
    if len(seen) and (seen.min() < 0 or seen.max() >= K):
        bad = seen[(seen < 0) | (seen >= K)][0]
        raise ValueError(f"contagion: seen_labels holds {bad}; label indices are 0..{K - 1}")
    bits = np.zeros(ix.rows, dtype=np.int64)  # bit l set: label l seen in this row
    nonempty = lengths > 0
    if len(seen):
        starts = (np.cumsum(lengths) - lengths)[nonempty]
        # 1 << l fits a byte while K <= 8: or-ed per row as bytes, the same bits
        small = np.uint8 if K <= 8 else np.int64
        flags = np.left_shift(small(1), seen.astype(small))
        bits[nonempty] = np.bitwise_or.reduceat(flags, starts)
        del flags
    distinct = np.bitwise_count(bits).astype(np.uint8)  # at most K
    adopted = (np.right_shift(bits, label) & 1).astype(np.uint8)
    return distinct, adopted


def reference_of(conditions: Sequence[str], reference: str | None = None) -> str:
    """The reference condition: ``reference`` if given, else ``"baseline"`` if among the
    conditions, else the first of them (in order of appearance).

    Raises
    ------
    ValueError
        When ``reference`` is not one of ``conditions`` (naming them), or there are none.
    """
    names = list(dict.fromkeys(str(c) for c in conditions))
    if not names:
        raise ValueError("a reference condition needs at least one condition")
    if reference is None:
        return BASELINE if BASELINE in names else names[0]
    if reference not in names:
        raise ValueError(f"reference {reference!r} is not a condition; the conditions are {names}")
    return reference


def paired_against(
    per_run: pd.DataFrame,
    value: str,
    reference: str,
    *,
    key: str = "condition",
    match: Sequence[str] = ("scenario", "cell", "seed"),
    what: str = "paired",
) -> pd.DataFrame:
    r"""Each run's ``value`` minus the reference run's at the same ``match`` keys.

    ``Δ = value(key = k, match) − value(key = reference, match)`` for every run whose
    ``key`` is not the reference and that has a reference run with equal ``match`` values
    (the seed, and the experiment: ``scenario`` and, in a sweep, ``cell``). ``key`` is
    usually ``condition``; a sweep pairs cells by a swept value instead (``key`` that
    value's column, ``match`` the other values, the condition and the seed).

    Returns
    -------
    DataFrame per paired run: ``key``, ``reference``, the ``match`` columns present,
    ``run_id``, ``reference_run_id``, ``value``, ``reference_<value>``, ``difference``;
    unpaired runs counted in ``attrs["not_applicable"]``.
    """
    if "seed" not in per_run.columns:
        raise NotApplicable(f"{what} needs the 'seed' column to pair runs")
    keys = [c for c in match if c in per_run.columns and c != key]
    levels = per_run[key].astype(str)
    if reference not in set(levels):
        raise NotApplicable(
            f"{what} needs a {reference!r} {key}; the table has {sorted(set(levels))}"
        )
    base = per_run[levels == reference][[*keys, "run_id", value]]
    if base.duplicated(keys).any():
        raise ValueError(f"{what}: more than one {reference!r} run for some {keys}")
    ref_value = f"reference_{value}"
    base = base.rename(columns={"run_id": "reference_run_id", value: ref_value})
    others = per_run[levels != reference][[key, *keys, "run_id", value]]
    if others.empty:
        raise NotApplicable(f"{what} needs a {key} besides {reference!r}")
    paired = others.merge(base, on=keys, how="inner")
    if paired.empty:
        raise NotApplicable(f"{what}: no seed was run under both {reference!r} and another {key}")
    paired.insert(1, "reference", reference)
    paired["difference"] = paired[value] - paired[ref_value]
    unmatched = len(others) - len(paired)
    if unmatched:
        paired.attrs["not_applicable"] = {
            "unpaired runs": f"{unmatched} runs have no {reference!r} run at the same {keys}"
        }
    columns = [key, "reference", *keys, "run_id", "reference_run_id", value, ref_value]
    return paired[[*columns, "difference"]].reset_index(drop=True)


def contagion_paired(traces: pd.DataFrame, reference: str | None = None) -> pd.DataFrame:
    r"""Excess adoption of each condition minus the reference condition's, seed by seed.

    ``Δ_s = excess(condition, s) − excess(reference, s)`` for every seed s run under both, in
    the same experiment (``scenario``, and ``cell`` in a sweep); the reference is
    :func:`reference_of` (``"baseline"`` if there is one, else the first condition). Common
    causes that align labels without anyone reading anyone (a reference that sees labels
    but ignores them) cancel in Δ; what remains is contagion. :func:`paired_against` pairs
    any per-run value the same way (a sweep's cells by a swept value).

    Reference: the paired (matched) design of a treatment/control comparison at equal random
    seeds (common random numbers): Law 2015, "Simulation Modeling and Analysis", 5th ed.,
    McGraw-Hill, §11.2.

    Returns
    -------
    DataFrame per (condition, seed): ``condition``, ``reference``, ``scenario``, [``cell``],
    ``seed``, ``run_id``, ``reference_run_id``, ``excess``, ``reference_excess``,
    ``difference``.
    """
    per_run = contagion(traces)
    reference = reference_of(per_run["condition"], reference)
    return paired_against(per_run, "excess", reference, what="contagion_paired")


def contagion_vs_baseline(traces: pd.DataFrame, reference: str | None = None) -> pd.DataFrame:
    r"""Contagion beyond a common cause: the mean paired difference against the reference.

    ``mean_s Δ_s`` with :func:`summarise`'s interval over the n seeds of
    :func:`contagion_paired`; also the conditions' own mean excesses.

    Returns
    -------
    DataFrame per condition (and cell): ``condition``, ``reference``, [``cell``], ``measure``
    (``difference``, ``excess``, ``reference_excess``), ``n``, ``mean``, ``sd``, ``ci_low``,
    ``ci_high`` (and the columns :func:`summarise` adds).
    """
    paired = contagion_paired(traces, reference)
    by = [c for c in ("condition", "reference", "cell") if c in paired.columns]
    return summarise(paired, ["difference", "excess", "reference_excess"], by=by)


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
    lengths, prob = ix.lists("seen_label_prob", np.float64, copy=False)  # read only
    scored = np.isfinite(prob)
    everything = bool(scored.all())  # skip the masked copies in the usual all-ToM case
    p = prob if everything else prob[scored]
    del scored
    if len(p) and (p.min() < 0 or p.max() > 1):
        raise ValueError("empathic_accuracy: seen_label_prob must lie in [0, 1]")
    n, total, log_total = _run_sums(ix, lengths, p, None if everything else np.isfinite(prob))
    with np.errstate(divide="ignore", invalid="ignore"):
        accuracy = total / n
        log_score = log_total / n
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


BLOCK = 1 << 20
"""Seen entries summed at once by :func:`_run_sums`: bounds its temporaries."""


def _run_sums(
    ix: _Index, lengths: np.ndarray, p: np.ndarray, scored: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per run: the count, sum and sum of logs of the scored entries ``p``, a block at a time.

    ``scored`` (None: every entry) masks the entries of the rows' lists, in order. Each
    block's ``bincount`` starts from the sums so far (one leading entry per run carries
    them), so every sum adds the same terms in the same order as one ``bincount`` over all
    entries: the same bits.
    """
    m = ix.num_runs
    ends = np.zeros(len(lengths) + 1, dtype=np.int64)
    np.cumsum(lengths, out=ends[1:])
    n = np.zeros(m, dtype=np.int64)
    if scored is None:  # every entry counts: a run's count is its rows' lengths
        n = np.bincount(ix.run_code, weights=lengths, minlength=m).astype(np.int64)
    total, log_total = np.zeros(m), np.zeros(m)
    carry, once = np.arange(m), np.ones(m, dtype=np.int64)
    taken = 0  # entries of p used so far
    for lo, hi in _entry_blocks(ends, BLOCK):
        # each run's carried sum first, then the block's entries: one repeat makes both
        codes = np.repeat(
            np.concatenate([carry, ix.run_code[lo:hi]]), np.concatenate([once, lengths[lo:hi]])
        )
        if scored is not None:
            codes = codes[np.concatenate([np.ones(m, dtype=bool), scored[ends[lo] : ends[hi]]])]
            n += np.bincount(codes[m:], minlength=m)
        count = len(codes) - m
        values = p[taken : taken + count]
        taken += count
        weights = np.empty(m + count)  # reused: the sums, then the sums of logs
        weights[:m] = total
        weights[m:] = values
        total = np.bincount(codes, weights=weights, minlength=m)
        weights[:m] = log_total
        np.log(values, out=weights[m:])
        log_total = np.bincount(codes, weights=weights, minlength=m)
    return n, total, log_total
