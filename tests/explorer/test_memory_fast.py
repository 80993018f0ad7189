"""The fast memory update against the full one, and its shared cells against shapely (hypothesis).

`TerrainMemory.update` takes a fast path by default (module docstring, *Speed*): the edges near
the explorer come from a shared lattice of cells (`_NearEdges`), and sight lines are only tested
where their answer matters. ``fast_update=False`` runs the full update of every step. The two must
remember exactly the same after every update, on random terrains (degenerate ones included:
coordinates snapped to a coarse lattice, odd tile sizes), random walks and jumps, standing on
vertices and on cell borders, with radii that change, and merges in between.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from colony.explorer import TerrainMemory
from colony.explorer.memory import _near_edges, build_view_cells
from colony.terrain import Terrain, generate_terrain
from tests.explorer.test_memory_properties import SMALL
from tests.terrain._random_terrain import random_terrain

PROPS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def make_terrain(kind: int, seed: int) -> Terrain:
    """Generated, random, snapped (degenerate), or random with odd tiles."""
    if kind == 0:
        return generate_terrain(SMALL, seed)
    if kind == 1:
        return random_terrain(seed, 120.0, 90.0)
    if kind == 2:
        return random_terrain(seed, 100.0, 80.0, snap=2.0)
    return random_terrain(seed, 100.0, 80.0, cells=5, snap=1.0, tile_size=7.3)


def state(memory: TerrainMemory) -> tuple:
    """Everything a memory remembers (the full update's per-tile *done* bytes aside: a cache,
    checked by `check_done`)."""
    return (
        bytes(memory._seen),
        bytes(memory._estate),
        dict(memory._stretch),
        dict(memory._cuts),
        memory._next_id,
        list(memory._node_order),
        list(memory._node_from),
        list(memory._from_pos),
        list(memory._full_order),
        memory._caps.view().tolist(),
        memory._turn,
        memory._pos,
        memory._radius,
        memory._open_radius,
        memory.changed,
        memory.version,
        memory.snapshot(),
    )


def check_done(memory: TerrainMemory) -> None:
    """A tile marked done lists only fully explored edges (what the full update relies on)."""
    if memory._done is None:
        return  # the fast update keeps none
    grid = memory.terrain.grid
    offsets, edges = grid.tile_offsets, grid.tile_edges
    estate = memory.edge_states
    for t in np.flatnonzero(np.frombuffer(memory._done, dtype=np.uint8)).tolist():
        assert np.all(estate[edges[offsets[t] : offsets[t + 1]]] == 2)


def walk_points(terrain: Terrain, rng: np.random.Generator, steps: int, step: float):
    """Positions of a walk: free steps, with jumps onto vertices, edges, cell borders, anywhere."""
    verts = terrain.vertices
    p = rng.uniform([0.0, 0.0], [terrain.width, terrain.height])
    angle = rng.uniform(0, 2 * math.pi)
    for _ in range(steps):
        u = rng.random()
        if u < 0.04 and len(verts):
            p = verts[rng.integers(len(verts))].copy()  # standing on a vertex
        elif u < 0.07 and len(verts):
            k = int(rng.integers(len(verts)))
            a, b = verts[k], verts[terrain.vertex_next[k]]
            p = a + rng.random() * (b - a)  # on an edge (a hair off it, after rounding)
        elif u < 0.10:
            p = rng.uniform([-5.0, -5.0], [terrain.width + 5.0, terrain.height + 5.0])
        else:
            for _try in range(8):
                if rng.random() > 0.7:
                    angle = rng.uniform(0, 2 * math.pi)
                q = p + step * np.array([math.cos(angle), math.sin(angle)])
                if terrain.in_bounds(q) and terrain.is_free(p, q):
                    p = q
                    break
        yield p


@PROPS
@given(
    kind=st.integers(0, 3),
    seed=st.integers(0, 10_000),
    walk_seed=st.integers(0, 10_000),
    radius=st.floats(2.0, 40.0),
    step_frac=st.floats(0.05, 0.9),
    vary=st.booleans(),
)
def test_fast_update_remembers_what_the_full_update_does(
    kind, seed, walk_seed, radius, step_frac, vary
):
    terrain = make_terrain(kind, seed)
    rng = np.random.default_rng(walk_seed)
    fast = TerrainMemory(terrain)
    full = TerrainMemory(terrain, fast_update=False)
    other = TerrainMemory(terrain, fast_update=bool(walk_seed % 2))
    for k, p in enumerate(walk_points(terrain, rng, 120, step_frac * radius)):
        r = radius * (rng.uniform(0.5, 1.5) if vary and rng.random() < 0.3 else 1.0)
        if rng.random() < 0.2:
            # On a border of the shared cells exactly.
            s = _near_edges(terrain, r).s
            p = p.copy()
            i = int(rng.integers(2))
            p[i] = s * round(p[i] / s)
        if rng.random() < 0.15:
            fast.record_position(p)
            full.record_position(p)
        assert fast.update(p, r) == full.update(p, r)
        assert state(fast) == state(full)
        if k == 60:
            # A merge in between: fully explored edges appear without an update.
            for q in walk_points(terrain, rng, 40, step_frac * radius):
                other.update(q, radius)
            assert fast.merge(other) == full.merge(other)
            assert state(fast) == state(full)
    check_done(fast)
    check_done(full)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.integers(0, 3),
    seed=st.integers(0, 10_000),
    point_seed=st.integers(0, 10_000),
    radius=st.floats(0.5, 60.0),
)
def test_the_shared_cells_hold_every_edge_a_view_disc_meets(kind, seed, point_seed, radius):
    terrain = make_terrain(kind, seed)
    near = _near_edges(terrain, radius)
    rng = np.random.default_rng(point_seed)
    lines = [
        LineString([terrain.vertices[e], terrain.vertices[terrain.vertex_next[e]]])
        for e in range(terrain.n_vertices)
    ]
    s = near.s
    points = [rng.uniform([-10.0, -10.0], [terrain.width + 10.0, terrain.height + 10.0])]
    points += (
        [terrain.vertices[int(rng.integers(terrain.n_vertices))]] if terrain.n_vertices else []
    )
    points += [np.round(points[0] / s) * s]  # a cell corner
    for p in points:
        x0, x1, y0, y1, recs = near.cell(float(p[0]), float(p[1]))
        assert x0 <= p[0] <= x1 and y0 <= p[1] <= y1
        got = {rec[4] for rec in recs}
        assert [rec[4] for rec in recs] == sorted(got)  # by increasing index
        disc = Point(p)
        for e, line in enumerate(lines):
            if line.length > 0 and shapely.distance(line, disc) <= radius * (1 + 1e-9):
                assert e in got, (e, p)


def test_a_point_on_a_cell_border_gets_a_cell_whose_box_holds_it():
    """``floor(x / s)`` may round a point on a border into the next cell: `cell` steps back."""
    terrain = random_terrain(3, 100.0, 80.0)
    for radius in (0.3, 1.0 / 3.0, 7.3, 40.0):
        near = _near_edges(terrain, radius)
        s = near.s
        for k in range(-3, 400):
            for x in (k * s, math.nextafter(k * s, math.inf), math.nextafter(k * s, -math.inf)):
                x0, x1, y0, y1, _ = near.cell(x, 0.5 * x)
                assert x0 <= x <= x1 and y0 <= 0.5 * x <= y1


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.integers(0, 3), seed=st.integers(0, 10_000), radius=st.floats(2.0, 30.0))
def test_view_cells_built_at_once_are_the_cells_built_as_reached(kind, seed, radius):
    """`build_view_cells` builds every block over the rectangle, the same cells as those built
    on first use; after it no cell in the rectangle is built again."""
    lazy, eager = make_terrain(kind, seed), make_terrain(kind, seed)
    build_view_cells(eager, radius)
    built = _near_edges(eager, radius)
    blocks = dict(built._blocks)
    rng = np.random.default_rng(seed)
    points = rng.random((60, 2)) * [lazy.width, lazy.height]
    points = np.concatenate([points, [[0.0, 0.0], [lazy.width, lazy.height]]])
    for x, y in points.tolist():
        assert _near_edges(lazy, radius).cell(x, y) == built.cell(x, y)
    assert built._blocks == blocks  # nothing built after
