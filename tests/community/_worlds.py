"""Small terrains and checks shared by the community tests."""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Polygon

from colony.community.model import ColonyModel
from colony.terrain import Terrain, TerrainParams

SMALL = TerrainParams(
    width=400.0,
    height=400.0,
    circles=14,
    min_diameter=30.0,
    max_diameter=70.0,
    link_probability=0.5,
    min_gap=15.0,
    penetration=10.0,
    chain_gap=5.0,
    max_chain_length=4,
    points_per_diameter=0.3,
    min_point_distance=6.0,
)

MODEL_KW = {
    "foragers": 4,
    "speed": 3.0,
    "view_radius": 25.0,
    "food_patches": 4,
    "food_quantity": 6,
    "terrain": SMALL,
    "terrain_seed": 3,
    "max_steps": 400,
}


def square(cx: float, cy: float, half: float) -> list[tuple[float, float]]:
    """A counter-clockwise square."""
    return [
        (cx - half, cy - half),
        (cx + half, cy - half),
        (cx + half, cy + half),
        (cx - half, cy + half),
    ]


def one_box() -> Terrain:
    """A 200 x 200 terrain with one 60 x 60 square in the middle."""
    return Terrain.from_polygons([square(100.0, 100.0, 30.0)], 200.0, 200.0)


def walled() -> Terrain:
    """Four overlapping walls enclosing the square [300, 700]^2 of a 1000 x 1000 terrain.

    Overlapping obstacles are not a valid terrain (`Terrain.from_polygons` refuses them); built
    through the raw constructor, they make free space that the nest cannot reach.
    """
    walls = [
        [(250, 250), (750, 250), (750, 300), (250, 300)],
        [(250, 700), (750, 700), (750, 750), (250, 750)],
        [(250, 250), (300, 250), (300, 750), (250, 750)],
        [(700, 250), (750, 250), (750, 750), (700, 750)],
    ]
    rings = [np.array(w, dtype=np.float64) for w in walls]
    return Terrain._from_rings(rings, [Polygon(r) for r in rings], 1000.0, 1000.0, None)


def run(**kw) -> ColonyModel:
    """A model of `MODEL_KW` updated by ``kw``, run to its end."""
    model = ColonyModel(**{**MODEL_KW, **kw})
    while model.running:
        model.step()
    return model


def bad_steps(terrain: Terrain, track: np.ndarray, speed: float) -> list[str]:
    """Every step of a ``(steps + 1, 2)`` track that is too long or enters an obstacle.

    Two oracles: the terrain's exact test and shapely's (interior of the segment meets the
    interior of an obstacle).
    """
    problems = []
    steps = np.hypot(*(track[1:] - track[:-1]).T)
    for k in np.flatnonzero(steps > speed * (1 + 1e-9)).tolist():
        problems.append(f"step {k + 1} has length {steps[k]!r} > {speed}")
    moved = np.flatnonzero(steps > 0)
    a, b = track[moved], track[moved + 1]
    free = terrain.segments_free(a, b)
    for k in moved[~free].tolist():
        problems.append(f"step {k + 1} is not free (terrain)")
    if terrain.n_obstacles and len(moved):
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        tree = shapely.STRtree(list(terrain.obstacles))
        li, pi = tree.query(lines, predicate="intersects")
        for i, j in zip(li.tolist(), pi.tolist(), strict=True):
            if shapely.relate_pattern(lines[i], terrain.obstacles[j], "T********"):
                problems.append(f"step {int(moved[i]) + 1} enters obstacle {j} (shapely)")
    return problems


def free_point(terrain: Terrain, rng: np.random.Generator) -> tuple[float, float]:
    """A random point outside every obstacle."""
    while True:
        p = (float(rng.uniform(0, terrain.width)), float(rng.uniform(0, terrain.height)))
        if not terrain.contains(p):
            return p


def rel(a: float, b: float) -> float:
    """Relative difference."""
    return abs(a - b) / max(abs(b), 1e-300) if math.isfinite(b) else math.inf
