"""Collective metrics on synthetic traces whose answers are known analytically.

networkx (assortativity) and plain per-group loops serve as the slow, obvious references.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from social_affect import metrics as M
from social_affect.emotion import LABELS, label_index, polar

K = len(LABELS)


# --------------------------------------------------------------------------------------------
# synthetic trace tables


def table(
    valence: np.ndarray,
    arousal: np.ndarray | None = None,
    *,
    run: str = "exp-c-seed0",
    condition: str | None = "c",
    scenario: str = "exp",
    seed: int = 0,
    node: np.ndarray | None = None,
    label: np.ndarray | None = None,
    found: np.ndarray | None = None,
    seen_agents: list | None = None,
    seen_labels: list | None = None,
    seen_prob: list | None = None,
) -> pd.DataFrame:
    """One run in the trace schema from (agents, T) arrays; angle/radius/label from (V, A)."""
    valence = np.asarray(valence, dtype=float)
    n, steps = valence.shape
    arousal = np.zeros_like(valence) if arousal is None else np.asarray(arousal, dtype=float)
    radius, angle = polar(valence, arousal)
    if label is None:
        label = label_index(angle)
    label = np.asarray(label)
    agent = np.repeat([f"agent_{i}" for i in range(n)], steps)
    empty = [[[] for _ in range(steps)] for _ in range(n)]
    data = {
        "run_id": run,
        "scenario": scenario,
        "seed": seed,
        "agent": agent,
        "t": np.tile(np.arange(steps), n),
        "node": (np.zeros((n, steps), int) if node is None else np.asarray(node)).ravel(),
        "action": 0,
        "visible": False,
        "found": (np.zeros((n, steps), bool) if found is None else np.asarray(found)).ravel(),
        "valence": valence.ravel(),
        "arousal": arousal.ravel(),
        "radius": radius.ravel(),
        "angle_deg": angle.ravel(),
        "label": np.asarray(LABELS, dtype=object)[label.ravel()],
        "seen_agents": _cells(empty if seen_agents is None else seen_agents),
        "seen_labels": _cells(empty if seen_labels is None else seen_labels),
        "seen_label_prob": _cells(empty if seen_prob is None else seen_prob),
    }
    frame = pd.DataFrame(data)
    if condition is not None:
        frame.insert(2, "condition", condition)
    return frame


def _cells(nested: list) -> np.ndarray:
    out = np.empty(sum(len(row) for row in nested), dtype=object)
    out[:] = [list(cell) for row in nested for cell in row]
    return out


def angles_table(angles_deg: np.ndarray, radius: np.ndarray | float = 1.0, **kw) -> pd.DataFrame:
    angles = np.radians(np.asarray(angles_deg, dtype=float))
    r = np.broadcast_to(radius, angles.shape)
    return table(r * np.cos(angles), r * np.sin(angles), **kw)


# --------------------------------------------------------------------------------------------
# synchrony, centroid, spread, label entropy


def test_all_agents_at_one_angle_are_fully_synchronised():
    rng = np.random.default_rng(0)
    angles = np.repeat(rng.uniform(0, 360, size=(1, 12)), 7, axis=0)  # 7 agents, 12 steps
    radius = rng.uniform(0.1, 1.0, size=angles.shape)
    steps = M.synchrony(angles_table(angles, radius))
    assert len(steps) == 12
    np.testing.assert_allclose(steps["synchrony"], 1.0, atol=1e-12)
    np.testing.assert_allclose(steps["synchrony_weighted"], 1.0, atol=1e-12)


@pytest.mark.parametrize("n", [2, 3, 8, 13])
def test_evenly_spread_angles_have_zero_synchrony(n):
    offsets = np.array([0.0, 10.0, 123.4])  # one per step
    angles = offsets[None, :] + 360.0 * np.arange(n)[:, None] / n
    steps = M.synchrony(angles_table(angles, 0.7))
    np.testing.assert_allclose(steps["synchrony"], 0.0, atol=1e-12)
    np.testing.assert_allclose(steps["synchrony_weighted"], 0.0, atol=1e-12)


def test_synchrony_and_centroid_equal_a_per_step_reference():
    rng = np.random.default_rng(1)
    runs = [
        table(rng.uniform(-1, 1, (n, 9)), rng.uniform(-1, 1, (n, 9)), run=f"r{n}", seed=n)
        for n in (2, 5, 11)
    ]
    traces = pd.concat(runs, ignore_index=True).sample(frac=1.0, random_state=3)  # any order
    steps = M.step_metrics(traces)
    for (run_id, t), group in traces.groupby(["run_id", "t"]):
        row = steps[(steps["run_id"] == run_id) & (steps["t"] == t)].iloc[0]
        z = np.exp(1j * np.radians(group["angle_deg"].to_numpy()))
        r = group["radius"].to_numpy()
        v, a = group["valence"].to_numpy(), group["arousal"].to_numpy()
        assert row["agents"] == len(group)
        assert row["synchrony"] == pytest.approx(abs(z.mean()), abs=1e-12)
        assert row["synchrony_weighted"] == pytest.approx(abs((r * z).sum()) / r.sum(), abs=1e-12)
        assert row["centroid_valence"] == pytest.approx(v.mean(), abs=1e-12)
        assert row["centroid_arousal"] == pytest.approx(a.mean(), abs=1e-12)
        assert row["spread"] == pytest.approx(math.sqrt(v.var() + a.var()), abs=1e-12)
        p = group["label"].value_counts(normalize=True).to_numpy()
        assert row["label_entropy"] == pytest.approx(-(p * np.log(p)).sum() / np.log(K), abs=1e-12)
    # steps come ordered by run (first appearance) then t
    assert steps.groupby("run_id", sort=False)["t"].apply(lambda s: s.is_monotonic_increasing).all()


def test_label_entropy_bounds_and_occupancy():
    angles = np.stack([np.full(3, c) for c in np.arange(8) * 45.0])  # one agent per label
    one_each = angles_table(angles)
    np.testing.assert_allclose(M.label_entropy(one_each)["label_entropy"], 1.0)
    same = angles_table(np.full((5, 3), 100.0))
    np.testing.assert_allclose(M.label_entropy(same)["label_entropy"], 0.0)
    occupancy = M.label_occupancy(same)
    assert len(occupancy) == 3 * K
    assert (occupancy.groupby("t")["fraction"].sum() == 1.0).all()
    alert = occupancy[occupancy["label"] == "alert"]
    assert (alert["count"] == 5).all()


def test_weighted_synchrony_falls_back_to_unweighted_at_the_origin():
    traces = angles_table(np.array([[0.0], [90.0]]), radius=0.0)
    steps = M.synchrony(traces)
    assert steps["synchrony_weighted"].iloc[0] == steps["synchrony"].iloc[0]


# --------------------------------------------------------------------------------------------
# bimodality


def _sarle_reference(x: np.ndarray) -> float:
    n = len(x)
    d = x - x.mean()
    m2, m3, m4 = (d**2).mean(), (d**3).mean(), (d**4).mean()
    skew = m3 / m2**1.5 * math.sqrt(n * (n - 1)) / (n - 2)
    kurt = (n - 1) / ((n - 2) * (n - 3)) * ((n + 1) * (m4 / m2**2 - 3) + 6)
    return (skew**2 + 1) / (kurt + 3 * (n - 1) ** 2 / ((n - 2) * (n - 3)))


def test_two_peaks_are_bimodal_and_a_normal_sample_is_not():
    rng = np.random.default_rng(2)
    n, steps = 400, 5
    peaks = np.where(rng.random((n, steps)) < 0.5, -0.6, 0.6) + rng.normal(0, 0.08, (n, steps))
    normal = rng.normal(0.0, 0.3, (n, steps))
    bc_two = M.bimodality(table(peaks))["bimodality"]
    bc_normal = M.bimodality(table(normal))["bimodality"]
    assert (bc_two > 5 / 9).all()
    assert (bc_normal < 5 / 9).all()
    for t in range(steps):
        assert bc_two.iloc[t] == pytest.approx(_sarle_reference(peaks[:, t]), rel=1e-10)
        assert bc_normal.iloc[t] == pytest.approx(_sarle_reference(normal[:, t]), rel=1e-10)


def test_bimodality_is_nan_and_says_so_where_every_valence_is_equal():
    valence = np.array([[0.3, 0.1], [0.3, 0.2], [0.3, 0.4], [0.3, 0.9]])
    out = M.bimodality(table(valence))
    assert np.isnan(out["bimodality"].iloc[0])
    assert out["bimodality"].iloc[1] == pytest.approx(_sarle_reference(valence[:, 1]))
    assert "1 of 2" in out.attrs["undefined"]["bimodality"]


def test_bimodality_needs_four_agents():
    with pytest.raises(ValueError, match="bimodality needs at least 4 agents per run"):
        M.bimodality(table(np.zeros((3, 4))))


# --------------------------------------------------------------------------------------------
# assortativity against networkx


def _agent_graph(nodes, labels, graph) -> nx.Graph:
    agents = nx.Graph()
    for i, lab in enumerate(labels):
        agents.add_node(i, label=int(lab))
    for i in range(len(nodes)):
        for j in range(i + 1, len(nodes)):
            if nodes[i] == nodes[j] or graph.has_edge(nodes[i], nodes[j]):
                agents.add_edge(i, j)
    return agents


@pytest.mark.parametrize("seed", range(12))
def test_assortativity_equals_networkx_on_random_graphs(seed):
    rng = np.random.default_rng(seed)
    num_nodes = int(rng.integers(4, 25))
    graph = nx.gnp_random_graph(num_nodes, float(rng.uniform(0.05, 0.4)), seed=int(seed))
    n, steps = int(rng.integers(2, 30)), 4
    nodes = rng.integers(0, num_nodes, size=(n, steps))
    # few labels, biased towards the node (so r is often far from 0), some noise
    labels = np.where(rng.random((n, steps)) < 0.6, nodes % 3, rng.integers(0, K, (n, steps)))
    edges = np.array(sorted(graph.edges()), dtype=np.int64).reshape(-1, 2)
    out = M.assortativity(table(np.zeros((n, steps)), node=nodes, label=labels), edges=edges)
    for t in range(steps):
        agents = _agent_graph(nodes[:, t], labels[:, t], graph)
        got = out["assortativity"].iloc[t]
        assert out["pairs"].iloc[t] == agents.number_of_edges()
        if agents.number_of_edges() == 0:
            # networkx returns 0 for an empty mixing matrix; r is 0/0 there
            assert np.isnan(got)
            continue
        with np.errstate(invalid="ignore", divide="ignore"):
            expected = nx.attribute_assortativity_coefficient(agents, "label")
        if np.isnan(expected):
            assert np.isnan(got)
        else:
            assert got == pytest.approx(expected, abs=1e-10)


def test_assortativity_of_clustered_and_undefined_steps():
    # a path 0-1-2-3-4-5; agents on nodes 0,1 feel happy, on 4,5 sad: pairs are all alike
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]])
    nodes = np.array([[0, 0], [1, 1], [4, 4], [5, 5]])
    labels = np.array([[0, 0], [0, 0], [4, 0], [4, 0]])  # t=1: one label only
    out = M.assortativity(table(np.zeros((4, 2)), node=nodes, label=labels), edges=edges)
    assert out["assortativity"].iloc[0] == pytest.approx(1.0)
    assert out["pairs"].iloc[0] == 2
    assert np.isnan(out["assortativity"].iloc[1])
    assert "assortativity" in out.attrs["undefined"]


def test_assortativity_needs_the_graph_and_step_metrics_says_why():
    traces = table(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="needs the graph"):
        M.assortativity(traces)
    steps = M.step_metrics(traces)
    assert "assortativity" not in steps
    assert "needs the graph" in steps.attrs["not_applicable"]["assortativity"]
    assert "assortativity" in M.step_metrics(traces, edges=np.array([[0, 1]]))


def test_bad_edges_are_rejected():
    traces = table(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"edges must be an \(E, 2\) integer array"):
        M.assortativity(traces, edges=np.array([0.0, 1.0]))


# --------------------------------------------------------------------------------------------
# lagged cross-correlation


def _pair_table(lag: int, steps: int = 80, seed: int = 0) -> pd.DataFrame:
    """agent_1 copies agent_0's valence and arousal k = lag steps later (k < 0: the reverse)."""
    rng = np.random.default_rng(seed)
    source = rng.uniform(-1, 1, (2, steps + abs(lag)))
    lead, follow = source[:, abs(lag) :], source[:, :steps]
    # follow(t) = lead(t - |lag|)
    v = np.stack([lead[0], follow[0]]) if lag >= 0 else np.stack([follow[0], lead[0]])
    a = np.stack([lead[1], follow[1]]) if lag >= 0 else np.stack([follow[1], lead[1]])
    seen = [[[1] for _ in range(steps)], [[0] for _ in range(steps)]]
    return table(v * 0.7, a * 0.7, seen_agents=seen)


@pytest.mark.parametrize("lag", [0, 1, 3, 7, -2, -10])
def test_a_copied_series_recovers_its_lag(lag):
    best = M.lead_lag(_pair_table(lag))
    assert set(best["variable"]) == {"valence", "arousal"}
    assert (best["lag"] == lag).all()
    np.testing.assert_allclose(best["correlation"], 1.0, atol=1e-12)
    expected = "agent_0" if lag > 0 else ("agent_1" if lag < 0 else "neither")
    assert (best["leader"] == expected).all()


def test_cross_correlation_equals_corrcoef_on_the_overlap():
    rng = np.random.default_rng(5)
    steps = 25
    v = rng.normal(size=(3, steps))
    seen = [
        [[1] if t % 3 == 0 else [] for t in range(steps)],
        [[2] for _ in range(steps)],
        [[] for _ in range(steps)],
    ]
    out = M.cross_correlation(table(v, rng.normal(size=(3, steps)), seen_agents=seen), max_lag=4)
    pairs = out[["agent_a", "agent_b", "sightings"]].drop_duplicates()
    # (1, 2) sighted 25 times comes before (0, 1) sighted 9 times
    assert pairs.values.tolist() == [["agent_1", "agent_2", 25], ["agent_0", "agent_1", 9]]
    for row in out[out["variable"] == "valence"].itertuples():
        a, b, k = int(row.agent_a[-1]), int(row.agent_b[-1]), row.lag
        x, y = (v[a, : steps - k], v[b, k:]) if k >= 0 else (v[a, -k:], v[b, : steps + k])
        assert row.n == len(x)
        assert row.correlation == pytest.approx(np.corrcoef(x, y)[0, 1], abs=1e-12)


def test_cross_correlation_keeps_at_most_max_pairs_per_run():
    steps = 12
    rng = np.random.default_rng(6)
    seen = [[[j for j in range(4) if j != i] for _ in range(steps)] for i in range(4)]
    one = table(rng.normal(size=(4, steps)), seen_agents=seen, run="r0")
    two = table(rng.normal(size=(4, steps)), seen_agents=seen, run="r1", seed=1)
    out = M.cross_correlation(pd.concat([one, two]), max_pairs=2, max_lag=1)
    per_run = out.drop_duplicates(["run_id", "agent_a", "agent_b"]).groupby("run_id").size()
    assert per_run.to_dict() == {"r0": 2, "r1": 2}
    with pytest.raises(ValueError, match="max_lag must be an integer >= 0"):
        M.cross_correlation(one, max_lag=-1)
    with pytest.raises(ValueError, match="seen_agents is empty"):
        M.cross_correlation(table(rng.normal(size=(2, 5))))


def test_seen_agents_must_name_agents_of_the_run():
    seen = [[[5] for _ in range(4)], [[] for _ in range(4)]]
    with pytest.raises(ValueError, match="names agent 5"):
        M.cross_correlation(table(np.zeros((2, 4)), seen_agents=seen))
    # agent numbers far apart take the sorted lookup: agent 2 is inside the range, not in run r1
    seen = [[[2] for _ in range(4)], [[] for _ in range(4)]]
    sparse = table(np.zeros((2, 4)), seen_agents=seen, run="r1", seed=1)
    sparse["agent"] = sparse["agent"].replace({"agent_1": "agent_3000"})
    other = table(np.zeros((2, 4)), run="r0")
    with pytest.raises(ValueError, match="names agent 2, which has no rows in run 'r1'"):
        M.cross_correlation(pd.concat([other, sparse], ignore_index=True))


# --------------------------------------------------------------------------------------------
# contagion


def _contagion_table(strength: float, distinct: int, rng, agents=150, steps=150, **kw):
    """Each row sees ``distinct`` different labels; it copies one of them with probability
    ``strength``, else draws its label uniformly (so excess = strength / distinct)."""
    seen = np.stack([rng.permutation(K)[:distinct] for _ in range(agents * steps)])
    pick = seen[np.arange(len(seen)), rng.integers(0, distinct, len(seen))]
    label = np.where(rng.random(len(seen)) < strength, pick, rng.integers(0, K, len(seen)))
    # a repeated sender with the same label must count once
    nested = [
        [[*seen[i * steps + t], seen[i * steps + t][0]] for t in range(steps)]
        for i in range(agents)
    ]
    return table(
        np.zeros((agents, steps)), label=label.reshape(agents, steps), seen_labels=nested, **kw
    )


def _standard_error(row) -> float:
    p1, p2 = row["p_seen"], row["p_unseen"]
    return math.sqrt(p1 * (1 - p1) / row["seen"] + p2 * (1 - p2) / row["unseen"])


def test_independent_labels_show_no_excess_adoption():
    out = M.contagion(_contagion_table(0.0, 1, np.random.default_rng(7))).iloc[0]
    assert abs(out["excess"]) < 4 * _standard_error(out)


@pytest.mark.parametrize(("strength", "distinct"), [(0.3, 1), (0.8, 1), (0.6, 2)])
def test_a_copying_rule_of_known_strength_is_recovered(strength, distinct):
    out = M.contagion(_contagion_table(strength, distinct, np.random.default_rng(8))).iloc[0]
    assert abs(out["excess"] - strength / distinct) < 4 * _standard_error(out)


def test_contagion_counts_equal_a_row_by_row_reference():
    rng = np.random.default_rng(9)
    agents, steps = 5, 6
    seen = [
        [list(rng.integers(0, K, rng.integers(0, 4))) for _ in range(steps)] for _ in range(agents)
    ]
    label = rng.integers(0, K, (agents, steps))
    out = M.contagion(table(np.zeros((agents, steps)), label=label, seen_labels=seen)).iloc[0]
    a_seen = n_seen = a_unseen = n_unseen = 0
    for i in range(agents):
        for t in range(steps):
            for lab in range(K):
                if lab in seen[i][t]:
                    n_seen += 1
                    a_seen += label[i, t] == lab
                else:
                    n_unseen += 1
                    a_unseen += label[i, t] == lab
    assert (out["seen"], out["adopted_seen"], out["unseen"], out["adopted_unseen"]) == (
        n_seen,
        a_seen,
        n_unseen,
        a_unseen,
    )
    assert out["excess"] == pytest.approx(a_seen / n_seen - a_unseen / n_unseen)


def test_contagion_is_paired_with_the_baseline_at_the_same_seeds():
    rng = np.random.default_rng(10)
    parts = []
    for seed in range(6):
        for condition, strength in (("baseline", 0.0), ("contagion", 0.5)):
            if condition == "baseline" and seed == 5:
                continue  # an unpaired seed
            parts.append(
                _contagion_table(
                    strength,
                    1,
                    rng,
                    agents=40,
                    steps=60,
                    run=f"exp-{condition}-seed{seed}",
                    condition=condition,
                    seed=seed,
                )
            )
    traces = pd.concat(parts, ignore_index=True)
    paired = M.contagion_paired(traces)
    assert sorted(paired["seed"]) == [0, 1, 2, 3, 4]
    assert "1 runs have no 'baseline' run" in paired.attrs["not_applicable"]["unpaired runs"]
    np.testing.assert_allclose(paired["difference"], paired["excess"] - paired["reference_excess"])
    summary = M.contagion_vs_baseline(traces).set_index("measure")
    diff = summary.loc["difference"]
    assert diff["n"] == 5
    assert diff["ci_low"] < 0.5 < diff["ci_high"]
    assert diff["ci_low"] > 0.3  # far from 0: contagion, not a common cause
    with pytest.raises(ValueError, match="needs a condition besides 'contagion'"):
        M.contagion_vs_baseline(traces[traces["condition"] != "baseline"])
    # any condition may be the reference: against "contagion" itself the excess is the other way
    reverse = M.contagion_paired(traces, reference="contagion")
    assert set(reverse["condition"]) == {"baseline"}
    np.testing.assert_allclose(
        np.sort(reverse["difference"].to_numpy()),
        np.sort(-paired["difference"].to_numpy()),
    )


def test_contagion_needs_seen_labels():
    with pytest.raises(ValueError, match="contagion needs seen labels"):
        M.contagion(table(np.zeros((2, 3))))
    with pytest.raises(ValueError, match="seen_labels holds 9"):
        M.contagion(table(np.zeros((2, 1)), seen_labels=[[[9]], [[]]]))


# --------------------------------------------------------------------------------------------
# empathic accuracy


def test_empathic_accuracy_is_the_mean_probability_and_log_score():
    probs = [[[0.5, 0.25], [1.0]], [[0.125], []]]
    tom = table(np.zeros((2, 2)), seen_prob=probs, run="tom", condition="tom")
    no_tom = table(
        np.zeros((2, 2)),
        seen_prob=[[[np.nan], []], [[], [np.nan]]],
        run="base",
        condition="baseline",
    )
    out = M.empathic_accuracy(pd.concat([no_tom, tom]))
    assert out["run_id"].tolist() == ["tom"]
    row = out.iloc[0]
    values = np.array([0.5, 0.25, 1.0, 0.125])
    assert row["labels_scored"] == 4
    assert row["accuracy"] == pytest.approx(values.mean())
    assert row["excess_accuracy"] == pytest.approx(values.mean() - 1 / 8)
    assert row["log_score"] == pytest.approx(np.log(values).mean())
    assert row["chance_log_score"] == pytest.approx(-math.log(8))
    assert "base" in out.attrs["not_applicable"]
    with pytest.raises(ValueError, match="empathic_accuracy needs theory-of-mind"):
        M.empathic_accuracy(no_tom)


# --------------------------------------------------------------------------------------------
# task outcomes and intervals


def test_task_outcomes_per_agent_run_and_condition():
    steps = 10
    parts = []
    finds = {0: (3, None), 1: (5, 2), 2: (None, None)}  # seed -> first find of agents 0, 1
    for seed, firsts in finds.items():
        found = np.zeros((2, steps), bool)
        for i, first in enumerate(firsts):
            if first is not None:
                found[i, first:] = True
        valence = np.full((2, steps), -0.2)
        valence[:, -1] = [0.5, 0.1 * seed]
        parts.append(table(valence, found=found, run=f"r{seed}", seed=seed))
    traces = pd.concat(parts, ignore_index=True)
    agents = M.agent_outcomes(traces)
    np.testing.assert_array_equal(agents["found"], [True, False, True, True, False, False])
    # unfound agents are censored at T = 10, their number of rows
    np.testing.assert_array_equal(agents["time_to_find"], [3, 10, 5, 2, 10, 10])
    np.testing.assert_array_equal(agents["steps"], [10] * 6)
    np.testing.assert_allclose(agents["final_valence"], [0.5, 0.0, 0.5, 0.1, 0.5, 0.2])
    assert "undefined" not in agents.attrs
    runs = M.run_outcomes(traces)
    np.testing.assert_allclose(runs["success_rate"], [0.5, 1.0, 0.0])
    np.testing.assert_array_equal(runs["group_time_to_find"], [3, 2, 10])
    np.testing.assert_array_equal(runs["time_to_find"], [(3 + 10) / 2, (5 + 2) / 2, 10])
    np.testing.assert_array_equal(runs["time_to_find_finders"], [3, 3.5, np.nan])
    assert "time_to_find_finders" in runs.attrs["undefined"]
    assert runs["group_found"].tolist() == [True, True, False]
    assert runs["final_happy"].tolist() == [1.0, 1.0, 1.0]
    # valence -0.2 for 9 of 10 steps (sad), then 0.5 or 0.1*seed >= 0 (happy)
    np.testing.assert_allclose(runs["share_happy"], [0.1, 0.1, 0.1])
    np.testing.assert_allclose(runs["share_sad"], [0.9, 0.9, 0.9])
    summary = M.task_outcomes(traces).set_index("measure")
    assert list(summary.index) == list(M.OUTCOME_MEASURES)
    success = summary.loc["success_rate"]
    values = np.array([0.5, 1.0, 0.0])
    # a fractional share: the t interval on the logit scale, slope 1/(p(1-p)) = 4 at p = 1/2
    half = stats.t.ppf(0.975, 2) * 4 * values.std(ddof=1) / math.sqrt(3)
    assert success["n"] == 3
    assert success["mean"] == pytest.approx(0.5)
    assert success["interval"] == "logit t"
    assert (success["ci_low"], success["ci_high"]) == pytest.approx(
        (1 / (1 + math.exp(half)), 1 / (1 + math.exp(-half)))
    )
    assert summary.loc["group_found", "interval"] == "wilson"  # 0/1 per run: 2 of 3
    assert summary.loc["group_found", "ci_low"] == pytest.approx(
        stats.binomtest(2, 3).proportion_ci(method="wilson").low
    )
    # censored measures count every seed; the finders-only one leaves out the seed nobody found
    assert summary.loc["time_to_find", "n"] == 3
    assert summary.loc["time_to_find", "mean"] == pytest.approx((6.5 + 3.5 + 10) / 3)
    assert summary.loc["group_time_to_find", "mean"] == pytest.approx((3 + 2 + 10) / 3)
    assert summary.loc["time_to_find_finders", "n"] == 2
    assert summary.loc["time_to_find_finders", "mean"] == pytest.approx((3 + 3.5) / 2)


def test_an_agent_that_leaves_on_finding_is_not_censored_and_the_others_are_at_T():
    # terminate-on-find: agent_0 finds at t = 3 and its rows stop there; agent_1 never finds
    # and has all T = 8 rows; agent_2 finds at t = 0 (its only row)
    steps = 8
    found = np.zeros((3, steps), bool)
    found[0, 3:] = True
    found[2, :] = True
    traces = table(np.zeros((3, steps)), found=found)
    keep = ~((traces["agent"] == "agent_0") & (traces["t"] > 3))
    keep &= ~((traces["agent"] == "agent_2") & (traces["t"] > 0))
    traces = traces[keep].reset_index(drop=True)
    agents = M.agent_outcomes(traces)
    np.testing.assert_array_equal(agents["steps"], [4, 8, 1])
    np.testing.assert_array_equal(agents["time_to_find"], [3, 8, 0])
    run = M.run_outcomes(traces).iloc[0]
    assert run["time_to_find"] == pytest.approx((3 + 8 + 0) / 3)
    assert run["group_time_to_find"] == 0
    assert run["time_to_find_finders"] == pytest.approx(1.5)
    assert run["success_rate"] == pytest.approx(2 / 3)
    # shares of (agent, t) rows: 4 + 8 + 1 = 13 rows, all at the origin (label happy)
    assert run["share_happy"] == 1.0


def test_a_group_nobody_found_is_censored_at_T_not_left_out():
    traces = table(np.zeros((2, 5)))
    run = M.run_outcomes(traces).iloc[0]
    assert (run["group_time_to_find"], run["time_to_find"]) == (5, 5)
    assert not run["group_found"] and run["success_rate"] == 0
    assert np.isnan(run["time_to_find_finders"]) and run["finders"] == 0


# --------------------------------------------------------------------------------------------
# the paper traces, conditions, applicability and bad input


@pytest.fixture(scope="module")
def paper_traces(tmp_path_factory):
    from experiments import paper
    from social_affect.traces import read_traces, write_traces

    path = tmp_path_factory.mktemp("paper") / "traces.parquet"
    write_traces(paper.run_all(seeds=2, horizon=4, progress=False), path)
    return read_traces(path)


SINGLE_AGENT_OK = {"centroid", "label_occupancy", "agent_outcomes", "run_outcomes", "task_outcomes"}


def test_the_paper_traces_go_through_every_metric_that_applies(paper_traces):
    assert "condition" not in paper_traces
    for name, metric in M.METRICS.items():
        if name in SINGLE_AGENT_OK:
            out = metric(paper_traces)
            assert len(out) > 0
            assert set(out["condition"]) == set(paper_traces["scenario"])
            for column in out.select_dtypes("number").columns:
                if out[column].isna().any():  # only where documented as undefined
                    assert column in out.attrs.get("undefined", {}), (name, column)
        else:
            with pytest.raises(ValueError, match=r"needs at least \d agents per run"):
                metric(paper_traces)
    steps = M.step_metrics(paper_traces)
    assert len(steps) == paper_traces.groupby(["run_id", "t"]).ngroups
    assert list(steps.columns) == [
        "condition",
        "run_id",
        "t",
        "agents",
        "centroid_valence",
        "centroid_arousal",
    ]
    assert not steps.isna().any().any()
    for column in (
        "synchrony",
        "synchrony_weighted",
        "spread",
        "label_entropy",
        "bimodality",
        "assortativity",
    ):
        assert "needs at least" in steps.attrs["not_applicable"][column]
    # scenario 2 finds the object at t = 2 (the paper's shortest path)
    s2 = M.run_outcomes(paper_traces).query("condition == 'paper_s2'")
    assert (s2["group_time_to_find"] == 2).all()


def test_a_trace_without_condition_takes_its_scenario():
    traces = table(np.zeros((2, 3)), condition=None, scenario="paper_s9")
    assert M.with_condition(traces)["condition"].unique().tolist() == ["paper_s9"]
    assert M.synchrony(traces)["condition"].unique().tolist() == ["paper_s9"]


@pytest.mark.parametrize(
    "name",
    [
        "spread",
        "label_entropy",
        "synchrony",
        "assortativity",
        "cross_correlation",
        "lead_lag",
        "contagion",
        "contagion_paired",
        "contagion_vs_baseline",
        "empathic_accuracy",
    ],
)
def test_pairwise_metrics_need_two_agents(name):
    one = table(np.zeros((1, 4)), seen_labels=[[[1]] * 4], seen_prob=[[[0.5]] * 4])
    with pytest.raises(ValueError, match="needs at least 2 agents per run; 'exp-c-seed0' has 1"):
        M.METRICS[name](one, edges=np.array([[0, 1]]))


def test_bad_input_is_named():
    good = table(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="holds 'joyful'; allowed labels"):
        M.label_entropy(good.assign(label="joyful"))
    with pytest.raises(ValueError, match="more than one row for run"):
        M.centroid(pd.concat([good, good.iloc[:1]]))
    with pytest.raises(ValueError, match="missing \\['valence'\\]"):
        M.centroid(good.drop(columns="valence"))
    with pytest.raises(ValueError, match="'valence' must be finite"):
        M.centroid(good.assign(valence=np.nan))
    with pytest.raises(ValueError, match="agent name 'bob'"):
        M.centroid(good.assign(agent=["bob"] * 3 + ["agent_1"] * 3))
    with pytest.raises(ValueError, match="more than one condition"):
        M.centroid(good.assign(condition=["a", "b"] * 3))
    with pytest.raises(ValueError, match="must hold a list in every row"):
        M.contagion(good.assign(seen_labels=None))


def test_every_registered_metric_documents_its_formula_and_reference():
    for name, metric in M.METRICS.items():
        doc = metric.function.__doc__ or ""
        assert "Reference" in doc or "Returns" in doc, name
        assert metric.formula and metric.description, name
        assert metric.per in {"step", "agent", "run", "pair", "condition"}


def test_every_metric_runs_on_a_multi_agent_table_without_silent_nan():
    rng = np.random.default_rng(11)
    agents, steps = 6, 15
    parts = []
    for seed in range(3):
        for condition in ("baseline", "tom"):
            nodes = rng.integers(0, 5, (agents, steps))
            seen = [
                [
                    [j for j in range(agents) if j != i and nodes[j, t] == nodes[i, t]]
                    for t in range(steps)
                ]
                for i in range(agents)
            ]
            labels = [[list(rng.integers(0, K, len(c))) for c in row] for row in seen]
            probs = [
                [
                    list(
                        rng.uniform(0.01, 1, len(c))
                        if condition == "tom"
                        else np.full(len(c), np.nan)
                    )
                    for c in row
                ]
                for row in seen
            ]
            parts.append(
                table(
                    rng.uniform(-1, 1, (agents, steps)),
                    rng.uniform(-1, 1, (agents, steps)),
                    node=nodes,
                    found=rng.random((agents, steps)) < 0.3,
                    run=f"exp-{condition}-seed{seed}",
                    condition=condition,
                    seed=seed,
                    seen_agents=seen,
                    seen_labels=labels,
                    seen_prob=probs,
                )
            )
    traces = pd.concat(parts, ignore_index=True)
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
    for name, metric in M.METRICS.items():
        out = metric(traces, edges=edges)
        assert len(out) > 0, name
        for column in out.select_dtypes("number").columns:
            if out[column].isna().any():  # allowed only where documented as undefined
                assert column in out.attrs.get("undefined", {}), (name, column)
    steps_table = M.step_metrics(traces, edges=edges)
    assert steps_table.attrs["not_applicable"] == {}
    for column in (
        "synchrony",
        "synchrony_weighted",
        "centroid_valence",
        "centroid_arousal",
        "spread",
        "label_entropy",
        "bimodality",
        "assortativity",
    ):
        assert column in steps_table


def test_arrow_list_columns_give_the_same_answers():
    pa = pytest.importorskip("pyarrow")
    rng = np.random.default_rng(12)
    traces = _contagion_table(0.4, 1, rng, agents=20, steps=30)
    arrow = traces.assign(
        seen_labels=pd.Series(
            [list(map(int, c)) for c in traces["seen_labels"]],
            dtype=pd.ArrowDtype(pa.list_(pa.int64())),
        )
    )
    pd.testing.assert_frame_equal(M.contagion(arrow), M.contagion(traces))


def test_probabilities_outside_the_unit_interval_are_rejected():
    bad = table(np.zeros((2, 1)), seen_prob=[[[1.5]], [[0.2]]])
    with pytest.raises(ValueError, match=r"seen_label_prob must lie in \[0, 1\]"):
        M.empathic_accuracy(bad)


def test_summarise_keeps_intervals_inside_the_range_by_a_transform():
    runs = pd.DataFrame(
        {
            "condition": "a",
            "success_rate": [1.0, 1.0, 1.0, 0.75],
            "spread": [1.0, 1.0, 1.0, 0.75],  # same numbers, range [0, inf): log scale
            "time_to_find": [0.0, 0.0, 0.0, 0.5],  # a time is never negative
            "centroid_valence": [1.0, 1.0, 1.0, 0.75],  # unbounded: plain t
        }
    )
    measures = ["success_rate", "spread", "time_to_find", "centroid_valence"]
    table = M.summarise(runs, measures).set_index("measure")
    q = stats.t.ppf(0.975, 3)
    sd, mean = np.std(runs["success_rate"], ddof=1), runs["success_rate"].mean()
    t_half = q * sd / 2
    assert mean + t_half > 1.0  # the plain t interval does pass 1
    assert table.loc["centroid_valence", "ci_high"] == pytest.approx(mean + t_half)
    assert table.loc["centroid_valence", "interval"] == "t"
    logit_half = t_half / (mean * (1 - mean))
    logit = math.log(mean / (1 - mean))
    assert table.loc["success_rate", "ci_high"] == pytest.approx(
        1 / (1 + math.exp(-logit - logit_half))
    )
    assert table.loc["success_rate", "ci_high"] < 1.0
    assert table.loc["spread", "ci_high"] == pytest.approx(mean * math.exp(t_half / mean))
    assert table.loc["spread", "interval"] == "log t"
    low = table.loc["time_to_find", "ci_low"]
    assert 0.0 < low == pytest.approx(0.125 * math.exp(-q * 0.25 / 2 / 0.125))


# --------------------------------------------------------------------------------------------
# the adversary's cases: each test below fails with one small bug planted in the metrics


def test_negative_steps_and_nodes_are_refused():
    good = table(np.zeros((2, 3)), node=np.ones((2, 3), int))
    with pytest.raises(ValueError, match="'t' must hold non-negative integers"):
        M.centroid(good.assign(t=good["t"] - 1))
    with pytest.raises(ValueError, match="'node' must hold non-negative integers"):
        M.assortativity(good.assign(node=-good["node"]), edges=np.array([[0, 1]]))


def test_a_seen_agent_one_past_the_largest_number_is_refused():
    # two runs of agents 0 and 1: agent 2 (the number span) must not alias run r1's agent 0
    seen = [[[2] for _ in range(4)], [[0] for _ in range(4)]]
    first = table(np.zeros((2, 4)), seen_agents=seen, run="r0")
    second = table(np.zeros((2, 4)), run="r1", seed=1)
    with pytest.raises(ValueError, match="names agent 2, which has no rows in run 'r0'"):
        M.cross_correlation(pd.concat([first, second], ignore_index=True))


def _assortativity_case():
    rng = np.random.default_rng(21)
    nodes = rng.integers(0, 5, (7, 6))
    labels = rng.integers(0, 3, (7, 6))
    return table(np.zeros((7, 6)), node=nodes, label=labels)


def test_assortativity_counts_a_duplicate_edge_once_and_ignores_self_loops():
    traces = _assortativity_case()
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
    plain = M.assortativity(traces, edges=edges)
    graph = nx.Graph(edges.tolist())
    reference = M.assortativity(traces, edges=np.array(graph.edges))
    pd.testing.assert_frame_equal(plain, reference)
    twice = np.concatenate([edges, edges[:2], edges[2:3, ::-1]])  # repeated, one reversed
    pd.testing.assert_frame_equal(M.assortativity(traces, edges=twice), plain)
    loops = np.concatenate([edges, [[0, 0], [3, 3]]])  # agents on a node pair up once only
    pd.testing.assert_frame_equal(M.assortativity(traces, edges=loops), plain)


def test_negative_edges_are_refused():
    with pytest.raises(ValueError, match="edges must hold non-negative node indices"):
        M.assortativity(_assortativity_case(), edges=np.array([[0, 1], [-1, 2]]))


def test_a_lagged_correlation_needs_the_documented_minimum_overlap():
    # 4 steps: lag ±2 overlaps on 2 steps, where any two distinct points correlate ±1 exactly
    rng = np.random.default_rng(3)
    seen = [[[1] for _ in range(4)], [[0] for _ in range(4)]]
    traces = table(rng.normal(size=(2, 4)), rng.normal(size=(2, 4)), seen_agents=seen)
    out = M.cross_correlation(traces, max_lag=3)
    assert M.MIN_OVERLAP == 3
    short = out[out["n"] < M.MIN_OVERLAP]
    assert set(short["lag"].abs()) == {2, 3}
    assert short["correlation"].isna().all()
    assert out.loc[out["n"] >= M.MIN_OVERLAP, "correlation"].notna().all()
    assert "fewer than 3 overlapping steps" in out.attrs["undefined"]["correlation"]


def test_an_agent_listed_as_seeing_itself_is_no_pair():
    rng = np.random.default_rng(4)
    seen = [[[0, 1] for _ in range(6)], [[1] for _ in range(6)], [[2] for _ in range(6)]]
    out = M.cross_correlation(table(rng.normal(size=(3, 6)), seen_agents=seen), max_lag=1)
    pairs = out[["agent_a", "agent_b", "sightings"]].drop_duplicates().values.tolist()
    assert pairs == [["agent_0", "agent_1", 6]]
    with pytest.raises(ValueError, match="needs agents that saw each other"):
        M.cross_correlation(table(rng.normal(size=(2, 6)), seen_agents=[[[0]] * 6, [[1]] * 6]))


def test_lead_lag_ties_take_the_smallest_lag_then_the_negative_one():
    steps = 12
    alternating = np.where(np.arange(steps) % 2 == 0, 0.5, -0.5)
    seen = [[[1] for _ in range(steps)], [[0] for _ in range(steps)]]
    # the same alternating series: ρ = 1 at lags 0, ±2, ±4: the smallest |k| is 0
    same = table(np.stack([alternating, alternating]), seen_agents=seen)
    # opposite: ρ = 1 at lags ±1, ±3: the negative one of the smallest |k|
    opposite = table(np.stack([alternating, -alternating]), seen_agents=seen)
    for traces, lag in ((same, 0), (opposite, -1)):
        table_ = M.cross_correlation(traces, max_lag=4, variables=("valence",))
        best = table_["correlation"].max()
        ties = table_.loc[table_["correlation"] == best, "lag"].tolist()
        assert len(ties) >= 2, ties  # the case really is a tie
        out = M.lead_lag(traces, max_lag=4, variables=("valence",))
        assert out["lag"].tolist() == [lag]


def test_a_constant_series_left_with_rounding_residue_has_no_correlation():
    # seven values of 0.7: the mean is not 0.7 in binary, so x - mean is ~1e-16, not 0
    rng = np.random.default_rng(8)
    seen = [[[1] for _ in range(7)], [[0] for _ in range(7)]]
    v = np.stack([np.full(7, 0.7), rng.normal(size=7)])
    assert np.any(v[0] - v[0].mean() != 0)
    out = M.cross_correlation(table(v, seen_agents=seen), max_lag=0, variables=("valence",))
    assert out["correlation"].isna().all()


def test_a_correlation_never_passes_one_by_rounding():
    # y = c x correlates exactly 1, but the sums round to 1.0000000000000002 for this x
    x = [-0.4604265724722594, -0.9180529521276106, -0.9669447289429418, 0.6265404784005448,
         0.8255111545554434, 0.21327155153435973, 0.4589931219679968, 0.08724998293084574,
         0.8701448475755365, 0.6317071082430643]  # fmt: skip
    x = np.array(x)
    seen = [[[1] for _ in range(10)], [[0] for _ in range(10)]]
    traces = table(np.stack([x, 0.10794165049342948 * x]), seen_agents=seen)
    out = M.cross_correlation(traces, max_lag=0, variables=("valence",))
    assert out["correlation"].iloc[0] == 1.0


def test_a_negative_radius_is_refused_by_synchrony():
    traces = angles_table(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="'radius' must be non-negative"):
        M.synchrony(traces.assign(radius=-1.0))


def test_bimodality_of_equal_values_with_rounding_residue_is_nan():
    # seven agents at valence 0.7: m2 is ~1e-32 from rounding alone, and BC would be noise
    v = np.full((7, 2), 0.7)
    v[:, 1] = np.linspace(-1, 1, 7)
    out = M.bimodality(table(v))
    assert np.isnan(out["bimodality"].iloc[0])
    assert np.isfinite(out["bimodality"].iloc[1])


def test_a_seen_label_index_of_K_is_refused():
    seen = [[[1], [1]], [[0], [0]]]
    labels = [[[K], [0]], [[0], [0]]]
    with pytest.raises(ValueError, match=r"seen_labels holds 8; label indices are 0\.\.7"):
        M.contagion(table(np.zeros((2, 2)), seen_agents=seen, seen_labels=labels))


def test_contagion_paired_refuses_two_baseline_runs_for_one_seed():
    rng = np.random.default_rng(9)
    parts = [
        _contagion_table(0.0, 1, rng, agents=4, steps=10, run=run, condition=cond, seed=0)
        for run, cond in (("b1", "baseline"), ("b2", "baseline"), ("c1", "contagion"))
    ]
    with pytest.raises(ValueError, match="more than one 'baseline' run"):
        M.contagion_paired(pd.concat(parts, ignore_index=True))


def test_found_must_be_boolean():
    good = table(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="'found' must be boolean"):
        M.agent_outcomes(good.assign(found=good["found"].astype(int)))


def test_summarise_does_not_clip_felt_values_past_one():
    # felt arousal keeps the own radius under contagion: a mean of 2 is a real value
    runs = pd.DataFrame({"condition": "c", "final_arousal": [1.8, 2.0, 2.2, 2.4]})
    out = M.summarise(runs, ["final_arousal"])
    assert out["mean"].iloc[0] == pytest.approx(2.1)
    assert out["ci_low"].iloc[0] < 2.1 < out["ci_high"].iloc[0]
    assert out["ci_high"].iloc[0] > 2.4


def test_the_label_metrics_count_the_rows_at_the_origin():
    # agent 1 at the origin at t = 1 (contagion towards the opposite label, λ = 0.5)
    v = np.array([[0.5, 0.5], [0.3, 0.0]])
    a = np.array([[0.2, 0.2], [0.3, -0.0]])
    traces = table(v, a, node=np.zeros((2, 2), int))
    assert traces["label"].tolist() == ["happy", "happy", "excited", "happy"]
    for out in (
        M.label_occupancy(traces),
        M.label_entropy(traces),
        M.synchrony(traces),
        M.step_metrics(traces),
        M.run_outcomes(traces),
        M.agent_outcomes(traces),
        M.assortativity(traces, edges=np.array([[0, 1]])),
    ):
        assert out.attrs["origin"].startswith("1 of 4 rows at the origin"), out.attrs
    assert "origin" not in M.label_entropy(table(v + 1.0, a)).attrs


def test_interval_inputs_outside_their_ranges_are_refused():
    runs = pd.DataFrame({"condition": "c", "success_rate": [0.2, 0.4, 0.6]})
    for level in (0.0, 1.0, 1.5):
        with pytest.raises(ValueError, match="level must lie in \\(0, 1\\)"):
            M.summarise(runs, ["success_rate"], level=level)
        with pytest.raises(ValueError, match="level must lie in \\(0, 1\\)"):
            M.mean_interval(0.5, 0.1, 5, level=level)
    with pytest.raises(ValueError, match=r"success_rate = 1.5 lies outside its range \(0.0, 1.0\)"):
        M.summarise(pd.DataFrame({"success_rate": [0.2, 1.5]}), ["success_rate"])
    with pytest.raises(ValueError, match="method must be one of"):
        M.summarise(runs, ["success_rate"], method="studentised")


def test_a_metric_reporter_names_its_row_unit():
    with pytest.raises(ValueError, match=r"Metric\.per must be step/agent/run/pair/condition"):
        M.Metric(M.centroid, "d", "f", "r", per="steps")
