"""Batched emotional contagion: the seen labels pull each agent's own point (social.py).

Every seen label pulls, whether or not the observer has theory of mind: the felt point is
``(1 - λ) own + λ |own| u / R`` towards the mean ``u`` of the seen labels' unit vectors (of
length R), unless no label was seen or their pull cancels (R below ``NO_PULL_RESULTANT``).
"""

from __future__ import annotations

import numpy as np

from ..social import LABEL_UNIT_VECTORS, NO_PULL_RESULTANT, NUM_LABELS


def felt_point(
    own_valence: np.ndarray,
    own_arousal: np.ndarray,
    label_cells: np.ndarray,
    strength: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The felt (valence, arousal) of a group's agents after contagion.

    Parameters
    ----------
    own_valence, own_arousal : np.ndarray, shape (g,)
        The own point.
    label_cells : np.ndarray, shape (m,), int
        ``observer row * NUM_LABELS + label`` of each label the group's agents saw.
    strength : np.ndarray, shape (g,)
        λ of each agent.

    Returns
    -------
    valence, arousal : np.ndarray, shape (g,)
        The own arrays themselves when no agent is pulled, else fresh ones.
    """
    num_rows = own_valence.size
    per_label = np.bincount(label_cells, minlength=num_rows * NUM_LABELS).reshape(
        num_rows, NUM_LABELS
    )
    count = per_label.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_cos = (per_label * LABEL_UNIT_VECTORS[:, 0]).sum(axis=1) / count
        mean_sin = (per_label * LABEL_UNIT_VECTORS[:, 1]).sum(axis=1) / count
    resultant = np.hypot(mean_cos, mean_sin)
    pull = (count > 0) & (resultant >= NO_PULL_RESULTANT)
    if not pull.any():
        return own_valence, own_arousal
    scale = np.hypot(own_valence[pull], own_arousal[pull]) / resultant[pull]
    lam = strength[pull]
    valence, arousal = own_valence.copy(), own_arousal.copy()
    valence[pull] = (1.0 - lam) * own_valence[pull] + lam * (scale * mean_cos[pull])
    arousal[pull] = (1.0 - lam) * own_arousal[pull] + lam * (scale * mean_sin[pull])
    return valence, arousal
