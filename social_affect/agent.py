"""One step of a search agent: infer → read affect → plan → act.

The agent holds no hidden state: its beliefs go in and come out of :func:`agent_step`
explicitly, and its randomness comes only from the ``rng`` passed in.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import emotion
from .inference import posterior_marginals, predict
from .jit import kernel
from .model import GenerativeModel
from .planning import PLANNERS, action_marginals, best_control
from .planning.dispatch import recursion_choice
from .planning.fused import SELECT_BEST, SELECT_DRAW
from .planning.recursion import model_blocker as recursion_blocker_of_model
from .planning.selection import draw_control
from .spec import AgentSpec
from .validation import require_int

READOUT_MODALITY = 1
"""The modality whose preferences give utility: the search model's visibility."""
READOUT_FACTOR = 1
"""The factor whose posterior entropy gives arousal: the search model's object."""


@dataclass(frozen=True)
class Readout:
    """The circumplex readout of one step (docs/design.md, "Emotion readout")."""

    utility: float
    expected_utility: float
    valence: float
    entropy: float
    arousal: float
    radius: float
    angle_deg: float
    label: str


@dataclass(frozen=True)
class AgentStep:
    """What one step produced.

    Attributes
    ----------
    qs : tuple of np.ndarray
        Posterior after the observation, ``qs[f]`` of shape ``(S_f,)``.
    readout : Readout
    marginal : np.ndarray, shape (U,)
        Action marginal of the controllable factor.
    action : int
        Chosen control of the controllable factor.
    """

    qs: tuple[np.ndarray, ...]
    readout: Readout
    marginal: np.ndarray
    action: int


def _check_readout(model: GenerativeModel, modality: int, factor: int) -> None:
    require_int("readout_modality", modality, 0)
    require_int("readout_factor", factor, 0)
    if modality >= len(model.A) or factor >= len(model.B):
        raise ValueError(
            f"readout_modality {modality} / readout_factor {factor} do not exist in a model "
            f"with {len(model.A)} modalities and {len(model.B)} factors"
        )


def read_affect(
    model: GenerativeModel,
    prior: Sequence[np.ndarray],
    qs: Sequence[np.ndarray],
    obs: Sequence[int],
    readout_modality: int = READOUT_MODALITY,
    readout_factor: int = READOUT_FACTOR,
) -> Readout:
    """Valence, arousal and label of one step.

    Utility and expected utility use modality ``readout_modality`` only; the prediction
    combines the posterior over every other factor (the agent's observed location) with the
    prior over ``readout_factor`` (the belief carried from t-1). Arousal is the normalised
    entropy of the posterior over ``readout_factor``.
    """
    layout = _step_layout(model, readout_modality, readout_factor)
    emotion.utility(obs[layout.modality], layout.log_c)  # its checks of the outcome index
    return _readout(layout, prior, qs, obs)


@dataclass(frozen=True)
class _StepLayout:
    """What every step of one model needs, checked and laid out once (:func:`_step_layout`)."""

    modality: int
    factor: int
    a_readout: np.ndarray  # A_full[modality], (O_m, S_0, ..., S_{F-1})
    log_c: np.ndarray  # (O_m,)
    log_c_values: tuple[float, ...]  # the same, as Python floats (the utility of each outcome)
    log_num_states: float  # ln S of the readout factor (np.log's bits, as a Python float)
    controlled: int
    recursion: bool  # the model admits the exact recursion (given a known location)


def _step_layout(model: GenerativeModel, modality: int, factor: int) -> _StepLayout:
    """The checked layout of ``model`` for this readout (made once per model and indices)."""
    if type(modality) is not int or type(factor) is not int:  # True == 1 as a cache key
        _check_readout(model, modality, factor)
        modality, factor = int(modality), int(factor)
    return _cached_layout(model, modality, factor)


@lru_cache(maxsize=64)
def _cached_layout(model: GenerativeModel, modality: int, factor: int) -> _StepLayout:
    _check_readout(model, modality, factor)
    num_states = model.num_states[factor]
    if num_states < 2:
        raise ValueError(f"arousal needs at least two object states, got {num_states}")
    return _StepLayout(
        modality=modality,
        factor=factor,
        a_readout=model.A_full[modality],
        log_c=model.log_C[modality],
        log_c_values=tuple(model.log_C[modality].tolist()),
        log_num_states=float(np.log(num_states)),
        controlled=int(np.argmax(model.num_controls)),
        recursion=recursion_blocker_of_model(model) is None,
    )


def _readout(
    layout: _StepLayout, prior: Sequence[np.ndarray], qs: Sequence[np.ndarray], obs: Sequence[int]
) -> Readout:
    """:func:`read_affect` on a checked layout: the same operations, scalars kept scalar."""
    m, f = layout.modality, layout.factor
    p_outcome = layout.a_readout
    for g in range(len(qs) - 1, -1, -1):  # contract the state axes, last factor first
        p_outcome = p_outcome @ (prior[g] if g == f else qs[g])
    u = layout.log_c_values[obs[m]]  # emotion.utility's bits; obs was checked by inference
    eu = float(p_outcome @ layout.log_c)
    valence = u - eu
    q = qs[f]
    if (
        type(q) is np.ndarray
        and q.dtype == np.float64
        and q.ndim == 1
        and q.size <= _KERNEL_ENTROPY_SIZE
        and q.flags.c_contiguous
        and q.flags.writeable
    ):  # emotion.entropy's logs, then the rest compiled
        log_q = np.log(np.where(q > 0, q, 1.0))
        h, a, radius, angle, label = readout_kernel(
            q, log_q, valence, layout.log_num_states, _SECTOR_EDGES, emotion.ORIGIN_RADIUS
        )
        if label >= 0:
            return Readout(u, eu, valence, h, a, radius, angle, emotion.LABELS[label])
    h = float(emotion.entropy(q))
    a = 2.0 * h / layout.log_num_states - 1.0  # Python floats: numpy scalars' bits
    radius, angle, label = emotion.polar_label(valence, a)  # raises for a non-finite angle
    return Readout(u, eu, valence, h, a, radius, angle, label)


_KERNEL_ENTROPY_SIZE = 128  # numpy sums up to this many terms as one pairwise block
_SECTOR_EDGES = np.array(emotion.SECTOR_UPPER_EDGES_DEG, dtype=np.float64)


@kernel
def readout_kernel(q, log_q, valence, log_num_states, edges, origin_radius):
    """Entropy, arousal, polar form and label of one step with numpy's bits.

    ``h = -sum(q * log_q)`` as :func:`~social_affect.emotion.entropy` sums it (numpy's
    pairwise summation of one block: up to 7 terms from left to right, else 8 accumulators
    combined in pairs, then the rest), ``a = 2 h / ln S - 1``, then
    :func:`~social_affect.emotion.polar_label`: ``hypot``, ``atan2``, degrees as
    ``x * (180 / pi)``, the floating modulo, the origin and 360-degree cases, and the sector
    by counting the upper edges at or below the angle (``bisect_right``).

    Parameters
    ----------
    q, log_q : np.ndarray, shape (S,), S <= 128
        The readout factor's posterior and ``ln`` of it (0 where q is 0).
    valence, log_num_states, origin_radius : float
    edges : np.ndarray, shape (L,)
        :data:`~social_affect.emotion.SECTOR_UPPER_EDGES_DEG`.

    Returns
    -------
    h, a, radius, angle : float
    label : int
        Index into :data:`~social_affect.emotion.LABELS`; -1 for a non-finite angle.
    """
    n = q.shape[0]
    if n < 8:
        total = 0.0
        for i in range(n):
            total += q[i] * log_q[i]
    else:
        r = q[:8] * log_q[:8]
        i = 8
        while i < n - n % 8:
            for j in range(8):
                r[j] += q[i + j] * log_q[i + j]
            i += 8
        total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        for rest in range(i, n):
            total += q[rest] * log_q[rest]
    h = -total
    a = 2.0 * h / log_num_states - 1.0
    radius = np.hypot(valence, a)
    angle = (np.arctan2(a, valence) * (180.0 / np.pi)) % 360.0
    if angle >= 360.0 or radius < origin_radius:
        angle = 0.0
    if not np.isfinite(angle):
        return h, a, radius, angle, -1
    label = 0
    for edge in edges:
        if edge <= angle:
            label += 1
    return h, a, radius, angle, label % edges.shape[0]


def agent_step(
    model: GenerativeModel,
    agent: AgentSpec,
    prior: Sequence[np.ndarray],
    obs: Sequence[int],
    rng: np.random.Generator,
    *,
    planner: str = "auto",
    readout_modality: int = READOUT_MODALITY,
    readout_factor: int = READOUT_FACTOR,
) -> AgentStep:
    """Infer the posterior, read affect, plan and choose the next move.

    Parameters
    ----------
    model : GenerativeModel
        A, B, C, D (for a search, :func:`social_affect.scenarios.search_model` of ``agent``).
    agent : AgentSpec
        The planning and selection settings used here: ``horizon``, ``gamma``, ``alpha``,
        ``selection`` (the model already holds the prior, detection and preference).
    prior : sequence of np.ndarray
        Belief before this observation (D at t = 0, else :func:`next_prior`).
    obs : sequence of int
        One outcome index per modality.
    rng : np.random.Generator
        Used by stochastic selection only.
    planner : {"auto", "enumerate", "recursion"}
        The exact recursion where it applies, else enumeration; always the reference
        enumerator; or the recursion (an error where it does not apply).
    readout_modality, readout_factor : int
        The modality whose preferences give utility and the factor whose entropy gives
        arousal (the search model's visibility and object).

    Notes
    -----
    The model's checks and tables are made once per model (:func:`_step_layout`,
    :func:`social_affect.planning.node_tables`); each step checks its prior and observation
    and runs the recursion without re-checking what ``agent`` already guarantees. On the
    search model the step is a few compiled calls with the bits of the numpy code they
    replace: the posterior (:func:`~social_affect.inference.posterior_kernel`), the readout
    (:func:`readout_kernel`) and the plan with the choice of move
    (:func:`~social_affect.planning.fused.fused_step_kernel`); the stochastic choice's one
    uniform draw is taken before planning.
    """
    if planner not in PLANNERS:
        raise ValueError(f"planner must be one of {PLANNERS}, got {planner!r}")
    if agent.precision != "fixed":
        raise ValueError(
            f"agent_step plans at the fixed precision gamma; precision = {agent.precision!r} "
            "carries beta from step to step: use social_affect.social.reference_step or the "
            "population step"
        )
    layout = _step_layout(model, readout_modality, readout_factor)
    prior, qs = posterior_marginals(model, prior, obs)
    readout = _readout(layout, prior, qs, obs)
    if agent.selection == "deterministic":
        mode, draw = SELECT_BEST, 0.0
    elif not isinstance(rng, np.random.Generator):
        raise TypeError("stochastic selection needs rng=np.random.Generator")
    else:  # the step's one draw, taken before planning (nothing else draws in between)
        mode, draw = SELECT_DRAW, rng.random()
    found = None
    if planner != "enumerate" and layout.recursion:
        found = recursion_choice(model, qs, agent.horizon, agent.gamma, mode, agent.alpha, draw)
    if found is None:  # enumeration, or an error for planner="recursion"
        per_factor = action_marginals(model, qs, agent.horizon, agent.gamma, method=planner)
        marginal, action = per_factor[layout.controlled], -1
    else:
        marginal, action = found
    if action < 0:  # not chosen by the planner's kernel
        if mode == SELECT_BEST:
            action = best_control(marginal)
        else:
            action = draw_control(marginal, agent.alpha, draw)
    return AgentStep(qs=qs, readout=readout, marginal=marginal, action=action)


def next_prior(
    model: GenerativeModel, qs: Sequence[np.ndarray], action: int
) -> tuple[np.ndarray, ...]:
    """The prior for the next step: ``qs`` pushed through B under the chosen move."""
    controlled = _controlled_factor(model)
    actions = [action if f == controlled else 0 for f in range(len(model.B))]
    return predict(model, qs, actions)


@lru_cache(maxsize=64)
def _controlled_factor(model: GenerativeModel) -> int:
    """The factor with the most controls (the first of them), once per model."""
    return int(np.argmax(model.num_controls))
