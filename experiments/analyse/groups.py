"""Groups: what is analysed together on one graph (a source, or one cell of a sweep), and
the ``source`` / ``cell`` key columns that tell groups apart in the combined tables."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from experiments.analyse.sources import Graph, Source


@dataclass(frozen=True)
class Group:
    """Traces analysed together on one graph: a source, or one cell of a sweep."""

    name: str  # "" for the only group
    source: str
    cell: str | None
    traces: pd.DataFrame
    graph: Graph | None


def groups_of(sources: Sequence[Source]) -> list[Group]:
    """One group per source, or per cell of a sweep source (cells in sorted order)."""
    many_sources = len(sources) > 1
    names = [s.name for s in sources]
    labels = [
        f"{n} ({i + 1})" if names.count(n) > 1 else n for i, n in enumerate(names)
    ]  # two folders both called "analysis" stay apart
    groups = []
    for source, label in zip(sources, labels, strict=True):
        if source.kind == "sweep folder" and "cell" in source.traces:
            for cell, part in source.traces.groupby("cell", sort=True):
                name = f"{label} · {cell}" if many_sources else str(cell)
                graph = source.graphs.get(str(cell))
                groups.append(Group(name, label, str(cell), part.reset_index(drop=True), graph))
        else:
            name = label if many_sources else ""
            groups.append(Group(name, label, None, source.traces, source.graphs.get(None)))
    return groups


def key_columns(groups: Sequence[Group]) -> list[str]:
    """The columns that tell the groups apart: ``source`` (several sources), ``cell`` (sweeps)."""
    keys = []
    if len({g.source for g in groups}) > 1:
        keys.append("source")
    if any(g.cell is not None for g in groups):
        keys.append("cell")
    return keys


def tag(frame: pd.DataFrame, group: Group, keys: Sequence[str]) -> pd.DataFrame:
    """``frame`` with the group's key columns first (its ``attrs`` kept)."""
    values = {"source": group.source, "cell": group.cell}
    tagged = frame.copy()
    for position, key in enumerate(keys):
        column = tagged.pop(key) if key in tagged else values[key]  # a sweep's traces carry it
        tagged.insert(position, key, column)
    tagged.attrs = dict(frame.attrs)
    return tagged


def rows_of(frame: pd.DataFrame | None, group: Group, keys: Sequence[str]) -> pd.DataFrame | None:
    """The group's rows of a combined table (by its key columns); None when it has none."""
    if frame is None:
        return None
    mask = np.ones(len(frame), dtype=bool)
    values = {"source": group.source, "cell": group.cell}
    for key in keys:
        mask &= (frame[key] == values[key]).to_numpy()
    part = frame[mask]
    return part if len(part) else None
