"""The grid (paper's MBP): CSR tile -> edge lists, tile types, ray tables, tile size rule.

Default tile size. Measured (best of 3, 2-core machine under load, so +-20 % noise) on three
generated 1000 x 1000 terrains: the defaults (35 obstacles, 493 vertices), a p_link = 1 chain
(1 obstacle, 516 vertices) and many small obstacles (212 obstacles, 2618 vertices), for tile
factors 0.75-2.5 x the mean edge length. Random segments of 0.05-0.2 x width: 0.7-1.8 M/s;
vertex-to-vertex segments: 0.1-0.76 M/s; r = 50 view circles: 35-560 k/s. The best factor was
about 1.0-1.25 on the many-obstacle terrain (1.5 was 1.5x slower there), 1.25-1.5 on the
defaults and 2.0 on the chain (1.25 within 20 % of it); 1.25 is the default.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from colony.geometry.raster import Lattice
from colony.terrain import Terrain
from colony.terrain import grid as grid_module
from colony.terrain.grid import DEFAULT_TILE_FACTOR, MAX_TILES, GridIndex, TileType
from tests.terrain._random_terrain import random_terrain

TERRAINS = [
    (1, None, None),
    (2, None, 3.0),  # coarse tiles: many edges per tile
    (3, 0.5, None),  # snapped coordinates: axis-parallel edges, collinear vertices
    (4, 1.25, 1.25),  # snapped to the tile size: vertices and edges on tile borders
    (5, None, 0.8),  # fine tiles: filled tiles inside the big polygons
]


@pytest.fixture(scope="module", params=TERRAINS, ids=lambda p: f"seed{p[0]}-snap{p[1]}-tile{p[2]}")
def terrain(request) -> Terrain:
    seed, snap, tile = request.param
    return random_terrain(seed, snap=snap, tile_size=tile)


def tile_boxes(grid: GridIndex) -> np.ndarray:
    lat = grid.lattice
    t = np.arange(grid.n_tiles)
    col, row = t % grid.ncols, t // grid.ncols
    return shapely.box(lat.xs[col], lat.ys[row], lat.xs[col + 1], lat.ys[row + 1])


def test_csr_lists_exactly_the_edges_touching_each_closed_tile(terrain):
    grid = terrain.grid
    assert grid.tile_offsets.shape == (grid.n_tiles + 1,)
    assert grid.tile_offsets[0] == 0 and grid.tile_offsets[-1] == len(grid.tile_edges)
    assert np.all(np.diff(grid.tile_offsets) >= 0)
    lines = shapely.linestrings(terrain.edge_segments)
    boxes = tile_boxes(grid)
    tree = shapely.STRtree(lines)
    box_idx, edge_idx = tree.query(boxes, predicate="intersects")
    expected = [set() for _ in range(grid.n_tiles)]
    for b, e in zip(box_idx.tolist(), edge_idx.tolist(), strict=True):
        expected[b].add(e)
    for t in range(grid.n_tiles):
        listed = grid.tile_edges_of(t)
        assert np.all(np.diff(listed) > 0), "ascending, no repeats"
        assert set(listed.tolist()) == expected[t], f"tile {t}"


def test_tile_types_match_shapely(terrain):
    grid = terrain.grid
    union = shapely.union_all(terrain.obstacles)
    boxes = tile_boxes(grid)
    counts = np.diff(grid.tile_offsets)
    kind = grid.tile_type
    np.testing.assert_array_equal(kind == TileType.CROSSED, counts > 0)
    centres = grid.tile_centres()
    centre_inside = shapely.contains_xy(union, centres[:, 0], centres[:, 1])
    filled = kind == TileType.FILLED
    free = kind == TileType.FREE
    np.testing.assert_array_equal(centre_inside[filled], True)
    np.testing.assert_array_equal(centre_inside[free], False)
    # Stronger: a filled tile lies in an obstacle's interior, border included; a free one
    # meets no obstacle at all.
    assert all(shapely.contains_properly(union, boxes[filled]))
    assert not any(shapely.intersects(union, boxes[free]))


def test_some_terrains_have_every_tile_type():
    grid = random_terrain(5, tile_size=0.8).grid
    assert set(np.unique(grid.tile_type).tolist()) == {0, 1, 2}


def test_ray_tables_follow_their_definition(terrain):
    grid = terrain.grid
    kinds = grid.tile_type.reshape(grid.nrows, grid.ncols)
    for t in range(0, grid.n_tiles, 7):
        row, col = divmod(t, grid.ncols)
        later = [c for c in range(col, grid.ncols) if kinds[row, c] != TileType.CROSSED]
        stop = later[0] if later else grid.ncols
        assert grid.ray_stop[t] == stop
        assert grid.ray_stop_inside[t] == (
            stop < grid.ncols and kinds[row, stop] == TileType.FILLED
        )
    # entry_left_dup: the entry's edge is listed in the tile just left, same row.
    tile_of_entry = np.repeat(np.arange(grid.n_tiles), np.diff(grid.tile_offsets))
    for k in range(0, len(grid.tile_edges), 11):
        t, e = tile_of_entry[k], grid.tile_edges[k]
        left = t - 1 if t % grid.ncols else None
        expected = left is not None and e in grid.tile_edges_of(left)
        assert grid.entry_left_dup[k] == expected


def test_default_tile_size_rule():
    terrain = random_terrain(1)
    seg = terrain.edge_segments
    mean = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1).mean()
    assert GridIndex.default_tile_size(terrain) == pytest.approx(DEFAULT_TILE_FACTOR * mean)
    grid = terrain.grid
    size = DEFAULT_TILE_FACTOR * mean
    assert grid.ncols == math.ceil(terrain.width / size)
    assert grid.nrows == math.ceil(terrain.height / size)
    assert grid.tile_w <= size and grid.tile_h <= size
    assert grid.lattice.xs[-1] == terrain.width and grid.lattice.ys[-1] == terrain.height


def test_tile_size_parameter_and_validation(monkeypatch):
    terrain = random_terrain(2)
    grid = GridIndex.build(terrain, 10.0)
    assert (grid.ncols, grid.nrows) == (10, 8)
    assert grid.tile_w == 10.0 and grid.tile_h == 10.0
    with pytest.raises(ValueError, match="tile_size"):
        GridIndex.build(terrain, 0.0)
    with pytest.raises(ValueError, match="tile_size"):
        GridIndex.build(terrain, float("nan"))
    assert MAX_TILES >= 1 << 20
    monkeypatch.setattr(grid_module, "MAX_TILES", 500)
    tiny = GridIndex.build(terrain, 1e-6)
    assert 400 <= tiny.n_tiles <= 500


def test_tile_of_points_clamps_the_far_border():
    terrain = Terrain.from_polygons([[(1, 1), (3, 1), (2, 3)]], 10, 5)
    grid = GridIndex.build(terrain, 2.5)
    pts = np.array([[0, 0], [2.5, 2.5], [2.4999, 2.5001], [10, 5], [9.99, 4.99], [10, 0]])
    col, row = grid.tile_of(pts)
    assert col.tolist() == [0, 1, 0, 3, 3, 3]
    assert row.tolist() == [0, 1, 1, 1, 1, 0]
    assert grid.tile_id(col, row).tolist() == (row * 4 + col).tolist()


def test_tiles_of_boxes_and_segments():
    terrain = Terrain.from_polygons([[(1, 1), (3, 1), (2, 3)]], 8, 8)
    grid = GridIndex.build(terrain, 2.0)
    box, tile = grid.tiles_of_boxes(
        np.array([[1.0, 1.0], [2.0, 2.0]]), np.array([[1.5, 3.0], [2, 2]])
    )
    assert box.tolist() == [0, 0, 1, 1, 1, 1]
    assert tile.tolist() == [0, 4, 0, 1, 4, 5]
    seg, tile = grid.tiles_of_segments(np.array([[0.5, 0.5]]), np.array([[4.5, 0.5]]))
    assert seg.tolist() == [0, 0, 0] and tile.tolist() == [0, 1, 2]


def test_empty_terrain_grid():
    terrain = Terrain.from_polygons([], 10, 10)
    grid = terrain.grid
    assert np.all(grid.tile_type == TileType.FREE)
    assert len(grid.tile_edges) == 0
    assert GridIndex.default_tile_size(terrain) == pytest.approx(10 / 16)


def test_grid_is_cached_and_read_only():
    terrain = random_terrain(3)
    assert terrain.grid is terrain.grid
    with pytest.raises(ValueError):
        terrain.grid.tile_type[0] = 2
    assert isinstance(terrain.grid.lattice, Lattice)
