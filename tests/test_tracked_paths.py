"""The tracked reader with the sender's unseen path marginalised (social_affect.tracked_paths):
the path filter by hand, and the reader against the exact reference and the tracked reader."""

from __future__ import annotations

import numpy as np
import pytest
import tom_exact as te

from social_affect.spec import AgentSpec
from social_affect.tracked import unknown_miss
from social_affect.tracked_paths import (
    move_matrix,
    path_advance,
    path_constrain,
    path_posterior,
    path_start,
    unseen_look_logs,
)
from social_affect.worlds import paper_world, ring_world

LINE = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], dtype=bool)  # 0 - 1 - 2


def test_one_move_on_a_line_by_hand():
    # from node 0, states 0, 1, 2 and absent, two levels (looked at x or not)
    moves = move_matrix(LINE)
    np.testing.assert_allclose(moves, [[1 / 2, 1 / 2, 0], [1 / 3, 1 / 3, 1 / 3], [0, 1 / 2, 1 / 2]])
    alpha = path_advance(path_start(4, 3, start=0, levels=2), moves, finder_leaves=1.0)
    # under x = 0 it looked at 0 (c = 1) and moved to 0 or 1; under any other x, c stays 0
    np.testing.assert_allclose(alpha[0], [[0, 0.5], [0, 0.5], [0, 0]])
    for x in (1, 2, 3):
        np.testing.assert_allclose(alpha[x], [[0.5, 0], [0.5, 0], [0, 0]])


def test_a_finder_on_the_object_stays_with_one_minus_eta():
    moves = move_matrix(LINE)
    eta = 0.05
    alpha = path_start(4, 3, start=1, levels=3)
    alpha = path_advance(alpha, moves, eta)  # under x = 1: looked once, a finder
    np.testing.assert_allclose(alpha[1, :, 1], [eta / 3, 1 - eta + eta / 3, eta / 3])
    np.testing.assert_allclose(alpha[0, :, 0], [1 / 3, 1 / 3, 1 / 3])  # x = 0: a searcher
    alpha = path_advance(alpha, moves, eta)  # from 1, a second look: c = 2
    at_1 = 1 - eta + eta / 3
    np.testing.assert_allclose(alpha[1, 1, 2], at_1 * at_1)
    np.testing.assert_allclose(alpha[1].sum(), 1.0)  # the moves are a distribution
    # seen at 2 next: the finder has left (η), which is evidence against x = 1
    at_2 = np.array([False, False, True])
    _, log_kept = path_constrain(alpha, at_2)
    assert log_kept[1] < log_kept[0] - 1.0
    _, uniform_kept = path_constrain(path_advance(path_start(4, 3, 1, 3), moves, 1.0), at_2)
    np.testing.assert_allclose(uniform_kept, np.log(1 / 3))  # η = 1: no evidence at all


def test_uniform_unseen_looks_are_the_unknown_miss():
    agent = AgentSpec(detection=0.9)
    occupancy = np.full((4, 3), 1 / 3)
    logs = unseen_look_logs(agent, [occupancy, occupancy])
    # under "absent" no node is excluded: each look is μ at every present y, 1 at absent
    np.testing.assert_allclose(logs[3], [2 * np.log(unknown_miss(agent, 3))] * 3 + [0.0])
    # under x = 0 the look is at 1 or 2: y = 0 misses with p, y = 1 with (p + (1 - p)) / 2
    np.testing.assert_allclose(
        logs[0], 2 * np.log([0.9, 0.5 * (0.1 + 0.9), 0.5 * (0.1 + 0.9), 1.0])
    )


def _cases(seed, count, **options):
    rng = np.random.default_rng(seed)
    return [te.random_case(rng, **options).case for _ in range(count)]


def test_exact_where_every_step_is_seen_at_detection_one():
    worst = max(
        float(np.abs(te.paths_reader(case) - te.exact_posterior(case)).max())
        for case in _cases(4, 10, radius=None, detection=1.0, max_steps=6)
    )
    assert worst < 1e-9


def test_equals_the_tracked_reader_without_gaps():
    # seen at every step, the path model knows every look: (7) is (4) at any detection
    worst = max(
        float(np.abs(te.paths_reader(case) - te.tracked_reader(case, 1.0)).max())
        for case in _cases(7, 8, radius=None, detection=(0.6, 0.99), max_steps=6)
    )
    assert worst < 1e-12


def test_a_finder_seen_calm_at_the_object_after_a_gap():
    # the case in small: j leaves node 0 of the paper graph, where the observer
    # stays (radius 0), and four steps later is seen calm at 5, two hops away. The path
    # model knows j can have been at 5 for two of those steps, and "calm" is what a finder
    # seeing it again shows: q(5) rises far above D(5), the more so if finders stay (η < 1)
    world, agent = paper_world(), AgentSpec(tom=True)
    D = agent.prior.vector(13)
    hidden = world.distances()[0] > 0
    calm = te.LABELS.index("calm")
    steps = [[], [], [], [], [], [(0, 5, 5, calm)]]
    masks = [None, hidden, hidden, hidden, hidden, None]

    def q(eta):
        return path_posterior(agent, world.adjacency, D, steps, masks, 1, 0, finder_leaves=eta)

    uniform, staying = q(1.0), q(0.05)
    assert 5 * D[5] < uniform[5] < staying[5]
    assert staying[13] < D[13] / 10  # and "absent" falls: no lock-out


def test_bad_input_is_refused():
    agent = AgentSpec(tom=True)
    D = agent.prior.vector(4)
    world = ring_world(4)
    with pytest.raises(ValueError, match="no sightings at step 0"):
        path_posterior(agent, world.adjacency, D, [[(0, 0, 0, 1)]], [None], 1, start=0)
    with pytest.raises(ValueError, match="unseen_looks"):
        path_posterior(agent, world.adjacency, D, [[]], [None], 1, unseen_looks="nearest")
    with pytest.raises(ValueError, match="finder_leaves"):
        path_posterior(agent, world.adjacency, D, [[]], [None], 1, finder_leaves=0.0)
    with pytest.raises(ValueError, match="no path"):  # seen two hops away after one move
        path_posterior(agent, world.adjacency, D, [[], [(0, 0, 2, 1)]], [None, None], 1, start=0)
