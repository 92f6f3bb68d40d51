"""One agent's settings, declared once: :class:`AgentSpec` and its prior, :class:`Prior`.

Every way of making an agent takes this one frozen value: the paper's scenarios
(:class:`social_affect.scenarios.SearchScenario` holds one), the single-agent step
(:func:`social_affect.agent.agent_step`), the reference social step and the batched population
(:mod:`social_affect.social`, :mod:`social_affect.population`), and the experiment files
(``[agents]`` keys are the field names below). Each field's rule lives in :data:`SETTINGS`, so a
setting is checked the same way wherever it is given; an experiment file reports a broken rule
with its own key path, a Python caller with the field name.

Adding a setting: add the field to :class:`AgentSpec` with its default and docs, add its rule
to :data:`SETTINGS`, and use it where it acts. The experiment files accept it at once
(``agents.<name>``), and the trace provenance records it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .emotion import log_softmax
from .learning import LEARNINGS
from .precision import PRECISIONS
from .validation import is_finite_number, is_integer

SELECTIONS: tuple[str, ...] = ("stochastic", "deterministic")
"""Action selection: sample ``softmax(alpha ln marginal)``, or take the argmax."""
STANDINS: tuple[str, ...] = ("self", "prior")
"""Whose belief a theory-of-mind observer simulates for the other: its own prior, or D."""
TOM_MODELS: tuple[str, ...] = ("tracked", "like_me")
"""How a theory-of-mind observer models the other's belief: tracked from the other's own
visits (:mod:`social_affect.tracked`), or its own stand-in (equation (1) of
:mod:`social_affect.social`)."""
DISPLAYS: tuple[str, ...] = ("honest", "random", "none")
"""What an agent shows with each move: its felt label, a uniform random label, or nothing."""
DISPLAY_SOURCES: tuple[str, ...] = ("felt", "mood")
"""Which point an honest displayer's label comes from: this step's felt point, or its mood."""
PRIOR_KINDS: tuple[str, ...] = ("uniform", "remembered", "given")
"""The forms of D: uniform, ``softmax(precision * onehot(remembered))``, or given values."""
MAX_CERTAIN_PRECISION = 700.0
"""Largest ``|precision|`` of a remembered prior at detection 1: ``exp(-700)`` ≈ 1e-304 is still
a positive float64, ``exp(-746)`` is 0."""
MAX_HORIZON = 100
"""Longest planning horizon H, as ``paper --horizon`` allows: 100 moves look more than twice
past the paper's longest run (44 rows). Each agent-step's planning costs O(H N (deg + 1))
(the backward recursion: H levels, each a sum over every node's successors), so time grows
linearly with H; without a bound a mistyped horizon would run for ever."""


@dataclass(frozen=True)
class Setting:
    """What one agent setting allows: a test of the value, its plain form and, in words, why.

    ``choices`` (a setting naming one of a few strings) and ``bool`` settings describe
    themselves with the caller's ``show``, so a file's errors can read as the file does.
    """

    accepts: Callable[[Any], bool]
    convert: Callable[[Any], Any]
    allowed: str = ""
    choices: tuple[str, ...] = ()

    def describe(self, show: Callable[[Any], str] = repr) -> str:
        """What the setting allows, in words (values written with ``show``)."""
        if self.choices:
            return "one of " + ", ".join(show(c) for c in self.choices)
        if self.convert is bool:
            return f"{show(True)} or {show(False)}"
        return self.allowed


def _number(test: Callable[[float], bool], allowed: str) -> Setting:
    return Setting(lambda v: is_finite_number(v) and test(float(v)), float, allowed)


def _choice(choices: tuple[str, ...]) -> Setting:
    return Setting(lambda v: isinstance(v, str) and v in choices, str, choices=choices)


SETTINGS: dict[str, Setting] = {
    "detection": _number(lambda x: 0.5 < x <= 1.0, "a number in (0.5, 1]"),
    "preference": _number(lambda x: True, "a finite number"),
    "horizon": Setting(
        lambda v: is_integer(v) and 1 <= v <= MAX_HORIZON, int, f"an integer in 1..{MAX_HORIZON}"
    ),
    "gamma": _number(lambda x: x > 0, "a number > 0"),
    "alpha": _number(lambda x: x > 0, "a number > 0"),
    "selection": _choice(SELECTIONS),
    "display": _choice(DISPLAYS),
    "tom": Setting(lambda v: isinstance(v, bool | np.bool_), bool),
    "tom_noise": _number(
        lambda x: 0.0 < x <= 1.0, "a number in (0, 1] (epsilon; 0 would make labels certain)"
    ),
    "tom_standin": _choice(STANDINS),
    "tom_model": _choice(TOM_MODELS),
    "contagion": _number(lambda x: 0.0 <= x <= 1.0, "a number in [0, 1]"),
    # affective precision (social_affect.precision)
    "precision": _choice(PRECISIONS),
    "precision_rate": _number(lambda x: x >= 0, "a number >= 0 (kappa)"),
    "precision_anchor": _number(lambda x: 0 <= x <= 1, "a number in [0, 1] (omega)"),
    "gamma_min": _number(lambda x: x > 0, "a number > 0"),
    "gamma_max": _number(lambda x: x > 0, "a number > 0"),
    # learning across episodes (social_affect.learning)
    "learning": _choice(LEARNINGS),
    "learning_rate": _number(lambda x: x >= 0, "a number >= 0 (eta)"),
    "learning_forget": _number(lambda x: 0 <= x < 1, "a number in [0, 1) (omega)"),
    # the mood (social_affect/mood.py)
    "mood_rate": _number(lambda x: 0.0 < x <= 1.0, "a number in (0, 1] (rho; 1 is no memory)"),
    "display_source": _choice(DISPLAY_SOURCES),
}
"""The rule of every scalar field of :class:`AgentSpec` (the prior has its own checks)."""


def setting(name: str, value: Any) -> Any:
    """``value`` of the agent setting ``name`` in its plain form (float, int, str or bool).

    Raises
    ------
    ValueError
        ``"<name> must be <what is allowed>, got <value>"``.
    """
    rule = SETTINGS[name]
    if not rule.accepts(value):
        raise ValueError(f"{name} must be {rule.describe()}, got {value!r}")
    return rule.convert(value)


def object_prior(
    num_nodes: int, absent_state: bool, remembered_node: int | None, precision: float
) -> np.ndarray:
    """Prior D over the object factor, shape ``(N + absent_state,)``.

    Uniform when ``remembered_node`` is None, else ``softmax(precision * onehot(k))``.
    """
    num_object = num_nodes + int(absent_state)
    if num_object < 2:
        raise ValueError(f"the object factor needs at least two states, got {num_object}")
    if remembered_node is None:
        return np.full(num_object, 1.0 / num_object)
    if not 0 <= remembered_node < num_nodes:
        raise ValueError(
            f"remembered_node must be a node in 0..{num_nodes - 1}, got {remembered_node}"
        )
    logits = np.zeros(num_object)
    logits[remembered_node] = precision
    weights = np.exp(logits - logits.max())
    return weights / weights.sum()


@dataclass(frozen=True)
class Prior:
    """The prior D over an agent's object factor.

    Attributes
    ----------
    kind : {"uniform", "remembered", "given"}
        Uniform over the object states; a remembered node,
        ``softmax(precision * onehot(remembered))``; or the probabilities in ``values``.
    remembered : int or None
        The remembered node (``kind == "remembered"`` only).
    precision : float
        Logit gap of the remembered node.
    absent_state : bool
        Whether the object factor has the "absent" state (last, index N).
    values : tuple of float
        D itself (``kind == "given"`` only), of length ``N + absent_state``.

    Experiment files write the uniform forms as ``"uniform"`` (with the absent state) and
    ``"uniform_no_absent"``, and a remembered node as ``{ remembered = k, precision = 5 }``.
    """

    kind: str = "uniform"
    remembered: int | None = None
    precision: float = 5.0
    absent_state: bool = True
    values: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in PRIOR_KINDS:
            raise ValueError(f"prior kind must be one of {PRIOR_KINDS}, got {self.kind!r}")
        if not isinstance(self.absent_state, bool | np.bool_):
            raise ValueError(f"absent_state must be True or False, got {self.absent_state!r}")
        object.__setattr__(self, "absent_state", bool(self.absent_state))
        if (self.kind == "remembered") != (self.remembered is not None):
            raise ValueError(
                "a remembered prior needs a node (remembered = k), and only it takes one; "
                f"got kind {self.kind!r} with remembered={self.remembered!r}"
            )
        if self.remembered is not None and (not is_integer(self.remembered) or self.remembered < 0):
            raise ValueError(f"remembered must be a node index >= 0, got {self.remembered!r}")
        if self.remembered is not None:
            object.__setattr__(self, "remembered", int(self.remembered))
        if not is_finite_number(self.precision):
            raise ValueError(f"prior precision must be a finite number, got {self.precision!r}")
        object.__setattr__(self, "precision", float(self.precision))
        if (self.kind == "given") != (len(self.values) > 0):
            raise ValueError("a given prior needs its values, and only it takes them")
        if self.kind == "given":
            D = np.asarray(self.values, dtype=float)
            if D.ndim != 1 or D.size < 2:
                raise ValueError(
                    f"D must be a vector of at least 2 object states, got shape {D.shape}"
                )
            if not np.all(np.isfinite(D)) or (D < 0).any() or abs(float(D.sum()) - 1.0) > 1e-9:
                raise ValueError(
                    f"D must be finite, non-negative and sum to 1 (within 1e-9), got {D!r}"
                )
            object.__setattr__(self, "values", tuple(float(x) for x in D))

    @classmethod
    def given(cls, D: Any, absent_state: bool) -> Prior:
        """A prior with the probabilities ``D``, shape ``(N + absent_state,)``."""
        D = np.asarray(D, dtype=float)
        if D.ndim != 1:
            raise ValueError(f"D must be a vector of at least 2 object states, got shape {D.shape}")
        return cls(kind="given", values=tuple(D), absent_state=absent_state)

    def num_states(self, num_nodes: int) -> int:
        """S, the number of object states on an N-node world."""
        return num_nodes + int(self.absent_state)

    def vector(self, num_nodes: int) -> np.ndarray:
        """D, shape ``(N + absent_state,)``.

        Raises
        ------
        ValueError
            When the remembered node is not in the graph, or given values do not fit it.
        """
        if self.kind == "given":
            D = np.array(self.values)
            if D.size != self.num_states(num_nodes):
                raise ValueError(
                    f"D has {D.size} states; a {num_nodes}-node world with "
                    f"absent_state={self.absent_state} needs {self.num_states(num_nodes)}"
                )
            return D
        return object_prior(num_nodes, self.absent_state, self.remembered, self.precision)

    def as_value(self) -> str | dict[str, Any] | list[float]:
        """The experiment file's form: a name, a ``{remembered, ...}`` table or the values."""
        if self.kind == "uniform":
            return "uniform" if self.absent_state else "uniform_no_absent"
        if self.kind == "given":
            return list(self.values)
        return {
            "remembered": self.remembered,
            "precision": float(self.precision),
            "absent_state": self.absent_state,
        }


@dataclass(frozen=True)
class AgentSpec:
    """One agent's model and settings: everything that makes one searcher differ from another.

    Attributes
    ----------
    prior : Prior
        D over the object factor, and whether that factor has an "absent" state.
    detection : float
        ``p = P(visible | agent on the object)`` in the agent's model, in (0.5, 1].
    preference : float
        ``C = [preference, 0]``: logits over (visible, not visible).
    horizon : int
        Planning horizon H >= 1.
    gamma, alpha : float
        Policy and action precision (> 0).
    selection : {"stochastic", "deterministic"}
        Sample ``softmax(alpha ln marginal)``, or take the argmax (lowest index among ties).
    display : {"honest", "random", "none"}
        What the agent shows with each move: its felt label, a uniform random label, or
        nothing (``none`` turns the environment's displays off and so applies to everyone).
    tom : bool
        Theory of mind: read each seen label as evidence about the object.
    tom_noise : float
        ε in (0, 1]: the chance that a shown label is uniform rather than the felt one.
    tom_standin : {"self", "prior"}
        The other's belief the like-me reader simulates: its own prior this step, or D.
    tom_model : {"tracked", "like_me"}
        How the observer models the other's belief: ``tracked`` (the default), from the
        other's own visits that the observer saw (each sender's belief under each hypothesis
        of where the object is, :mod:`social_affect.tracked`), or ``like_me``, the naive
        stand-in of ``tom_standin`` (:mod:`social_affect.social`, equation (1)), kept for
        comparison. Acts only with ``tom``. Against the exact posterior on small worlds
        whose senders stay on the object once they see it, as the population's searchers
        do, the tracked reader is the closer one, with senders out of sight too; against
        senders who move whatever they saw it is not, and with the object absent its
        readers, reading readers, grow sure of a node where it is not
        (``benchmarks/tom_exact.py``, ``benchmarks/echo.py --absent``).
    contagion : float
        λ in [0, 1]: the felt point is ``(1 - λ) own + λ seen``.
    precision : {"fixed", "affective_charge", "valence"}
        How the policy precision is set (:mod:`social_affect.precision`): the constant
        ``gamma``; ``1 / beta`` with beta driven by affective charge; or driven by felt valence.
    precision_rate : float
        κ >= 0: ``beta <- beta - κ drive + ω (beta_0 - beta)`` after each outcome (not used
        when ``fixed``).
    precision_anchor : float
        ω in [0, 1]: the pull of beta back to its prior ``beta_0 = 1 / gamma`` per step (the
        prior term of Friston et al. 2017's precision update; SPM's step is ω = κ = 1/2).
        0, the default, is the unanchored update.
    gamma_min, gamma_max : float
        Bounds ``0 < gamma_min <= gamma_max`` on the updated precision; ``gamma`` is its
        initial value and must lie within them unless ``precision = "fixed"``.
    learning : {"fixed", "valence"}
        The learning rate of each episode (:mod:`social_affect.learning`): ``learning_rate``,
        or ``learning_rate (1 - tanh(V_e))`` with V_e the episode's summed felt valence.
    learning_rate : float
        η >= 0: Dirichlet counts over the object take ``η q_final`` at each episode's end
        (0, the default, learns nothing: every episode starts from D).
    learning_forget : float
        ω in [0, 1): old counts decay by ``1 - ω`` per episode.
    mood_rate : float
        ρ in (0, 1]: the mood is ``m_t = (1 - ρ) m_{t-1} + ρ felt_t`` on the circumplex, with
        ``m_0 = felt_0`` (:mod:`social_affect.mood`). ρ = 1 makes the mood the felt point.
    display_source : {"felt", "mood"}
        Whether an honest displayer shows the label of its felt point or of its mood. A
        theory-of-mind reader still explains a shown label as the sender's felt one (it does
        not model the sender's mood).

    The defaults are the paper's agent (H = 4, γ = α = 16, detection 0.95, a one-nat
    preference, a uniform prior with the absent state), alone (no theory of mind, no
    contagion).
    """

    prior: Prior = Prior()
    detection: float = 0.95
    preference: float = 1.0
    horizon: int = 4
    gamma: float = 16.0
    alpha: float = 16.0
    selection: str = "stochastic"
    display: str = "honest"
    tom: bool = False
    tom_noise: float = 0.1
    tom_standin: str = "self"
    tom_model: str = "tracked"
    contagion: float = 0.0
    # affective precision (social_affect.precision)
    precision: str = "fixed"
    precision_rate: float = 0.01
    precision_anchor: float = 0.0
    gamma_min: float = 1.0
    gamma_max: float = 64.0
    # learning across episodes (social_affect.learning)
    learning: str = "fixed"
    learning_rate: float = 0.0
    learning_forget: float = 0.0
    mood_rate: float = 1.0
    display_source: str = "felt"

    def __post_init__(self) -> None:
        if not isinstance(self.prior, Prior):
            raise ValueError(f"prior must be a Prior, got {type(self.prior).__name__}")
        for name in SETTINGS:
            object.__setattr__(self, name, setting(name, getattr(self, name)))
        self._check_precision()
        if self.prior_underflows():
            raise ValueError(
                f"prior precision must be within ±{MAX_CERTAIN_PRECISION:g} with detection = 1, "
                f"got {self.prior.precision:g}: beyond it exp(-|precision|) underflows, D is "
                "exactly 0 at some states and an observation there has zero probability (use "
                "detection < 1 or a smaller precision)"
            )

    def _check_precision(self) -> None:
        """The bounds of the updated precision, and gamma (its start) within them."""
        if self.gamma_min > self.gamma_max:
            raise ValueError(
                f"gamma_min must be <= gamma_max, got gamma_min = {self.gamma_min:g} and "
                f"gamma_max = {self.gamma_max:g}"
            )
        if self.precision != "fixed" and not self.gamma_min <= self.gamma <= self.gamma_max:
            raise ValueError(
                f"gamma (the initial precision) must lie in [gamma_min, gamma_max] = "
                f"[{self.gamma_min:g}, {self.gamma_max:g}] with precision = "
                f"{self.precision!r}, got {self.gamma:g}"
            )

    def prior_underflows(self) -> bool:
        """Whether D holds an exact 0 that, at detection 1, makes an outcome impossible.

        A remembered prior of ``|precision|`` past :data:`MAX_CERTAIN_PRECISION` stores
        ``exp(-|precision|)`` as 0 in float64; with detection 1 a miss (or a sighting) there
        then has zero probability and the first step fails. Below detection 1 no outcome
        rules a state out, so such a prior still runs.
        """
        return (
            self.detection == 1.0
            and self.prior.kind == "remembered"
            and abs(self.prior.precision) > MAX_CERTAIN_PRECISION
        )

    @property
    def log_c(self) -> np.ndarray:
        """``ln P(o | C)`` over (visible, not visible), shape (2,)."""
        return log_softmax(np.array([self.preference, 0.0]))

    def never_seeing_is_impossible(self) -> bool:
        """Whether an absent object contradicts this model: detection 1, no absent state.

        The agent would visit every node, miss everywhere, and meet an observation its model
        calls impossible; worlds without the object refuse such an agent.
        """
        return self.detection == 1.0 and not self.prior.absent_state

    def as_dict(self) -> dict[str, Any]:
        """The experiment file's field names and plain values (numbers never booleans)."""
        return {f.name: plain_value(self, f.name) for f in fields(AgentSpec)}


FIELDS: tuple[str, ...] = tuple(f.name for f in fields(AgentSpec))
"""The names of every agent setting, in declaration order (``[agents]`` keys)."""
assert set(FIELDS) == {"prior", *SETTINGS}


def plain_value(spec: AgentSpec, name: str) -> Any:
    """Field ``name`` of ``spec`` as a file writes it (the prior's TOML form)."""
    value = getattr(spec, name)
    if name == "prior":
        return value.as_value()
    return SETTINGS[name].convert(value)
