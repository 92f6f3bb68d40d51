"""Tests for social_affect.model: the validated, frozen generative model."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from social_affect.model import GenerativeModel, visibility_likelihood


def _columns(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Strictly positive array normalised over axis 0."""
    x = rng.gamma(1.0, size=shape) + 1e-3
    return x / x.sum(axis=0, keepdims=True)


def _parts(seed: int = 0) -> dict:
    """A valid two-factor (3 and 2 states), two-modality model's arrays.

    Modality 0 (2 outcomes) depends on both factors; modality 1 (3 outcomes) on factor 1 only.
    """
    rng = np.random.default_rng(seed)
    return {
        "A": [_columns(rng, (2, 3, 2)), _columns(rng, (3, 2))],
        "B": [_columns(rng, (3, 3, 4)), _columns(rng, (2, 2, 1))],
        "C": [np.array([1.0, 0.0]), np.zeros(3)],
        "D": [np.array([0.2, 0.3, 0.5]), np.array([0.5, 0.5])],
        "A_dependencies": [[0, 1], [1]],
    }


@pytest.fixture
def model() -> GenerativeModel:
    return GenerativeModel(**_parts())


# --- valid models -------------------------------------------------------------------------------


def test_sizes(model):
    assert model.num_states == (3, 2)
    assert model.num_controls == (4, 1)
    assert model.num_obs == (2, 3)
    assert model.A_dependencies == ((0, 1), (1,))


def test_default_names_labels_and_dependencies():
    parts = _parts()
    parts["A"][1] = np.broadcast_to(parts["A"][1][:, None, :], (3, 3, 2)).copy()
    del parts["A_dependencies"]
    m = GenerativeModel(**parts)
    assert m.A_dependencies == ((0, 1), (0, 1))
    assert m.factor_names == ("factor_0", "factor_1")
    assert m.modality_names == ("modality_0", "modality_1")
    assert m.state_labels == (("0", "1", "2"), ("0", "1"))
    assert m.outcome_labels == (("0", "1"), ("0", "1", "2"))


def test_given_names_and_labels_are_kept_as_tuples():
    m = GenerativeModel(
        **_parts(),
        factor_names=["where", "what"],
        modality_names=["see", "hear"],
        state_labels=[["a", "b", "c"], ["x", "y"]],
        outcome_labels=[["on", "off"], [1, 2, 3]],
    )
    assert m.factor_names == ("where", "what")
    assert m.modality_names == ("see", "hear")
    assert m.state_labels == (("a", "b", "c"), ("x", "y"))
    assert m.outcome_labels == (("on", "off"), ("1", "2", "3"))


def test_arrays_are_float_copies_of_the_inputs():
    parts = _parts()
    original = parts["A"][0].copy()
    m = GenerativeModel(**parts)
    parts["A"][0][:] = 0.0  # mutating the caller's array must not reach the model
    assert_array_equal(m.A[0], original)
    assert all(a.dtype == np.float64 for a in (*m.A, *m.B, *m.C, *m.D))
    assert isinstance(m.A, tuple) and isinstance(m.D, tuple)


def test_integer_input_arrays_are_accepted():
    m = GenerativeModel(
        A=[np.eye(2, dtype=int)],
        B=[np.eye(2, dtype=int)[:, :, None]],
        C=[np.array([0, 0])],
        D=[np.array([1, 0])],
    )
    assert m.A[0].dtype == np.float64


def test_log_c_is_log_softmax_of_c(model):
    # C[0] = [1, 0] -> [1 - ln(1 + e), -ln(1 + e)]; C[1] = 0 -> ln(1/3) everywhere
    ln_1_plus_e = math.log(1.0 + math.e)
    assert_allclose(model.log_C[0], [1.0 - ln_1_plus_e, -ln_1_plus_e], atol=1e-15)
    assert_allclose(model.log_C[1], np.full(3, -math.log(3.0)), atol=1e-15)


def test_a_full_broadcasts_over_factors_a_modality_ignores(model):
    assert model.A_full[0].shape == (2, 3, 2)
    assert model.A_full[1].shape == (3, 3, 2)
    assert_array_equal(model.A_full[0], model.A[0])
    for o in range(3):
        for s0 in range(3):
            for s1 in range(2):
                assert model.A_full[1][o, s0, s1] == model.A[1][o, s1]


def test_a_full_for_a_modality_depending_on_the_first_factor_only():
    parts = _parts()
    rng = np.random.default_rng(1)
    parts["A"][1] = _columns(rng, (3, 3))
    parts["A_dependencies"] = [[0, 1], [0]]
    m = GenerativeModel(**parts)
    for s1 in range(2):
        assert_array_equal(m.A_full[1][:, :, s1], m.A[1])


def test_tolerance_accepts_rounding_in_column_sums():
    parts = _parts()
    parts["D"][0] = np.array([0.2, 0.3, 0.5 + 1e-10])
    GenerativeModel(**parts)  # within 1e-8 of one: accepted


# --- immutability -------------------------------------------------------------------------------


@pytest.mark.parametrize("field", ["A", "B", "C", "D"])
def test_arrays_are_read_only(model, field):
    array = getattr(model, field)[0]
    with pytest.raises(ValueError, match="read-only"):
        array[(0,) * array.ndim] = 0.5


def test_broadcast_likelihood_is_read_only(model):
    with pytest.raises(ValueError, match="read-only"):
        model.A_full[1][0, 0, 0] = 0.5


@pytest.mark.parametrize("field", ["A", "B", "C", "D", "A_dependencies", "factor_names"])
def test_dataclass_is_frozen(model, field):
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(model, field, None)


# --- validation ---------------------------------------------------------------------------------


def _with(**changes) -> dict:
    parts = _parts()
    for key, value in changes.items():
        if isinstance(value, tuple) and len(value) == 2 and isinstance(value[0], int):
            index, array = value  # replace one entry of a list field
            parts[key][index] = array
        else:
            parts[key] = value
    return parts


def _bad_a0_columns() -> np.ndarray:
    a = _parts()["A"][0].copy()
    a[:, 0, 0] *= 0.9  # this column sums to 0.9
    return a


@pytest.mark.parametrize(
    ("parts", "message"),
    [
        (_with(A=(0, _bad_a0_columns())), r"A\[0\] is not normalised over axis 0.*sums to 0\.9"),
        (
            _with(B=(0, np.ones((3, 3, 4)) / 2.0)),
            r"B\[0\] is not normalised over axis 0.*sums to 1\.5",
        ),
        (_with(D=(0, np.array([0.2, 0.2, 0.2]))), r"D\[0\] is not normalised.*sums to 0\.6"),
        (
            _with(A=(1, np.array([[1.5, 0.5], [-0.5, 0.5], [0.0, 0.0]]))),
            r"A\[1\] has negative entries \(min -0\.5\)",
        ),
        (_with(D=(1, np.array([1.2, -0.2]))), r"D\[1\] has negative entries"),
        (_with(A=(0, np.full((2, 3, 2), np.nan))), r"A\[0\] contains NaN or inf"),
        (_with(C=(0, np.array([np.inf, 0.0]))), r"C\[0\] contains NaN or inf"),
        (_with(D=(0, np.array([np.nan, 0.5, 0.5]))), r"D\[0\] contains NaN or inf"),
        (_with(B=(1, np.eye(2))), r"B\[1\] must have shape \(S, S, U\), got \(2, 2\)"),
        (
            _with(B=(1, np.ones((2, 3, 1)) / 2.0)),
            r"B\[1\] must have shape \(S, S, U\), got \(2, 3, 1\)",
        ),
        (_with(B=(1, np.ones((2, 2, 0)))), r"B\[1\] needs at least one control state"),
        (_with(D=(0, np.array([0.5, 0.5]))), r"D\[0\] must have shape \(3,\), got \(2,\)"),
        (_with(D=[np.array([0.2, 0.3, 0.5])]), r"D has 1 factors but B has 2"),
        (_with(C=[np.array([1.0, 0.0])]), r"C has 1 modalities but A has 2"),
        (
            _with(A=(0, np.full((2, 2, 3), 0.5))),
            r"A\[0\] must have shape \(O, 3, 2\), got \(2, 2, 3\)",
        ),
        (_with(A=(1, np.full((3, 3), 1 / 3))), r"A\[1\] must have shape \(O, 2\), got \(3, 3\)"),
        (_with(C=(1, np.zeros(2))), r"C\[1\] must have shape \(3,\), got \(2,\)"),
        (_with(A_dependencies=[[1, 0], [1]]), r"A_dependencies\[0\] = \(1, 0\) must be increasing"),
        (_with(A_dependencies=[[0, 0], [1]]), r"A_dependencies\[0\] = \(0, 0\) must be increasing"),
        (_with(A_dependencies=[[0, 1], [2]]), r"A_dependencies\[1\] = \(2,\).*0\.\.1"),
        (_with(A_dependencies=[[0, 1], [-1]]), r"A_dependencies\[1\] = \(-1,\)"),
        (_with(A_dependencies=[[0, 1], []]), r"A_dependencies\[1\] = \(\) must be increasing"),
        (_with(A_dependencies=[[0, 1]]), r"A_dependencies has 1 entries for 2 modalities"),
        (_with(A=[], C=[]), r"at least one modality \(A\) and one factor \(B\)"),
        (_with(B=[], D=[]), r"at least one modality \(A\) and one factor \(B\)"),
    ],
)
def test_invalid_models_are_rejected_with_the_reason(parts, message):
    with pytest.raises(ValueError, match=message):
        GenerativeModel(**parts)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ({"factor_names": ["one"]}, r"factor_names has 1 entries, expected 2"),
        ({"modality_names": ["a", "b", "c"]}, r"modality_names has 3 entries, expected 2"),
        ({"state_labels": [["a", "b"], ["x", "y"]]}, r"state_labels sizes \[2, 2\].*\[3, 2\]"),
        ({"outcome_labels": [["a", "b"]]}, r"outcome_labels sizes \[2\] do not match \[2, 3\]"),
    ],
)
def test_names_and_labels_must_match_sizes(extra, message):
    with pytest.raises(ValueError, match=message):
        GenerativeModel(**_parts(), **extra)


def test_column_sums_just_outside_tolerance_are_rejected():
    parts = _parts()
    parts["D"][0] = np.array([0.2, 0.3, 0.5 + 1e-6])
    with pytest.raises(ValueError, match=r"D\[0\] is not normalised"):
        GenerativeModel(**parts)


# --- the paper's visibility likelihood ----------------------------------------------------------


@pytest.mark.parametrize("absent_state", [True, False])
@pytest.mark.parametrize("detection", [0.95, 0.6, 1.0])
def test_visibility_likelihood_entries(detection, absent_state):
    n = 5
    a = visibility_likelihood(n, detection, absent_state)
    num_object = n + int(absent_state)
    assert a.shape == (2, n, num_object)
    for i in range(n):
        for j in range(num_object):
            if absent_state and j == n:
                expected = 0.0  # an absent object is never seen
            elif i == j:
                expected = detection
            else:
                expected = 1.0 - detection  # false alarm
            assert a[0, i, j] == pytest.approx(expected, abs=1e-15)
            assert a[1, i, j] == pytest.approx(1.0 - expected, abs=1e-15)
    assert_allclose(a.sum(axis=0), 1.0, atol=1e-15)


def test_visibility_likelihood_makes_a_valid_model():
    a = visibility_likelihood(3, 0.95, absent_state=True)
    m = GenerativeModel(
        A=[np.eye(3), a],
        A_dependencies=[[0], [0, 1]],
        B=[np.eye(3)[:, :, None], np.eye(4)[:, :, None]],
        C=[np.zeros(3), np.array([1.0, 0.0])],
        D=[np.eye(3)[0], np.full(4, 0.25)],
    )
    assert m.num_obs == (3, 2)


@settings(max_examples=50, deadline=None)
@given(
    st.integers(2, 15),
    st.floats(0.501, 1.0),
    st.integers(0, 2**32 - 1),
)
def test_visibility_probability_has_the_closed_form_of_design_section_4(n, p, seed):
    # P(visible at i) = (1 - p)(1 - q_absent) + (2p - 1) q_i for any object belief q
    a = visibility_likelihood(n, p, absent_state=True)
    q = np.random.default_rng(seed).dirichlet(np.ones(n + 1))
    p_visible = a[0] @ q
    expected = (1.0 - p) * (1.0 - q[-1]) + (2.0 * p - 1.0) * q[:n]
    assert_allclose(p_visible, expected, atol=1e-12)


@pytest.mark.parametrize("detection", [0.5, 0.2, 0.0, -1.0, 1.0000001, 2.0, float("nan")])
def test_visibility_likelihood_rejects_detection_outside_half_one(detection):
    with pytest.raises(ValueError, match=r"detection probability must lie in \(0\.5, 1\]"):
        visibility_likelihood(4, detection, absent_state=True)


def test_pymdp_style_object_arrays_are_accepted_and_single_arrays_are_not():
    A = np.empty(1, dtype=object)
    A[0] = np.array([[0.9, 0.2], [0.1, 0.8]])
    B = np.empty(1, dtype=object)
    B[0] = np.eye(2)[:, :, None]
    model = GenerativeModel(A=A, B=B, C=[np.zeros(2)], D=[np.array([0.5, 0.5])])
    np.testing.assert_array_equal(model.A[0], A[0])
    with pytest.raises(TypeError, match="A must be a sequence of arrays"):
        GenerativeModel(
            A=np.eye(2), B=[np.eye(2)[:, :, None]], C=[np.zeros(2)], D=[np.array([0.5, 0.5])]
        )
