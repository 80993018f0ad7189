"""Random terrains for tests, independent of the paper's generator.

Obstacles are star-shaped polygons, one per cell of a coarse layout grid, kept well inside their
cell so that they never meet: triangles, polygons of 20+ vertices, and very concave ones (radii
alternating between long and short spikes). With ``snap`` the coordinates are rounded to a coarse
lattice, which produces the degenerate cases floating-point code gets wrong: collinear vertices,
horizontal and vertical edges, vertices on tile borders.
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import Polygon

from colony.terrain import Terrain

__all__ = ["random_polygons", "random_terrain"]


def _star(rng: np.random.Generator, cx: float, cy: float, reach: float, kind: str) -> np.ndarray:
    if kind == "triangle":
        n = 3
    elif kind == "big":
        n = int(rng.integers(20, 60))
    else:
        n = int(rng.integers(4, 24))
    # Strictly increasing angles around the centre make a simple star-shaped polygon.
    angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    angles += np.linspace(0, 1e-3, n)  # no two equal angles
    if kind == "spiky":
        radii = np.where(np.arange(n) % 2 == 0, 1.0, rng.uniform(0.1, 0.35, n)) * reach
    elif kind == "big":
        radii = rng.uniform(0.75, 1.0, n) * reach
    else:
        radii = rng.uniform(0.3, 1.0, n) * reach
    return np.stack([cx + radii * np.cos(angles), cy + radii * np.sin(angles)], axis=1)


def random_polygons(
    rng: np.random.Generator,
    width: float,
    height: float,
    cells: int = 6,
    fill: float = 0.75,
    snap: float | None = None,
) -> list[Polygon]:
    """Disjoint random polygons in ``[0, width] x [0, height]``, at most one per layout cell.

    Args:
        rng: Random generator.
        width: Terrain width.
        height: Terrain height.
        cells: Layout cells per side.
        fill: Probability that a cell holds an obstacle.
        snap: If given, round every coordinate to a multiple of it (invalid results are dropped).

    Returns:
        Valid polygons, pairwise disjoint.
    """
    cw, ch = width / cells, height / cells
    kinds = ["triangle", "plain", "plain", "spiky", "big"]
    polys: list[Polygon] = []
    for i in range(cells):
        for j in range(cells):
            if rng.random() > fill:
                continue
            kind = kinds[int(rng.integers(len(kinds)))]
            # The star stays within 0.45 of the cell from its centre: cells keep a gap.
            reach = 0.45 * min(cw, ch) * rng.uniform(0.6, 1.0)
            cx = (i + 0.5) * cw + rng.uniform(-1, 1) * (0.5 * cw - reach) * 0.9
            cy = (j + 0.5) * ch + rng.uniform(-1, 1) * (0.5 * ch - reach) * 0.9
            ring = _star(rng, cx, cy, reach, kind)
            if snap:
                ring = np.round(ring / snap) * snap
                keep = np.ones(len(ring), dtype=bool)
                keep[1:] = np.any(ring[1:] != ring[:-1], axis=1)
                ring = ring[keep]
                if len(ring) > 1 and np.all(ring[0] == ring[-1]):
                    ring = ring[:-1]
                if len(ring) < 3:
                    continue
            ring = np.clip(ring, [0, 0], [width, height])
            poly = Polygon(ring)
            if poly.is_valid and poly.area > 0 and len(poly.interiors) == 0:
                polys.append(poly)
    return polys


def random_terrain(
    seed: int,
    width: float = 100.0,
    height: float = 80.0,
    cells: int = 6,
    snap: float | None = None,
    tile_size: float | None = None,
) -> Terrain:
    """A `Terrain` of `random_polygons`, optionally with a grid of the given tile size."""
    rng = np.random.default_rng(seed)
    terrain = Terrain.from_polygons(
        random_polygons(rng, width, height, cells, snap=snap), width, height
    )
    if tile_size is not None:
        from colony.terrain.grid import GridIndex

        # Terrain is frozen; the cached property lives in the instance dict.
        terrain.__dict__["grid"] = GridIndex.build(terrain, tile_size)
    return terrain
