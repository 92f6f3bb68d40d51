"""Checks on the tables the figures draw: columns present, one run, the condition of a row."""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd


def _require_columns(table: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ValueError(f"{what} lacks the columns {missing} (has {list(table.columns)})")


def _one_run(run: pd.DataFrame, *, one_agent: bool = True) -> pd.DataFrame:
    if run.empty:
        raise ValueError("cannot plot an empty run")
    checks = [("run_id", "run")] + ([("agent", "agent")] if one_agent else [])
    for column, what in checks:
        if column in run and run[column].nunique() > 1:
            raise ValueError(f"expected one {what}, got {run[column].nunique()}; select one first")
    keys = ["t", "agent"] if "agent" in run and not one_agent else ["t"]
    return run.sort_values(keys, kind="stable")


def _conditions(table: pd.DataFrame) -> pd.Series:
    """The condition of each row as text; a trace without ``condition`` takes ``scenario``."""
    if "condition" in table:
        return table["condition"].astype(str)
    if "scenario" in table:
        return table["scenario"].astype(str)
    return pd.Series("all", index=table.index)
