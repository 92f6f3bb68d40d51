"""``social-affect fit TRACES --params gamma,alpha,... [--labels]``: per-agent estimates.

TRACES is a traces file (Parquet or CSV) or a run folder (``traces.parquet`` with
``provenance.json``). Each (run, agent) is fitted on its own by maximum likelihood
(:func:`social_affect.fit.fit_trajectory`); what is not estimated (horizon, preference, the
remembered node, the parameters not in ``--params``) comes from the flags, else the
provenance's scenario, else the paper's values.

Outputs (staged and swapped in together): ``fit.csv`` (one row per agent: estimates,
intervals and how each was found, log-likelihood, AIC, BIC, steps used, and the comparison
models' AIC), ``report.md`` and ``provenance.json``.

An agent that saw others' labels (non-empty ``seen_*`` columns) is fitted by the social
likelihood (:class:`social_affect.fit.SocialLikelihood`): its beliefs and felt labels are
replayed through the population step from what it saw, so ``--params`` may include
``tom_noise`` (for an agent with theory of mind) and ``contagion`` (with ``--labels``: it
moves only the felt label).

The comparison models, fitted to the same choices (and labels): **random** (every control
equally likely, and with ``--labels`` every label; no parameters); when ``prior_precision``
is estimated, **ignores memory** (precision fixed at 0: a uniform prior over the nodes, the
remembered node unused); and for an agent that saw others, **ignores others** (no theory of
mind and no contagion: the single-agent likelihood, its other parameters fitted again).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from experiments import UsageError
from experiments.fit.data import problem_for, read_recordings, recordings, world_of
from experiments.outputs import provenance_header, staged_output
from social_affect.fit import (
    INTERVALS,
    SOCIAL,
    Likelihood,
    SocialLikelihood,
    fit_trajectory,
    parse_params,
)
from social_affect.fit.likelihood import NUM_LABELS
from social_affect.traces import atomic_write_bytes, write_json, write_text

SEED = 0
"""Seed of the optimiser's random starts (so the same input gives the same fit.csv)."""


def _comparisons(likelihood: Likelihood, params, rng, starts, result) -> dict:
    u = likelihood.problem.world.num_nodes
    traj = likelihood.trajectory
    counts = likelihood._tables.transition_counts
    known = traj.actions != -1
    moves = np.flatnonzero(~known[:-1])
    ll_random = -np.log(u) * known.sum() + float(
        np.log(counts[traj.nodes[moves], traj.nodes[moves + 1]] / u).sum()
    )
    ll_random -= likelihood.num_labels * np.log(NUM_LABELS)  # a uniform label, if fitted
    out = {"aic_random": -2.0 * ll_random}
    if "prior_precision" in params:
        rest = [p for p in params if p != "prior_precision"]
        plain = Likelihood(
            _with_fixed(likelihood.problem, prior_precision=0.0), traj, likelihood.labels
        )
        if rest:
            other = fit_trajectory(plain, rest, rng, starts=starts)
            out["aic_ignores_memory"] = other.aic
        else:
            ll = plain({})
            out["aic_ignores_memory"] = 2.0 * int(likelihood.labels) - 2.0 * ll
    if isinstance(likelihood, SocialLikelihood):
        out["aic_ignores_others"] = _ignores_others(likelihood, params, rng, starts)
    models = {"agent": result.aic, **{k.removeprefix("aic_"): v for k, v in out.items()}}
    out["preferred"] = min(models, key=models.get)
    return out


def _ignores_others(likelihood: SocialLikelihood, params, rng, starts) -> float:
    """AIC of the same agent reading nobody: no ToM, no contagion, single-agent likelihood."""
    from dataclasses import replace

    problem = replace(
        likelihood.problem, tom=False, fixed={**likelihood.problem.fixed, "contagion": 0.0}
    )
    plain = Likelihood(problem, likelihood.trajectory, likelihood.labels)
    rest = [p for p in params if p not in SOCIAL]
    if rest:
        return fit_trajectory(plain, rest, rng, starts=starts).aic
    return 2.0 * int(likelihood.labels) - 2.0 * plain({})


def _likelihood(problem, rec, labels: bool) -> Likelihood:
    """The social likelihood for an agent that saw others' labels, else the single-agent one."""
    if rec.seen is not None and rec.seen.size:
        return SocialLikelihood(problem, rec.trajectory, labels, seen=rec.seen)
    return Likelihood(problem, rec.trajectory, labels)


def _with_fixed(problem, **values):
    from dataclasses import replace

    return replace(problem, fixed={**problem.fixed, **values})


def fit_table(path: str, params, labels: bool, flags: dict, starts: int, intervals: str):
    """Fit every agent of the traces at ``path``; (fit.csv frame, report text)."""
    table, provenance, source = read_recordings(path)
    world = world_of(provenance)
    recorded = recordings(table, world, provenance)
    rng = np.random.default_rng(SEED)
    rows = []
    for rec in recorded:
        problem = problem_for(rec, world, provenance, flags)
        try:
            likelihood = _likelihood(problem, rec, labels)
            result = fit_trajectory(likelihood, params, rng, starts=starts, intervals=intervals)
        except ValueError as error:
            raise UsageError(f"{rec.run_id} {rec.agent}: {error}") from None
        row = {"run_id": rec.run_id, "agent": rec.agent, "steps": rec.trajectory.num_steps}
        for name, value in result.estimates.items():
            low, high = result.intervals[name]
            row.update({name: value, f"{name}_low": low, f"{name}_high": high})
            row[f"{name}_interval"] = result.methods[name]
        row.update(
            choices=result.num_choices,
            labels=result.num_labels,
            log_likelihood=result.log_likelihood,
            aic=result.aic,
            bic=result.bic,
        )
        row.update(_comparisons(likelihood, params, rng, starts, result))
        rows.append(row)
    frame = pd.DataFrame(rows)
    text = report(frame, params, labels, source.name, intervals)
    social = sum(rec.seen is not None and rec.seen.size > 0 for rec in recorded)
    if social:
        text += (
            f"\n{social} agent(s) saw others' labels (`seen_*` columns): their beliefs and "
            "felt labels are replayed from what they saw (the social likelihood), and "
            "`aic_ignores_others` is the same agent reading nobody.\n"
        )
    return frame, text


def report(frame: pd.DataFrame, params, labels: bool, name: str, intervals: str) -> str:
    """The short Markdown report: medians, interval widths and the model comparison."""
    lines = [
        f"# Fit of {name}",
        "",
        f"{len(frame)} agent(s), {int(frame['choices'].sum())} choices"
        + (f" and {int(frame['labels'].sum())} labels" if labels else "")
        + f"; estimated: {', '.join(params)}{' and label_noise' if labels else ''}; "
        + f"95% intervals by {intervals} (see fit.csv for each agent's).",
        "",
        "| parameter | median estimate | IQR | median interval width | intervals found |",
        "|---|---|---|---|---|",
    ]
    names = list(params) + (["label_noise"] if labels else [])
    for p in names:
        width = frame[f"{p}_high"] - frame[f"{p}_low"]
        q1, q3 = frame[p].quantile([0.25, 0.75])
        lines.append(
            f"| {p} | {frame[p].median():.3g} | {q1:.3g}–{q3:.3g} | "
            f"{width.median():.3g} | {int(width.notna().sum())}/{len(frame)} |"
        )
    lines += ["", "## Model comparison (AIC, lower is better)", ""]
    models = [c for c in frame.columns if c.startswith("aic_")]
    lines.append("| model | total AIC | agents preferring it |")
    lines.append("|---|---|---|")
    for label, column in [("agent (fitted)", "aic"), *[(c[4:], c) for c in models]]:
        key = "agent" if column == "aic" else column[4:]
        lines.append(
            f"| {label} | {frame[column].sum():.1f} | {int((frame['preferred'] == key).sum())} |"
        )
    lines.append("")
    return "\n".join(lines)


def command(args) -> int:
    """``social-affect fit``: check the flags and the table, fit, write the outputs."""
    try:
        params = parse_params(args.params)
    except ValueError as error:
        raise UsageError(str(error)) from None
    if args.intervals not in INTERVALS:
        raise UsageError(f"--intervals must be one of {', '.join(INTERVALS)}")
    if args.starts < 1:
        raise UsageError(f"--starts must be >= 1, got {args.starts}")
    flags = {
        "horizon": args.horizon,
        "remembered": args.remembered,
        "no_absent_state": args.no_absent_state,
    }
    given = Path(args.traces)
    out = Path(args.out) if args.out else (given if given.is_dir() else given.parent) / "fit"
    frame, text = fit_table(args.traces, params, args.labels, flags, args.starts, args.intervals)
    with staged_output(out, force=args.force, command="fit") as stage:
        atomic_write_bytes(stage / "fit.csv", lambda tmp: frame.to_csv(tmp, index=False))
        write_text(text, stage / "report.md")
        write_json({**provenance_header("fit"), "params": list(params)}, stage / "provenance.json")
    preferred = frame["preferred"].value_counts().to_dict()
    print(
        f"fitted {len(frame)} agent(s) into {out}: "
        + ", ".join(f"{k} preferred by {v}" for k, v in preferred.items())
    )
    return 0
