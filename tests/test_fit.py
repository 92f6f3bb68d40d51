"""The likelihood of a recorded search, its maximum and intervals, and the fit command."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import optimize

from experiments import UsageError
from experiments.cli import main
from experiments.fit.data import recordings
from social_affect.agent import agent_step, next_prior
from social_affect.emotion import LABELS
from social_affect.fit import (
    UNKNOWN,
    FitProblem,
    Likelihood,
    SocialLikelihood,
    Trajectory,
    check_trajectory,
    fit_trajectory,
    hessian,
    parse_params,
    profile_social,
    simulate_searches,
    simulate_social,
)
from social_affect.fit.likelihood import best_label_noise, label_log_likelihood
from social_affect.scenarios import search_model
from social_affect.worlds import paper_world

WORLD = paper_world()
VALUES = {"gamma": 4.0, "alpha": 3.0, "prior_precision": 3.0, "detection": 0.9}


def _reference_run(problem: FitProblem, values: dict, steps: int, object_node, seed: int):
    """A run driven by agent_step itself: per step the probability it gave the chosen move."""
    spec = problem.spec(values)
    model = search_model(WORLD, spec)
    rng = np.random.default_rng(seed)
    targets = np.argmax(model.B[0], axis=0)
    node, prior = 0, model.D
    nodes, visible, actions, labels, probs = [], [], [], [], []
    for _ in range(steps):
        seen = node == object_node
        step = agent_step(model, spec, prior, (node, 0 if seen else 1), rng)
        weights = step.marginal**spec.alpha
        nodes.append(node)
        visible.append(seen)
        actions.append(step.action)
        labels.append(LABELS.index(step.readout.label))
        probs.append(weights / weights.sum())
        prior = next_prior(model, step.qs, step.action)
        node = int(targets[node, step.action])
    trajectory = Trajectory(
        np.array(nodes),
        np.array(visible),
        np.array(actions),
        np.array(labels),
        np.arange(steps),
        -1 if object_node is None else object_node,
    )
    return trajectory, np.array(probs)


@pytest.mark.parametrize("object_node", [5, None])
def test_likelihood_is_the_product_of_agent_steps_action_probabilities(object_node):
    problem = FitProblem(WORLD, remembered=6)
    trajectory, probs = _reference_run(problem, VALUES, 25, object_node, seed=3)
    check_trajectory(trajectory, WORLD)
    likelihood = Likelihood(problem, trajectory)
    expected = np.log(probs[np.arange(25), trajectory.actions])
    np.testing.assert_allclose(likelihood.choice_log_probs(VALUES), expected, atol=1e-10)
    assert likelihood(VALUES) == pytest.approx(expected.sum(), abs=1e-9)
    # from the nodes alone: every control leading to the next node counts, the last row none
    moves = Trajectory(
        trajectory.nodes,
        trajectory.visible,
        np.full(25, UNKNOWN),
        trajectory.labels,
        trajectory.rows,
    )
    targets = np.argmax(search_model(WORLD, problem.spec(VALUES)).B[0], axis=0)
    by_move = [
        probs[t][targets[trajectory.nodes[t]] == trajectory.nodes[t + 1]].sum() for t in range(24)
    ]
    np.testing.assert_allclose(
        Likelihood(problem, moves).choice_log_probs(VALUES), np.log(by_move), atol=1e-10
    )


def test_the_readout_labels_are_agent_steps_labels():
    problem = FitProblem(WORLD, remembered=6)
    trajectory, _ = _reference_run(problem, VALUES, 30, 5, seed=1)
    predicted = Likelihood(problem, trajectory, labels=True).predicted_labels(VALUES)
    np.testing.assert_array_equal(predicted, trajectory.labels)
    assert len(set(trajectory.labels)) > 1  # a run whose labels change, so the check bites


def test_true_values_lie_in_the_fitted_intervals_of_long_runs():
    problem = FitProblem(WORLD)
    true = {"gamma": 4.0, "alpha": 4.0}
    rng = np.random.default_rng(11)
    runs = simulate_searches(WORLD, [problem.spec(problem.values(true))] * 40, 100, rng)
    covered = dict.fromkeys(true, 0)
    for trajectory in runs:
        fit = fit_trajectory(Likelihood(problem, trajectory), list(true), rng, starts=1)
        for name, value in true.items():
            low, high = fit.intervals[name]
            covered[name] += low <= value <= high
            assert low < fit.estimates[name] < high
    assert min(covered.values()) >= 36, covered


def test_the_label_noise_maximum_is_the_closed_form():
    for matches, count in [(30, 30), (20, 30), (3, 30), (0, 10)]:
        numeric = optimize.minimize_scalar(
            lambda e, m=matches, c=count: -label_log_likelihood(m, c, e),
            bounds=(1e-9, 1.0),
            method="bounded",
            options={"xatol": 1e-10},
        ).x
        assert best_label_noise(matches, count) == pytest.approx(numeric, abs=1e-6)


def test_labels_fit_recovers_a_known_label_noise():
    problem = FitProblem(WORLD)
    rng = np.random.default_rng(5)
    [trajectory] = simulate_searches(WORLD, [problem.spec(problem.values({}))], 100, rng)
    flipped = trajectory.labels.copy()
    flip = np.arange(0, 100, 4)  # a quarter of the labels replaced by another label
    flipped[flip] = (flipped[flip] + 3) % len(LABELS)
    noisy = Trajectory(
        trajectory.nodes, trajectory.visible, trajectory.actions, flipped, trajectory.rows
    )
    fit = fit_trajectory(Likelihood(problem, noisy, labels=True), ["gamma"], rng, starts=1)
    assert fit.estimates["label_noise"] == pytest.approx(8 * 25 / (7 * 100))
    low, high = fit.intervals["label_noise"]
    assert low < 8 * 25 / (7 * 100) < high and fit.num_labels == 100


def test_hessian_of_a_known_quadratic():
    a = np.array([[3.0, 1.0], [1.0, 2.0]])
    h = hessian(lambda z: 0.5 * z @ a @ z + z[0] ** 3, np.array([0.5, -1.0]))
    np.testing.assert_allclose(h, a + np.array([[3.0, 0.0], [0.0, 0.0]]), atol=1e-6)


def _table(trajectories, object_node=None) -> pd.DataFrame:
    rows = []
    for i, tr in enumerate(trajectories):
        for t in range(tr.num_steps):
            rows.append(
                {
                    "run_id": f"run{i}",
                    "agent": "agent_0",
                    "t": t,
                    "node": int(tr.nodes[t]),
                    "action": int(tr.actions[t]),
                    "visible": bool(tr.visible[t]),
                    "label": LABELS[tr.labels[t]],
                }
            )
    frame = pd.DataFrame(rows)
    if object_node is not None:
        frame["object_node"] = object_node
    return frame


def test_an_impossible_move_and_a_contradicting_outcome_are_refused_naming_the_row():
    problem = FitProblem(WORLD)
    runs = simulate_searches(
        WORLD, [problem.spec(problem.values({}))], 10, np.random.default_rng(0)
    )
    table = _table(runs, object_node=-1)
    jump = table.copy()
    jump.loc[4, "node"] = 12  # node 12 is no neighbour of where the agent was
    with pytest.raises(UsageError, match=r"row 5: impossible move from node \d+ to node 12"):
        recordings(jump.drop(columns="action"), WORLD, None)
    seen = table.copy()
    seen.loc[6, "visible"] = True
    with pytest.raises(UsageError, match=r"row 7: the object is recorded visible .* absent"):
        recordings(seen, WORLD, None)
    wrong_action = table.copy()
    wrong_action.loc[2, "action"] = (int(table.loc[3, "node"]) + 5) % 13
    with pytest.raises(UsageError, match="row 3: action"):
        recordings(wrong_action, WORLD, None)


def test_parse_params_errors_name_what_is_allowed():
    assert parse_params("alpha,gamma") == ("gamma", "alpha")
    with pytest.raises(ValueError, match="unknown parameter 'beta'; allowed: gamma, alpha"):
        parse_params("gamma,beta")
    with pytest.raises(ValueError, match="at least one"):
        parse_params(" , ")


def test_fit_command_writes_one_row_per_agent_the_same_from_csv_and_parquet(tmp_path):
    problem = FitProblem(WORLD, remembered=6)
    truth = problem.values({"gamma": 3.0, "alpha": 3.0, "prior_precision": 4.0})
    runs = simulate_searches(WORLD, [problem.spec(truth)] * 2, 20, np.random.default_rng(2))
    table = _table(runs)
    table.to_csv(tmp_path / "rec.csv", index=False)
    table.astype({"run_id": "category"}).to_parquet(tmp_path / "rec.parquet")
    outputs = {}
    for name in ("rec.csv", "rec.parquet"):
        out = tmp_path / f"fit_{name}"
        code = main(
            [
                "fit",
                str(tmp_path / name),
                "--params",
                "gamma,alpha,prior_precision",
                "--remembered",
                "6",
                "--starts",
                "1",
                "--out",
                str(out),
            ]
        )
        assert code == 0
        outputs[name] = (out / "fit.csv").read_text()
        assert "Model comparison" in (out / "report.md").read_text()
    assert outputs["rec.csv"] == outputs["rec.parquet"]
    fit = pd.read_csv(tmp_path / "fit_rec.csv" / "fit.csv")
    assert list(fit["run_id"]) == ["run0", "run1"] and (fit["choices"] == 20).all()
    assert {"aic_random", "aic_ignores_memory", "preferred"} <= set(fit.columns)
    assert (fit["aic"] < fit["aic_random"]).all()


def test_fit_command_refuses_bad_flags_in_one_line(tmp_path, capsys):
    assert main(["fit", str(tmp_path / "none.csv"), "--params", "gamma,beta"]) == 2
    assert "unknown parameter 'beta'" in capsys.readouterr().err
    assert main(["fit", str(tmp_path / "none.csv")]) == 2
    assert "no such traces file" in capsys.readouterr().err


def test_profile_and_hessian_intervals_agree_where_the_likelihood_is_regular():
    problem = FitProblem(WORLD)
    rng = np.random.default_rng(4)
    truth = problem.values({"gamma": 3.0, "alpha": 3.0})
    [trajectory] = simulate_searches(WORLD, [problem.spec(truth)], 100, rng)
    likelihood = Likelihood(problem, trajectory)
    wald = fit_trajectory(likelihood, ["gamma"], rng, starts=1)
    profile = fit_trajectory(likelihood, ["gamma"], rng, starts=1, intervals="profile")
    assert wald.methods["gamma"] == "hessian" and profile.methods["gamma"] == "profile"
    assert profile.estimates["gamma"] == pytest.approx(wald.estimates["gamma"], rel=1e-4)
    # both are second-order pictures of one log-likelihood: on the log scale their ends agree
    np.testing.assert_allclose(
        np.log(profile.intervals["gamma"]), np.log(wald.intervals["gamma"]), atol=0.1
    )
    # and the profile's ends are where ln L has dropped by chi2(0.95, 1) / 2 = 1.92
    for end in profile.intervals["gamma"]:
        drop = profile.log_likelihood - likelihood({"gamma": end})
        assert drop == pytest.approx(1.9207, abs=0.02)


def test_social_likelihood_is_the_product_of_population_step_action_probabilities():
    # three like-me readers seeing each other's labels; the replay must reproduce each step
    problem = FitProblem(WORLD, tom=True)
    truth = problem.values({"gamma": 4.0, "alpha": 3.0, "tom_noise": 0.2, "contagion": 0.3})
    runs, seen, steps = simulate_social(
        WORLD, [problem.spec(truth)] * 3, 12, np.random.default_rng(1), object_node=9
    )
    assert sum(s.size for s in seen) > 0
    found = {}
    for i in (0, 2):
        likelihood = SocialLikelihood(problem, runs[i], labels=True, seen=seen[i])
        weights = np.array([s.marginal[i] for s in steps]) ** truth["alpha"]
        probs = weights / weights.sum(axis=1, keepdims=True)
        expected = np.log(probs[np.arange(12), runs[i].actions])
        np.testing.assert_allclose(likelihood.choice_log_probs(truth), expected, atol=1e-10)
        # the felt labels (after contagion) are the recorded ones, and ε is then 0
        np.testing.assert_array_equal(likelihood.predicted_labels(truth), runs[i].labels)
        assert likelihood.label_matches(truth) == (12, 12)
        found[i] = expected
    # ignoring the seen labels gives other beliefs, hence other choice probabilities
    alone = Likelihood(FitProblem(WORLD), runs[0])
    assert np.abs(alone.choice_log_probs(truth) - found[0]).max() > 1e-3


def test_social_parameters_need_what_they_act_on():
    problem = FitProblem(WORLD, tom=True)
    runs, seen, _ = simulate_social(
        WORLD, [problem.spec(problem.values({}))] * 2, 4, np.random.default_rng(0)
    )
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="social recording"):
        fit_trajectory(Likelihood(problem, runs[0]), ("tom_noise",), rng)
    with pytest.raises(ValueError, match="with the labels"):
        fit_trajectory(SocialLikelihood(problem, runs[0], seen=seen[0]), ("contagion",), rng)
    plain = FitProblem(WORLD)
    with pytest.raises(ValueError, match="reads others"):
        fit_trajectory(SocialLikelihood(plain, runs[0], seen=seen[0]), ("tom_noise",), rng)


@pytest.mark.parametrize("tom_model", ["like_me", "tracked"])
def test_fitted_tom_noise_recovers_the_simulated_value(tom_model):
    problem = FitProblem(WORLD, tom=True, tom_model=tom_model)
    truth = problem.values({"gamma": 4.0, "alpha": 4.0, "tom_noise": 0.3})
    runs, seen, _ = simulate_social(
        WORLD, [problem.spec(truth)] * 4, 30, np.random.default_rng(2), object_node=None
    )
    grid = np.geomspace(1e-3, 1.0, 16)
    widths = {}
    for labels in (False, True):
        likelihood = SocialLikelihood(problem, runs[0], labels=labels, seen=seen[0])
        fit = profile_social(likelihood, "tom_noise", truth, grid=grid)
        low, high = fit.interval
        assert low <= truth["tom_noise"] <= high, (labels, fit.interval)
        # the data exclude "ignores the labels" (ε = 1: every label equally likely) ...
        assert fit.log_likelihoods[-1] < fit.log_likelihood - 1.92, (labels, fit.interval)
        if tom_model == "like_me":  # ... which is the model without theory of mind, exactly
            ignores = Likelihood(FitProblem(WORLD), runs[0], labels=labels)
            assert fit.log_likelihoods[-1] == pytest.approx(ignores(truth), abs=1e-9)
        # (the tracked reader still reads the senders' moves at ε = 1: a finder stays)
        widths[labels] = high - low
    assert widths[True] < widths[False]  # the labels narrow it (the arousal reads the beliefs)


def test_fitted_contagion_recovers_the_simulated_value_from_the_labels():
    problem = FitProblem(WORLD, tom=True)
    truth = problem.values({"gamma": 4.0, "alpha": 4.0, "tom_noise": 0.2, "contagion": 0.3})
    runs, seen, _ = simulate_social(WORLD, [problem.spec(truth)] * 4, 30, np.random.default_rng(3))
    likelihood = SocialLikelihood(problem, runs[0], labels=True, seen=seen[0])
    fit = profile_social(likelihood, "contagion", truth, grid=np.linspace(0.0, 1.0, 11))
    assert fit.interval[0] <= truth["contagion"] <= fit.interval[1], fit.interval
    assert fit.interval[0] > 0.0  # no contagion is excluded
    # contagion leaves the beliefs and so the choices alone (a fresh replay without it)
    unpulled = SocialLikelihood(problem, runs[0], seen=seen[0])
    np.testing.assert_array_equal(
        likelihood.choice_log_probs(truth),
        unpulled.choice_log_probs({**truth, "contagion": 0.0}),
    )


SOCIAL_RUN = """name = "social_fit"
[world]
graph = "paper"
steps = 12
object = "absent"
observe_others = "everyone"
[agents]
count = 2
gamma = 4.0
alpha = 4.0
tom = true
tom_noise = 0.3
contagion = 0.9
[[agents.each]]
index = 1
prior = { remembered = 6, precision = 5.0 }
"""


@pytest.fixture(scope="module")
def social_run(tmp_path_factory):
    """A simulated social run written by the ``run`` command (traces and provenance)."""
    folder = tmp_path_factory.mktemp("social")
    (folder / "social.toml").write_text(SOCIAL_RUN)
    assert (
        main(["run", str(folder / "social.toml"), "--seeds", "1", "--out", str(folder / "run")])
        == 0
    )
    return folder / "run"


def test_the_seen_columns_replay_what_each_agent_saw(social_run):
    from dataclasses import replace

    from social_affect.fit import SeenRecord

    FIELDS = ("sender", "label", "node")
    from experiments.fit.data import problem_for, read_recordings, world_of
    from experiments.fit.run import _likelihood

    table, provenance, _ = read_recordings(str(social_run))
    world = world_of(provenance)
    recorded = recordings(table, world, provenance)
    assert [r.agent for r in recorded] == ["agent_0", "agent_1"]
    for rec in recorded:
        assert rec.seen.size == 11  # one label from the other agent at each t >= 1
        problem = problem_for(rec, world, provenance, {})
        assert problem.tom and problem.values({})["contagion"] == 0.9  # from the provenance
        assert problem.remembered == (6 if rec.agent == "agent_1" else None)  # its override
        likelihood = _likelihood(problem, rec, labels=True)
        assert isinstance(likelihood, SocialLikelihood)
        # replaying what it saw gives back every recorded felt label (contagion included) ...
        assert likelihood.label_matches({}) == (12, 12)
        # ... which reading nobody does not, nor the same labels seen one step later
        nobody = replace(problem, tom=False, fixed={**problem.fixed, "contagion": 0.0})
        alone = Likelihood(nobody, rec.trajectory, labels=True)
        assert alone.label_matches({})[0] < 12
        late = SeenRecord(rec.seen.t[:-1] + 1, *(getattr(rec.seen, n)[:-1] for n in FIELDS))
        shifted = SocialLikelihood(problem, rec.trajectory, labels=True, seen=late)
        assert shifted.label_matches({})[0] < 12
        # theory of mind moves the beliefs, hence the choices
        assert np.abs(alone.choice_log_probs({}) - likelihood.choice_log_probs({})).max() > 1e-3
    # the same from a CSV, whose list cells are text
    csv = social_run.parent / "run.csv"
    table.to_csv(csv, index=False)
    again = recordings(pd.read_csv(csv), world, provenance)
    for a, b in zip(recorded, again, strict=True):
        for name in ("t", "sender", "label", "node"):
            np.testing.assert_array_equal(getattr(a.seen, name), getattr(b.seen, name))


def test_fit_command_fits_tom_noise_of_a_social_run(social_run):
    out = social_run.parent / "fit"
    code = main(
        ["fit", str(social_run), "--params", "tom_noise", "--starts", "1", "--out", str(out)]
    )
    assert code == 0
    fit = pd.read_csv(out / "fit.csv")
    assert len(fit) == 2 and {"tom_noise", "aic_ignores_others"} <= set(fit.columns)
    assert fit["tom_noise"].between(0.001, 1.0).all()
    assert "saw others' labels" in (out / "report.md").read_text()


def test_bad_seen_columns_are_refused_naming_the_row(social_run):
    table = pd.read_parquet(social_run / "traces.parquet")
    short = table.copy()
    short.at[3, "seen_labels"] = []
    with pytest.raises(UsageError, match="row 4: seen_agents, seen_labels and seen_nodes"):
        recordings(short, WORLD, None)
    bad = table.copy()
    bad.at[2, "seen_labels"] = [9]
    with pytest.raises(UsageError, match=r"row 3: seen_labels must be label indices 0\.\.7"):
        recordings(bad, WORLD, None)
    with pytest.raises(UsageError, match="no 'seen_nodes' column"):
        recordings(table.drop(columns="seen_nodes"), WORLD, None)


def test_settings_the_likelihood_does_not_model_are_refused(social_run):
    from experiments.fit.data import problem_for, read_recordings

    table, provenance, _ = read_recordings(str(social_run))
    [rec, _] = recordings(table, WORLD, provenance)
    provenance["conditions"]["default"]["agents"]["precision"] = "valence"
    with pytest.raises(UsageError, match=r"agents\.precision = 'valence'; the fit models"):
        problem_for(rec, WORLD, provenance, {})


def test_the_labelled_search_reaches_the_likelihood_of_the_truth():
    # a case where the label term's all-match terrace is a thin band in (detection,
    # precision) that a search from the choices-only maximum missed by 81 nats
    known = {"gamma": 4.51, "alpha": 13.36}
    problem = FitProblem(WORLD, remembered=6, absent_state=False, fixed=known)
    truth = {**known, "prior_precision": 4.9, "detection": 0.70}
    rng = np.random.default_rng(5)
    [trajectory] = simulate_searches(WORLD, [problem.spec(truth)], 30, rng)
    likelihood = Likelihood(problem, trajectory, labels=True)
    assert likelihood.label_matches(truth) == (30, 30)
    fit = fit_trajectory(likelihood, ("prior_precision", "detection"), rng, starts=2)
    assert fit.log_likelihood >= likelihood(truth) - 1e-9
    assert fit.estimates["label_noise"] == 0.0


def test_at_horizon_one_only_the_product_of_the_precisions_is_identified():
    # H = 1: the marginal is softmax(-gamma g), so P(a) = softmax(-alpha gamma g): the
    # likelihood is a function of gamma * alpha alone (why gamma and alpha trade off)
    problem = FitProblem(WORLD, horizon=1)
    [trajectory] = simulate_searches(
        WORLD, [problem.spec({"gamma": 3.0, "alpha": 2.0})], 20, np.random.default_rng(1)
    )
    likelihood = Likelihood(problem, trajectory)
    ridge = [likelihood({"gamma": 6.0 / a, "alpha": a}) for a in (0.5, 1.0, 2.0, 4.0)]
    np.testing.assert_allclose(ridge, ridge[0], rtol=0, atol=1e-9)
    assert abs(likelihood({"gamma": 3.0, "alpha": 4.0}) - ridge[0]) > 1e-3
    deeper = Likelihood(FitProblem(WORLD, horizon=4), trajectory)
    h4 = [deeper({"gamma": 6.0 / a, "alpha": a}) for a in (0.5, 4.0)]
    assert abs(h4[0] - h4[1]) > 1e-3  # deeper plans shape the marginal beyond its scale
