"""Tests for ``social-affect analyse``: sources, metric tables, figures and report.html."""

from __future__ import annotations

import base64
import json
import os
import re

import numpy as np
import pandas as pd
import pytest

from experiments import analyse
from experiments.cli import main
from social_affect.emotion import LABELS, label_of
from social_affect.traces import traces_frame, write_json, write_traces

GRID_2x3 = [[0, 1], [1, 2], [3, 4], [4, 5], [0, 3], [1, 4], [2, 5]]
RING_6 = [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [0, 5]]


def _traces(
    num_agents=4, num_steps=8, conditions=("baseline", "tom"), seeds=(0, 1), name="demo", rng=0
) -> pd.DataFrame:
    """A small multi-agent table of the trace schema, agents wandering on 6 nodes."""
    rng = np.random.default_rng(rng)
    rows = []
    for condition in conditions:
        for seed in seeds:
            nodes = np.zeros(num_agents, dtype=int)
            for t in range(num_steps):
                for i in range(num_agents):
                    valence, arousal = rng.uniform(-1, 1, size=2)
                    angle = float(np.degrees(np.arctan2(arousal, valence)) % 360)
                    seen = [j for j in range(num_agents) if j != i and nodes[j] == nodes[i]]
                    rows.append(
                        {
                            "run_id": f"{name}-{condition}-seed{seed}", "scenario": name,
                            "seed": seed, "agent": f"agent_{i}", "t": t,
                            "node": int(nodes[i]), "action": 0, "visible": t == 5 and i == 0,
                            "found": t >= 5 and i == 0, "utility": 0.0,
                            "expected_utility": 0.0, "valence": valence, "entropy": 1.0,
                            "arousal": arousal, "radius": float(np.hypot(valence, arousal)),
                            "angle_deg": angle, "label": label_of(angle),
                            "q_object": [0.5, 0.5], "condition": condition, "display": 0,
                            "own_valence": valence, "own_arousal": arousal,
                            "seen_agents": seen, "seen_labels": [0] * len(seen),
                            "seen_nodes": [int(nodes[i])] * len(seen),
                            "seen_label_prob": [0.5 if condition == "tom" else np.nan]
                            * len(seen),
                        }
                    )  # fmt: skip
                nodes = rng.integers(0, 6, size=num_agents)
    return traces_frame(rows)


def _run_folder(folder, traces, edges=GRID_2x3, marker="run-marker-123"):
    folder.mkdir(parents=True, exist_ok=True)
    write_traces(traces, folder / "traces.parquet")
    provenance = {
        "package": "social-affect",
        "command": "run",
        "marker": marker,
        "num_nodes": 6,
        "world": {"name": "grid", "edges": edges},
    }
    write_json(provenance, folder / "provenance.json")
    return folder


def _sweep_folder(folder):
    (folder / "parts").mkdir(parents=True)
    cells = {"radius=1": GRID_2x3, "radius=2": RING_6}
    for k, cell in enumerate(cells):
        for condition in ("baseline", "tom"):
            for seed in (0, 1):
                part = _traces(conditions=(condition,), seeds=(seed,), rng=10 * k + seed)
                part["run_id"] = f"demo.{cell}-{condition}-seed{seed}"
                part["cell"] = cell
                write_traces(part, folder / "parts" / f"{cell}-{condition}-seed{seed}.parquet")
    write_json(
        {
            "package": "social-affect",
            "command": "sweep",
            "cells": {c: {"world": {"edges": e, "num_nodes": 6}} for c, e in cells.items()},
        },
        folder / "provenance.json",
    )
    write_json({"name": "demo_sweep"}, folder / "sweep.json")  # what marks a sweep folder
    return folder


def _kuramoto(traces: pd.DataFrame) -> pd.DataFrame:
    """Slow, obvious reference: R and radius-weighted R per (run_id, t)."""
    out = []
    for (run_id, t), step in traces.groupby(["run_id", "t"]):
        theta = np.radians(step["angle_deg"].to_numpy())
        r = step["radius"].to_numpy()
        unit = np.exp(1j * theta)
        out.append((run_id, t, abs(unit.mean()), abs((r * unit).sum()) / r.sum()))
    return pd.DataFrame(out, columns=["run_id", "t", "R", "R_w"])


def _command(argv, **options):
    """``social-affect analyse ARGV`` with the analyse options given as attributes (the
    command reads --reference, --per-cell, --format, --dpi from its arguments)."""
    from experiments.cli import _parser

    args = _parser().parse_args(["analyse", *argv])
    for name, value in options.items():
        setattr(args, name, value)
    return analyse.command(args)


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    """One multi-agent run folder analysed through the command (with its per-cell figures,
    the GIF among them) into its default folder."""
    root = tmp_path_factory.mktemp("analyse")
    traces = _traces()
    run = _run_folder(root / "run", traces)
    assert _command([str(run)], per_cell=True) == 0
    return traces, run / "analysis"


def test_steps_has_one_row_per_run_and_t_with_both_synchronies(analysed):
    traces, out = analysed
    steps = pd.read_csv(out / "steps.csv")
    assert {"run_id", "t", "condition", "synchrony", "synchrony_weighted"} <= set(steps)
    assert not steps.duplicated(["run_id", "t"]).any()
    assert len(steps) == traces.groupby(["run_id", "t"]).ngroups
    reference = _kuramoto(traces).merge(steps, on=["run_id", "t"], validate="one_to_one")
    np.testing.assert_allclose(reference["synchrony"], reference["R"], atol=1e-12)
    np.testing.assert_allclose(reference["synchrony_weighted"], reference["R_w"], atol=1e-12)


def test_steps_parquet_holds_the_same_table(analysed):
    _, out = analysed
    csv = pd.read_csv(out / "steps.csv")
    parquet = pd.read_parquet(out / "steps.parquet")
    assert list(parquet.columns) == list(csv.columns)
    pd.testing.assert_frame_equal(
        parquet.reset_index(drop=True), csv, check_dtype=False, check_exact=False, rtol=1e-12
    )


def test_the_graph_from_provenance_gives_assortativity(analysed):
    _, out = analysed
    steps = pd.read_csv(out / "steps.csv")
    assert "assortativity" in steps


def test_every_applicable_metric_table_is_written_as_csv_and_parquet(analysed):
    _, out = analysed
    for name in ("run_outcomes", "task_outcomes", "contagion", "label_occupancy", "lead_lag"):
        assert (out / f"{name}.csv").is_file() and (out / f"{name}.parquet").is_file(), name


def _images(html: str) -> list[tuple[str, bytes]]:
    found = re.findall(r'<img src="data:(image/(?:png|gif));base64,([A-Za-z0-9+/=]+)"', html)
    return [(mime, base64.b64decode(data)) for mime, data in found]


def test_report_embeds_every_figure_and_the_gif(analysed):
    _, out = analysed
    html = (out / "report.html").read_text(encoding="utf-8")
    images = _images(html)
    assert len(images) == html.count("<img ")
    on_disk = sorted(p for p in out.iterdir() if p.suffix in (".png", ".gif"))
    assert len(on_disk) >= 8
    assert sorted(data for _, data in images) == sorted(p.read_bytes() for p in on_disk)
    assert [mime for mime, _ in images].count("image/gif") == 1
    assert "http://" not in html and "https://" not in html  # self-contained


def test_report_shows_provenance_and_what_each_metric_means(analysed):
    from markupsafe import escape

    from social_affect.metrics import METRICS

    _, out = analysed
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "run-marker-123" in html  # the source's provenance.json
    for name, metric in METRICS.items():
        assert f"<code>{name}</code>" in html
        assert str(escape(metric.description)) in html
    assert str(out.parent.resolve()) not in html  # no absolute paths outside provenance.json


def test_provenance_names_the_sources(analysed):
    _, out = analysed
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["package"] == "social-affect" and provenance["command"] == "analyse"
    assert provenance["sources"][0]["kind"] == "run folder"
    assert provenance["sources"][0]["path"] == str(out.parent.resolve())
    assert "report.html" in provenance["files"] and "steps.csv" in provenance["files"]


def test_single_agent_traces_list_collective_metrics_as_not_applicable(tmp_path):
    traces = _traces(num_agents=1, conditions=("x",), seeds=(0, 1)).drop(
        columns=["condition", "display", "own_valence", "own_arousal", "seen_agents",
                 "seen_labels", "seen_nodes", "seen_label_prob"]
    )  # fmt: skip
    path = tmp_path / "single.parquet"
    write_traces(traces, path)
    out = tmp_path / "out"
    assert main(["analyse", str(path), "--out", str(out)]) == 0
    steps = pd.read_csv(out / "steps.csv")
    assert "synchrony" not in steps and set(steps["condition"]) == {"demo"}  # scenario
    reasons = pd.read_csv(out / "not_applicable.csv")
    why = reasons.set_index("metric")["reason"]
    assert "needs at least 2 agents" in why["steps.synchrony"]
    assert "needs at least 2 agents" in why["contagion"]
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Metrics that do not apply" in html and "steps.synchrony" in html
    assert "circumplex_demo.png" in {p.name for p in out.iterdir()}


def test_a_sweep_folder_is_analysed_cell_by_cell_and_compared(tmp_path):
    sweep = _sweep_folder(tmp_path / "sweep")
    assert _command([str(sweep)], per_cell=True) == 0
    out = tmp_path / "sweep-analysis"  # beside the sweep: its only Parquet files are its parts
    assert not (sweep / "analysis").exists()
    assert sorted(p.relative_to(sweep).parts[0] for p in sweep.rglob("*.parquet")) == ["parts"] * 8
    steps = pd.read_csv(out / "steps.csv")
    assert set(steps["cell"]) == {"radius=1", "radius=2"}
    assert not steps.duplicated(["run_id", "t"]).any()
    assert steps["assortativity"].notna().any()
    names = {p.name for p in out.iterdir()}
    assert {"radius=1_graph.png", "radius=2_graph.png", "compare_conditions.png"} <= names
    # each cell is analysed on its own graph: the ring cell's layout differs from the grid's
    assert (out / "radius=1_graph.png").read_bytes() != (out / "radius=2_graph.png").read_bytes()


def test_a_rerun_into_its_own_folder_needs_no_force_and_gives_identical_bytes(
    tmp_path, monkeypatch
):
    from experiments.analyse import cli

    run = _run_folder(tmp_path / "run", _traces(num_agents=2, conditions=("tom",), seeds=(0,)))
    out = run / "analysis"
    jobs = []
    real = cli._processes
    monkeypatch.setattr(cli, "_processes", lambda js: jobs.append(real(js)) or jobs[-1])
    assert main(["analyse", str(run)]) == 0
    first = {p.name: p.read_bytes() for p in out.iterdir()}
    # the rerun draws in this process alone: the same bytes as the forked drawing processes
    monkeypatch.setattr(cli, "_processes", lambda js: jobs.append(1) or 1)
    assert main(["analyse", str(run)]) == 0  # made by analyse: no --force needed
    second = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(first) == sorted(second)
    for name in first:
        if name != "provenance.json":  # the only file allowed to hold times and paths
            assert first[name] == second[name], name
    if len(os.sched_getaffinity(0)) >= 2:
        assert jobs == [2, 1]  # the first run did draw in two processes


@pytest.mark.parametrize(
    ("setup", "message"),
    [
        ("missing", "no such file or folder"),
        ("empty_folder", "neither a traces file, a run folder"),
        ("bad_edges", r"provenance.json → world.edges must be a list of \[i, j\] pairs"),
        ("edges_beyond", "beyond num_nodes = 6"),
        ("not_parquet", "not a readable Parquet file"),
        ("two_paths", "--out is required when analysing more than one PATH"),
    ],
)
def test_bad_input_exits_2_naming_the_problem_and_writes_nothing(tmp_path, capsys, setup, message):
    traces = _traces(conditions=("tom",), seeds=(0,), num_steps=3)
    paths = [str(tmp_path / "run")]
    if setup == "missing":
        paths = [str(tmp_path / "nowhere")]
    elif setup == "empty_folder":
        (tmp_path / "run").mkdir()
    elif setup == "bad_edges":
        _run_folder(tmp_path / "run", traces, edges=[[0, 1.5]])
    elif setup == "edges_beyond":
        _run_folder(tmp_path / "run", traces, edges=[[0, 7]])
    elif setup == "not_parquet":
        (tmp_path / "run").mkdir()
        (tmp_path / "run" / "traces.parquet").write_text("not parquet")
    else:
        _run_folder(tmp_path / "run", traces)
        _run_folder(tmp_path / "run2", traces)
        paths.append(str(tmp_path / "run2"))
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert main(["analyse", *paths]) == 2
    err = capsys.readouterr().err
    assert err.startswith("social-affect analyse: error:")
    assert re.search(message, err), err
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before


def test_a_foreign_non_empty_folder_needs_force(tmp_path, capsys):
    traces = _traces(num_agents=2, conditions=("tom",), seeds=(0,), num_steps=3)
    run = _run_folder(tmp_path / "run", traces)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main(["analyse", str(run), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["analyse", str(run), "--out", str(out), "--force"]) == 0
    assert (out / "notes.txt").read_text() == "keep me" and (out / "report.html").is_file()


def test_two_sources_are_told_apart(tmp_path):
    traces = _traces(num_agents=2, conditions=("tom",), seeds=(0,), num_steps=3)
    a = _run_folder(tmp_path / "a", traces)
    b = _run_folder(tmp_path / "b", traces)
    out = tmp_path / "out"
    assert main(["analyse", str(a), str(b), "--out", str(out)]) == 0
    steps = pd.read_csv(out / "steps.csv")
    assert set(steps["source"]) == {"a", "b"}
    assert not steps.duplicated(["source", "run_id", "t"]).any()


def test_wide_summary_reads_mean_and_interval_per_group():
    summary = pd.DataFrame(
        {
            "condition": ["a", "a", "b", "b"],
            "measure": ["x", "y", "x", "y"],
            "n": [10, 7, 10, 1],
            "mean": [0.123456, 2.0, -1.5, 3.0],
            "sd": [0.1, 0.2, 0.3, np.nan],
            "ci_low": [0.1, 1.5, -2.0, np.nan],
            "ci_high": [0.15, 2.5, -1.0, np.nan],
        }
    )
    wide = analyse.wide_summary(summary, ["condition"])
    assert list(wide.columns) == ["measure", "a", "b"]
    assert wide.set_index("measure").to_dict() == {
        "a": {"x": "0.123 [0.1, 0.15]", "y": "2 [1.5, 2.5] n=7"},
        "b": {"x": "-1.5 [-2, -1]", "y": "3 n=1"},
    }


# --------------------------------------------------------------------------------------------
# comparisons, the reference, contacts, per-cell figures (issue 17)

FIRST_FIND = {"fast": [1, 2, 1, 3], "slow": [3, 5, 3, 7]}  # agent_0's first find, seeds 0..3


def _timed(num_steps=10):
    """Two conditions whose true paired difference in the time to find is known: agent_0
    first finds at FIRST_FIND[condition][seed], the other agents never (censored at T)."""
    traces = _traces(num_agents=3, num_steps=num_steps, conditions=("fast", "slow"),
                     seeds=(0, 1, 2, 3), name="timed")  # fmt: skip
    first = traces.apply(lambda r: FIRST_FIND[r["condition"]][r["seed"]], axis=1)
    traces["found"] = (traces["agent"] == "agent_0") & (traces["t"] >= first)
    return traces


@pytest.fixture(scope="module")
def timed(tmp_path_factory):
    """The timed run folder analysed once with the default reference (no condition is named
    baseline, so the first, fast): shared by the comparison tests."""
    run = _run_folder(tmp_path_factory.mktemp("timed") / "run", _timed())
    assert _command([str(run)]) == 0
    return run


def test_the_comparison_table_recovers_a_known_paired_difference(timed):
    run = timed  # reference: fast (the default here, checked in the next test)
    table = pd.read_csv(run / "analysis" / "comparisons.csv").set_index("measure")
    d = np.subtract(FIRST_FIND["slow"], FIRST_FIND["fast"]).astype(float)  # 2, 3, 2, 4
    row = table.loc["group_time_to_find"]
    assert (row["condition"], row["reference"], row["n_pairs"]) == ("slow", "fast", 4)
    assert row["difference"] == pytest.approx(d.mean())
    assert row["reference_mean"] == pytest.approx(np.mean(FIRST_FIND["fast"]))
    assert d.min() <= row["ci_low"] <= d.mean() <= row["ci_high"] <= d.max()
    assert row["effect_kind"] == "d_z"
    assert row["effect"] == pytest.approx(d.mean() / d.std(ddof=1))
    # every difference positive: of the 2^4 sign flips only all-plus and all-minus reach it
    assert row["p_value"] == pytest.approx(2 / 16)
    # the agent mean: agent_0's time and two agents censored at T = 10, over three agents
    assert table.loc["time_to_find", "difference"] == pytest.approx(d.mean() / 3)
    assert table.loc["success_rate", "effect_kind"] == "risk difference"
    assert table.loc["success_rate", "difference"] == pytest.approx(0.0)
    assert table["p_holm"].between(table["p_value"] - 1e-12, 1).all()
    html = (run / "analysis" / "report.html").read_text(encoding="utf-8")
    assert "Conditions against the reference" in html and "Holm" in html


def test_the_reference_flips_the_comparison_and_defaults_to_the_first_condition(timed, tmp_path):
    first = pd.read_csv(timed / "analysis" / "comparisons.csv").set_index("measure")
    assert set(first["reference"]) == {"fast"}  # no baseline: the first condition, fast
    out = tmp_path / "flipped"  # not into the shared folder
    assert _command([str(timed), "--out", str(out)], reference="slow") == 0
    flipped = pd.read_csv(out / "comparisons.csv").set_index("measure")
    assert set(flipped["condition"]) == {"fast"}
    assert flipped.loc["group_time_to_find", "difference"] == pytest.approx(
        -first.loc["group_time_to_find", "difference"]
    )


def test_an_unknown_reference_is_a_usage_error_naming_the_conditions(tmp_path):
    from experiments import UsageError

    run = _run_folder(tmp_path / "run", _timed())
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    with pytest.raises(UsageError, match=r"--reference 'nope' is not a condition.*fast, slow"):
        _command([str(run)], reference="nope")
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before


def test_contacts_hold_one_row_per_entry_of_the_seen_lists(analysed):
    traces, out = analysed
    contacts = pd.read_parquet(out / "contacts.parquet")
    assert list(contacts.columns) == ["run", "t", "observer", "sender", "label", "node"]
    expected = sorted(
        (row.run_id, row.t, row.agent, f"agent_{a}", LABELS[k], n)
        for row in traces.itertuples()
        for a, k, n in zip(row.seen_agents, row.seen_labels, row.seen_nodes, strict=True)
    )
    assert len(expected) > 0
    got = sorted(contacts.itertuples(index=False, name=None))
    assert [tuple(g) for g in got] == expected


def test_per_cell_figures_and_gifs_are_opt_in(tmp_path):
    sweep = _sweep_folder(tmp_path / "sweep")
    out = tmp_path / "out"
    assert _command([str(sweep), "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"survival.png", "comparisons.csv", "contacts.parquet"} <= names
    assert not any(n.endswith(".gif") or n.startswith("radius=") for n in names), names
    html = (out / "report.html").read_text(encoding="utf-8")
    assert html.count("<img ") == len([n for n in names if n.endswith(".png")])


def test_report_says_what_each_condition_changes(tmp_path):
    run = _run_folder(tmp_path / "run", _traces(conditions=("baseline", "tom"), seeds=(0,)))
    provenance = json.loads((run / "provenance.json").read_text())
    agents = {"count": 4, "tom": False, "contagion": 0.0}
    provenance["conditions"] = {
        "baseline": {"name": "demo", "agents": agents},
        "tom": {"name": "demo", "agents": {**agents, "tom": True}},
    }
    write_json(provenance, run / "provenance.json")
    assert _command([str(run)]) == 0
    html = (run / "analysis" / "report.html").read_text(encoding="utf-8")
    assert "agents.tom = true" in html and "agents.count = 4" not in html
    assert "Reference condition: baseline" in html


def test_figures_in_several_formats(tmp_path):
    run = _run_folder(tmp_path / "run", _timed())
    assert _command([str(run)], format="svg,png", dpi=50) == 0
    out = run / "analysis"
    assert (out / "survival.svg").is_file() and (out / "survival.png").is_file()
    from PIL import Image

    # the SVG gives the figure's size in points (72 a inch): the PNG is that size at 50 dpi,
    # not at the default 100
    svg = (out / "survival.svg").read_text(encoding="utf-8")
    width_pt = float(re.search(r'<svg[^>]*\bwidth="([0-9.]+)pt"', svg).group(1))
    with Image.open(out / "survival.png") as image:
        assert image.size[0] == pytest.approx(width_pt / 72 * 50, abs=2)


def test_sweep_condition_changes_keep_list_values_whole():
    # a list-valued setting ("a, b" inside its JSON) must neither be cut apart nor lose a
    # swept field's neighbour; the swept field itself is left out of the condition rows
    from pathlib import Path

    from experiments.analyse.design import condition_changes
    from experiments.analyse.sources import Source

    agents = {"count": 3, "contagion": 0.0, "prior": [0.2, 0.3, 0.5], "start": [0, 1, 2]}
    base = {"name": "demo", "agents": agents}
    tom = {"name": "demo", "agents": {**agents, "contagion": 0.5, "prior": [0.5, 0.3, 0.2],
                                      "start": [3, 4, 5], "tom": True}}  # fmt: skip
    provenance = {
        "fields": ["agents.contagion", "agents.start"],
        "cells": {
            "contagion=0": {
                "conditions": {"baseline": base, "tom": tom},
                "values": {"baseline": {"agents.contagion": 0.0, "agents.start": [0, 1, 2]}},
            }
        },
    }
    source = Source("s", Path("s"), "sweep folder", pd.DataFrame(), provenance, {})
    table = condition_changes([source], "baseline").set_index("condition")["changes"]
    assert table["baseline"] == "the reference"
    assert table["tom"] == "agents.prior = [0.5, 0.3, 0.2], agents.tom = true"
    assert table["cell contagion=0"] == "agents.contagion = 0.0, agents.start = [0, 1, 2]"
