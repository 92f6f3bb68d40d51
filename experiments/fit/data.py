"""Recorded searches in: a traces table (Parquet or CSV) → checked trajectories, and what is
known about the agents (the graph, the planner's horizon, the prior) from ``provenance.json``
or the command's flags.

What each agent saw of the others is read from the ``seen_agents``, ``seen_labels`` and
``seen_nodes`` columns (the traces' list columns; in a CSV, one cell per row holding the
integers separated by commas, semicolons or spaces, brackets allowed): row t's entries are
the labels (indices into :data:`social_affect.emotion.LABELS`) the agent saw at t, who showed
each and the node where it was felt (-1 where the world did not show it), as
:class:`social_affect.fit.SeenRecord`. An agent's settings come from the provenance of the
``paper`` command (its scenario's ``agent`` block) or of the ``run`` command (its condition's
``agents`` table with the agent's ``[[agents.each]]`` overrides, by the ``condition`` column
and the agent's number in ``agent_<i>``)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from experiments import UsageError
from social_affect.emotion import LABELS
from social_affect.fit import UNKNOWN, FitProblem, SeenRecord, Trajectory, check_trajectory
from social_affect.spec import AgentSpec
from social_affect.worlds import World, paper_world

REQUIRED = ("agent", "t", "node", "visible")
"""Columns every recording needs, besides ``run_id`` (or ``group``)."""
GROUP_COLUMNS = ("run_id", "group")


@dataclass(frozen=True)
class Recording:
    """One agent's trajectory and where it came from."""

    run_id: str
    agent: str
    scenario: str | None
    trajectory: Trajectory
    condition: str | None = None
    seen: SeenRecord | None = None
    """What it saw of the others (None: the table has no ``seen_*`` columns)."""


def read_table(path: Path) -> pd.DataFrame:
    """A Parquet or CSV table (by its suffix); one-line error otherwise."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".csv":
            return pd.read_csv(path)
        if suffix in (".parquet", ".pq"):
            return pd.read_parquet(path)
    except (OSError, ValueError) as error:
        raise UsageError(f"{path}: not a readable {suffix[1:]} table ({error})") from None
    raise UsageError(f"{path}: expected a .parquet or .csv table, got {suffix or 'no suffix'!r}")


def read_recordings(path_text: str) -> tuple[pd.DataFrame, dict | None, Path]:
    """The table and the provenance beside it (a run folder or a file); the table's path."""
    path = Path(path_text)
    if path.is_dir():
        path = path / "traces.parquet"
    if not path.is_file():
        raise UsageError(f"{path_text}: no such traces file or run folder")
    table = read_table(path)
    if table.empty:
        raise UsageError(f"{path}: the table has no rows")
    beside = path.parent / "provenance.json"
    provenance = None
    if beside.is_file():
        try:
            provenance = json.loads(beside.read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            raise UsageError(f"{beside}: not a readable JSON file ({error})") from None
    return table, provenance, path


def world_of(provenance: dict | None) -> World:
    """The graph the provenance names (``world.edges``), else the paper's."""
    block = (provenance or {}).get("world")
    if not isinstance(block, dict) or "edges" not in block:
        return paper_world()
    import networkx as nx

    from social_affect.worlds import world_from_networkx

    graph = nx.Graph()
    edges = [tuple(int(v) for v in e) for e in block["edges"]]
    graph.add_nodes_from(range(int(block.get("num_nodes", 1 + max(max(e) for e in edges)))))
    graph.add_edges_from(edges)
    return world_from_networkx(graph, str(block.get("name", "graph")))


def _group_column(table: pd.DataFrame) -> str:
    for name in GROUP_COLUMNS:
        if name in table.columns:
            return name
    raise UsageError("the table needs a run_id (or group) column")


def _integers(table: pd.DataFrame, name: str) -> np.ndarray:
    values = pd.to_numeric(table[name], errors="coerce")
    bad = values.isna() | (values != np.round(values))
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0]) + 1
        raise UsageError(
            f"row {row}: column {name!r} must hold integers, got {table[name].iloc[row - 1]!r}"
        )
    return values.to_numpy(dtype=np.int64)


_TRUE = {"true", "1", "1.0", "yes"}
_FALSE = {"false", "0", "0.0", "no"}


def _booleans(table: pd.DataFrame, name: str) -> np.ndarray:
    """A column of booleans, 1/0 or "true"/"false" (any case), as bool; else the row."""
    text = table[name].astype("string").str.strip().str.lower()
    true, false = text.isin(_TRUE), text.isin(_FALSE)
    bad = ~(true | false).fillna(False).to_numpy(dtype=bool)
    if bad.any():
        row = int(np.flatnonzero(bad)[0]) + 1
        raise UsageError(
            f"row {row}: column {name!r} must be true/false (or 1/0), "
            f"got {table[name].iloc[row - 1]!r}"
        )
    return true.to_numpy(dtype=bool)


def _labels(table: pd.DataFrame) -> np.ndarray:
    if "label" not in table.columns:
        return np.full(len(table), UNKNOWN, dtype=np.int64)
    index = {name: i for i, name in enumerate(LABELS)}
    column = table["label"].astype("string")
    values = column.map(lambda v: index.get(v, -2) if v is not pd.NA else UNKNOWN)
    bad = np.flatnonzero(values.to_numpy() == -2)
    if bad.size:
        raise UsageError(
            f"row {bad[0] + 1}: label {column.iloc[bad[0]]!r} is not one of {', '.join(LABELS)}"
        )
    return values.to_numpy(dtype=np.int64)


def recordings(table: pd.DataFrame, world: World, provenance: dict | None) -> list[Recording]:
    """Every (run, agent) trajectory of the table, checked against ``world``.

    Rows are numbered from 1 in the table's order (a CSV's header is not counted).
    """
    group = _group_column(table)
    missing = [c for c in REQUIRED if c not in table.columns]
    if missing:
        raise UsageError(f"the table has no {missing[0]!r} column (needed: {', '.join(REQUIRED)})")
    table = table.reset_index(drop=True)
    t = _integers(table, "t")
    nodes = _integers(table, "node")
    visible = _booleans(table, "visible")
    actions = (
        _integers(table, "action") if "action" in table.columns else np.full(len(table), UNKNOWN)
    )
    labels = _labels(table)
    objects = _integers(table, "object_node") if "object_node" in table.columns else None
    rows = np.arange(len(table)) + 1
    keys = table[group].astype("string") + "\x00" + table["agent"].astype("string")
    out = []
    for key, index in sorted(keys.groupby(keys).groups.items()):
        index = np.asarray(index)[np.argsort(t[np.asarray(index)], kind="stable")]
        steps = t[index]
        if (np.diff(steps) != 1).any() or steps[0] != 0:
            i = (
                index[int(np.flatnonzero(np.diff(steps) != 1)[0]) + 1]
                if (np.diff(steps) != 1).any()
                else index[0]
            )
            raise UsageError(
                f"row {rows[i]}: t must run 0, 1, 2, ... for each agent, without gaps or repeats"
            )
        run_id, agent = key.split("\x00")
        scenario = table["scenario"].iloc[index[0]] if "scenario" in table.columns else None
        object_node = _object_node(objects, index, rows, scenario, provenance)
        trajectory = Trajectory(
            nodes[index], visible[index], actions[index], labels[index], rows[index], object_node
        )
        try:
            check_trajectory(trajectory, world)
        except ValueError as error:
            raise UsageError(f"{run_id} {agent}: {error}") from None
        condition = table["condition"].iloc[index[0]] if "condition" in table.columns else None
        out.append(
            Recording(
                run_id,
                agent,
                None if scenario is None else str(scenario),
                trajectory,
                None if condition is None else str(condition),
                _seen_record(table, index, rows),
            )
        )
    return out


SEEN_COLUMNS = ("seen_agents", "seen_labels", "seen_nodes")
"""What an agent saw at each row: who showed a label, the label, where it was felt."""


def _int_list(value, row: int, name: str) -> list[int]:
    """A list cell (a Parquet list, or a CSV cell such as ``[1, 2]`` or ``1;2``) as ints."""
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return []
    if isinstance(value, str):
        words = value.strip().strip("[]").replace(",", " ").replace(";", " ").split()
    else:
        words = list(value)
    try:
        numbers = [float(w) for w in words]
    except (TypeError, ValueError):
        raise UsageError(f"row {row}: column {name!r} must list integers, got {value!r}") from None
    if any(x != round(x) for x in numbers):
        raise UsageError(f"row {row}: column {name!r} must list integers, got {value!r}")
    return [int(x) for x in numbers]


def _seen_record(table: pd.DataFrame, index: np.ndarray, rows: np.ndarray) -> SeenRecord | None:
    """The labels one agent saw (rows ``index`` in time order), or None without the columns."""
    present = [c for c in SEEN_COLUMNS if c in table.columns]
    if not present:
        return None
    if len(present) < len(SEEN_COLUMNS):
        missing = [c for c in SEEN_COLUMNS if c not in table.columns]
        raise UsageError(
            f"the table has {', '.join(present)} but no {missing[0]!r} column (what was seen "
            f"needs all of {', '.join(SEEN_COLUMNS)})"
        )
    parts = {c: [] for c in ("t", *SEEN_COLUMNS)}
    for t, i in enumerate(index.tolist()):
        cells = [_int_list(table[c].iloc[i], int(rows[i]), c) for c in SEEN_COLUMNS]
        if len({len(cell) for cell in cells}) != 1:
            raise UsageError(
                f"row {rows[i]}: seen_agents, seen_labels and seen_nodes must have one entry "
                f"each per label seen, got {', '.join(str(len(c)) for c in cells)}"
            )
        labels = cells[1]
        if any(not 0 <= k < len(LABELS) for k in labels):
            raise UsageError(
                f"row {rows[i]}: seen_labels must be label indices 0..{len(LABELS) - 1} "
                f"({', '.join(LABELS)}), got {labels}"
            )
        parts["t"] += [t] * len(labels)
        for c, cell in zip(SEEN_COLUMNS, cells, strict=True):
            parts[c] += cell
    return SeenRecord(parts["t"], parts["seen_agents"], parts["seen_labels"], parts["seen_nodes"])


def _object_node(objects, index, rows, scenario, provenance) -> int | None:
    if objects is not None:
        values = objects[index]
        if (values != values[0]).any():
            i = index[int(np.flatnonzero(values != values[0])[0])]
            raise UsageError(f"row {rows[i]}: object_node changes within one agent's run")
        return int(values[0])
    block = _scenario_block(provenance, scenario)
    if block is None or "object_node" not in block:
        return None
    return -1 if block["object_node"] is None else int(block["object_node"])


def _scenario_block(provenance: dict | None, scenario) -> dict | None:
    scenarios = (provenance or {}).get("scenarios")
    if isinstance(scenarios, dict) and scenario in scenarios:
        return scenarios[scenario]
    return None


def _run_agent_block(provenance: dict | None, recording: Recording) -> dict | None:
    """The ``run`` command's settings of this agent: its condition's ``agents`` table with
    the agent's ``[[agents.each]]`` overrides; None if the provenance has none."""
    conditions = (provenance or {}).get("conditions")
    if not isinstance(conditions, dict) or recording.condition not in conditions:
        return None
    block = conditions[recording.condition].get("agents")
    if not isinstance(block, dict):
        return None
    agent = {k: v for k, v in block.items() if k not in ("count", "each")}
    number = recording.agent.removeprefix("agent_")
    for override in block.get("each", []):
        if number.isdigit() and override.get("index") == int(number):
            agent.update({k: v for k, v in override.items() if k != "index"})
    return agent


def _check_replayable(recording: Recording, agent: dict) -> None:
    """Refuse settings the likelihood does not model, naming the setting."""
    who = f"{recording.run_id} {recording.agent}"
    for key, allowed in (("precision", "fixed"), ("tom_standin", "self")):
        if agent.get(key, allowed) != allowed:
            raise UsageError(
                f"{who}: agents.{key} = {agent[key]!r}; the fit models {key} = {allowed!r} only"
            )


def problem_for(
    recording: Recording, world: World, provenance: dict | None, flags: dict
) -> FitProblem:
    """What is known about a recorded agent: the flags, else its provenance, else the paper's."""
    agent = _run_agent_block(provenance, recording)
    if agent is None:
        agent = (_scenario_block(provenance, recording.scenario) or {}).get("agent", {})
    _check_replayable(recording, agent)
    if agent.get("selection") == "deterministic":
        raise UsageError(
            f"{recording.run_id} {recording.agent}: its agent chose deterministically (the "
            "argmax), so every choice has probability 0 or 1 and there is nothing to fit"
        )
    prior = agent.get("prior", "uniform")
    remembered, absent, fixed = None, True, {}
    if isinstance(prior, dict):
        remembered = prior.get("remembered")
        absent = bool(prior.get("absent_state", True))
        fixed["prior_precision"] = float(prior.get("precision", 5.0))
    elif prior == "uniform_no_absent":
        absent = False
    elif isinstance(prior, list):
        raise UsageError(
            f"{recording.run_id} {recording.agent}: its prior is a given list of values; the "
            "fit models a uniform or a remembered prior only"
        )
    for name in ("gamma", "alpha", "detection", "tom_noise", "contagion"):
        if name in agent:
            fixed[name] = float(agent[name])
    if flags.get("remembered") is not None:
        remembered = flags["remembered"]
    if flags.get("no_absent_state"):
        absent = False
    horizon = flags.get("horizon") or int(agent.get("horizon", 4))
    try:
        return FitProblem(
            world,
            horizon=horizon,
            preference=float(agent.get("preference", 1.0)),
            absent_state=absent,
            remembered=remembered,
            fixed=fixed,
            tom=bool(agent.get("tom", False)),
            tom_model=str(agent.get("tom_model", AgentSpec.tom_model)),
        )
    except ValueError as error:
        raise UsageError(str(error)) from None
