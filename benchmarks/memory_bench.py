"""Cost of the explorer's memory update, and the bytes one explorer holds (`TerrainMemory`).

``run()`` returns rows ``(label, value)``:

- µs per `TerrainMemory.update` in open space (nothing in view: the tile fast path), walking along
  an edge (the front cut node moves every step), and on a dense generated terrain (random walk);
- a lawnmower walk over the lower half of a generated terrain of about 10,000 vertices: µs per
  update in the first and the last quarter of the walk (flat as the memory fills?), and the bytes
  the explorer's memory holds at the end (`TerrainMemory.nbytes`), also per vertex node.

Run alone with ``python -m benchmarks.memory_bench``.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon, box
from shapely.ops import substring

from colony.explorer import TerrainMemory
from colony.terrain import Terrain, TerrainParams, generate_terrain

__all__ = ["run"]

RADIUS = 30.0
STEP = 5.0


def _timed_updates(memory: TerrainMemory, points: np.ndarray, radius: float) -> np.ndarray:
    """Update at each point (a straight walk: no turning points); seconds per update."""
    out = np.empty(len(points))
    update = memory.update
    clock = time.perf_counter
    for i, p in enumerate(points):
        t = clock()
        update(p, radius)
        out[i] = clock() - t
    return out


def bench_open_space(n: int = 4000) -> float:
    """µs per update with nothing in view."""
    terrain = Terrain.from_polygons([[(10, 10), (20, 10), (15, 20)]], 2000.0, 2000.0)
    memory = TerrainMemory(terrain)
    xs = np.linspace(100.0, 1900.0, n)
    points = np.stack([xs, np.full(n, 1000.0)], axis=1)
    return float(_timed_updates(memory, points, RADIUS).mean() * 1e6)


def bench_along_edge(n: int = 2000) -> float:
    """µs per update sliding along an obstacle's edge at distance 3 (a new cut node each step)."""
    length = n * STEP + 200.0
    wall = [(50.0, 50.0), (50.0 + length, 50.0), (50.0 + length, 80.0), (50.0, 80.0)]
    terrain = Terrain.from_polygons([wall], length + 100.0, 130.0)
    memory = TerrainMemory(terrain)
    xs = 100.0 + STEP * np.arange(n)
    points = np.stack([xs, np.full(n, 47.0)], axis=1)
    seconds = _timed_updates(memory, points, RADIUS)
    assert memory.cut_node_ids().size >= 1
    return float(seconds.mean() * 1e6)


def _random_walk(
    terrain: Terrain, memory: TerrainMemory, steps: int, rng: np.random.Generator
) -> np.ndarray:
    """A persistent random walk of free steps; returns seconds per update."""
    p = np.array([terrain.width / 2, terrain.height / 2])
    while terrain.contains(p):
        p = rng.uniform(0, [terrain.width, terrain.height])
    memory.record_position(p, RADIUS)
    angle = rng.uniform(0, 2 * math.pi)
    out = []
    for _ in range(steps):
        for _try in range(12):
            a = angle + rng.normal(0.0, 0.3)
            q = p + STEP * np.array([math.cos(a), math.sin(a)])
            if terrain.in_bounds(q) and terrain.is_free(p, q):
                break
            angle = rng.uniform(0, 2 * math.pi)
        else:
            continue
        angle = a
        memory.record_position(p)
        p = q
        t = time.perf_counter()
        memory.update(p, RADIUS)
        out.append(time.perf_counter() - t)
    return np.array(out)


def bench_dense(steps: int = 4000) -> tuple[float, int]:
    """µs per update on a dense generated terrain (random walk), and its vertex count."""
    params = TerrainParams(
        width=800.0,
        height=800.0,
        circles=400,
        min_diameter=30.0,
        max_diameter=80.0,
        min_gap=10.0,
        link_probability=0.3,
        max_failures=2000,
    )
    terrain = generate_terrain(params, 3)
    memory = TerrainMemory(terrain)
    seconds = _random_walk(terrain, memory, steps, np.random.default_rng(5))
    return float(seconds.mean() * 1e6), terrain.n_vertices


def _arc(ring: LineString, s_in: float, s_out: float) -> list[tuple[float, float]]:
    """The shorter way along a closed ring from arc length ``s_in`` to ``s_out``."""
    total = ring.length
    fwd = (s_out - s_in) % total
    if fwd <= total - fwd:
        if s_in <= s_out:
            parts = [substring(ring, s_in, s_out)]
        else:
            parts = [substring(ring, s_in, total), substring(ring, 0.0, s_out)]
    elif s_in >= s_out:
        parts = [substring(ring, s_in, s_out)]
    else:
        parts = [substring(ring, s_in, 0.0), substring(ring, total, s_out)]
    coords: list[tuple[float, float]] = []
    for part in parts:
        if part.geom_type == "LineString":
            coords += list(part.coords)
    return coords


def _lawnmower_path(terrain: Terrain, y_max: float, clearance: float = 6.0) -> np.ndarray:
    """Polyline of boustrophedon rows over ``y < y_max`` that goes round obstacles.

    The rows run at ``1.8 R`` spacing. Every straight piece (a row, or the step to the next row)
    that meets an obstacle grown by ``clearance`` follows the grown obstacle's outline, the
    shorter way, from where it enters to where it leaves; row ends inside a grown obstacle are
    moved onto its outline. The benchmark scripts the walk with shapely on the true terrain; the
    memory sees none of that.
    """
    frame = box(0.0, 0.0, terrain.width, terrain.height)
    grown = shapely.union_all([o.buffer(clearance, quad_segs=2) for o in terrain.obstacles])
    grown = grown.intersection(frame)
    blobs = [Polygon(g.exterior) for g in getattr(grown, "geoms", [grown]) if not g.is_empty]
    tree = shapely.STRtree(blobs)

    def outside(pt: tuple[float, float]) -> tuple[float, float]:
        for k in tree.query(Point(pt), predicate="intersects"):
            ring = blobs[k].exterior
            q = ring.interpolate(ring.project(Point(pt)))
            return (q.x, q.y)
        return pt

    def detour(a: tuple[float, float], b: tuple[float, float]) -> list[tuple[float, float]]:
        line = LineString([a, b])
        spans = []
        for k in tree.query(line, predicate="intersects"):
            cut = line.intersection(blobs[k])
            ts = [line.project(Point(c)) for c in shapely.get_coordinates(cut)]
            if max(ts) - min(ts) > 1e-9:
                spans.append((min(ts), max(ts), k))
        spans.sort()
        out, at = [a], 0.0
        for t_in, t_out, k in spans:
            if t_in < at:
                continue
            ring = blobs[k].exterior
            p_in, p_out = line.interpolate(t_in), line.interpolate(t_out)
            out += [(p_in.x, p_in.y), *_arc(ring, ring.project(p_in), ring.project(p_out))]
            out.append((p_out.x, p_out.y))
            at = t_out
        out.append(b)
        return out

    ends: list[tuple[float, float]] = []
    for i, y in enumerate(np.arange(RADIUS, y_max, 1.8 * RADIUS)):
        row = [(RADIUS, float(y)), (terrain.width - RADIUS, float(y))]
        ends += [outside(q) for q in (row if i % 2 == 0 else row[::-1])]
    path: list[tuple[float, float]] = [ends[0]]
    for a, b in itertools.pairwise(ends):
        path += detour(a, b)[1:]
    pts = np.array(path)
    keep = np.concatenate([[True], np.any(np.diff(pts, axis=0) != 0, axis=1)])
    return pts[keep]


def _walk_polyline(
    terrain: Terrain, memory: TerrainMemory, path: np.ndarray, max_steps: int
) -> tuple[np.ndarray, int, int]:
    """Walk a polyline in steps of at most STEP (a turning point at each corner), updating the
    memory at every step. Steps that are not free segments are not taken (counted)."""
    out = []
    blocked = 0
    p = path[0]
    memory.update(p, RADIUS)
    memory.record_position(p)
    for a, b in itertools.pairwise(path):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / STEP))
        for j in range(1, n + 1):
            q = a + (b - a) * (j / n)
            if not terrain.is_free(p, q):
                blocked += 1
                continue
            p = q
            t = time.perf_counter()
            memory.update(p, RADIUS)
            out.append(time.perf_counter() - t)
            if len(out) >= max_steps:
                return np.array(out), len(out), blocked
        memory.record_position(p)
    return np.array(out), len(out), blocked


def bench_half_terrain(max_steps: int = 60_000) -> list[tuple[str, str]]:
    """Explore the lower half of a ~10,000-vertex terrain; cost per update and bytes held."""
    params = TerrainParams(width=4500.0, height=4500.0, circles=1250, max_failures=5000)
    terrain = generate_terrain(params, 7)
    memory = TerrainMemory(terrain)
    path = _lawnmower_path(terrain, terrain.height / 2)
    seconds, steps, blocked = _walk_polyline(terrain, memory, path, max_steps)
    q = max(1, len(seconds) // 4)
    nbytes = memory.nbytes()
    nodes = memory.vertex_nodes().size
    return [
        ("half terrain: vertices in terrain", f"{terrain.n_vertices:,}"),
        ("half terrain: steps walked (steps not free, skipped)", f"{steps:,} ({blocked})"),
        ("half terrain: share of vertices seen", f"{nodes / terrain.n_vertices:.0%}"),
        (
            "half terrain: vertex nodes / fully explored edges / cut nodes",
            f"{nodes:,} / {memory.fully_explored_edges().size:,} / {memory.cut_node_ids().size:,}",
        ),
        ("half terrain: capsules", f"{memory.capsules.shape[0]:,}"),
        ("half terrain: µs per update, all", f"{seconds.mean() * 1e6:.1f}"),
        ("half terrain: µs per update, first quarter", f"{seconds[:q].mean() * 1e6:.1f}"),
        ("half terrain: µs per update, last quarter", f"{seconds[-q:].mean() * 1e6:.1f}"),
        ("half terrain: bytes held by one explorer's memory", f"{nbytes:,}"),
        ("half terrain: bytes per vertex node", f"{nbytes / max(nodes, 1):.0f}"),
    ]


def run() -> list[tuple[str, str]]:
    """All memory benchmarks as ``(label, value)`` rows (about 30 s)."""
    rows = [
        ("update µs, open space (nothing in view)", f"{bench_open_space():.1f}"),
        ("update µs, along an edge (cut node moves each step)", f"{bench_along_edge():.1f}"),
    ]
    dense_us, dense_n = bench_dense()
    rows.append(
        (f"update µs, dense terrain ({dense_n:,} vertices, random walk)", f"{dense_us:.1f}")
    )
    rows += bench_half_terrain()
    return rows


if __name__ == "__main__":
    start = time.perf_counter()
    for label, value in run():
        print(f"{label:<64} {value}")
    print(f"({time.perf_counter() - start:.1f} s)")
