"""Smoke tests of the ``targets`` benchmark section, of ``benchmarks.profile`` and of the explorer
bench's Dijkstra comparison, at a tiny size.

Only the form of the rows is checked (a finite positive ratio, a target, a verdict): never a
timing, which would depend on the machine and its load.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from benchmarks import format_table
from benchmarks import long_run_bench as lrb
from benchmarks import profile as bench_profile
from benchmarks import targets_bench as tb
from colony.terrain import TerrainParams


def _check(rows: list[tb.Target], details: list[list]) -> None:
    assert rows
    for r in rows:
        measure, value, target, verdict = r.row()
        assert isinstance(measure, str) and measure
        assert isinstance(value, float) and math.isfinite(value) and value > 0, r
        assert target.split()[0] in ("<=", ">=") and math.isfinite(float(target.split()[1]))
        assert verdict in ("met", "NOT met")
        assert verdict == ("met" if r.met else "NOT met")
    for d in details:
        assert len(d) == 2 and all(isinstance(c, str) and c for c in d)


def _tiny_clock() -> tb.BoidsClock:
    return tb.BoidsClock(agents=20, tick=1, cycle=4, warmup=1)


def test_colony_targets_tiny() -> None:
    boids = _tiny_clock()
    small, big, drawn, d_area = tb.area_runs(2, 6, boids, scale=2, chunk=3)
    assert small.steps == big.steps == drawn.steps == 6
    assert len(small.boids) == small.steps and all(b > 0 for b in small.boids)
    rows, details = tb.measure_boids_and_fill(small, boids)
    _check(rows, details)
    rows, details = tb.measure_area(small, big, 2, drawn)
    _check(rows, details + d_area)
    assert any("generated terrain" in d[0] for d in details)
    rows, details = tb.measure_foragers(4, _tiny_clock(), few=2, many=3, chunk=2)
    _check(rows, details)
    table = tb._table(rows, details, ["a note"])
    text = format_table(table[0])
    assert "NOT met" in text or "met" in text


def test_the_lockstep_runs_with_the_setup_frozen_out_of_the_collector() -> None:
    """During the lockstep what the process held before it is frozen (``gc.freeze``), so a
    full collection scans the run's objects only; afterwards the collector is as it was."""
    import gc

    model = tb.reference_model(foragers=2, steps=4)
    seen: list[int] = []
    step = model.step

    def counting_step() -> None:
        seen.append(gc.get_freeze_count())
        step()

    model.step = counting_step
    before = gc.get_freeze_count()
    trace = tb.lockstep({"m": model}, 4, _tiny_clock(), chunk=2)["m"]
    assert trace.steps == 4 and len(seen) == 4
    assert min(seen) > before  # the model itself, built before, is among the frozen
    assert gc.get_freeze_count() == before


def test_the_tiled_terrain_is_the_reference_at_the_same_density() -> None:
    """`tiled_model`: k x k copies of the reference terrain and food, the nest in tile
    (k // 2, k // 2): the obstacle share, vertex and food density are the reference's."""
    small = tb.reference_model(foragers=3, steps=5)
    big = tb.tiled_model(small, 3, steps=5)
    t, u = small.terrain, big.terrain
    assert (u.width, u.height) == (3 * t.width, 3 * t.height)
    assert u.n_vertices == 9 * t.n_vertices and u.n_obstacles == 9 * t.n_obstacles
    share = 1 - t.free_area / (t.width * t.height)
    assert 1 - u.free_area / (u.width * u.height) == pytest.approx(share, rel=1e-12)
    assert big.nest == (small.nest[0] + t.width, small.nest[1] + t.height)
    assert len(big.food.patches) == 9 * len(small.food.patches)
    assert big.food.remaining == 9 * small.food.remaining
    # The middle tile is the reference terrain, moved.
    middle = shapely.box(t.width, t.height, 2 * t.width, 2 * t.height)
    there = shapely.union_all(list(u.obstacles)).intersection(middle)
    back = shapely.transform(there, lambda c: c - np.array([t.width, t.height]))
    here = shapely.union_all(list(t.obstacles))
    assert back.symmetric_difference(here).area <= 1e-9 * here.area
    assert big.n_foragers == small.n_foragers


def test_the_median_run_is_picked_per_target() -> None:
    def run(*values: float) -> tuple:
        return (*(tb.Target("m", v, 1.0, "<=") for v in values), [])

    runs = [run(0.9, 1.5, 0.7), run(1.1, 1.2, 0.9), run(1.0, 1.3, 0.8)]
    assert tb._median_run(runs, 0) is runs[2]
    assert tb._median_run(runs, 1) is runs[2]
    assert tb._median_run(runs, 2) is runs[2]
    assert tb._median_run(runs[:2], 1) is runs[0]  # even count: the upper one
    assert tb._median_run(runs[:1], 0) is runs[0]


def test_tables_target_tiny() -> None:
    params = TerrainParams(width=300.0, height=300.0, circles=5, max_failures=40)
    rows, details = tb.measure_tables(params, 3, rounds=1, builds=1, queries=3)
    _check(rows, details)
    assert rows[1].value == 1.0  # every shortest path length equals pyvisgraph's


def test_bytes_target_tiny() -> None:
    params = TerrainParams(width=400.0, height=400.0, circles=8, max_failures=40)
    rows, details = tb.measure_bytes(params, 7, max_walk=200, walk_back=10, walk_on=10)
    _check(rows, details)


def test_profile_tiny(capsys: pytest.CaptureFixture[str]) -> None:
    assert bench_profile.main(["--foragers", "2", "--steps", "3", "--top", "5"]) == 0
    out = capsys.readouterr().out
    assert "Top 5 by self time" in out and "Top 5 by total time" in out


def test_long_run_target_tiny() -> None:
    rows, details = lrb.measure_long_run(foragers=2, steps=30, boids=_tiny_clock(), chunk=3)
    _check(rows, details)
    assert rows[0].measure.startswith("step cost") and rows[1].measure.startswith("bytes")
    assert any(d[0].startswith("cost per forager-step by tenth") for d in details)


def test_the_explorer_bench_times_the_search_the_planner_uses() -> None:
    """The Dijkstra row names and times `LinkGraph.shortest_through` (what the planner calls),
    beside networkx and scipy, and checks that all three give the same lengths."""
    from benchmarks import explorer_bench as eb
    from colony.explorer import Explorer, ExplorerStatus
    from colony.terrain import generate_terrain

    terrain = generate_terrain(TerrainParams(width=200, height=200, circles=6), 3)
    ex = Explorer(terrain, (5.0, 5.0), speed=2.0, view_radius=6.0)
    ex.go_to((195.0, 195.0))
    while ex.status is ExplorerStatus.MOVING and ex.steps < 2_000:
        ex.step()
    t_used, t_nx, t_scipy, size = eb.dijkstra_compare([(ex.links.nx_graph, ex.links)], queries=5)
    assert size >= 4
    assert all(math.isfinite(t) and t > 0 for t in (t_used, t_nx, t_scipy))
