"""The single agent step's kernels against the numpy and Python code they replace, bit for bit.

Each kernel (the posterior, the readout, the fused recursion with its selection) and the
matrix-free belief push are compared with the plain code the step ran before, on random
cases and their edges; the step itself against the reference composition along walks.
"""

from __future__ import annotations

from dataclasses import astuple

import numpy as np
import pytest

from social_affect import emotion
from social_affect.agent import _SECTOR_EDGES, agent_step, next_prior, read_affect, readout_kernel
from social_affect.inference import (
    _posterior,
    check_prior,
    exact_posterior,
    marginals,
    posterior_kernel,
    posterior_marginals,
    predict,
)
from social_affect.planning.fused import (
    SELECT_BEST,
    SELECT_DRAW,
    SELECT_NONE,
    fused_step_kernel,
    fused_tables,
)
from social_affect.planning.selection import best_control, draw_control
from social_affect.scenarios import PAPER_SCENARIOS, scenario_model, search_model
from social_affect.spec import AgentSpec
from social_affect.worlds import grid_world, paper_world, random_world, ring_world

SHAPES = [(1, 5), (6, 1), (2, 2), (13, 14), (9, 130), (100, 101), (17, 300)]


def _frozen(array):
    array = np.ascontiguousarray(array)
    array.setflags(write=False)
    return array


@pytest.mark.parametrize("shape", SHAPES, ids=str)
def test_posterior_kernel_equals_numpys_posterior_and_marginals(shape):
    # rows and columns of one, one pairwise block, several blocks per row, 30,000 terms
    rng = np.random.default_rng(shape[0] * 1000 + shape[1])
    rows, columns = shape
    for trial in range(12):
        p0 = rng.dirichlet(np.full(rows, (0.05, 1.0, 30.0)[trial % 3]))
        p1 = rng.dirichlet(np.full(columns, 0.5))
        if trial % 4 == 0:
            p0 = np.eye(rows)[rng.integers(rows)]  # a known location, as in the search
        likelihood = rng.random(shape) * (rng.random(shape) < 0.7)  # exact zeros
        likelihood[:, 0] += 0.1  # some evidence wherever the location is
        status, q0, q1 = posterior_kernel(p0, p1, _frozen(likelihood))
        joint, evidence = _posterior((p0, p1), likelihood, (0,))
        assert status == 0 and evidence > 0
        want0, want1 = marginals(joint)
        assert q0.tobytes() == want0.tobytes() and q1.tobytes() == want1.tobytes()


def test_posterior_kernel_refuses_what_the_checks_refuse_and_its_python_twin_agrees():
    p0, p1 = np.full(3, 1 / 3), np.full(4, 0.25)
    likelihood = _frozen(np.random.default_rng(0).random((3, 4)))
    for bad in (p1 * 2.0, p1 * np.nan, np.array([0.5, 0.75, -0.25, 0.0])):
        assert posterior_kernel(p0, bad, likelihood)[0] == 1
        assert posterior_kernel(bad[:3] if bad.size > 3 else bad, p1, likelihood)[0] == 1
    assert posterior_kernel(p0, p1, _frozen(np.zeros((3, 4))))[0] == 2
    compiled, plain = (
        posterior_kernel(p0, p1, likelihood),
        posterior_kernel.py_func(p0, p1, likelihood),
    )
    assert compiled[0] == plain[0] == 0
    for got, want in zip(compiled[1:], plain[1:], strict=True):
        assert got.tobytes() == want.tobytes()


def test_posterior_marginals_takes_any_prior_and_raises_as_before():
    model = scenario_model(PAPER_SCENARIOS["paper_s3"], paper_world())
    obs = (int(np.argmax(model.D[0])), 1)
    joint, _ = exact_posterior(model, model.D, obs)
    want = marginals(joint)
    writable = tuple(q.copy() for q in model.D)
    strided = (np.repeat(model.D[0], 2)[::2], model.D[1])
    for prior in (model.D, writable, strided, [q.tolist() for q in model.D]):
        checked, qs = posterior_marginals(model, prior, obs)
        assert all(a.tobytes() == b.tobytes() for a, b in zip(qs, want, strict=True))
        assert all(np.array_equal(a, b) for a, b in zip(checked, model.D, strict=True))
    for scale, message in ((2.0, "sums to 2"), (np.nan, "NaN or inf"), (-1.0, "negative")):
        prior = (model.D[0], model.D[1] * scale)
        with pytest.raises(ValueError, match=message):
            check_prior(model, prior)
        with pytest.raises(ValueError, match=rf"prior over factor 1 \('object'\) .*{message}"):
            posterior_marginals(model, prior, obs)
    with pytest.raises(ValueError, match="zero probability under the prior"):
        posterior_marginals(model, (np.eye(13)[5], model.D[1]), (3, 1))  # not where it was
    with pytest.raises(ValueError, match="outcome of modality 1"):
        posterior_marginals(model, model.D, (0, 2))


def test_readout_kernel_equals_emotions_entropy_and_polar_label():
    rng = np.random.default_rng(4)
    for trial in range(800):
        size = int(rng.integers(2, 129))
        q = rng.dirichlet(np.full(size, (0.05, 1.0, 30.0)[trial % 3]))
        q[rng.random(size) < 0.2] = 0.0
        if trial % 11 == 0:
            q = np.eye(size)[rng.integers(size)]  # certain: entropy 0
        valence = (rng.normal(), 0.0, -0.0, 1e-13, -3e-13, 1e-7 * rng.normal())[trial % 6]
        log_q = np.log(np.where(q > 0, q, 1.0))
        log_n = float(np.log(size))
        got = readout_kernel(q, log_q, valence, log_n, _SECTOR_EDGES, emotion.ORIGIN_RADIUS)
        h = float(emotion.entropy(q))
        a = 2.0 * h / log_n - 1.0
        radius, angle, label = emotion.polar_label(valence, a)
        assert got[:4] == (h, a, radius, angle)
        assert emotion.LABELS[got[4]] == label


def test_readout_of_more_than_one_block_of_states_takes_the_array_functions():
    world = ring_world(150)  # 151 object states: past the kernel's one pairwise block
    model = search_model(world, AgentSpec())
    q_object = np.random.default_rng(2).dirichlet(np.ones(151))
    qs = (np.eye(150)[4], q_object)
    r = read_affect(model, model.D, qs, (4, 1))
    h = float(emotion.entropy(q_object))
    assert r.entropy == h and r.arousal == float(emotion.arousal(h, 151))


MODELS = {
    "paper": lambda: scenario_model(PAPER_SCENARIOS["paper_s3"], paper_world()),
    "grid10x10": lambda: search_model(grid_world(10, 10), AgentSpec()),
    "random20": lambda: search_model(
        random_world(20, 0.25, np.random.default_rng(3)), AgentSpec(detection=0.7)
    ),
}


# numpy's power has exact special cases at 1, 0.5 and 2 (identity, sqrt, square)
SELECTIONS = [(SELECT_NONE, 1.0), (SELECT_BEST, 1.0)] + [
    (SELECT_DRAW, alpha) for alpha in (16.0, 1.0, 2.0, 0.5, 3.7)
]


@pytest.mark.parametrize("name", sorted(MODELS))
def test_fused_kernel_equals_the_python_recursion_and_selection(name):
    model = MODELS[name]()
    fused = fused_tables(model)
    rng = np.random.default_rng(len(name))
    size, n = model.num_states[1], model.num_states[0]
    compared = refused = 0
    for trial in range(160):
        q = rng.dirichlet(np.full(size, (0.05, 1.0, 20.0)[trial % 3]))
        if trial % 9 == 0:
            q = np.eye(size)[rng.integers(size)]
        current, horizon = int(rng.integers(n)), int(rng.integers(1, 6))
        gamma = float(rng.choice([0.25, 1.0, 16.0, 64.0, 400.0]))
        want = fused.marginal(q, current, gamma, horizon)
        for mode, alpha in SELECTIONS:
            draw = float(rng.random())
            got = fused.choose(q, current, gamma, horizon, mode, alpha, draw)
            if want is None:  # unsafe without rescaling: both refuse
                assert got is None
                refused += 1
                continue
            marginal, action = got
            assert marginal.tobytes() == np.array(want).tobytes()
            if mode == SELECT_BEST:
                assert action == best_control(np.array(want))
            elif mode == SELECT_DRAW:
                assert action == draw_control(np.array(want), alpha, draw)
            compared += 1
    assert compared > 500 and refused > 0


def test_fused_kernel_python_twin_agrees():
    fused = fused_tables(MODELS["paper"]())
    q = np.random.default_rng(1).dirichlet(np.ones(14))
    program, counts = fused.program(2, 4)
    args = (q @ fused.expectations, fused.num_outcomes, program, counts, 16.0, 4)
    args += (fused.log_largest_row_sum, SELECT_DRAW, 16.0, 0.37)
    compiled = fused.choose(q, 2, 16.0, 4, SELECT_DRAW, 16.0, 0.37)
    plain = fused_step_kernel.py_func(*args)
    assert plain[0] and plain[1] == compiled[1]
    assert plain[2].tobytes() == compiled[0].tobytes()


@pytest.mark.parametrize("name", sorted(MODELS))
def test_predict_without_the_matrix_equals_the_product_byte_for_byte(name):
    model = MODELS[name]()
    rng = np.random.default_rng(7)
    b_location, b_object = model.B
    for trial in range(60):
        qs = [rng.dirichlet(np.full(s, 0.3)) for s in model.num_states]
        if trial % 3 == 0:
            qs[0] = np.eye(model.num_states[0])[rng.integers(model.num_states[0])]
        if trial % 4 == 0:
            qs[1][rng.integers(qs[1].size)] = -0.0  # +0 in the product
        if trial % 5 == 0:
            qs[0] = rng.normal(size=model.num_states[0])  # not a belief: still the product
        if trial % 7 == 0:
            qs[1][0] = np.nan  # spreads through 0 * NaN: the product itself
        u = int(rng.integers(model.num_controls[0]))
        got = predict(model, qs, [u, 0])
        want = (b_location[:, :, u] @ qs[0], b_object[:, :, 0] @ qs[1])
        for a, b in zip(got, want, strict=True):
            assert a.tobytes() == b.tobytes()


def _reference_step(model, agent, prior, obs, draw):
    """The step from the plain functions: numpy's posterior, the array readout, the Python
    recursion and selection."""
    joint, _ = exact_posterior(model, prior, obs)
    qs = marginals(joint)
    p_outcome = model.A_full[1] @ prior[1] @ qs[0]
    u = float(emotion.utility(obs[1], model.log_C[1]))
    eu = float(emotion.expected_utility(p_outcome, model.log_C[1]))
    h = float(emotion.entropy(qs[1]))
    a = float(emotion.arousal(h, model.num_states[1]))
    radius, angle = emotion.polar(u - eu, a)
    readout = (u, eu, u - eu, h, a, float(radius), float(angle), emotion.label_of(angle))
    here = int(np.argmax(qs[0]))
    marginal = np.array(fused_tables(model).marginal(qs[1], here, agent.gamma, agent.horizon))
    if agent.selection == "deterministic":
        return qs, readout, marginal, best_control(marginal)
    return qs, readout, marginal, draw_control(marginal, agent.alpha, draw)


@pytest.mark.parametrize(
    "agent",
    [
        AgentSpec(horizon=4),
        AgentSpec(horizon=4, selection="deterministic"),
        AgentSpec(horizon=3, gamma=2.0, alpha=2.0),
    ],
    ids=["h4", "h4-deterministic", "h3-alpha2"],
)
def test_agent_step_equals_the_reference_composition_along_paper_walks(agent):
    for name in ("paper_s1", "paper_s3", "paper_s5"):
        scenario = PAPER_SCENARIOS[name]
        model = scenario_model(scenario, paper_world())
        rng, replay = np.random.default_rng(5), np.random.default_rng(5)
        prior, node = model.D, scenario.start_node
        for _ in range(12):
            obs = (node, 0 if node == scenario.object_node else 1)
            step = agent_step(model, agent, prior, obs, rng)
            draw = 0.0 if agent.selection == "deterministic" else replay.random()
            qs, readout, marginal, action = _reference_step(model, agent, prior, obs, draw)
            assert all(a.tobytes() == b.tobytes() for a, b in zip(step.qs, qs, strict=True))
            assert astuple(step.readout) == readout
            assert step.marginal.tobytes() == marginal.tobytes() and step.action == action
            prior = next_prior(model, step.qs, step.action)
            node = int(np.argmax(prior[0]))
