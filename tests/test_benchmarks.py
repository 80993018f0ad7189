"""Smoke test of the ``targets`` benchmark section and of ``benchmarks.profile``, at a tiny size.

Only the form of the rows is checked (a finite positive ratio, a target, a verdict): never a
timing, which would depend on the machine and its load.
"""

from __future__ import annotations

import math

import pytest

from benchmarks import format_table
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
    small, big, d_area = tb.area_runs(2, 6, boids, scale=1.25, chunk=3)
    assert small.steps == big.steps == 6
    assert len(small.boids) == small.steps and all(b > 0 for b in small.boids)
    rows, details = tb.measure_boids_and_fill(small, boids)
    _check(rows, details)
    rows, details = tb.measure_area(small, big, 1.25)
    _check(rows, details + d_area)
    rows, details = tb.measure_foragers(4, _tiny_clock(), few=2, many=3, chunk=2)
    _check(rows, details)
    table = tb._table(rows, details, ["a note"])
    text = format_table(table[0])
    assert "NOT met" in text or "met" in text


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
