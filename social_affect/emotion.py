"""The circumplex emotion readout: valence, arousal, polar form and labels.

Scalars or arrays in, the same out; numpy only. The formulas (docs/design.md, "Emotion
readout"):

* utility ``U = log P(o_t | C)`` of the observed visibility outcome;
* expected utility ``EU = sum_o P(o | location_t, prior predictive) log P(o | C)``;
* valence ``V = U - EU``;
* arousal ``A = 2 H[Q(object | o_<=t)] / ln(S_object) - 1`` in [-1, 1];
* ``r = hypot(V, A)``, ``theta = atan2(A, V) mod 360`` degrees;
* eight half-open sectors ``[c - 22.5, c + 22.5)`` around the label centres below.

Ranges. Own arousal lies in [-1, 1]; own valence in ``[-g, g]`` for a preference gap of g nats
(g = 1 in the paper: [-1, 1]). A *felt* point under contagion keeps the agent's own radius
``r`` and turns towards the seen direction, so each felt coordinate lies in ``[-r, r]``:
felt arousal can exceed 1 in magnitude (up to about 3.9 at a preference of 5).

The origin. A point with ``r < ORIGIN_RADIUS`` (exactly 0, or a rounding residue of a
cancellation such as contagion at λ = 0.5 towards the opposite label) has no direction.
:func:`polar` gives it ``theta = 0`` whatever the signs of its zeros, so its label is
:data:`ORIGIN_LABEL` ("happy", the sector of theta = 0) by convention, not by feeling: the
display space has the eight labels only. Read such rows (``radius`` < ``ORIGIN_RADIUS``) as
neutral; the metrics count them in ``attrs["origin"]``.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

# The tick labels of the paper's circumplex plots, counter-clockwise from positive valence.
LABEL_CENTRES_DEG: tuple[tuple[str, float], ...] = (
    ("happy", 0.0),
    ("excited", 45.0),
    ("alert", 90.0),
    ("angry", 135.0),
    ("sad", 180.0),
    ("depressed", 225.0),
    ("calm", 270.0),
    ("relaxed", 315.0),
)
LABELS: tuple[str, ...] = tuple(name for name, _ in LABEL_CENTRES_DEG)
SECTOR_WIDTH_DEG: float = 360.0 / len(LABELS)
SECTOR_UPPER_EDGES_DEG: np.ndarray = np.array(
    [centre + SECTOR_WIDTH_DEG / 2.0 for _, centre in LABEL_CENTRES_DEG]
)  # 22.5, 67.5, ..., 337.5: sector i is [edge[i-1], edge[i]), happy wraps around 0


ORIGIN_RADIUS: float = 1e-12
"""Radii below this are the origin: no direction, angle 0, :data:`ORIGIN_LABEL`.

V and A are O(1) sums of a few terms, so a cancellation leaves a residue near 1e-16; any
genuine reading lies far above 1e-12."""
ORIGIN_LABEL: str = LABELS[0]
"""The label of the origin by convention: that of theta = 0 ("happy"); see the module notes."""


def log_softmax(x: np.ndarray) -> np.ndarray:
    """``log softmax(x)`` along the last axis, computed stably."""
    x = np.asarray(x, dtype=float)
    shifted = x - x.max(axis=-1, keepdims=True)
    return shifted - np.log(np.exp(shifted).sum(axis=-1, keepdims=True))


def utility(outcome: np.ndarray | int, log_c: np.ndarray) -> np.ndarray:
    """``U = log P(o | C)`` for observed outcome indices.

    Parameters
    ----------
    outcome : int or array of int
        Observed outcome index (0 = visible, 1 = not visible for the paper's modality).
    log_c : np.ndarray, shape (O,)
        Log preferences ``log_softmax(C)``.
    """
    outcome = np.asarray(outcome)
    if not np.issubdtype(outcome.dtype, np.integer):  # a bool would act as a mask
        raise ValueError(f"outcome must be an integer index (or array of them), got {outcome!r}")
    return np.asarray(log_c, dtype=float)[outcome]


def expected_utility(p_outcome: np.ndarray, log_c: np.ndarray) -> np.ndarray:
    """``EU = sum_o P(o) log P(o | C)``.

    Parameters
    ----------
    p_outcome : np.ndarray, shape (..., O)
        Predicted outcome distribution(s).
    log_c : np.ndarray, shape (O,)
    """
    return np.asarray(p_outcome, dtype=float) @ np.asarray(log_c, dtype=float)


def valence(outcome: np.ndarray | int, p_outcome: np.ndarray, log_c: np.ndarray) -> np.ndarray:
    """``V = U - EU``: how much better (> 0) or worse (< 0) than expected an outcome is.

    Parameters
    ----------
    outcome : int or array of int, shape (...)
        Observed outcome index.
    p_outcome : np.ndarray, shape (..., O)
        The outcome distribution predicted before observing it.
    log_c : np.ndarray, shape (O,)
        Log preferences ``log_softmax(C)``.
    """
    return utility(outcome, log_c) - expected_utility(p_outcome, log_c)


def entropy(q: np.ndarray) -> np.ndarray:
    """Shannon entropy in nats along the last axis (``0 log 0 = 0``)."""
    q = np.asarray(q, dtype=float)
    log_q = np.log(np.where(q > 0, q, 1.0))  # ln 1 = 0 exactly where q = 0
    return -(q * log_q).sum(axis=-1)


def arousal(entropy_nats: np.ndarray | float, num_states: int) -> np.ndarray:
    """Signed, normalised arousal ``2 H / ln(S) - 1`` in [-1, 1].

    Raises
    ------
    ValueError
        If ``num_states < 2`` (ln S would be 0).
    """
    if num_states < 2:
        raise ValueError(f"arousal needs at least two object states, got {num_states}")
    return 2.0 * np.asarray(entropy_nats, dtype=float) / np.log(num_states) - 1.0


def polar(valence: np.ndarray, arousal_value: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Radius ``hypot(V, A)`` and four-quadrant angle ``atan2(A, V) mod 360`` in degrees.

    At the origin (``r < ORIGIN_RADIUS``) the angle is 0 by convention: atan2 would give 0 or
    180 degrees by the signs of the zeros (``atan2(0, -0) = 180``), or any angle for a
    rounding residue, so one point would read "happy" or "sad" by accident.
    """
    valence = np.asarray(valence, dtype=float)
    arousal_value = np.asarray(arousal_value, dtype=float)
    radius = np.hypot(valence, arousal_value)
    angle = np.mod(np.degrees(np.arctan2(arousal_value, valence)), 360.0)
    # mod of a tiny negative angle rounds to exactly 360.0; keep the range half-open
    angle = np.where((angle >= 360.0) | (radius < ORIGIN_RADIUS), 0.0, angle)
    return radius, angle


def label_index(
    angle_deg: np.ndarray | float, radius: np.ndarray | float | None = None
) -> np.ndarray:
    """Index into :data:`LABELS` of the half-open sector containing each angle.

    Parameters
    ----------
    angle_deg : float or array
        Angles in degrees (any finite value; taken mod 360).
    radius : float or array, optional
        The points' radii, broadcastable with the angles. Where ``radius < ORIGIN_RADIUS``
        the label is :data:`ORIGIN_LABEL` whatever the angle (for angles that did not come
        from :func:`polar`, which already gives the origin angle 0).
    """
    angle = np.asarray(angle_deg, dtype=float)
    if not np.all(np.isfinite(angle)):
        raise ValueError(f"angles must be finite to have a label, got {angle_deg!r}")
    if radius is not None:
        radius = np.asarray(radius, dtype=float)
        if np.any(np.isnan(radius)) or np.any(radius < 0):
            raise ValueError(f"radii must be non-negative numbers, got {radius!r}")
        angle = np.where(radius < ORIGIN_RADIUS, 0.0, angle)
    angle = np.mod(angle, 360.0)
    # compare against the exact sector edges: adding half a sector first would round
    # angles one ulp below an edge onto it
    return np.searchsorted(SECTOR_UPPER_EDGES_DEG, angle, side="right") % len(LABELS)


def label_of(angle_deg: float, radius: float | None = None) -> str:
    """The circumplex label of one angle in degrees (:data:`ORIGIN_LABEL` at the origin)."""
    return LABELS[int(label_index(angle_deg, radius))]


_EDGES: tuple[float, ...] = tuple(float(edge) for edge in SECTOR_UPPER_EDGES_DEG)


def polar_label(valence_value: float, arousal_value: float) -> tuple[float, float, str]:
    """:func:`polar` and :func:`label_of` of one point, as Python floats and a label.

    The same numpy operations on scalars (so the same bits) without the array handling;
    the sector is found by bisection over :data:`SECTOR_UPPER_EDGES_DEG`, which is
    ``searchsorted(..., side="right")``.
    """
    radius = np.hypot(valence_value, arousal_value)
    angle = np.mod(np.degrees(np.arctan2(arousal_value, valence_value)), 360.0)
    if angle >= 360.0 or radius < ORIGIN_RADIUS:
        angle = 0.0
    if not math.isfinite(angle):
        raise ValueError(f"angles must be finite to have a label, got {angle!r}")
    return float(radius), float(angle), LABELS[bisect.bisect_right(_EDGES, angle) % len(LABELS)]
