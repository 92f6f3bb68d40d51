"""Sweeps at their boundaries: the last value allowed and the first refused, ties, orders.

Each test here was written against a small deliberate bug (an off-by-one, a wrong
comparison, a skipped check) that the rest of the suite let through.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from experiments import UsageError
from experiments.simulation import run_one
from experiments.sweep import (
    MAX_CELLS,
    MAX_SEED,
    MAX_SEEDS,
    MAX_TASKS,
    part_outcomes,
    run_sweep,
    run_task,
    summarise,
    summary_markdown,
    sweep_from_dict,
)
from experiments.sweep import summary as summary_module
from experiments.sweep.cells import MAX_CELL_ID, cell_id, cell_rows, grid_rows
from experiments.sweep.folder import exclusive, first_difference, prepare_folder
from experiments.sweep.values import column_kind, is_int

TINY = """
name = "tiny"
description = "{description}"
[world]
graph = "paper"
start = 0
object = 5
steps = 3
[agents]
count = 2
horizon = 2
[conditions.plain]
[conditions.lam]
"agents.contagion" = 0.5
"""


@pytest.fixture
def base(tmp_path) -> Path:
    (tmp_path / "tiny.toml").write_text(textwrap.dedent(TINY.format(description="one")))
    return tmp_path


def sweep(base: Path, **data):
    data = {"experiment": "tiny.toml", "seeds": 1, "grid": {"agents.count": [2]}, **data}
    given = {key: value for key, value in data.items() if value is not None}  # None: left out
    return sweep_from_dict(given, "s", base_dir=base)


# --- seeds ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("seeds", "expected"),
    [
        (1, (0,)),
        ({"start": MAX_SEED - 1, "count": 2}, (MAX_SEED - 1, MAX_SEED)),  # ends at the bound
        ([MAX_SEED, 0], (MAX_SEED, 0)),
    ],
)
def test_the_last_seeds_allowed(base, seeds, expected):
    assert sweep(base, seeds=seeds).seeds == expected


def test_as_many_seeds_as_allowed(base):
    assert len(sweep(base, seeds=MAX_SEEDS).seeds) == MAX_SEEDS
    assert len(sweep(base, seeds=list(range(MAX_SEEDS))).seeds) == MAX_SEEDS
    with pytest.raises(ValueError, match="at most 1,000,000"):
        sweep(base, seeds=list(range(MAX_SEEDS + 1)))


@pytest.mark.parametrize(
    ("seeds", "message"),
    [
        (0, "seeds = 0 is not allowed"),
        ({"start": 0, "count": 0}, "is not allowed"),
        ({"start": 0, "count": 2, "step": 3}, "is not allowed"),
        ({"start": MAX_SEED, "count": 2}, "start + count - 1"),
        ([MAX_SEED + 1], "seeds[0] ="),
        ([3, 7, 3], "seeds lists 3 twice"),
        ([], "seeds = [] is not allowed"),
    ],
)
def test_the_first_seeds_refused(base, seeds, message):
    with pytest.raises(ValueError) as error:
        sweep(base, seeds=seeds)
    assert message in str(error.value)


# --- conditions and size -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("conditions", "message"),
    [([], "conditions = [] is not allowed"), (["lam", "plain", "lam"], "lists 'lam' twice")],
)
def test_bad_condition_lists(base, conditions, message):
    with pytest.raises(ValueError) as error:
        sweep(base, conditions=conditions)
    assert message in str(error.value)


def test_exactly_the_most_tasks_is_allowed(base):
    grid = {"agents.count": list(range(1, 11))}
    assert len(sweep(base, conditions=["plain"], seeds=MAX_SEEDS, grid=grid)) == MAX_TASKS


def test_exactly_the_most_cells_is_allowed():
    keys, rows = grid_rows({"agents.count": list(range(100)), "agents.horizon": list(range(1000))})
    assert len(rows) == MAX_CELLS and keys == ("agents.count", "agents.horizon")
    with pytest.raises(ValueError, match="100,100 cells"):
        grid_rows({"agents.count": list(range(100)), "agents.horizon": list(range(1001))})
    table = [{"agents": {"count": i}} for i in range(MAX_CELLS)]
    assert len(cell_rows(table)[1]) == MAX_CELLS
    with pytest.raises(ValueError, match="100,001 tables"):
        cell_rows([*table, {"agents": {"count": -1}}])


# --- cells ---------------------------------------------------------------------------------


def test_two_rows_of_one_cell_are_refused(base):
    with pytest.raises(ValueError, match="cells 0 and 2 are the same cell"):
        sweep(
            base, grid=None, cells=[{"agents.count": 2}, {"agents.count": 3}, {"agents.count": 2}]
        )


def test_an_empty_cells_table_is_refused():
    with pytest.raises(ValueError, match="every \\[\\[cells\\]\\] table is empty"):
        cell_rows([{}, {}])


def test_a_cell_id_is_cut_only_past_its_bound_and_never_longer():
    name = "n" * (MAX_CELL_ID - 2)  # "n...n=7": exactly the bound
    assert cell_id([(name, 7)]) == f"{name}=7"
    long = cell_id([(name + "n", 7)])
    assert len(long) == MAX_CELL_ID and "~" in long
    # the hash covers every value, not only the first
    assert cell_id([("a", "x"), ("b", "p/q")]) != cell_id([("a", "x"), ("b", "p:q")])


def test_booleans_are_never_integers():
    assert not is_int(True) and is_int(3)
    assert column_kind([True, 2]) == "json" and column_kind([True, 0.5]) == "json"
    assert column_kind([1, 0.5]) == "float" and column_kind([True, False]) == "bool"


# --- the folder ----------------------------------------------------------------------------


def test_first_difference_tells_types_apart():
    assert first_difference({"a": [1, 2]}, {"a": [1, 2]}) is None
    assert first_difference({"a": 1}, {"a": 1.0}) == "a: 1 → 1.0"
    assert first_difference({"a": [True]}, {"a": [1]}) == "a[0]: true → 1"


def test_a_folder_a_sweep_is_running_into_is_refused(base):
    small = sweep(base)
    folder = prepare_folder(small, base / "out")
    with exclusive(folder), pytest.raises(UsageError, match="another sweep is running"):
        run_sweep(small, folder, workers=1, progress=False)


def test_a_parts_folder_a_worker_does_not_see_fails_the_task_and_is_not_made(base):
    task = sweep(base).tasks()[0]
    missing = base / "elsewhere" / "parts"
    result = run_task(task, str(missing))
    assert result["status"] == "failed" and "is not a folder on host" in result["error"]
    assert not missing.parent.exists()


def test_a_part_holds_no_pandas_metadata_whichever_runner_made_it(base):
    task = sweep(base).tasks()[0]
    for name, run in (("arrow", None), ("pandas", run_one)):
        (base / name).mkdir()
        assert run_task(task, str(base / name), run=run)["status"] == "ok"
    arrow, pandas_ = (base / n / f"{task.name}.parquet" for n in ("arrow", "pandas"))
    assert pq.read_schema(pandas_).metadata is None
    assert arrow.read_bytes() == pandas_.read_bytes()


# --- the summary ---------------------------------------------------------------------------


def varied_run(resolved, seed):
    """Cheap stand-in runs whose measures differ from cell to cell and condition to condition."""
    from test_sweep import stand_in_run

    return stand_in_run(resolved, seed + (1000 if resolved.condition == "lam" else 0))


@pytest.fixture
def finished(base):
    done = sweep(base, conditions=["plain", "lam"], seeds=3, grid={"agents.count": [2, 3]})
    run_sweep(done, base / "out", workers=1, run=varied_run, progress=False, echo=print)
    return done, base / "out"


def test_the_summary_reads_parts_in_batches_and_labels_them_in_task_order(finished, monkeypatch):
    done, out = finished
    whole = summarise(done, out)
    monkeypatch.setattr(summary_module, "READ_BATCH", 5)  # batches of 5, 5 and 2 parts
    pd.testing.assert_frame_equal(summarise(done, out), whole)
    read = summary_module.part_outcomes
    monkeypatch.setattr(summary_module, "part_outcomes", lambda paths: read(paths)[::-1])
    pd.testing.assert_frame_equal(summarise(done, out), whole)  # whatever order they came in
    assert whole.loc[whole.measure == "share_calm", "mean"].nunique() == 4  # cells differ
    # each cell's mean is the mean of its own runs
    for task in done.tasks()[:: len(done.seeds)]:
        paths = [
            out / "parts" / f"{task.cell}-{task.condition}-seed{s}.parquet" for s in done.seeds
        ]
        mean = part_outcomes(paths)["share_calm"].mean()
        row = whole[(whole.cell == task.cell) & (whole.condition == task.condition)]
        assert row.loc[row.measure == "share_calm", "mean"].item() == pytest.approx(mean)


def test_summary_markdown_names_the_seeds_the_top_label_and_the_failures(base, finished):
    done, out = finished
    table = summarise(done, out)
    failure = {"cell": "count=2", "condition": "lam", "seed": 1, "error": "boom"}
    text = summary_markdown(table, done, [failure])
    assert "(seeds 0..2, the same" in text
    assert "## 1 failed run" in text and "seed 1: boom" in text
    shares = table[table.measure.str.startswith("share_")]
    first = shares[(shares.cell == "count=2") & (shares.condition == "plain")]
    top = first.loc[first["mean"].idxmax(), "measure"].removeprefix("share_")
    row = next(line for line in text.splitlines() if line.startswith("| count=2 | plain |"))
    assert row.endswith(f"| {top} ({first['mean'].max():.0%}) |"), row
    assert " [" in row  # three seeds: an interval
    single = table.assign(ci_low=float("nan"), ci_high=float("nan"))  # as one seed gives
    row = next(
        line
        for line in summary_markdown(single, done).splitlines()
        if line.startswith("| count=2 | plain |")
    )
    assert " [" not in row, row
    listed = sweep(base, seeds=[3, 7])
    assert "(seeds 3, 7, the same" in summary_markdown(table.iloc[:0], listed)


def test_the_base_experiments_description_is_not_the_sweeps_identity(base):
    before = sweep(base).identity()
    (base / "tiny.toml").write_text(textwrap.dedent(TINY.format(description="two")))
    assert sweep(base).identity() == before
