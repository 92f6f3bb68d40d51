"""Sweeps on the local process pool: sweep files, validation, cell ids, parts, resume, failures."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from interrupts import interruptible

from experiments import UsageError
from experiments.cli import main
from experiments.run_command import run_measures
from experiments.simulation import run_one
from experiments.sweep import (
    MAX_ATTEMPTS,
    SUMMARY_MEASURES,
    load_sweep,
    part_outcomes,
    run_sweep,
    run_task,
)
from experiments.sweep.cells import cell_id, short_names
from social_affect.traces import COLUMN_TYPES, columns_table, read_traces

TINY_EXPERIMENT = """
name = "tiny"
[world]
graph = "paper"
start = 0
object = 5
steps = 4
[agents]
count = 2
horizon = 2
[conditions.plain]
[conditions.tom]
"agents.tom" = true
[conditions.lam]
"agents.contagion" = 0.5
"""


def write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


@pytest.fixture
def tiny(tmp_path) -> Path:
    """A tiny experiment file (2 agents, 4 steps, horizon 2) beside the sweep files."""
    return write(tmp_path / "tiny.toml", TINY_EXPERIMENT)


def sweep_file(tmp_path: Path, body: str, name: str = "s.toml") -> Path:
    return write(tmp_path / name, 'experiment = "tiny.toml"\n' + textwrap.dedent(body))


# --- stand-in run functions (module level, so pool workers can import them) -----------------


def stand_in_run(resolved, seed):
    """Trace rows shaped like run_one's, cheap and seed-determined (machinery tests only)."""
    rng = np.random.Generator(np.random.PCG64(seed))
    steps, count = resolved.world.steps, resolved.agents.count
    n = steps * count
    visible = rng.random(n) < 0.3
    frame = pd.DataFrame(
        {
            "run_id": f"{resolved.name}-{resolved.condition}-seed{seed}",
            "scenario": resolved.name,
            "seed": seed,
            "agent": np.repeat([f"agent_{i}" for i in range(count)], steps).astype(object),
            "t": np.tile(np.arange(steps), count),
            "node": 0,
            "action": 0,
            "visible": visible,
            "found": False,
            "utility": 0.0,
            "expected_utility": 0.0,
            "valence": rng.normal(size=n),
            "entropy": 1.0,
            "arousal": rng.normal(size=n),
            "radius": 1.0,
            "angle_deg": 0.0,
            "label": np.array(["calm", "alert"], dtype=object)[rng.integers(0, 2, n)],
            "q_object": [np.full(3, 1 / 3)] * n,
            "condition": resolved.condition,
            "seen_agents": [np.empty(0, np.int64)] * n,
        }
    )
    frame["found"] = frame.groupby("agent")["visible"].cummax()
    return frame


def failing_on_seed_1(resolved, seed):
    if seed == 1:
        raise RuntimeError(f"boom in {resolved.condition}")
    return stand_in_run(resolved, seed)


def dies_once_on_seed_1(resolved, seed):
    """Kills its worker process the first time it runs seed 1 of a 2-agent cell.

    The marker file's path travels in the experiment's description (pool workers do not see
    environment variables set after the pool's server process started).
    """
    marker = Path(resolved.description)
    if seed == 1 and resolved.agents.count == 2 and not marker.exists():
        marker.write_text("died")
        os._exit(3)
    return stand_in_run(resolved, seed)


def always_dies_on_seed_1(resolved, seed):
    if seed == 1:
        os._exit(3)
    return stand_in_run(resolved, seed)


def read_parts(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "parts").iterdir())}


# --- the sweep file ------------------------------------------------------------------------


def test_grid_is_the_product_and_cells_override_conditions(tmp_path, tiny):
    path = sweep_file(
        tmp_path,
        """
        conditions = ["plain", "lam"]
        seeds = 2
        [grid]
        "agents.count" = [2, 3]
        "agents.contagion" = [0, 0.25, 1]
        "world.steps" = 3
        """,
    )
    sweep = load_sweep(path)
    assert sweep.name == "s"
    assert sweep.fields == ("agents.count", "agents.contagion")
    assert [c.id for c in sweep.cells] == [
        f"count={n}_contagion={lam}" for n in (2, 3) for lam in ("0", "0.25", "1")
    ]
    assert len(sweep) == 6 * 2 * 2
    for cell in sweep.cells:
        for condition in ("plain", "lam"):
            resolved = sweep.resolved[(cell.id, condition)]
            # base < condition < cell: the cell's lambda wins over the condition's 0.5
            assert resolved.agents.contagion == float(cell.overrides["agents.contagion"])
            assert resolved.agents.count == cell.overrides["agents.count"]
            assert resolved.world.steps == 3  # a scalar: every cell, not a swept field
    columns = dict(sweep.columns("count=3_contagion=0.25", "lam"))
    assert columns == {"agents.count": 3, "agents.contagion": 0.25}
    assert isinstance(columns["agents.contagion"], float)


def test_conditions_default_to_all_of_the_base(tmp_path, tiny):
    sweep = load_sweep(sweep_file(tmp_path, 'seeds = [3, 7]\n[grid]\n"agents.count" = [2]\n'))
    assert sweep.conditions == ("plain", "tom", "lam")
    assert sweep.seeds == (3, 7)


def test_seed_forms(tmp_path, tiny):
    sweep = load_sweep(
        sweep_file(tmp_path, 'seeds = { start = 10, count = 3 }\n[grid]\n"agents.count" = [2]\n')
    )
    assert sweep.seeds == (10, 11, 12)


def test_nested_tables_read_as_dotted_keys(tmp_path, tiny):
    nested = load_sweep(
        sweep_file(tmp_path, "seeds = 1\n[grid.agents]\ncount = [2, 3]\n", name="a.toml")
    )
    dotted = load_sweep(sweep_file(tmp_path, 'seeds = 1\n[grid]\n"agents.count" = [2, 3]\n'))
    assert nested.identity()["cells"] == dotted.identity()["cells"]


def test_explicit_cells_table(tmp_path, tiny):
    path = sweep_file(
        tmp_path,
        """
        conditions = ["plain", "lam"]
        seeds = 1
        [[cells]]
        "agents.count" = 3
        "agents.contagion" = 1.0
        [[cells]]
        "agents.count" = 2
        """,
    )
    sweep = load_sweep(path)
    assert [c.id for c in sweep.cells] == ["count=3_contagion=1", "count=2"]
    # a field a row leaves out shows what the run used: the condition's value
    assert dict(sweep.columns("count=2", "lam"))["agents.contagion"] == 0.5
    assert dict(sweep.columns("count=2", "plain"))["agents.contagion"] == 0.0
    assert dict(sweep.columns("count=3_contagion=1", "lam"))["agents.contagion"] == 1.0


def test_list_valued_settings_are_written_inside_a_list(tmp_path, tiny):
    sweep = load_sweep(
        sweep_file(tmp_path, 'seeds = 1\n[grid]\n"world.start" = [[0, 1], [2, 3]]\n')
    )
    assert [c.id for c in sweep.cells] == ["start=0+1", "start=2+3"]
    assert sweep.resolved[("start=2+3", "plain")].start_nodes == (2, 3)
    # a list-valued column holds its exact value as JSON text, the same type in every part
    assert sweep.kinds["world.start"] == "json"
    assert dict(sweep.columns("start=0+1", "tom"))["world.start"] == "[0, 1]"


def test_cell_ids_are_a_function_of_the_cells_values(tmp_path, tiny):
    a = load_sweep(
        sweep_file(tmp_path, 'seeds = 1\n[grid]\n"agents.contagion" = [0, 0.5]\n', "a.toml")
    )
    b = load_sweep(
        sweep_file(tmp_path, 'seeds = 1\n[grid]\n"agents.contagion" = [1.0, 0.5, 0.0]\n')
    )
    assert {c.id for c in a.cells} < {c.id for c in b.cells}  # 0 and 0.0 are one value
    assert cell_id([("prior", {"remembered": 6})]) == "prior=remembered6"
    odd = [cell_id([("selection", v)]) for v in ("a b", "a/b", "a:b")]
    assert len(set(odd)) == 3 and all("~" in i and "/" not in i for i in odd)
    assert short_names(["world.radius", "agents.radius", "agents.count"]) == {
        "world.radius": "world_radius",
        "agents.radius": "agents_radius",
        "agents.count": "count",
    }


BAD_SWEEPS = [
    ('seeds = 2\ncolour = "red"\n[grid]\n"agents.count" = [2]\n', "unknown key 'colour'"),
    ('seeds = 2\n[grid]\n"agents.cuont" = [2, 3]\n', "unknown key 'agents.cuont'"),
    ('seeds = 2\n[grid]\n"agents.count" = []\n', "grid.agents.count is an empty list"),
    ("seeds = 2\n[grid]\n", "grid is empty"),
    ('seeds = 2\n[grid]\n"agents.count" = 2\n', "grid has no list of values"),
    ('seeds = "five"\n[grid]\n"agents.count" = [2]\n', 'seeds = "five" is not allowed'),
    # a bad value is written as TOML writes it, as the experiment's messages write it
    (
        'seeds = { start = -1, count = 2 }\n[grid]\n"agents.count" = [2]\n',
        "seeds = { start = -1, count = 2 } is not allowed",
    ),
    ('[grid]\n"agents.count" = [2]\n', "missing 'seeds'"),
    ('seeds = 2\n[grid]\n"agents.count" = ["two"]\n', 'agents.count = "two" is not allowed'),
    ('seeds = 2\n[grid]\n"agents.contagion" = [0, 1.5]\n', "agents.contagion = 1.5"),
    ('seeds = 2\n[grid]\n"agents.tom_noise" = [0]\n', "agents.tom_noise = 0"),
    ('seeds = 2\n[grid]\n"agents.count" = [2, 2.0]\n', "lists 2.0 twice"),
    ('seeds = 2\nconditions = ["nope"]\n[grid]\n"agents.count" = [2]\n', "conditions[0]"),
    ('seeds = 2\n[grid]\n"agents.count" = [2]\n[[cells]]\n"agents.count" = 3\n', "exactly one"),
    ("seeds = 2\ncells = []\n", "cells is empty"),
    ('seeds = 2\n[grid]\n"world.observe_locations" = [false]\n', "theory of mind reads each label"),
    # sizes: refused on the numbers, before any range, grid or resolve is built
    (
        'seeds = 100000000000\n[grid]\n"agents.count" = [2]\n',
        "seeds = 100000000000 is not allowed: expected a count N in 1..1,000,000",
    ),
    (
        'seeds = { start = 0, count = 100000000000 }\n[grid]\n"agents.count" = [2]\n',
        "seeds.count = 100000000000 is not allowed: expected an integer in 1..1,000,000",
    ),
    (
        'seeds = { start = 9223372036854775807, count = 2 }\n[grid]\n"agents.count" = [2]\n',
        "start + count - 1 <= 9223372036854775807",
    ),
    (
        'seeds = [0, 9223372036854775808]\n[grid]\n"agents.count" = [2]\n',
        "seeds[1] = 9223372036854775808 is not allowed: expected an integer in 0..",
    ),
    (
        'seeds = 1\n[grid]\n"world.steps" = [100000000]\n',
        "overrides: world.steps = 100000000 is not allowed: expected an integer in 1..100000",
    ),
    (
        'seeds = 1\n[grid]\n"agents.count" = [2, 100000000]\n',
        "overrides: agents.count = 100000000 is not allowed: expected an integer in 1..10000",
    ),
    (
        "seeds = 1\n[grid]\n"
        + "".join(f'"agents.{k}" = {list(range(1, 101))}\n' for k in ("horizon", "count"))
        + '"world.radius" = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n',
        "grid has 110,000 cells (100 × 100 × 11 values of agents.horizon, agents.count, "
        "world.radius): at most 100,000",
    ),
    (
        'seeds = 1000000\n[grid]\n"agents.horizon" = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]\n',
        "the sweep has 33,000,000 tasks (11 cells × 3 conditions × 1,000,000 seeds): at most "
        "10,000,000",
    ),
]


@pytest.mark.parametrize(("body", "message"), BAD_SWEEPS)
def test_bad_sweep_files_fail_before_any_task_runs(tmp_path, tiny, capsys, body, message):
    if "observe_locations" in body:  # ToM without locations: only the tom condition fails
        body = 'conditions = ["tom"]\n' + body
    path = sweep_file(tmp_path, body)
    with pytest.raises(ValueError, match=None) as error:
        load_sweep(path)
    assert message in str(error.value)
    assert str(path) in str(error.value)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("social-affect sweep: error: ") and message in err
    assert not out.exists()


def test_a_rejected_value_names_its_cell_and_condition(tmp_path, tiny):
    path = sweep_file(tmp_path, 'seeds = 1\n[grid]\n"agents.detection" = [0.9, 0.4]\n')
    with pytest.raises(ValueError) as error:
        load_sweep(path)
    assert "cell detection=0.4, condition plain:" in str(error.value)
    assert "(0.5, 1]" in str(error.value)


def test_a_cross_field_error_reads_as_one_sentence(tmp_path, tiny):
    path = sweep_file(
        tmp_path, 'conditions = ["tom"]\nseeds = 1\n[grid]\n"world.observe_locations" = [false]\n'
    )
    with pytest.raises(ValueError) as error:
        load_sweep(path)
    # tom comes from the condition, observe_locations from the cell (the overrides): both
    # origins lead, and the sentence itself holds bare paths
    assert (
        "cell observe_locations=false, condition tom: conditions.tom and overrides: "
        "agents.tom = true needs world.observe_locations = true: theory of mind"
    ) in str(error.value)


def test_one_of_each_is_singular_in_the_summary_and_the_command(tmp_path, tiny, capsys):
    path = sweep_file(tmp_path, 'conditions = ["plain"]\nseeds = 1\n[grid]\n"agents.count" = [2]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    text = (out / "summary.md").read_text()
    assert "1 cell × 1 condition × 1 seed (" in text, text
    printed = capsys.readouterr().out
    assert "1 run (1 run now" in printed and "1 runs" not in printed, printed


def test_unknown_preset_and_missing_base(tmp_path):
    with pytest.raises(ValueError, match="unknown sweep preset 'nope'; presets: contagion_sweep"):
        load_sweep("nope")
    path = write(tmp_path / "s.toml", 'experiment = "missing.toml"\nseeds = 1\n[grid]\na = [1]\n')
    with pytest.raises(ValueError, match="no experiment file at"):
        load_sweep(path)


def test_contagion_sweep_preset():
    sweep = load_sweep("contagion_sweep")
    assert sweep.experiment.name == "empathy"
    assert sweep.conditions == ("contagion", "tom_contagion")
    assert sweep.seeds == (0, 1, 2, 3, 4)
    assert sweep.fields == ("agents.count", "agents.contagion")
    assert len(sweep.cells) == 6 and len(sweep) == 60
    resolved = sweep.resolved[("count=4_contagion=1", "tom_contagion")]
    assert (resolved.agents.count, resolved.agents.contagion, resolved.agents.tom) == (4, 1.0, True)
    assert sweep.resolved[("count=2_contagion=0", "contagion")].agents.tom is False


# --- running: parts, resume, identity ------------------------------------------------------


@pytest.fixture
def small(tmp_path, tiny):
    return load_sweep(
        sweep_file(
            tmp_path,
            """
            conditions = ["plain", "lam"]
            seeds = 2
            [grid]
            "agents.count" = [2, 3]
            """,
        )
    )


def test_parts_are_run_one_with_the_sweep_columns(tmp_path, small):
    out = tmp_path / "out"
    result = run_sweep(small, out, workers=2, progress=False, echo=lambda s: None)
    assert (result.total, result.ran, result.skipped, result.failures) == (8, 8, 0, ())
    names = sorted(p.name for p in (out / "parts").iterdir())
    assert names == sorted(
        f"count={n}-{c}-seed{s}.parquet" for n in (2, 3) for c in ("plain", "lam") for s in (0, 1)
    )
    assert sorted(p.name for p in out.rglob("*.parquet")) == names  # no Parquet elsewhere
    assert len({str(pq.read_schema(out / "parts" / n)) for n in names}) == 1
    # a part is the real run, plus the sweep's run_id, cell and swept columns
    part = read_traces(out / "parts" / "count=3-lam-seed1.parquet")
    resolved = small.resolved[("count=3", "lam")]
    expected = run_one(resolved, 1)
    assert (resolved.agents.count, resolved.agents.contagion) == (3, 0.5)
    assert set(part["run_id"]) == {"tiny.count=3-lam-seed1"}
    assert set(part["cell"]) == {"count=3"} and part["agents.count"].dtype == np.int64
    assert set(part["agents.count"]) == {3}
    pd.testing.assert_frame_equal(
        part.drop(columns=["run_id", "cell", "agents.count"]), expected.drop(columns=["run_id"])
    )
    schema = pq.read_schema(out / "parts" / names[0])
    for column, dtype in COLUMN_TYPES.items():
        assert schema.field(column).type == dtype, column
    assert not any(c in schema.names for c in ("host", "pid", "seconds", "started"))
    assert json.loads((out / "sweep.json").read_text()) == small.identity()
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["command"] == "sweep" and provenance["status"] == "complete"
    world = provenance["cells"]["count=2"]["world"]
    assert world["num_nodes"] == 13 and [0, 1] in world["edges"]
    assert provenance["cells"]["count=3"]["conditions"]["lam"] == resolved.as_dict()
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    tasks = [r for r in log if r["event"] == "task"]
    assert len(tasks) == 8 and all({"host", "pid", "seconds"} <= set(r) for r in tasks)
    assert {r["pid"] for r in tasks}.isdisjoint({os.getpid()})  # ran in pool workers


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"world.terminate_on_find": True, "agents.count": 3},  # traces end at each find
        {"world.object": "absent"},  # nobody finds it: censored at T
        {"agents.count": 1, "world.steps": 1},
    ],
)
def test_part_outcomes_equal_the_run_commands_measures(tmp_path, tiny, overrides):
    experiment = load_sweep(sweep_file(tmp_path, 'seeds = 1\n[grid]\n"agents.count" = [2]\n'))
    paths, references = [], []
    for condition in ("plain", "tom"):
        resolved = experiment.experiment.resolve(condition, overrides)
        for seed in range(3):
            frame = run_one(resolved, seed)
            frame["run_id"] = f"{condition}-{seed}"
            references.append(run_measures(frame, {condition: resolved.world.steps}).iloc[0])
            paths.append(tmp_path / f"{condition}-{seed}.parquet")
            pq.write_table(
                columns_table({c: frame[c].to_numpy() for c in frame.columns}), paths[-1]
            )
    measured = part_outcomes(paths[::-1])  # the order of the paths, one row per part
    assert list(measured.columns) == ["run_id", *SUMMARY_MEASURES]
    assert list(measured["run_id"]) == [p.stem for p in paths[::-1]]
    for (_, row), reference in zip(measured.iterrows(), references[::-1], strict=True):
        for measure in SUMMARY_MEASURES:
            assert row[measure] == pytest.approx(reference[measure], abs=1e-12), measure


def test_the_summary_averages_each_cells_runs(tmp_path, small):
    out = tmp_path / "out"
    run_sweep(small, out, workers=2, progress=False, echo=lambda s: None)
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary.groupby(["cell", "condition"])) == 4
    # against the run command's own measures of the same runs
    runs = pd.concat([run_one(small.resolved[("count=3", "plain")], seed) for seed in small.seeds])
    measures = run_measures(runs, {"plain": small.resolved[("count=3", "plain")].world.steps})
    row = summary[(summary["cell"] == "count=3") & (summary["condition"] == "plain")]
    for measure in ("time_to_find", "group_time_to_find", "group_found", "share_calm"):
        mean = row.loc[row["measure"] == measure, "mean"].item()
        assert mean == pytest.approx(measures[measure].mean(), rel=1e-9), measure
        assert row.loc[row["measure"] == measure, "n"].item() == 2
    assert "| count=3 | lam | 2 |" in (out / "summary.md").read_text()


def test_rerun_skips_finished_parts_and_refuses_a_changed_sweep(tmp_path, tiny, small):
    out = tmp_path / "out"
    run_sweep(small, out, workers=1, progress=False, echo=lambda s: None)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "parts").iterdir()}
    (out / "parts" / "count=2-lam-seed0.parquet").unlink()
    again = run_sweep(small, out, workers=2, progress=False, echo=print)
    assert (again.ran, again.skipped) == (1, 7)  # --workers is not part of the identity
    after = {p.name: p.stat().st_mtime_ns for p in (out / "parts").iterdir()}
    assert {k for k in after if after[k] != before.get(k)} == {"count=2-lam-seed0.parquet"}
    changed = load_sweep(
        sweep_file(
            tmp_path,
            'conditions = ["plain", "lam"]\nseeds = 3\n[grid]\n"agents.count" = [2, 3]\n',
            name="changed.toml",
        )
    )
    with pytest.raises(UsageError, match=r"holds a different sweep .*seeds"):
        run_sweep(changed, out, workers=1, run=stand_in_run, progress=False)
    assert {p.name: p.stat().st_mtime_ns for p in (out / "parts").iterdir()} == after
    # a changed value the runs use is named by its key path
    write(tmp_path / "tiny.toml", TINY_EXPERIMENT.replace("horizon = 2", "horizon = 3"))
    with pytest.raises(UsageError) as error:
        run_sweep(load_sweep(tmp_path / "s.toml"), out, workers=1, progress=False)
    assert "cells.count=2.conditions.plain.agents.horizon: 2 → 3" in str(error.value)
    # a new description or sweep name is not a different sweep
    renamed = write(tmp_path / "t.toml", 'description = "x"\n' + (tmp_path / "s.toml").read_text())
    write(tmp_path / "tiny.toml", TINY_EXPERIMENT)
    assert run_sweep(load_sweep(renamed), out, workers=1, progress=False).ran == 0


def test_a_folder_of_something_else_is_refused(tmp_path, small):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(UsageError, match="not empty"):
        run_sweep(small, out, run=stand_in_run, progress=False)
    assert sorted(os.listdir(out)) == ["notes.txt"]


SWEEP_PROVENANCE = json.dumps({"package": "social-affect", "command": "sweep"})


@pytest.mark.parametrize(
    ("files", "force", "message"),
    [
        # an earlier sweep's folder (by its provenance) whose identity is gone
        ({"provenance.json": SWEEP_PROVENANCE}, False, "holds parts but no sweep.json"),
        # a folder of parts from anywhere, let in by --force
        ({}, True, "holds parts but no sweep.json"),
        ({"sweep.json": "[]"}, False, "holds list, not a sweep's identity"),
        ({"sweep.json": '"count=2"'}, False, "holds str, not a sweep's identity"),
        ({"sweep.json": "{}"}, False, "holds a different sweep"),
        ({"sweep.json": "{not json"}, False, "cannot read"),
        ({"sweep.json/": ""}, True, "sweep.json is not a file"),
    ],
)
def test_parts_are_never_adopted_by_a_sweep_they_cannot_be_matched_to(
    tmp_path, small, capsys, files, force, message
):
    out = tmp_path / "out"
    (out / "parts").mkdir(parents=True)
    stranger = out / "parts" / "count=2-plain-seed0.parquet"  # one of this sweep's names
    stranger.write_bytes(b"some other run")
    for name, text in files.items():
        if name.endswith("/"):
            (out / name).mkdir()
        else:
            (out / name).write_text(text)
    before = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    with pytest.raises(UsageError, match=message):
        run_sweep(small, out, workers=1, force=force, run=stand_in_run, progress=False)
    argv = ["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--workers", "1"]
    assert main([*argv, "--force"] if force else argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == before
    assert stranger.read_bytes() == b"some other run"


def test_a_sweep_json_written_meanwhile_by_another_sweep_wins(tmp_path, small, monkeypatch):
    # two sweeps starting into one new folder: whichever wrote sweep.json first owns it
    import experiments.sweep.folder as folder

    other = load_sweep(
        sweep_file(tmp_path, 'seeds = 1\n[grid]\n"agents.count" = [4]\n', name="other.toml")
    )
    real = folder._create_once

    def first_the_other_sweep(identity, marker):
        real(other.identity(), marker)
        real(identity, marker)

    monkeypatch.setattr(folder, "_create_once", first_the_other_sweep)
    with pytest.raises(UsageError, match="holds a different sweep"):
        run_sweep(small, tmp_path / "out", workers=1, run=stand_in_run, progress=False)
    assert json.loads((tmp_path / "out" / "sweep.json").read_text()) == other.identity()
    assert list((tmp_path / "out" / "parts").iterdir()) == []


def test_a_foreign_folder_needs_force_on_the_command_line(tmp_path, tiny, capsys):
    path = sweep_file(tmp_path, 'conditions = ["plain"]\nseeds = 1\n[grid]\n"agents.count" = [2]\n')
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    argv = ["sweep", str(path), "--out", str(out), "--workers", "1"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("social-affect sweep: error: --out: ") and "pass --force" in err, err
    assert sorted(os.listdir(out)) == ["notes.txt"]
    # the flag the message names exists and is honoured; the other files are kept
    assert main([*argv, "--force"]) == 0
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "summary.md").is_file() and len(list((out / "parts").iterdir())) == 1
    assert main(argv) == 0  # now the folder is this sweep's: resumed without --force
    assert "0 run now, 1 done earlier" in capsys.readouterr().out


def test_a_failing_task_is_reported_and_the_sweep_carries_on(tmp_path, small, monkeypatch, capsys):
    out = tmp_path / "out"
    result = run_sweep(small, out, workers=2, run=failing_on_seed_1, progress=False)
    assert len(result.failures) == 4
    assert {(f["cell"], f["condition"], f["seed"]) for f in result.failures} == {
        (c, k, 1) for c in ("count=2", "count=3") for k in ("plain", "lam")
    }
    failure = result.failures[0]
    assert "RuntimeError: boom in" in failure["error"]
    assert "failing_on_seed_1" in failure["traceback"]  # the worker's own traceback
    assert len(list((out / "parts").iterdir())) == 4  # every other seed finished
    assert "FAILED cell count=" in capsys.readouterr().out
    # the command exits non-zero listing them; a rerun retries only the failed ones
    import experiments.sweep.cli as sweep_cli

    real = sweep_cli.run_sweep
    monkeypatch.setattr(
        sweep_cli, "run_sweep", lambda *a, **k: real(*a, **k, run=failing_on_seed_1)
    )
    sweep_path = tmp_path / "s.toml"
    assert main(["sweep", str(sweep_path), "--out", str(out), "--workers", "2"]) == 1
    err = capsys.readouterr().err
    assert "4 of 8 runs FAILED" in err
    assert "cell count=3, condition lam, seed 1: RuntimeError: boom in lam" in err


@pytest.mark.parametrize("in_flight", [4096, 3])
def test_a_dead_worker_process_is_replaced_and_its_task_rerun(
    tmp_path, small, monkeypatch, in_flight
):
    """Also with few tasks in flight, topped up as results arrive."""
    import experiments.sweep.executors as executors

    monkeypatch.setattr(executors, "MAX_IN_FLIGHT", in_flight)
    text = TINY_EXPERIMENT.replace(
        'name = "tiny"', f'name = "tiny"\ndescription = "{tmp_path}/marker"'
    )
    write(tmp_path / "tiny.toml", text)
    marked = load_sweep(tmp_path / "s.toml")
    out, reference = tmp_path / "out", tmp_path / "reference"
    result = run_sweep(marked, out, workers=2, run=dies_once_on_seed_1, progress=False)
    assert (tmp_path / "marker").exists()  # a worker did die
    assert result.failures == ()
    run_sweep(marked, reference, workers=1, run=stand_in_run, progress=False)
    assert read_parts(out) == read_parts(reference)
    assert not list((out / "parts").glob(".*"))


def test_a_task_that_always_kills_its_worker_fails_alone(tmp_path, tiny):
    sweep = load_sweep(
        sweep_file(tmp_path, 'conditions = ["plain"]\nseeds = 4\n[grid]\n"agents.count" = [2]\n')
    )
    result = run_sweep(
        sweep, tmp_path / "out", workers=2, run=always_dies_on_seed_1, progress=False
    )
    assert [(f["seed"], f["attempts"]) for f in result.failures] == [(1, MAX_ATTEMPTS)]
    assert "died each of the 3 times" in result.failures[0]["error"]
    names = sorted(p.name for p in (tmp_path / "out" / "parts").iterdir())
    assert names == [f"count=2-plain-seed{s}.parquet" for s in (0, 2, 3)]


def test_ctrl_c_stops_cleanly_and_the_rerun_completes_identically(tmp_path):
    """A real interrupt of the command, mid-sweep; then the same command again."""
    sweep = write(
        tmp_path / "grid_sweep.toml",
        """
        experiment = "empathy_grid"
        conditions = ["tom_contagion"]
        seeds = 6
        [grid]
        "agents.count" = [2, 4]
        "world.steps" = 30
        """,
    )
    out, reference = tmp_path / "out", tmp_path / "reference"
    command = [sys.executable, "-m", "experiments.cli", "sweep", str(sweep), "--workers", "2"]
    process = subprocess.Popen(
        interruptible([*command, "--out", str(out)]),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while not (out / "parts").is_dir() or len(list((out / "parts").glob("*.parquet"))) < 2:
        assert process.poll() is None and time.monotonic() < deadline, process.communicate()
        time.sleep(0.01)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "interrupted" in stderr and "run the same command again" in stdout
    kept = sorted((out / "parts").iterdir())
    assert 2 <= len(kept) < 12, "the interrupt came after the sweep had finished"
    assert all(p.suffix == ".parquet" for p in kept)  # no temporary file left behind
    for path in kept:
        pq.read_table(path)  # each one whole
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert log[-1]["event"] == "end" and log[-1]["status"] == "interrupted"

    rerun = subprocess.run(
        [*command, "--out", str(out)], capture_output=True, text=True, timeout=120
    )
    assert rerun.returncode == 0, rerun.stderr
    assert f"{len(kept)} done earlier, {12 - len(kept)} to run" in rerun.stdout
    (reference / "parts").mkdir(parents=True)
    for task in load_sweep(sweep).tasks():  # the same worker function, in this process
        assert run_task(task, str(reference / "parts"))["status"] == "ok"
    assert read_parts(out) == read_parts(reference)


# --- the scheduler address -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("scheduler", "message"),
    [
        ("notanaddress", "--scheduler 'notanaddress' is not a scheduler address: missing port"),
        ("tcp://127.0.0.1:notaport", "--scheduler 'tcp://127.0.0.1:notaport' is not a scheduler"),
        ("foo://127.0.0.1:1", "unknown address scheme 'foo'"),
        ("tls://127.0.0.1:1", "cannot reach a Dask scheduler at 'tls://127.0.0.1:1': TLS expects"),
        ("bad.json", "'bad.json' (address 'notanaddress') is not a scheduler address"),
        ("half.json", 'half.json is not a scheduler file: expected JSON with an "address"'),
    ],
)
def test_a_malformed_scheduler_address_exits_2_at_once(tmp_path, tiny, scheduler, message):
    """The process ends: a Client that failed in its constructor kept it alive for twice the
    connect timeout (here 30 s, Dask's default, so a regression outlasts the 50 s limit)."""
    pytest.importorskip("distributed")
    sweep = sweep_file(tmp_path, 'seeds = 1\n[grid]\n"agents.count" = [2]\n')
    (tmp_path / "bad.json").write_text(json.dumps({"address": "notanaddress"}))
    (tmp_path / "half.json").write_text('{"addr')
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "30s"}
    command = [sys.executable, "-m", "experiments.cli", "sweep", str(sweep)]
    result = subprocess.run(
        [*command, "--scheduler", scheduler, "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=50,
        cwd=tmp_path,
        env=env,
    )
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("social-affect sweep: error: "), lines
    assert message in lines[0], lines[0]
    assert not (tmp_path / "out").exists()
