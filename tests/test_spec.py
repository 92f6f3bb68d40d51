"""social_affect/spec.py: each agent setting's rule, the prior's forms, the plain values."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from social_affect.emotion import log_softmax
from social_affect.learning import LEARNINGS
from social_affect.precision import PRECISIONS
from social_affect.spec import (
    DISPLAY_SOURCES,
    DISPLAYS,
    FIELDS,
    MAX_HORIZON,
    PRIOR_KINDS,
    SELECTIONS,
    SETTINGS,
    STANDINS,
    TOM_MODELS,
    AgentSpec,
    Prior,
    plain_value,
    setting,
)

JUST_ABOVE_HALF = float(np.nextafter(0.5, 1.0))
JUST_ABOVE_ONE = float(np.nextafter(1.0, 2.0))
JUST_BELOW_ZERO = float(np.nextafter(0.0, -1.0))
TINY = 5e-324  # the smallest positive float

# Every setting: values on and just inside its boundaries, and values just outside them.
BOUNDARIES: dict[str, tuple[list, list]] = {
    "detection": (
        [JUST_ABOVE_HALF, 1.0, 1, np.float32(0.75)],
        [0.5, JUST_ABOVE_ONE, 0.0, float("nan"), True, "0.9", None],
    ),
    "preference": (
        [0.0, -1e300, 1e300, -3, np.float64(2.5)],
        [float("inf"), float("-inf"), float("nan"), True, "1"],
    ),
    "horizon": (
        [1, 12, np.int64(3), MAX_HORIZON],
        [0, -1, MAX_HORIZON + 1, 10**9, True, False, np.bool_(True), 1.0, 2.5, "4", None],
    ),
    "gamma": ([TINY, 16.0, 1, np.float64(1e300)], [0.0, -1.0, float("inf"), float("nan"), True]),
    "alpha": ([TINY, 16.0, 1, np.float64(1e300)], [0.0, -1.0, float("inf"), float("nan"), True]),
    "selection": (list(SELECTIONS), ["greedy", "Stochastic", "", 0, None]),
    "display": (list(DISPLAYS), ["lie", "Honest", "", None, False]),
    "tom": ([True, False, np.bool_(True), np.bool_(False)], [1, 0, 1.0, "true", None]),
    "tom_noise": (
        [TINY, 1.0, 1, 0.1],
        [0.0, 0, JUST_BELOW_ZERO, JUST_ABOVE_ONE, True, float("nan")],
    ),
    "tom_standin": (list(STANDINS), ["other", "Self", "", None]),
    "tom_model": (list(TOM_MODELS), ["tracked ", "Tracked", "likeme", "", None, True]),
    "contagion": (
        [0.0, 0, 1.0, 1, 0.5],
        [JUST_BELOW_ZERO, JUST_ABOVE_ONE, True, False, float("nan"), "0.5"],
    ),
    # affective precision (alone, each must fit the other bound's default: [1, 64])
    "precision": (list(PRECISIONS), ["Fixed", "affective", "", None, 0]),
    "precision_rate": ([0.0, 0, TINY, 1e300], [JUST_BELOW_ZERO, float("inf"), float("nan"), True]),
    "precision_anchor": (
        [0.0, 0, 0.5, 1, 1.0],
        [JUST_BELOW_ZERO, JUST_ABOVE_ONE, float("nan"), True, "0.5"],
    ),
    "gamma_min": ([TINY, 1.0, 64], [0.0, -1.0, float("inf"), float("nan"), True, "1"]),
    "gamma_max": ([1.0, 64.0, 1e300], [0.0, -1.0, float("inf"), float("nan"), False]),
    # learning across episodes
    "learning": (list(LEARNINGS), ["Fixed", "dirichlet", "", None]),
    "learning_rate": ([0.0, 1, 1e300], [JUST_BELOW_ZERO, float("inf"), float("nan"), True]),
    "learning_forget": ([0.0, 0.5, float(np.nextafter(1.0, 0.0))], [1.0, -0.1, float("nan"), True]),
    "mood_rate": (
        [TINY, 0.3, 1.0, 1],
        [0.0, 0, JUST_BELOW_ZERO, JUST_ABOVE_ONE, True, float("nan"), "0.5", None],
    ),
    "display_source": (list(DISPLAY_SOURCES), ["Mood", "shown", "", None, True]),
}

PLAIN_TYPES = {
    "detection": float,
    "preference": float,
    "horizon": int,
    "gamma": float,
    "alpha": float,
    "selection": str,
    "display": str,
    "tom": bool,
    "tom_noise": float,
    "tom_standin": str,
    "tom_model": str,
    "contagion": float,
    "precision": str,
    "precision_rate": float,
    "precision_anchor": float,
    "gamma_min": float,
    "gamma_max": float,
    "learning": str,
    "learning_rate": float,
    "learning_forget": float,
    "mood_rate": float,
    "display_source": str,
}


def _cases(which: int) -> list[tuple[str, object]]:
    return [(name, value) for name, pair in BOUNDARIES.items() for value in pair[which]]


def test_every_setting_has_its_boundaries_here():
    assert set(BOUNDARIES) == set(SETTINGS) == set(PLAIN_TYPES)
    assert set(FIELDS) == {"prior", *SETTINGS}


@pytest.mark.parametrize(("name", "value"), _cases(0))
def test_a_setting_accepts_its_boundary_values_in_plain_form(name, value):
    plain = setting(name, value)
    assert type(plain) is PLAIN_TYPES[name]
    assert plain == value
    stored = getattr(AgentSpec(**{name: value}), name)
    assert type(stored) is PLAIN_TYPES[name] and stored == plain


@pytest.mark.parametrize(("name", "value"), _cases(1))
def test_a_setting_refuses_values_just_outside(name, value):
    assert not SETTINGS[name].accepts(value)
    with pytest.raises(ValueError, match=rf"^{name} must be "):
        setting(name, value)
    with pytest.raises(ValueError, match=rf"^{name} must be "):
        AgentSpec(**{name: value})


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("detection", 0.5, "detection must be a number in (0.5, 1], got 0.5"),
        ("detection", 1.01, "detection must be a number in (0.5, 1], got 1.01"),
        ("preference", float("inf"), "preference must be a finite number, got inf"),
        ("horizon", 0, "horizon must be an integer in 1..100, got 0"),
        ("horizon", True, "horizon must be an integer in 1..100, got True"),
        ("horizon", 2.0, "horizon must be an integer in 1..100, got 2.0"),
        ("horizon", 10**9, "horizon must be an integer in 1..100, got 1000000000"),
        ("gamma", 0.0, "gamma must be a number > 0, got 0.0"),
        ("alpha", -1.0, "alpha must be a number > 0, got -1.0"),
        (
            "selection",
            "greedy",
            "selection must be one of 'stochastic', 'deterministic', got 'greedy'",
        ),
        ("display", "lie", "display must be one of 'honest', 'random', 'none', got 'lie'"),
        ("tom", 1, "tom must be True or False, got 1"),
        (
            "tom_noise",
            0,
            "tom_noise must be a number in (0, 1] (epsilon; 0 would make labels certain), got 0",
        ),
        ("tom_standin", "other", "tom_standin must be one of 'self', 'prior', got 'other'"),
        ("contagion", 1.5, "contagion must be a number in [0, 1], got 1.5"),
        ("contagion", True, "contagion must be a number in [0, 1], got True"),
    ],
)
def test_error_messages_name_the_field_and_what_is_allowed(name, value, message):
    with pytest.raises(ValueError) as caught:
        setting(name, value)
    assert str(caught.value) == message
    with pytest.raises(ValueError) as caught:
        AgentSpec(**{name: value})
    assert str(caught.value) == message


def test_choices_and_booleans_describe_themselves_in_the_callers_words():
    def toml(value):
        return str(value).lower() if isinstance(value, bool) else f'"{value}"'

    assert SETTINGS["selection"].describe(toml) == 'one of "stochastic", "deterministic"'
    assert SETTINGS["display"].describe(toml) == 'one of "honest", "random", "none"'
    assert SETTINGS["tom"].describe(toml) == "true or false"
    assert SETTINGS["tom"].describe() == "True or False"
    # a number's words do not depend on how values are shown
    assert SETTINGS["detection"].describe(toml) == "a number in (0.5, 1]"


# --- the prior ----------------------------------------------------------------------------------


def test_uniform_prior_with_and_without_the_absent_state():
    with_absent, without = Prior(), Prior(absent_state=False)
    assert with_absent.kind == "uniform" and with_absent.absent_state is True
    assert (with_absent.num_states(13), without.num_states(13)) == (14, 13)
    assert_array_equal(with_absent.vector(13), np.full(14, 1 / 14))
    assert_array_equal(without.vector(13), np.full(13, 1 / 13))


def test_remembered_prior_is_softmax_of_precision_onehot():
    prior = Prior(kind="remembered", remembered=2, precision=3)
    assert prior.precision == 3.0 and type(prior.precision) is float
    z = math.exp(3.0) + 4.0  # 4 other states: nodes 0, 1, 3 and "absent"
    assert_allclose(prior.vector(4), [1 / z, 1 / z, math.exp(3.0) / z, 1 / z, 1 / z], atol=1e-15)
    no_absent = Prior(kind="remembered", remembered=2, precision=3.0, absent_state=False)
    z = math.exp(3.0) + 3.0
    assert_allclose(no_absent.vector(4), [1 / z, 1 / z, math.exp(3.0) / z, 1 / z], atol=1e-15)
    # a negative precision makes the remembered node the least likely, and is allowed
    assert int(np.argmin(Prior(kind="remembered", remembered=1, precision=-2.0).vector(3))) == 1


def test_remembered_node_must_be_in_the_world():
    prior = Prior(kind="remembered", remembered=13)  # the index of "absent" is not a node
    assert prior.vector(14).size == 15
    with pytest.raises(ValueError, match=r"remembered_node must be a node in 0\.\.12, got 13"):
        prior.vector(13)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"kind": "peaked"}, r"prior kind must be one of \('uniform', 'remembered', 'given'\)"),
        ({"remembered": 3}, r"a remembered prior needs a node .* got kind 'uniform'"),
        ({"kind": "remembered"}, r"a remembered prior needs a node .*remembered=None"),
        ({"kind": "remembered", "remembered": -1}, r"remembered must be a node index >= 0"),
        ({"kind": "remembered", "remembered": True}, r"remembered must be a node index >= 0"),
        ({"kind": "remembered", "remembered": 2.0}, r"remembered must be a node index >= 0"),
        ({"precision": float("inf")}, r"prior precision must be a finite number, got inf"),
        ({"precision": True}, r"prior precision must be a finite number, got True"),
        ({"absent_state": 1}, r"absent_state must be True or False, got 1"),
        ({"absent_state": None}, r"absent_state must be True or False, got None"),
        ({"kind": "given"}, r"a given prior needs its values, and only it takes them"),
        ({"values": (0.5, 0.5)}, r"a given prior needs its values, and only it takes them"),
        ({"kind": "given", "values": (1.0,)}, r"D must be a vector of at least 2 object states"),
        ({"kind": "given", "values": (0.5, 0.4)}, r"D must be finite, non-negative and sum to 1"),
        ({"kind": "given", "values": (1.5, -0.5)}, r"D must be finite, non-negative"),
        ({"kind": "given", "values": (np.nan, 1.0)}, r"D must be finite"),
    ],
)
def test_bad_priors_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Prior(**kwargs)


def test_absent_state_is_stored_as_a_plain_bool():
    assert Prior(absent_state=np.bool_(False)).absent_state is False


def test_given_values_sum_to_one_within_1e_9():
    Prior.given([0.5, 0.5 + 0.9e-9], absent_state=False)
    with pytest.raises(ValueError, match="sum to 1"):
        Prior.given([0.5, 0.5 + 1.1e-9], absent_state=False)


def test_given_values_must_fit_the_world():
    D = np.full(14, 1 / 14)
    prior = Prior.given(D, absent_state=True)
    assert prior == Prior(kind="given", values=tuple(D), absent_state=True)
    assert all(type(x) is float for x in prior.values)
    assert_array_equal(prior.vector(13), D)
    with pytest.raises(ValueError, match="D has 14 states; a 12-node world with absent_state=True"):
        prior.vector(12)
    no_absent = Prior.given(D, absent_state=False)
    assert_array_equal(no_absent.vector(14), D)
    with pytest.raises(
        ValueError, match=r"D has 14 states; a 13-node world with absent_state=False needs 13"
    ):
        no_absent.vector(13)


def test_a_given_prior_is_not_changed_through_its_vector():
    prior = Prior.given([0.25, 0.75], absent_state=True)
    prior.vector(1)[0] = 9.0
    assert_array_equal(prior.vector(1), [0.25, 0.75])


def test_given_refuses_a_matrix():
    with pytest.raises(ValueError, match=r"D must be a vector .* got shape \(2, 2\)"):
        Prior.given(np.full((2, 2), 0.25), absent_state=True)


# --- plain values, as an experiment file writes them --------------------------------------------


@pytest.mark.parametrize(
    ("prior", "toml"),
    [
        (Prior(), 'prior = "uniform"'),
        (Prior(absent_state=False), 'prior = "uniform_no_absent"'),
        (
            Prior(kind="remembered", remembered=6),
            "prior = { remembered = 6, precision = 5.0, absent_state = true }",
        ),
        (
            Prior(kind="remembered", remembered=0, precision=2, absent_state=False),
            "prior = { remembered = 0, precision = 2.0, absent_state = false }",
        ),
        (Prior.given([0.25, 0.75], absent_state=True), "prior = [0.25, 0.75]"),
    ],
)
def test_as_value_is_the_experiment_files_form(prior, toml):
    written = tomllib.loads(toml)["prior"]
    value = prior.as_value()
    assert value == written
    assert type(value) is type(written)
    if isinstance(value, dict):
        assert {k: type(v) for k, v in value.items()} == {k: type(v) for k, v in written.items()}


def test_every_prior_kind_has_a_file_form():
    assert PRIOR_KINDS == ("uniform", "remembered", "given")


def test_a_numpy_remembered_node_is_written_plainly():
    value = Prior(kind="remembered", remembered=np.int64(6)).as_value()
    assert type(value["remembered"]) is int


def test_as_dict_has_every_field_in_order_with_plain_values():
    spec = AgentSpec(
        prior=Prior(kind="remembered", remembered=3, precision=np.float64(4.0)),
        horizon=np.int64(2),
        tom=np.bool_(True),
        detection=1,
    )
    d = spec.as_dict()
    assert tuple(d) == FIELDS
    assert FIELDS[0] == "prior"
    assert d["prior"] == {"remembered": 3, "precision": 4.0, "absent_state": True}
    assert (type(d["horizon"]), type(d["tom"]), type(d["detection"])) == (int, bool, float)
    assert d == {name: plain_value(spec, name) for name in FIELDS}
    # the paper's agent, as its file would say it
    assert AgentSpec().as_dict() == {
        "prior": "uniform",
        "detection": 0.95,
        "preference": 1.0,
        "horizon": 4,
        "gamma": 16.0,
        "alpha": 16.0,
        "selection": "stochastic",
        "display": "honest",
        "tom": False,
        "tom_noise": 0.1,
        "tom_standin": "self",
        "tom_model": "tracked",
        "contagion": 0.0,
        "precision": "fixed",
        "precision_rate": 0.01,
        "precision_anchor": 0.0,
        "gamma_min": 1.0,
        "gamma_max": 64.0,
        "learning": "fixed",
        "learning_rate": 0.0,
        "learning_forget": 0.0,
        "mood_rate": 1.0,
        "display_source": "felt",
    }


def test_as_dict_rebuilds_the_same_spec():
    spec = AgentSpec(
        prior=Prior(absent_state=False), detection=0.8, horizon=3, tom=True, contagion=0.25
    )
    settings = {k: v for k, v in spec.as_dict().items() if k != "prior"}
    assert AgentSpec(prior=spec.prior, **settings) == spec


# --- the spec value -----------------------------------------------------------------------------


def test_spec_is_frozen_hashable_and_compared_by_value():
    a = AgentSpec(prior=Prior.given([0.5, 0.5], absent_state=False), horizon=2)
    b = AgentSpec(prior=Prior(kind="given", values=(0.5, 0.5), absent_state=False), horizon=2)
    assert a == b and hash(a) == hash(b)
    assert a != dataclasses.replace(a, horizon=3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.horizon = 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.prior.absent_state = True


def test_spec_checks_settings_on_replace():
    with pytest.raises(ValueError, match=r"gamma must be a number > 0, got 0"):
        dataclasses.replace(AgentSpec(), gamma=0)


@pytest.mark.parametrize("prior", ["uniform", None, {"remembered": 3}])
def test_prior_must_be_a_prior(prior):
    with pytest.raises(ValueError, match=rf"prior must be a Prior, got {type(prior).__name__}"):
        AgentSpec(prior=prior)


@pytest.mark.parametrize("preference", [1.0, 0.0, -3.0, 50.0, 800.0])
def test_log_c_is_log_softmax_of_preference_and_zero(preference):
    spec = AgentSpec(preference=preference)
    assert_array_equal(spec.log_c, log_softmax(np.array([preference, 0.0])))
    # and by hand: [p - ln(1 + e^p), -ln(1 + e^p)]
    normaliser = np.logaddexp(preference, 0.0)
    assert_allclose(spec.log_c, [preference - normaliser, -normaliser], rtol=0, atol=1e-12)
    assert spec.log_c.shape == (2,)


@pytest.mark.parametrize(
    ("detection", "absent_state", "impossible"),
    [(1.0, False, True), (1.0, True, False), (0.95, False, False), (0.95, True, False)],
)
def test_never_seeing_is_impossible_truth_table(detection, absent_state, impossible):
    spec = AgentSpec(detection=detection, prior=Prior(absent_state=absent_state))
    assert spec.never_seeing_is_impossible() is impossible
    remembered = Prior(kind="remembered", remembered=0, absent_state=absent_state)
    assert (
        AgentSpec(detection=detection, prior=remembered).never_seeing_is_impossible() is impossible
    )
