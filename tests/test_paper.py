"""The paper reproduction: criteria across seeds and horizons, verdicts, the report, outputs."""

from __future__ import annotations

import json
import re
import subprocess
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from experiments import paper
from social_affect.emotion import LABEL_CENTRES_DEG
from social_affect.scenarios import PAPER_SCENARIOS
from social_affect.traces import CORE_COLUMNS, read_traces

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
CENTRE = dict(LABEL_CENTRES_DEG)
EXPECTED_FILES = {
    "traces.parquet",
    "provenance.json",
    "report.md",
    "paper_fig2_graph.png",
    "paper_fig4_s1_s3.png",
    "paper_fig5_s4_s5.png",
    "paper_s3_beliefs.png",
    *(f"paper_s{k}_circumplex.png" for k in range(1, 6)),
}


@pytest.fixture(scope="module")
def horizon4():
    traces = paper.run_all(seeds=10, horizon=4, progress=False)
    return traces, paper.evaluate(traces)


@pytest.fixture(scope="module")
def horizon1():
    return paper.run_all(seeds=10, horizon=1, progress=False)


def _counts(verdicts: pd.DataFrame) -> pd.Series:
    return verdicts.groupby(["scenario", "criterion"], sort=False)["passed"].sum()


# --- the reproduction holds ---------------------------------------------------------------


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


def test_horizon_one_does_not_reproduce(horizon1):
    # A myopic agent cannot see past its neighbours: the criteria must be able to tell.
    assert (_counts(paper.evaluate(horizon1)) < 8).any()


def test_scenario_2_finds_the_object_on_the_shortest_path(horizon4):
    traces, _ = horizon4
    s2 = traces[traces["scenario"] == "paper_s2"]
    for _, run in s2.groupby("seed"):
        assert run.sort_values("t")["node"].tolist()[:3] == [0, 3, 5]


def test_the_papers_comparisons_hold_on_average(horizon4):
    traces, _ = horizon4
    table = paper.compare(traces)
    assert len(table) == len(paper.COMPARISONS)
    failing = table[~table["holds"]]
    assert failing.empty, f"comparisons that do not hold:\n{failing}"


# --- hand-made runs: every criterion can fail ---------------------------------------------


def _run(labels, *, scenario="x", seed=0, visible=None, nodes=None, arousal=None, radius=None):
    n = len(labels)
    visible = [False] * n if visible is None else [bool(v) for v in visible]
    arousal = [0.5] * n if arousal is None else arousal
    radius = [0.8] * n if radius is None else radius
    angle = [CENTRE[label] for label in labels]
    return pd.DataFrame(
        {
            "scenario": scenario,
            "seed": seed,
            "t": np.arange(n),
            "node": [0] * n if nodes is None else nodes,
            "label": labels,
            "visible": visible,
            "found": np.cumsum(visible) > 0,
            "arousal": arousal,
            "radius": radius,
            "angle_deg": angle,
            "valence": [r * np.cos(np.radians(a)) for r, a in zip(radius, angle, strict=True)],
        }
    )


CONTEXT = paper.Context(mean_final_arousal_s4=0.0)
CASES = [
    # (scenario, criterion, run, expected): each False case is one a loosened check accepts
    ("paper_s1", "first label alert", _run(["alert", "calm"]), True),
    ("paper_s1", "first label alert", _run(["excited", "calm"]), False),
    ("paper_s1", "object found", _run(["alert", "calm"], visible=[False, True]), True),
    ("paper_s1", "object found", _run(["alert", "calm"]), False),
    ("paper_s1", "last label calm", _run(["alert", "calm"]), True),
    ("paper_s1", "last label calm", _run(["alert", "relaxed"]), False),  # "calm or relaxed"
    ("paper_s1", "last label calm", _run(["calm", "alert"]), False),  # "calm anywhere"
    ("paper_s2", "every label calm", _run(["calm"] * 3), True),
    ("paper_s2", "every label calm", _run(["calm", "relaxed", "calm"]), False),
    ("paper_s2", "object seen at t = 2", _run(["calm"] * 4, visible=[0, 0, 1, 1]), True),
    ("paper_s2", "object seen at t = 2", _run(["calm"] * 4, visible=[0, 0, 0, 1]), False),
    ("paper_s2", "object seen at t = 2", _run(["calm"] * 4, visible=[0, 1, 1, 1]), False),
    ("paper_s3", "calm at t = 0", _run(["calm", "angry"]), True),
    ("paper_s3", "calm at t = 0", _run(["relaxed", "calm"]), False),
    (
        "paper_s3",
        "angry at the first miss at node 6",
        _run(["calm", "angry", "alert"], nodes=[0, 6, 6]),
        True,
    ),
    (  # "not calm at the miss" would pass this
        "paper_s3",
        "angry at the first miss at node 6",
        _run(["calm", "alert", "angry"], nodes=[0, 6, 6]),
        False,
    ),
    (  # angry, but not at node 6
        "paper_s3",
        "angry at the first miss at node 6",
        _run(["calm", "angry", "alert"], nodes=[0, 5, 6]),
        False,
    ),
    (
        "paper_s3",
        "relaxed or happy at the find",
        _run(["angry", "relaxed"], visible=[False, True]),
        True,
    ),
    (
        "paper_s3",
        "relaxed or happy at the find",
        _run(["relaxed", "calm"], visible=[False, True]),
        False,
    ),
    ("paper_s3", "relaxed or happy at the find", _run(["relaxed", "happy"]), False),  # no find
    ("paper_s3", "last label calm", _run(["relaxed", "calm"]), True),
    ("paper_s3", "last label calm", _run(["calm", "relaxed"]), False),
    ("paper_s4", "first label alert", _run(["alert", "calm"]), True),
    ("paper_s4", "first label alert", _run(["angry", "alert"]), False),
    ("paper_s4", "last label calm", _run(["alert", "calm"]), True),
    ("paper_s4", "last label calm", _run(["alert", "depressed"]), False),
    ("paper_s4", "never found", _run(["alert", "calm"]), True),
    ("paper_s4", "never found", _run(["alert", "calm"], visible=[False, True]), False),
    ("paper_s5", "at least two angry points", _run(["angry", "alert", "angry"]), True),
    ("paper_s5", "at least two angry points", _run(["angry", "alert", "sad"]), False),
    ("paper_s5", "at least one depressed or sad point", _run(["alert", "sad"]), True),
    ("paper_s5", "at least one depressed or sad point", _run(["alert", "depressed"]), True),
    ("paper_s5", "at least one depressed or sad point", _run(["alert", "angry"]), False),
    ("paper_s5", "final arousal above S4's mean", _run(["alert"] * 2, arousal=[0, 0.1]), True),
    ("paper_s5", "final arousal above S4's mean", _run(["alert"] * 2, arousal=[0.1, 0]), False),
]


@pytest.mark.parametrize(("scenario", "criterion", "run", "expected"), CASES)
def test_each_criterion_on_a_hand_made_run(scenario, criterion, run, expected):
    assert bool(paper.CRITERIA[scenario][criterion](run, CONTEXT)) == expected


def test_every_criterion_has_a_case_where_it_must_fail():
    failing = {(s, c) for s, c, _, expected in CASES if not expected}
    passing = {(s, c) for s, c, _, expected in CASES if expected}
    every = {(s, c) for s, criteria in paper.CRITERIA.items() for c in criteria}
    assert failing == every and passing == every


def test_s5_is_compared_with_the_mean_of_s4_not_its_extremes():
    s4 = [
        _run(["calm"] * 2, scenario="paper_s4", seed=k, arousal=[0, a])
        for k, a in enumerate([-0.9, 0.5])
    ]
    s5 = _run(["angry"] * 2, scenario="paper_s5", arousal=[0, -0.5])  # above the min, below mean
    verdicts = paper.evaluate(pd.concat([*s4, s5]))
    row = verdicts[verdicts["criterion"] == "final arousal above S4's mean"]
    assert row["passed"].tolist() == [False]
    s5_high = _run(["angry"] * 2, scenario="paper_s5", arousal=[0, 0.1])  # below the max
    verdicts = paper.evaluate(pd.concat([*s4, s5_high]))
    assert verdicts.loc[verdicts["criterion"] == "final arousal above S4's mean", "passed"].all()


def _comparison_traces(s5_share: float, s4_share: float) -> pd.DataFrame:
    def labels(share):  # 4 points, share of negative ones
        k = round(4 * share)
        return ["angry"] * k + ["calm"] * (4 - k)

    return pd.concat(
        [
            _run(labels(s5_share), scenario="paper_s5"),
            _run(labels(s4_share), scenario="paper_s4"),
            _run(["alert", "happy"], scenario="paper_s1", visible=[False, True], arousal=[0, 0.2]),
            _run(["calm", "relaxed"], scenario="paper_s3", visible=[False, True], arousal=[0, 0.1]),
        ]
    )


def test_compare_needs_a_strict_excess():
    table = paper.compare(_comparison_traces(0.5, 0.5)).set_index("measure")
    negative = table.loc["share of angry, sad or depressed points"]
    assert negative["first_mean"] == negative["second_mean"] == 0.5
    assert not bool(negative["holds"])  # equal means: the claim "more" does not hold
    table = paper.compare(_comparison_traces(0.75, 0.5)).set_index("measure")
    assert bool(table.loc["share of angry, sad or depressed points", "holds"])
    at_find = table.loc["arousal at the first sighting"]
    assert (at_find["first_mean"], at_find["second_mean"]) == (0.2, 0.1)
    assert bool(at_find["holds"])


def test_compare_averages_over_seeds_and_skips_undefined_runs():
    traces = pd.concat(
        [
            _run(["angry", "sad", "calm"], scenario="paper_s5", seed=0),  # 2/3
            _run(["angry", "calm", "calm"], scenario="paper_s5", seed=1),  # 1/3
            _run(["calm"] * 3, scenario="paper_s4"),
            _run(["alert", "calm", "calm"], scenario="paper_s1", seed=0, arousal=[0, 0.4, 0]),
            _run(["alert", "calm"], scenario="paper_s1", seed=1, visible=[False, True],
                 arousal=[0, -0.5]),
            _run(["alert", "calm"], scenario="paper_s3", visible=[False, True], arousal=[0, 0.0]),
        ]
    )  # fmt: skip
    table = paper.compare(traces).set_index("measure")
    negative = table.loc["share of angry, sad or depressed points"]
    assert negative["first_mean"] == pytest.approx(0.5)
    at_find = table.loc["arousal at the first sighting"]
    assert (at_find["first_mean"], at_find["n_first"]) == (-0.5, 1)  # seed 0 never found it
    assert not bool(at_find["holds"])


def test_compare_without_any_defined_run_does_not_hold():
    traces = _comparison_traces(0.5, 0.25)
    traces.loc[traces["scenario"] == "paper_s1", "visible"] = False
    row = paper.compare(traces).set_index("measure").loc["arousal at the first sighting"]
    assert row["n_first"] == 0 and not bool(row["holds"])


# --- verdicts -----------------------------------------------------------------------------


def test_paper_rows_parse_into_stages():
    assert paper.paper_stages("Calm ⇒ Calmer") == (paper.PaperStage(("calm",), True),)
    assert paper.paper_stages("Alert ⇒ Anger ⇔ Depression") == (
        paper.PaperStage(("alert",)),
        paper.PaperStage(("angry", "depressed")),
    )
    assert [s.text for s in paper.paper_stages(PAPER_SCENARIOS["paper_s3"].paper_narrative)] == [
        "Calm",
        "Angry",
        "Decreasingly alert",
        "Relaxed",
        "Calm",
    ]
    with pytest.raises(ValueError, match="'joy' is not a circumplex label"):
        paper.paper_stages("Alert ⇒ Joy")


ROW = paper.paper_stages("Alert ⇒ Calm")


def test_a_run_telling_the_row_exactly_agrees():
    verdict = paper.judge_run(ROW, _run(["alert", "alert", "calm", "calm"]))
    assert verdict.verdict == "agrees" and verdict.extra == ()


def test_an_extra_stage_makes_it_agree_in_part():
    verdict = paper.judge_run(ROW, _run(["alert", "angry", "calm"]))
    assert (verdict.verdict, verdict.extra) == ("agrees in part", ("Angry",))


def test_a_near_neutral_extra_stage_does_not_count():
    verdict = paper.judge_run(ROW, _run(["alert", "angry", "calm"], radius=[0.8, 0.05, 0.8]))
    assert verdict.verdict == "agrees"


def test_a_stage_seen_only_near_the_origin_agrees_in_part():
    verdict = paper.judge_run(ROW, _run(["alert", "calm"], radius=[0.8, 0.06]))
    assert verdict.verdict == "agrees in part"
    assert verdict.weakest[1] == ("calm", 0.06) and verdict.neutral == (False, True)


def test_a_strong_match_is_preferred_to_an_earlier_neutral_one():
    labels = ["alert"] + ["calm"] * 4 + ["sad"] * 4 + ["calm"] * 4  # stays too long to flicker
    run = _run(labels, radius=[0.8] + [0.05] * 4 + [0.8] * 7 + [0.9])
    verdict = paper.judge_run(ROW, run)
    assert verdict.weakest[1] == ("calm", 0.9)


def test_a_missing_stage_in_the_middle_differs_unless_the_ends_match():
    row = paper.paper_stages("Calm ⇒ Angry ⇒ Relaxed")
    assert paper.judge_run(row, _run(["calm", "alert", "relaxed"])).verdict == "agrees in part"
    assert paper.judge_run(row, _run(["calm", "alert", "happy"])).verdict == "differs"
    assert paper.judge_run(row, _run(["relaxed", "angry", "calm"])).verdict == "differs"


def test_an_alternation_may_have_other_labels_between_its_turns():
    row = paper.paper_stages("Alert ⇒ Anger ⇔ Depression")
    # as in S5: "Sad ⇔ Angry ⇒ Depressed ⇒ Angry"
    run = _run(["alert"] * 3 + ["angry", "sad", "angry", "sad", "depressed", "depressed", "angry"])
    verdict = paper.judge_run(row, run)
    assert verdict.found == (True, True) and verdict.extra == ()
    no_turns = _run(["alert"] * 3 + ["angry", "sad", "angry", "sad", "depressed", "depressed"])
    assert paper.judge_run(row, no_turns).found == (True, False)
    apart = _run(["alert"] * 3 + ["angry", "calm", "calm", "calm", "calm", "depressed", "angry"])
    assert paper.judge_run(row, apart).found == (True, False)  # a long calm stay between


def test_scenario_verdict_thresholds():
    agree = paper.SeedVerdict("agrees", (True,), (("calm", 1.0),), ())
    part = paper.SeedVerdict("agrees in part", (True,), (("calm", 1.0),), ("Angry",))
    differ = paper.SeedVerdict("differs", (False,), (None,), ())
    assert paper.scenario_verdict([agree] * 8 + [part] * 2) == "agrees"
    assert paper.scenario_verdict([agree] * 7 + [part] * 3) == "agrees in part"
    assert paper.scenario_verdict([differ] * 6 + [agree] * 4) == "differs"
    assert paper.scenario_verdict([differ] * 5 + [agree] * 5) == "agrees in part"


def test_verdicts_on_the_reproduction(horizon4):
    traces, _ = horizon4
    judged = paper.verdicts(traces)
    assert judged["paper_s2"][0] == "agrees"
    # S1 passes through anger in most seeds; S5's "depressed" points sit at the origin
    assert judged["paper_s1"][0] == "agrees in part"
    assert all(v.neutral[-1] for v in judged["paper_s5"][1].values())


# --- the representative seed --------------------------------------------------------------


def test_representative_seed_is_the_medoid_of_the_label_sequences():
    traces = pd.concat(
        [
            _run(["alert", "alert", "alert"], seed=0),
            _run(["calm", "calm", "alert"], seed=1),  # distances 2 and 1: the medoid
            _run(["calm", "calm", "calm"], seed=2),
        ]
    )
    assert paper.representative_seed(traces, "x") == 1
    tie = pd.concat([_run(["calm"], seed=3), _run(["alert"], seed=2)])
    assert paper.representative_seed(tie, "x") == 2  # ties: the lowest seed
    with pytest.raises(ValueError, match="no runs"):
        paper.representative_seed(traces, "y")


def test_representative_seed_of_s1_is_a_late_finder(horizon4):
    traces, _ = horizon4
    runs = paper.runs_of(traces, "paper_s1")
    finds = {seed: paper.first_visible_t(run) for seed, run in runs.items()}
    rep = paper.representative_seed(traces, "paper_s1")
    assert finds[rep] >= np.median(list(finds.values())) - 2


# --- the report ---------------------------------------------------------------------------


def test_report_states_verdicts_claims_and_spread(horizon4):
    traces, verdicts = horizon4
    report = paper.report_markdown(traces, verdicts, 4)
    assert re.search(r"\| paper_s2 \|.*\| \*\*agrees\*\* \|", report)
    assert "S1 and S3 are equally positive in valence at the find" in report
    assert "S3's mood swings by nearly 180° at the find" in report
    assert "Phase artefact" in report.split("## paper_s5")[1]
    assert "Phase artefact" not in report.split("## paper_s5")[0]
    assert "All 10 seeds tell the same narrative" in report.split("## paper_s2")[1]
    assert "medoid" in report
    for name, scenario in PAPER_SCENARIOS.items():
        assert f"## {name}" in report and scenario.paper_narrative in report


def test_a_horizon_one_report_has_no_raw_nan(horizon1):
    report = paper.report_markdown(horizon1, paper.evaluate(horizon1), 1)
    assert not re.search(r"\bnan\b", report, flags=re.IGNORECASE)


def test_claims_without_data_say_why():
    traces = _comparison_traces(0.5, 0.25)
    traces["visible"] = False
    results = {r.claim: r for r in paper.claims(traces)}
    valence = results["S1 and S3 are equally positive in valence at the find"]
    assert valence.verdict == "not measurable" and "found the object" in valence.measured
    for result in results.values():
        assert "nan" not in result.measured.lower()


# --- outputs ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    folder = tmp_path_factory.mktemp("paper") / "out"
    folder.mkdir()
    (folder / "report.md").write_text("stale")
    (folder / "traces.parquet").write_text("stale")  # an earlier run's outputs: no --force
    outputs = paper.reproduce(seeds=2, horizon=4, out=folder, progress=False)
    return folder, outputs


def test_reproduce_writes_every_output(reproduced):
    out, outputs = reproduced
    assert {p.name for p in out.iterdir()} == EXPECTED_FILES
    assert [p.name for p in out.parent.iterdir()] == ["out"]  # nothing staged left beside it
    assert set(outputs.values()) == {out / name for name in EXPECTED_FILES}
    traces = read_traces(out / "traces.parquet")
    assert list(traces.columns[: len(CORE_COLUMNS)]) == list(CORE_COLUMNS)
    assert len(traces) == 2 * (30 + 30 + 30 + 40 + 44)
    assert set(traces["run_id"]) == {f"paper_s{k}-seed{s}" for k in range(1, 6) for s in (0, 1)}
    assert "stale" not in (out / "report.md").read_text()
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == PNG_SIGNATURE


def test_provenance_says_what_produced_the_run(reproduced):
    out, _ = reproduced
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["package"] == "social-affect" and provenance["command"] == "paper"
    assert provenance["seeds"] == [0, 1] and provenance["horizon"] == 4
    s3 = provenance["scenarios"]["paper_s3"]
    assert s3["agent"]["prior"] == {"remembered": 6, "precision": 5.0, "absent_state": True}
    assert s3["agent"]["horizon"] == 4 and s3["object_node"] == 5
    assert s3["q_object_absent_index"] == 13 and s3["q_object_states"][13] == "absent"
    assert provenance["scenarios"]["paper_s5"]["q_object_absent_index"] is None
    assert len(provenance["scenarios"]["paper_s5"]["q_object_states"]) == 13
    for library in ("numpy", "pandas", "pyarrow", "matplotlib", "networkx", "pettingzoo"):
        assert provenance["libraries"][library]
    written = datetime.fromisoformat(provenance["written_utc"])
    assert written.utcoffset() == timedelta(0)
    head = subprocess.run(
        ["git", "-C", str(Path(paper.__file__).parent.parent), "rev-parse", "HEAD"],
        capture_output=True,
        text=True,
        check=False,
    )
    if head.returncode == 0:
        assert provenance["git"]["commit"] == head.stdout.strip()


def test_only_provenance_differs_between_two_runs(reproduced, tmp_path, monkeypatch):
    out, _ = reproduced
    again = tmp_path / "again"
    # figures cost most of a run: the second run draws the graph and S3's two (one with the
    # other seed faint behind), enough to catch anything run-dependent in a PNG
    real = paper.write_figures
    monkeypatch.setattr(
        paper,
        "write_figures",
        lambda traces, folder: real(traces[traces["scenario"] == "paper_s3"], folder),
    )
    paper.reproduce(seeds=2, horizon=4, out=again, progress=False)
    names = sorted(p.name for p in again.iterdir())
    assert {"paper_fig2_graph.png", "paper_s3_circumplex.png", "paper_s3_beliefs.png"} <= set(names)
    assert set(names) <= {p.name for p in out.iterdir()}
    for name in names:
        if name != "provenance.json":
            assert (out / name).read_bytes() == (again / name).read_bytes(), name
    for path in (out, again):
        text = "".join(
            (path / n).read_text(errors="replace")
            for n in names
            if n.endswith((".md", ".json")) and n != "provenance.json"
        )
        assert str(path) not in text


@pytest.mark.parametrize(
    ("seeds", "horizon"),
    [(0, 4), (10, 0), (True, 4), (2.5, 4), (paper.MAX_SEEDS + 1, 4), (1, paper.MAX_HORIZON + 1)],
)
def test_bad_inputs_fail_before_any_work(tmp_path, seeds, horizon):
    with pytest.raises(ValueError, match=r"seeds|horizon"):
        paper.reproduce(seeds=seeds, horizon=horizon, out=tmp_path / "never")
    assert not (tmp_path / "never").exists()


def test_out_must_be_a_folder(tmp_path):
    clash = tmp_path / "file"
    clash.write_text("x")
    with pytest.raises(ValueError, match="not a directory"):
        paper.reproduce(seeds=1, out=clash)


def test_a_foreign_folder_is_refused_before_any_run(tmp_path, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("runs started before the output folder was checked")

    monkeypatch.setattr(paper, "run_all", refuse)
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="--force"):
        paper.reproduce(seeds=1, out=tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


# --- figure formats and resolution ---------------------------------------------------------


def _s3_only(real):
    """``write_figures`` on S3's runs only (the graph and S3's two figures): a quick stand-in
    that passes the figure options on."""
    return lambda traces, folder, **options: real(
        traces[traces["scenario"] == "paper_s3"], folder, **options
    )


def test_figures_in_every_format_are_byte_identical_on_a_rerun(reproduced, tmp_path):
    out, _ = reproduced
    traces = read_traces(out / "traces.parquet")
    s3 = traces[traces["scenario"] == "paper_s3"]
    written = {}
    for name in ("a", "b"):
        paths = paper.write_figures(s3, tmp_path / name, formats=("svg", "pdf", "png"), dpi=60)
        written[name] = paths
    stems = ["paper_fig2_graph", "paper_s3_circumplex", "paper_s3_beliefs"]
    assert [p.name for p in written["a"]] == [
        f"{stem}.{fmt}" for stem in stems for fmt in ("svg", "pdf", "png")
    ]
    for first, again in zip(written["a"], written["b"], strict=True):
        assert first.read_bytes() == again.read_bytes(), first.name
    # 60 dpi: 0.6 of the default PNG's pixels a side (the default's own bytes are unchanged:
    # compared with an earlier checkout's run, see the closing notes of issue 17)
    small = mpimg_shape(tmp_path / "a" / "paper_s3_beliefs.png")
    full = mpimg_shape(out / "paper_s3_beliefs.png")
    assert small == (round(full[0] * 0.6), round(full[1] * 0.6))


def mpimg_shape(path: Path) -> tuple[int, int]:
    import matplotlib.image as mpimg

    return mpimg.imread(path).shape[:2]


def test_the_paper_command_writes_the_formats_asked_for(reproduced, tmp_path, monkeypatch, capsys):
    from experiments.cli import main

    out, _ = reproduced
    traces = read_traces(out / "traces.parquet")
    monkeypatch.setattr(paper, "run_all", lambda seeds, horizon, progress=None: traces)
    monkeypatch.setattr(paper, "write_figures", _s3_only(paper.write_figures))
    target = tmp_path / "vector"
    argv = ["paper", "--seeds", "2", "--format", "svg,png", "--dpi", "50", "--out", str(target)]
    assert main(argv) == 0
    names = {p.name for p in target.iterdir()}
    for stem in ("paper_fig2_graph", "paper_s3_circumplex", "paper_s3_beliefs"):
        assert {f"{stem}.svg", f"{stem}.png"} <= names
    assert mpimg_shape(target / "paper_s3_beliefs.png") == tuple(
        round(n * 0.5) for n in mpimg_shape(out / "paper_s3_beliefs.png")
    )
    assert "wrote 9 files" in capsys.readouterr().out  # 3 figures x 2 formats, 3 others
    outputs = paper.reproduce(seeds=2, out=target, formats="png,svg", dpi=50, progress=False)
    assert outputs["paper_fig2_graph"] == target / "paper_fig2_graph.png"
    assert outputs["paper_fig2_graph.svg"] == target / "paper_fig2_graph.svg"


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--format", "png,gif"], "--format: figure formats must be one or more of png, svg, pdf"),
        (["--format", ""], "--format: figure formats must be one or more of png, svg, pdf"),
        (["--dpi", "0"], "--dpi: dpi must be an integer in 20..1200, got 0"),
        (["--dpi", "9000"], "--dpi: dpi must be an integer in 20..1200, got 9000"),
    ],
)
def test_bad_figure_flags_exit_2_with_one_line_before_any_run(
    tmp_path, monkeypatch, capsys, flags, message
):
    from experiments.cli import main

    def refuse(*args, **kwargs):
        raise AssertionError("runs started before the figure flags were checked")

    monkeypatch.setattr(paper, "run_all", refuse)
    assert main(["paper", *flags, "--out", str(tmp_path / "never")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("social-affect paper: error: ") and message in err
    assert err.count("\n") == 1
    assert not (tmp_path / "never").exists()
