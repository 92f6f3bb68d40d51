"""Actions of the shared search world: their spaces, and checking what agents send.

An action is "go to k" for a node index k (``Discrete(N)``) or, with displays, the pair
(move target, displayed label) (``MultiDiscrete([N, K])``). :func:`parse_action` checks one
agent's action and names the agent in its error; :func:`parse_actions` checks every live
agent's at once (vectorised when all are well formed). Both the parallel shell and its AEC
form (:mod:`envs.social_search_env`) check actions here.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from .config import NUM_LABELS, SocialSearchConfig

_INT_TYPES = (int, np.integer)
_BOOL_TYPES = (bool, np.bool_)
_DTYPE = operator.attrgetter("dtype")


def action_space(config: SocialSearchConfig) -> spaces.Space:
    """One agent's action space: ``Discrete(N)``, or ``MultiDiscrete([N, K])`` with displays."""
    if config.displays:
        return spaces.MultiDiscrete(np.array([config.num_nodes, NUM_LABELS]))
    return spaces.Discrete(config.num_nodes)


def mask_space(config: SocialSearchConfig) -> spaces.Space:
    """Gymnasium's sampling-mask form: one int8 0/1 vector per discrete action part."""
    moves = spaces.Box(low=0, high=1, shape=(config.num_nodes,), dtype=np.int8)
    if not config.displays:
        return moves
    labels = spaces.Box(low=0, high=1, shape=(NUM_LABELS,), dtype=np.int8)
    return spaces.Tuple((moves, labels))


def allowed_actions(config: SocialSearchConfig) -> str:
    """What one agent's action may be, in words (for error messages)."""
    num_nodes = config.num_nodes
    if config.displays:
        return (
            f"a pair (move target in 0..{num_nodes - 1}, displayed label in "
            f"0..{NUM_LABELS - 1}), MultiDiscrete([{num_nodes}, {NUM_LABELS}])"
        )
    return f"an integer move target in 0..{num_nodes - 1}, Discrete({num_nodes})"


def parse_action(config: SocialSearchConfig, agent: str, value: Any) -> int | tuple[int, int]:
    """One agent's action as a move (displays off) or a (move, label) pair (displays on).

    Python and numpy integers are accepted; booleans, floats, strings and wrong shapes are not.

    Raises
    ------
    ValueError
        Naming ``agent``, what is allowed and the value given.
    """
    num_nodes = config.num_nodes
    bad = ValueError(
        f"invalid action for {agent!r}: expected {allowed_actions(config)}, got {value!r}"
    )
    if config.displays:
        if isinstance(value, np.ndarray):
            if value.shape != (2,) or value.dtype.kind not in "iu":
                raise bad
            move, label = value.tolist()
        elif isinstance(value, list | tuple) and len(value) == 2:
            if not all(_is_int(x) for x in value):
                raise bad
            move, label = (int(x) for x in value)
        else:
            raise bad
        if not (0 <= move < num_nodes and 0 <= label < NUM_LABELS):
            raise bad
        return move, label
    if isinstance(value, np.ndarray):
        if value.shape != () or value.dtype.kind not in "iu":
            raise bad
        value = value.item()
    if not _is_int(value) or not 0 <= value < num_nodes:
        raise bad
    return int(value)


def _is_int(value: Any) -> bool:
    return isinstance(value, _INT_TYPES) and not isinstance(value, _BOOL_TYPES)


def _parse_all_at_once(values: list[Any], displays: bool, num_nodes: int) -> np.ndarray | None:
    """All actions as one int64 array if every one is valid, else None (then check each).

    Vectorised: one ``np.asarray`` and range check over all agents; the per-value Python work
    is a ``type`` lookup, so booleans and floats cannot slip through numpy's type promotion.
    """
    types = set(map(type, values))
    if displays:
        if types != {np.ndarray}:
            return None  # lists/tuples, or junk: the careful per-agent path decides
        if any(dtype.kind not in "iu" for dtype in set(map(_DTYPE, values))):
            return None
        try:
            array = np.asarray(values)
        except ValueError:  # ragged shapes
            return None
        if array.shape != (len(values), 2):
            return None
        if len(values) and (
            array.min() < 0 or array[:, 0].max() >= num_nodes or array[:, 1].max() >= NUM_LABELS
        ):
            return None
        return array.astype(np.int64, copy=False)
    if not all(issubclass(t, _INT_TYPES) and not issubclass(t, _BOOL_TYPES) for t in types):
        return None
    try:
        array = np.asarray(values)
    except OverflowError:
        return None
    if array.dtype.kind not in "iu" or array.shape != (len(values),):
        return None
    if len(values) and (array.min() < 0 or array.max() >= num_nodes):
        return None
    return array.astype(np.int64, copy=False)


def parse_actions(
    config: SocialSearchConfig, agents: Sequence[str], values: list[Any]
) -> np.ndarray:
    """Every given action checked, as int64: shape (m,) moves, or (m, 2) (move, label) pairs.

    One vectorised check when all are well formed; otherwise each is checked in turn, so the
    error names the first bad agent.

    Raises
    ------
    ValueError
        As :func:`parse_action`.
    """
    parsed = _parse_all_at_once(values, config.displays, config.num_nodes)
    if parsed is None:
        parsed = np.array(
            [parse_action(config, a, v) for a, v in zip(agents, values, strict=True)],
            dtype=np.int64,
        )
    return parsed


__all__ = ["action_space", "allowed_actions", "mask_space", "parse_action", "parse_actions"]
