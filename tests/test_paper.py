"""The paper reproduction: criteria across seeds and horizons, outputs on disk."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from experiments import paper
from social_affect.traces import CORE_COLUMNS, read_traces

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def horizon4():
    traces = paper.run_all(seeds=10, horizon=4, progress=False)
    return traces, paper.evaluate(traces)


def _counts(verdicts: pd.DataFrame) -> pd.Series:
    return verdicts.groupby(["scenario", "criterion"], sort=False)["passed"].sum()


def test_every_criterion_holds_in_at_least_8_of_10_seeds(horizon4):
    _, verdicts = horizon4
    counts = _counts(verdicts)
    assert len(counts) == sum(len(c) for c in paper.CRITERIA.values())
    failing = counts[counts < 8]
    assert failing.empty, f"criteria met by fewer than 8 of 10 seeds:\n{failing}"


@pytest.mark.parametrize("horizon", [3, 5, 6])
def test_other_long_horizons_also_reproduce(horizon):
    verdicts = paper.evaluate(paper.run_all(seeds=10, horizon=horizon, progress=False))
    assert (_counts(verdicts) >= 8).all()


def test_horizon_one_does_not_reproduce():
    # A myopic agent cannot see past its neighbours: the criteria must be able to tell.
    verdicts = paper.evaluate(paper.run_all(seeds=10, horizon=1, progress=False))
    assert (_counts(verdicts) < 8).any()


def test_scenario_2_finds_the_object_on_the_shortest_path(horizon4):
    traces, _ = horizon4
    s2 = traces[traces["scenario"] == "paper_s2"]
    for _, run in s2.groupby("seed"):
        assert run.sort_values("t")["node"].tolist()[:3] == [0, 3, 5]


def test_scenario_5_ends_more_aroused_than_scenario_4(horizon4):
    traces, _ = horizon4
    final = traces.sort_values("t").groupby(["scenario", "seed"])["arousal"].last()
    assert final["paper_s5"].mean() > final["paper_s4"].mean() + 0.5


def test_representative_seed_is_the_lowest_passing_one():
    verdicts = pd.DataFrame(
        {
            "scenario": ["x"] * 6,
            "seed": [0, 0, 1, 1, 2, 2],
            "criterion": ["a", "b"] * 3,
            "passed": [True, False, True, True, True, True],
        }
    )
    assert paper.representative_seed(verdicts, "x") == 1
    verdicts["passed"] = False
    assert paper.representative_seed(verdicts, "x") == 0


def test_reproduce_writes_every_output(tmp_path):
    out = tmp_path / "paper"
    out.mkdir()
    (out / "report.md").write_text("stale")
    outputs = paper.reproduce(seeds=2, horizon=4, out=out, progress=False)
    expected = {
        "traces.parquet",
        "provenance.json",
        "report.md",
        "paper_s3_beliefs.png",
        *(f"paper_s{k}_circumplex.png" for k in range(1, 6)),
    }
    assert {p.name for p in out.iterdir()} == expected  # no temporary files left behind
    assert set(outputs.values()) == {out / name for name in expected}
    traces = read_traces(out / "traces.parquet")
    assert list(traces.columns[: len(CORE_COLUMNS)]) == list(CORE_COLUMNS)
    assert len(traces) == 2 * (30 + 30 + 30 + 40 + 44)
    assert set(traces["run_id"]) == {f"paper_s{k}-seed{s}" for k in range(1, 6) for s in (0, 1)}
    report = (out / "report.md").read_text()
    assert "stale" not in report
    for name, scenario in paper.PAPER_SCENARIOS.items():
        assert f"## {name}" in report
        assert scenario.paper_narrative in report
    assert "| object seen at t = 2 | 2 |" in report
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["seeds"] == [0, 1] and provenance["horizon"] == 4
    assert provenance["scenarios"]["paper_s3"]["remembered_node"] == 6
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == PNG_SIGNATURE


@pytest.mark.parametrize(("seeds", "horizon"), [(0, 4), (10, 0), (True, 4), (2.5, 4)])
def test_bad_inputs_fail_before_any_work(tmp_path, seeds, horizon):
    with pytest.raises(ValueError, match=r"seeds|horizon"):
        paper.reproduce(seeds=seeds, horizon=horizon, out=tmp_path / "never")
    assert not (tmp_path / "never").exists()


def test_out_must_be_a_folder(tmp_path):
    clash = tmp_path / "file"
    clash.write_text("x")
    with pytest.raises(ValueError, match="not a directory"):
        paper.reproduce(seeds=1, out=clash)


def test_the_papers_comparisons_hold_on_average(horizon4):
    traces, _ = horizon4
    table = paper.compare(traces)
    assert len(table) == len(paper.COMPARISONS)
    failing = table[~table["holds"]]
    assert failing.empty, f"comparisons that do not hold:\n{failing}"


def test_compare_averages_the_measure_per_scenario():
    def run(scenario, seed, labels, visible):
        return pd.DataFrame(
            {
                "scenario": scenario,
                "seed": seed,
                "t": range(len(labels)),
                "label": labels,
                "visible": visible,
                "arousal": [0.5, -0.5, 0.0][: len(labels)],
            }
        )

    traces = pd.concat(
        [
            run("paper_s5", 0, ["angry", "sad", "calm"], [False] * 3),  # negative share 2/3
            run("paper_s5", 1, ["angry", "calm", "calm"], [False] * 3),  # 1/3
            run("paper_s4", 0, ["calm", "calm", "calm"], [False] * 3),  # 0
            run("paper_s1", 0, ["alert", "happy", "calm"], [False, True, True]),  # -0.5 at t = 1
            run("paper_s3", 0, ["calm", "calm", "relaxed"], [False, False, True]),  # 0.0 at t = 2
        ]
    )
    table = paper.compare(traces).set_index("measure")
    negative = table.loc["share of angry, sad or depressed points"]
    assert negative["first_mean"] == pytest.approx(0.5)
    assert negative["second_mean"] == pytest.approx(0.0)
    assert bool(negative["holds"])
    at_find = table.loc["arousal at the first sighting"]
    assert (at_find["first_mean"], at_find["second_mean"]) == (-0.5, 0.0)
    assert not bool(at_find["holds"])
