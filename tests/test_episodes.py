"""Multi-episode runs: the schedule, what carries across episodes, per-episode metrics."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from experiments.experiment import experiment_from_dict, load_experiment
from experiments.simulation import run_one
from social_affect.learning import counts_prior, episode_rate, update_counts
from social_affect.metrics import episode_curves, episode_outcomes, recovery
from social_affect.model import visibility_likelihood
from social_affect.plotting import learning_curve_figure


def _experiment(world=None, agents=None, episodes=4):
    data = {
        "world": {
            "graph": "paper",
            "steps": 12,
            "terminate_on_find": True,
            "observe_others": "none",
            "episodes": episodes,
            "object_schedule": [{"node": 5, "episodes": 2}, {"node": 11, "episodes": 2}],
            **(world or {}),
        },
        "agents": {"count": 1, "learning_rate": 1.0, **(agents or {})},
    }
    return experiment_from_dict(data, "episodes").resolve("default")


def test_episode_zero_is_the_one_episode_run():
    many = run_one(_experiment(agents={"precision": "affective_charge"}), 3)
    # the one-episode run keeps world.object ("random"): compare with the object at 5
    one = run_one(
        _experiment(
            world={"episodes": 1, "object_schedule": [], "object": 5},
            agents={"precision": "affective_charge"},
        ),
        3,
    )
    first = many[many["episode"] == 0].reset_index(drop=True)
    for column in ("node", "action", "visible", "valence", "gamma"):
        np.testing.assert_array_equal(first[column].to_numpy(), one[column].to_numpy())
    assert (one["episode"] == 0).all()


def test_the_schedule_moves_the_object_and_each_episode_restarts():
    frame = run_one(_experiment(world={"steps": 30}, agents={"learning_rate": 0.0}), 0)
    assert sorted(frame["episode"].unique()) == [0, 1, 2, 3]
    starts = frame[frame["t"] == 0]
    assert (starts["node"] == 0).all()  # every episode starts at the start node
    finds = frame[frame["visible"]].groupby("episode")["node"].first()
    assert finds.to_dict() == {0: 5, 1: 5, 2: 11, 3: 11}


def test_the_next_prior_is_the_normalised_counts_of_the_final_posterior():
    frame = run_one(_experiment(), 1)
    D = np.full(14, 1.0 / 14)
    counts = D.copy()  # a_0 = D
    likelihood = visibility_likelihood(13, 0.95, True)  # (2, N, S)
    for e in range(3):
        episode = frame[frame["episode"] == e]
        counts = update_counts(counts, np.asarray(episode["q_object"].iloc[-1]), 1.0)
        nxt = frame[(frame["episode"] == e + 1) & (frame["t"] == 0)].iloc[0]
        outcome = 0 if nxt["visible"] else 1
        posterior = counts_prior(counts) * likelihood[outcome, int(nxt["node"])]
        np.testing.assert_allclose(nxt["q_object"], posterior / posterior.sum(), atol=1e-12)


def test_a_population_learns_each_agent_by_the_per_agent_reference():
    # three agents, two groups (S = 14 and 13), fixed and valence learning, with forgetting
    each = [
        {"index": 1, "learning": "valence", "learning_rate": 0.6, "learning_forget": 0.2},
        {"index": 2, "prior": "uniform_no_absent", "learning": "valence", "learning_rate": 2.0},
    ]
    experiment = _experiment(agents={"count": 3, "each": each})
    frame = run_one(experiment, 4)
    for i, spec in enumerate(experiment.agent_specs):
        mine = frame[frame["agent"] == f"agent_{i}"]
        s = 13 + int(spec.prior.absent_state)
        counts = np.full(s, 1.0 / s)  # a_0 = D
        likelihood = visibility_likelihood(13, 0.95, spec.prior.absent_state)
        for e in range(3):
            episode = mine[mine["episode"] == e]
            rate = episode_rate(spec.learning_rate, spec.learning, episode["valence"].sum())
            q = np.asarray(episode["q_object"].iloc[-1])
            counts = update_counts(counts, q, rate, spec.learning_forget)
            nxt = mine[(mine["episode"] == e + 1) & (mine["t"] == 0)].iloc[0]
            posterior = counts_prior(counts) * likelihood[0 if nxt["visible"] else 1, nxt["node"]]
            np.testing.assert_allclose(
                nxt["q_object"], posterior / posterior.sum(), rtol=0, atol=1e-12
            )
    firsts = frame[(frame["episode"] == 3) & (frame["t"] == 0)]["q_object"]
    assert not np.allclose(firsts.iloc[0], firsts.iloc[1])  # the settings did differ


def test_beta_carries_from_the_last_row_of_one_episode_to_the_next():
    kappa = 0.02
    frame = run_one(
        _experiment(agents={"precision": "affective_charge", "precision_rate": kappa}), 2
    )
    for e in range(3):
        last = frame[frame["episode"] == e].iloc[-1]
        first = frame[(frame["episode"] == e + 1) & (frame["t"] == 0)].iloc[0]
        beta = 1.0 / last["gamma"] - kappa * first["affective_charge"]
        assert first["gamma"] == pytest.approx(np.clip(1.0 / beta, 1.0, 64.0), rel=1e-12)


@pytest.mark.parametrize(
    ("world", "message"),
    [
        ({"episodes": 0}, r"world\.episodes = 0 is not allowed"),
        ({"episodes": 5}, r"covers 4 episodes but world\.episodes = 5"),
        ({"object_schedule": [{"node": 13, "episodes": 4}]}, r"object_schedule\[0\]\.node"),
        ({"object_schedule": [{"node": 5}]}, r"object_schedule\[0\] = .* is not allowed"),
        ({"object_schedule": 5}, r"world\.object_schedule = 5 is not allowed"),
    ],
)
def test_bad_episode_settings_are_refused_before_any_run(world, message):
    with pytest.raises(ValueError, match=message):
        _experiment(world=world)


@pytest.mark.parametrize(
    ("agents", "message"),
    [
        ({"learning": "dirichlet"}, r"agents\.learning = \"dirichlet\" is not allowed"),
        ({"learning_rate": -1.0}, r"agents\.learning_rate = -1\.0 is not allowed"),
        ({"learning_forget": 1.0}, r"agents\.learning_forget = 1\.0 is not allowed"),
    ],
)
def test_bad_learning_settings_are_refused_before_any_run(agents, message):
    with pytest.raises(ValueError, match=message):
        _experiment(agents=agents)


def test_the_pettingzoo_driver_refuses_several_episodes():
    with pytest.raises(ValueError, match="runs one episode"):
        run_one(_experiment(), 0, driver="pettingzoo")


def _hand_traces():
    rows = []
    # run a: ttf per episode 2, 2, 6, 3 (found at t); run b: 2, 2, never (5 rows), 2
    for run, ttfs in (("a", [2, 2, 6, 3]), ("b", [2, 2, None, 2])):
        for e, ttf in enumerate(ttfs):
            length = 5 if ttf is None else ttf + 1
            for t in range(length):
                rows.append(
                    {
                        "condition": "c",
                        "run_id": run,
                        "seed": 0 if run == "a" else 1,
                        "agent": "agent_0",
                        "episode": e,
                        "t": t,
                        "visible": t == ttf,
                        "valence": 0.5 if t == ttf else -0.1,
                        "gamma": 10.0 + t,
                    }
                )
    return pd.DataFrame(rows)


def test_episode_outcomes_and_recovery_on_a_hand_case():
    outcomes = episode_outcomes(_hand_traces())
    a = outcomes[outcomes["run_id"] == "a"].set_index("episode")
    assert a["time_to_find"].tolist() == [2.0, 2.0, 6.0, 3.0]
    b = outcomes[outcomes["run_id"] == "b"].set_index("episode")
    assert b["found"].tolist() == [True, True, False, True] and b.loc[2, "time_to_find"] == 5.0
    assert a.loc[2, "gamma_end"] == 16.0 and a.loc[0, "valence_sum"] == pytest.approx(0.3)
    back = recovery(outcomes, change=2, window=2).set_index("run_id")
    # level 2, tolerance 20%: a is back at 2.4 or less never (6, 3); b at the second (2)
    assert not back.loc["a", "recovered"] and np.isnan(back.loc["a", "episodes_to_recover"])
    assert back.loc["b", "episodes_to_recover"] == 1.0
    fixed = recovery(outcomes, change=2, level=2.5).set_index("run_id")
    assert fixed.loc["a", "episodes_to_recover"] == 1.0  # 3 <= 1.2 * 2.5


def test_the_learning_curve_figure_draws_both_panels():
    curves = episode_curves(episode_outcomes(_hand_traces()))
    row = curves[(curves["measure"] == "time_to_find") & (curves["episode"] == 3)].iloc[0]
    assert row["mean"] == 2.5 and row["n"] == 2
    fig = learning_curve_figure(curves, change=2)
    assert len(fig.axes) == 2 and all(ax.lines for ax in fig.axes)


def test_the_reversal_preset_loads():
    experiment = load_experiment("reversal")
    assert experiment.condition_names == ("fixed", "affective", "valence_learning", "both")
    world = experiment.resolve("both").world
    assert world.episodes == 64 and world.episode_object(31) == 5 and world.episode_object(32) == 11
