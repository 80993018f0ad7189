"""The generator's record of how a terrain was built (paper, figure 1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Construction"]


@dataclass(frozen=True, eq=False)
class Construction:
    """What the procedural generator did, kept for tests and figures.

    Attributes:
        circles: ``(m, 3)`` circles ``(cx, cy, radius)`` in the order they were added.
        circle_chain: ``(m,)`` chain id of each circle, or -1 for a standalone circle. A circle
            that starts a chain (the one a later circle attached to) carries the chain's id.
        circle_parent: ``(m,)`` index of the circle each chained circle attached to, or -1.
        failures: Number of circles given up on (each after the placement tries ran out).
        points: ``(N, 2)`` the points kept after the MRT rejection and the cleanup across
            circles of a chain.
        point_circle: ``(N,)`` circle index of each kept point.
        dropped_points: ``(D, 2)`` points removed by the chain cleanup (the paper's X points).
        groups: One array of point indices per obstacle, in obstacle order (after merging
            groups whose hulls met, see `colony.terrain.generator`).
        hull_k: The k at which each obstacle's hull succeeded.
    """

    circles: np.ndarray
    circle_chain: np.ndarray
    circle_parent: np.ndarray
    failures: int
    points: np.ndarray
    point_circle: np.ndarray
    dropped_points: np.ndarray
    groups: tuple[np.ndarray, ...]
    hull_k: tuple[int, ...]
