"""The explorer over a random set of terrains: how far it walks, and what one step costs.

``run()`` returns rows ``(label, value)``:

- over random generated terrains (the set of ``tests/explorer/test_explorer_random.py``: 400 x
  400, up to 18 circles, random free start and goal; view radius 1.5 x and 20 x the speed, eager
  replanning): the distribution (median, 90th percentile, max) of the *out ratio* (length walked
  to the goal / true shortest path) and of the *return ratio* (length walked home / true shortest
  path; the walk home is the known optimum through the link graph);
- the cost per explorer step, mean over all steps of those trips, and its shares: memory updates
  (`TerrainMemory.update`), links (`LinkGraph.update`), planning (temporary nodes, goal links,
  Dijkstra), and the rest (the straight-sight test, the next-to-last checks, edge following, the
  free-step test, bookkeeping); plans per trip;
- the common step (straight for the goal through open terrain, nothing new in view);
- `Explorer.explore` over a small terrain: µs per step in the first and last quarter of the walk
  (does the cost grow as the memory fills with capsules and nodes?);
- Dijkstra on the final link graphs: the planner's search, `LinkGraph.shortest_through` (a
  compiled bidirectional Dijkstra over the compact links, used), against networkx's
  ``bidirectional_dijkstra`` on the same graph and ``scipy.sparse.csgraph.dijkstra`` with the CSR
  built per query (the same lengths are checked).

Run alone with ``python -m benchmarks.explorer_bench``. About 30-60 s.
"""

from __future__ import annotations

import math
import time

import networkx as nx
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from colony.explorer import Explorer, ExplorerStatus, LinkGraph
from colony.terrain import Terrain, TerrainParams, generate_terrain

__all__ = ["run"]

PARAMS = TerrainParams(
    width=400.0,
    height=400.0,
    circles=18,
    min_diameter=30.0,
    max_diameter=90.0,
    min_gap=10.0,
    penetration=10.0,
    max_failures=60,
)
SPEED = 2.0
SEEDS = 100


def _free_point(terrain: Terrain, rng: np.random.Generator) -> np.ndarray:
    while True:
        p = rng.uniform(0.0, 400.0, 2)
        if not terrain.contains(p):
            return p


def _trips(ratio: float, seeds: int) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {
        "out": [],
        "back": [],
        "seconds": [],
        "steps": [],
        "memory": [],
        "links": [],
        "planning": [],
        "plans": [],
    }
    graphs: list[tuple[nx.Graph, LinkGraph]] = []
    for seed in range(seeds):
        terrain = generate_terrain(PARAMS, seed)
        _ = terrain.visibility, terrain.grid  # built once per terrain, shared: not a step cost
        rng = np.random.default_rng(10_000 + seed)
        start, goal = _free_point(terrain, rng), _free_point(terrain, rng)
        true, _ = terrain.shortest_path(start, goal)
        ex = Explorer(terrain, start, speed=SPEED, view_radius=SPEED * ratio)
        ex.go_to(goal)
        while ex.status is ExplorerStatus.MOVING and ex.steps < 100_000:
            ex.step()
        walked = ex.distance_walked
        if ex.status is ExplorerStatus.REACHED:
            ex.return_home(start)
            while ex.status is ExplorerStatus.MOVING and ex.steps < 200_000:
                ex.step()
        if true > 0:
            out["out"].append(walked / true)
            out["back"].append((ex.distance_walked - walked) / true)
        pm = ex.path_manager
        out["seconds"].append(ex.timers["step"])
        out["steps"].append(ex.steps)
        out["memory"].append(ex.timers["memory"])
        out["links"].append(ex.links.stats["seconds"])
        out["planning"].append(pm.seconds - pm.link_seconds)
        out["plans"].append(pm.plans)
        graphs.append((ex.links.nx_graph, ex.links))
    out["graphs"] = graphs  # type: ignore[assignment]
    return out


def _dist(values: list[float]) -> str:
    v = np.asarray(values)
    return f"median {np.median(v):.3f}, p90 {np.percentile(v, 90):.3f}, max {v.max():.3f}"


def _common_step(n: int = 3000) -> float:
    """µs per step heading straight for a far goal in open terrain."""
    terrain = Terrain.from_polygons([[(10, 10), (20, 10), (15, 20)]], 10_000.0, 400.0)
    ex = Explorer(terrain, (100.0, 200.0), speed=SPEED, view_radius=30.0)
    ex.go_to((9_900.0, 200.0))
    for _ in range(10):
        ex.step()
    t = time.perf_counter()
    for _ in range(n):
        ex.step()
    return (time.perf_counter() - t) / n * 1e6


def _explore_quarters() -> tuple[float, float, int, int]:
    """`Explorer.explore` on a generated 300 x 300 terrain (view radius 6): mean µs per step in
    the first and the last quarter of the walk (flat as the memory fills?), steps, capsules."""
    params = TerrainParams(
        width=300.0, height=300.0, circles=14, min_diameter=20.0, max_diameter=60.0,
        min_gap=6.0, penetration=8.0, max_failures=100,
    )  # fmt: skip
    terrain = generate_terrain(params, 0)
    _ = terrain.visibility, terrain.grid
    ex = Explorer(terrain, (150.0, 150.0) if not terrain.contains((150.0, 150.0)) else (5.0, 5.0),
                  speed=SPEED, view_radius=6.0)  # fmt: skip
    ex.explore()
    times = []
    clock = time.perf_counter
    while ex.status is ExplorerStatus.MOVING and ex.steps < 20_000:
        t = clock()
        ex.step()
        times.append(clock() - t)
    q = max(1, len(times) // 4)
    return (
        float(np.mean(times[:q]) * 1e6),
        float(np.mean(times[-q:]) * 1e6),
        len(times),
        len(ex.memory.capsules),
    )


def dijkstra_compare(
    graphs: list[tuple[nx.Graph, LinkGraph]], queries: int = 20
) -> tuple[float, float, float, int]:
    """Mean ms per query: the planner's compiled search (`LinkGraph.shortest_through`), networkx
    bidirectional, scipy csgraph (CSR built per query)."""
    rng = np.random.default_rng(0)
    t_lg = t_nx = t_sp = 0.0
    count = 0
    sizes = []
    for g, links in graphs:
        nodes = list(g.nodes)
        if len(nodes) < 4:
            continue
        index = {u: i for i, u in enumerate(nodes)}
        sizes.append(g.number_of_nodes())
        links.shortest_through({nodes[0]: 0.0}, {nodes[1]: 0.0})  # compiled once, untimed
        for _ in range(queries):
            a, b = rng.choice(len(nodes), 2, replace=False)
            u, w = nodes[a], nodes[b]
            t = time.perf_counter()
            lg = links.shortest_through({u: 0.0}, {w: 0.0})[0]
            t_lg += time.perf_counter() - t
            t = time.perf_counter()
            try:
                ln = nx.bidirectional_dijkstra(g, u, w, weight="weight")[0]
            except nx.NetworkXNoPath:
                ln = math.inf
            t_nx += time.perf_counter() - t
            t = time.perf_counter()
            rows, cols, data = [], [], []
            for x, y, d in g.edges(data="weight"):
                rows += [index[x], index[y]]
                cols += [index[y], index[x]]
                data += [d, d]
            m = csr_matrix((data, (rows, cols)), shape=(len(nodes), len(nodes)))
            ls = dijkstra(m, indices=a)[b]
            t_sp += time.perf_counter() - t
            for other in (ls, lg):
                assert (math.isinf(ln) and math.isinf(other)) or abs(ln - other) <= 1e-9 * max(
                    ln, 1.0
                )
            count += 1
    return t_lg / count * 1e3, t_nx / count * 1e3, t_sp / count * 1e3, int(np.median(sizes))


def run() -> list[tuple[str, str]]:
    """The explorer's rows (see the module docstring)."""
    rows: list[tuple[str, str]] = []
    graphs: list[tuple[nx.Graph, LinkGraph]] = []
    for ratio in (1.5, 20.0):
        r = _trips(ratio, SEEDS)
        graphs += r.pop("graphs")  # type: ignore[arg-type]
        label = f"R = {ratio:g} x speed, {SEEDS} terrains"
        rows.append((f"{label}: out ratio", _dist(r["out"])))
        rows.append((f"{label}: return ratio", _dist(r["back"])))
        steps = float(sum(r["steps"]))
        total = float(sum(r["seconds"]))
        mem, links, plan = (float(sum(r[k])) for k in ("memory", "links", "planning"))
        rest = total - mem - links - plan
        rows.append(
            (
                f"{label}: µs per step (mean)",
                f"{total / steps * 1e6:.1f} (memory {mem / total:.0%}, links {links / total:.0%}, "
                f"planning {plan / total:.0%}, rest {rest / total:.0%})",
            )
        )
        rows.append((f"{label}: plans per trip out and home", f"{np.mean(r['plans']):.1f}"))
    rows.append(("common step (straight, open terrain): µs", f"{_common_step():.1f}"))
    first, last, steps, caps = _explore_quarters()
    rows.append(
        (
            f"explore 300 x 300, R = 6 ({steps} steps, {caps} capsules): µs per step",
            f"first quarter {first:.1f}, last quarter {last:.1f}",
        )
    )
    t_lg, t_nx, t_sp, size = dijkstra_compare(graphs)
    rows.append(
        (
            f"Dijkstra on final link graphs (median {size} nodes): ms per query",
            f"LinkGraph.shortest_through {t_lg:.3f} (used), networkx bidirectional {t_nx:.3f}, "
            f"scipy csgraph with CSR per query {t_sp:.3f}",
        )
    )
    return rows


if __name__ == "__main__":
    start = time.perf_counter()
    for label, value in run():
        print(f"{label:62s} {value}")
    print(f"({time.perf_counter() - start:.0f} s)")
