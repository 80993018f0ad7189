"""The paper's procedural terrain generator, PGT (paper, section "Proceduralni generator terena").

Three phases (paper, figure 1): circles, then random points inside the circles, then one concave
polygon (k-nearest-neighbours hull) per group of points. `generate_terrain` is the entry point;
every phase is a small function of numpy arrays so that it can be tested on its own.

Randomness comes only from one ``np.random.Generator`` (``np.random.default_rng(seed)`` or the one
passed in), consumed in a fixed order, so a seed gives the same terrain bit for bit.

**Circles (phase 1).** Each new circle draws a diameter uniform in ``[min_diameter,
max_diameter]`` and one link draw (``rng.random() < link_probability``). Which circle it attaches
to, if any (the paper names the rules; the orders among candidates are ours, **decided**):

1. The first circle, and any circle that loses the link draw, is placed standalone.
2. Otherwise it attaches to the previously added circle if that circle's chain holds fewer than
   ``max_chain_length`` circles (a standalone previous circle counts as a chain of one and starts
   a new chain with it).
3. If that chain is full: to the *earliest-added* free circle (standalone, in no chain). The paper
   says "the next free circle" without an order; the earliest is deterministic and spreads chains
   over the terrain in the order it filled.
4. If there is none: to the *earliest* chain (lowest id) shorter than the maximum, at its *most
   recently added* member, so that the chain grows on from its tip as rule 2 grows the current
   chain.
5. If there is none: standalone.

With ``max_chain_length == 1`` no chain can form and every circle is standalone.

A standalone circle draws its centre uniformly in the bounds and needs a gap (centre distance
minus both radii) of at least MINR to every circle. A chained circle draws an angle around its
target T and sits at centre distance ``r_T + r - PK`` from T, so it penetrates T by exactly PK; it
needs its centre inside the bounds, a gap of at least MINR to every circle outside T's chain and at
least MINRL to every member of T's chain except T. All ``placement_tries`` positions of one circle
are drawn at once and the first acceptable one is taken (the same as drawing them one by one,
vectorised). When none is acceptable that is one *failure* and a new circle starts from scratch
(new diameter, new link draw). Generation stops when ``circles`` circles are placed or when the
failures exceed ``max_failures`` (so a terrain that ran out of room records ``max_failures + 1``
failures). Circles may poke out of the bounds; only their points are clipped (below).

**Points (phase 2).** Each circle makes ``round(OBT * diameter)`` tries, uniform in its disc; a
try is kept when it lies inside the terrain bounds and at least MRT from every point already kept
in the same circle. A try outside the bounds is rejected like a too-close one and blocks nothing
(**decided**: the paper's terrain has no outside, so points there would only thin the circle's
inside). Then, per chain, circles are visited in chain order (order of addition) and a circle's
points closer than MRT to a kept point of an earlier circle of the same chain are dropped (the
paper's X points, kept in ``Construction.dropped_points``). Of every close pair the earlier
circle's point survives, and since MRT already held inside each circle, MRT then holds across the
whole chain.

**Polygons (phase 3).** Each standalone circle's points and each chain's points form one group,
whose obstacle is ``concave_hull(points, hull_k)`` (Moreira and Santos 2007, see
`colony.terrain.hull`). A group with fewer than 3 distinct points, or all of them collinear, makes
no obstacle (its points stay in ``Construction.points`` but in no group).

**Obstacles never overlap or touch (decided).** The paper does not say what happens when two hulls
meet (a chain's concave hull can bridge a bend and reach over a neighbour). After all hulls are
computed, every pair of hulls that intersects (touching counts) has its point groups merged
(union-find) and the merged groups' hulls are recomputed; this repeats until no two obstacles
meet. Each obstacle is a valid simple polygon holding all its group's points (inside or on its
boundary); its vertices are generated points, all inside the bounds, so it is too. A merged
obstacle takes the place of its earliest group in the obstacle order. Merges are rare with
concave hulls (none in 20 default terrains) and common only with near-convex hulls of crowded
chains.
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from colony.terrain.construction import Construction
from colony.terrain.errors import TerrainError
from colony.terrain.hull import HullError, concave_hull
from colony.terrain.params import TerrainParams
from colony.terrain.terrain import Terrain

__all__ = ["generate_terrain"]

_STANDALONE = -1
_GAP_TABLE = 1 << 18  # most candidate-circle gaps computed at once in `first_acceptable`


def generate_terrain(
    params: TerrainParams | None = None, seed: int | np.random.Generator = 0
) -> Terrain:
    """Generate a terrain with the paper's PGT (circles, points, concave hulls).

    Args:
        params: Generator parameters; the defaults of `TerrainParams` when None.
        seed: An integer seed for ``np.random.default_rng``, or a Generator to draw from (it is
            advanced).

    Returns:
        A `Terrain` whose ``construction`` records the circles, chains, points and hull groups.
    """
    params = params if params is not None else TerrainParams()
    if params.file is not None:
        raise TerrainError(
            "terrain.file: a terrain file is read, not generated (Terrain.from_geojson_file)"
        )
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    circles, chain, parent, failures = place_circles(params, rng)
    points, point_circle = draw_points(
        circles,
        points_per_diameter=params.points_per_diameter,
        min_distance=params.min_point_distance,
        width=params.width,
        height=params.height,
        rng=rng,
    )
    keep = chain_cleanup(points, point_circle, chain, params.min_point_distance)
    dropped = points[~keep]
    points, point_circle = points[keep], point_circle[keep]
    groups = initial_groups(point_circle, chain)
    groups, rings, ks = hull_obstacles(points, groups, params.hull_k)
    construction = Construction(
        circles=_frozen(circles),
        circle_chain=_frozen(chain),
        circle_parent=_frozen(parent),
        failures=failures,
        points=_frozen(points),
        point_circle=_frozen(point_circle),
        dropped_points=_frozen(dropped),
        groups=tuple(_frozen(g) for g in groups),
        hull_k=tuple(ks),
    )
    polygons = [Polygon(points[ring]) for ring in rings]
    return Terrain.from_polygons(polygons, params.width, params.height, construction=construction)


# ---------------------------------------------------------------------------------- phase 1


def place_circles(
    params: TerrainParams, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Phase 1: place circles, standalone or in chains (paper, PGT step 1).

    Returns:
        ``(circles, chain, parent, failures)``: ``(m, 3)`` rows ``(cx, cy, r)`` in order of
        addition; ``(m,)`` chain id or -1; ``(m,)`` circle attached to or -1; failure count.
    """
    target_count = params.circles
    circles = np.zeros((target_count, 3))
    chain = np.full(target_count, _STANDALONE, dtype=np.int64)
    parent = np.full(target_count, _STANDALONE, dtype=np.int64)
    chain_size: list[int] = []  # members per chain id
    chain_tip: list[int] = []  # most recently added member per chain id
    m = 0
    failures = 0
    while m < target_count and failures <= params.max_failures:
        radius = rng.uniform(params.min_diameter, params.max_diameter) / 2.0
        link = bool(rng.random() < params.link_probability)
        target = (
            choose_target(m, chain[:m], chain_size, chain_tip, params.max_chain_length)
            if link
            else _STANDALONE
        )
        if target == _STANDALONE:
            candidates = standalone_candidates(rng, params.placement_tries, params)
            required = np.full(m, params.min_gap)
        else:
            distance = circles[target, 2] + radius - params.penetration
            candidates = chained_candidates(
                rng, params.placement_tries, circles[target, :2], distance
            )
            required = chain_requirements(chain[:m], target, params.min_gap, params.chain_gap)
        found = first_acceptable(
            candidates, radius, circles[:m], required, params.width, params.height
        )
        if found < 0:
            failures += 1  # the paper: give up on this circle and start a new one from scratch
            continue
        circles[m] = (*candidates[found], radius)
        if target != _STANDALONE:
            if chain[target] == _STANDALONE:  # a free circle starts a new chain
                chain[target] = len(chain_size)
                chain_size.append(1)
                chain_tip.append(target)
            cid = int(chain[target])
            chain[m] = cid
            parent[m] = target
            chain_size[cid] += 1
            chain_tip[cid] = m
        m += 1
    return circles[:m].copy(), chain[:m].copy(), parent[:m].copy(), failures


def choose_target(
    m: int,
    chain: np.ndarray,
    chain_size: list[int],
    chain_tip: list[int],
    max_chain_length: int,
) -> int:
    """The circle a new circle that won the link draw attaches to, or -1 (module rules 1-5).

    Args:
        m: Circles placed so far; circle ``m - 1`` is the previously added one.
        chain: ``(m,)`` chain id of each placed circle, -1 when standalone.
        chain_size: Members of each chain id.
        chain_tip: Most recently added member of each chain id.
        max_chain_length: Most circles in one chain.
    """
    if m == 0 or max_chain_length < 2:
        return _STANDALONE  # the first circle has nothing to attach to; length 1 allows no chain
    prev = m - 1
    prev_size = 1 if chain[prev] == _STANDALONE else chain_size[int(chain[prev])]
    if prev_size < max_chain_length:
        return prev
    free = np.flatnonzero(chain == _STANDALONE)
    if free.size:
        return int(free[0])  # earliest-added free circle (our order; the paper gives none)
    for cid, size in enumerate(chain_size):
        if size < max_chain_length:
            return chain_tip[cid]  # earliest open chain, grown on from its tip
    return _STANDALONE


def standalone_candidates(
    rng: np.random.Generator, tries: int, params: TerrainParams
) -> np.ndarray:
    """``(tries, 2)`` centres uniform in the terrain bounds (a standalone circle's positions)."""
    x = rng.uniform(0.0, params.width, size=tries)
    y = rng.uniform(0.0, params.height, size=tries)
    return np.stack([x, y], axis=1)


def chained_candidates(
    rng: np.random.Generator, tries: int, centre: np.ndarray, distance: float
) -> np.ndarray:
    """``(tries, 2)`` centres at ``distance`` from ``centre`` at uniform random angles.

    ``distance = r_T + r - PK`` puts the new circle ``PK`` deep into its target T.
    """
    angle = rng.uniform(0.0, 2.0 * np.pi, size=tries)
    return centre + distance * np.stack([np.cos(angle), np.sin(angle)], axis=1)


def chain_requirements(
    chain: np.ndarray, target: int, min_gap: float, chain_gap: float
) -> np.ndarray:
    """``(m,)`` least gap a circle attaching to ``target`` needs to each placed circle.

    MINR to circles outside the target's chain, MINRL to the chain's other members, none to the
    target itself (the new circle overlaps it by construction).
    """
    required = np.full(chain.shape[0], min_gap)
    if chain[target] != _STANDALONE:
        required[chain == chain[target]] = chain_gap
    required[target] = -np.inf
    return required


def first_acceptable(
    candidates: np.ndarray,
    radius: float,
    circles: np.ndarray,
    required: np.ndarray,
    width: float,
    height: float,
) -> int:
    """Index of the first candidate centre that keeps every required gap, or -1.

    Args:
        candidates: ``(t, 2)`` centres to try, in draw order.
        radius: Radius of the new circle.
        circles: ``(m, 3)`` placed circles ``(cx, cy, r)``.
        required: ``(m,)`` least gap to each placed circle (``-inf``: no requirement).
        width: Terrain width; a centre must lie in ``[0, width] x [0, height]``.
        height: Terrain height.
    """
    inside = (
        (candidates[:, 0] >= 0.0)
        & (candidates[:, 0] <= width)
        & (candidates[:, 1] >= 0.0)
        & (candidates[:, 1] <= height)
    )
    m = circles.shape[0]
    if not m:
        hits = np.flatnonzero(inside)
        return int(hits[0]) if hits.size else -1
    # Candidates in order, a block at a time, so that the (block, m) gap table stays small
    # however many tries and circles there are; the first acceptable one is the same.
    block = max(1, _GAP_TABLE // m)
    for start in range(0, candidates.shape[0], block):
        part = slice(start, start + block)
        delta = candidates[part, None, :] - circles[None, :, :2]
        gap = np.sqrt((delta**2).sum(axis=2)) - radius - circles[None, :, 2]
        ok = inside[part] & (gap >= required[None, :]).all(axis=1)
        hits = np.flatnonzero(ok)
        if hits.size:
            return start + int(hits[0])
    return -1


# ---------------------------------------------------------------------------------- phase 2


def draw_points(
    circles: np.ndarray,
    points_per_diameter: float,
    min_distance: float,
    width: float,
    height: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Phase 2: random points in each circle, thinned to MRT (paper, PGT step 2).

    Each circle makes ``round(OBT * diameter)`` uniform tries in its disc; tries outside the
    bounds are rejected (see the module docstring).

    Returns:
        ``(points, point_circle)``: ``(N, 2)`` kept points grouped by circle in circle order, and
        ``(N,)`` the circle of each.
    """
    kept: list[np.ndarray] = [np.zeros((0, 2))]
    owner: list[np.ndarray] = [np.zeros(0, dtype=np.int64)]
    for c, (cx, cy, r) in enumerate(circles):
        n = round(points_per_diameter * 2.0 * r)
        tries = disc_points(rng, np.array([cx, cy]), r, n)
        inside = (
            (tries[:, 0] >= 0.0)
            & (tries[:, 0] <= width)
            & (tries[:, 1] >= 0.0)
            & (tries[:, 1] <= height)
        )
        keep = thin_points(tries, min_distance, inside)
        kept.append(tries[keep])
        owner.append(np.full(int(keep.sum()), c, dtype=np.int64))
    return np.concatenate(kept), np.concatenate(owner)


def disc_points(rng: np.random.Generator, centre: np.ndarray, radius: float, n: int) -> np.ndarray:
    """``(n, 2)`` points uniform in a disc (radius ``R sqrt(u)`` makes the density uniform)."""
    u = rng.random((n, 2))
    rho = radius * np.sqrt(u[:, 0])
    theta = 2.0 * np.pi * u[:, 1]
    return centre + np.stack([rho * np.cos(theta), rho * np.sin(theta)], axis=1)


def thin_points(points: np.ndarray, min_distance: float, eligible: np.ndarray) -> np.ndarray:
    """Mask of the points kept, in order: eligible and at least MRT from every kept earlier one.

    The close pairs come from a k-d tree, so memory stays linear even for dense circles.
    """
    keep = eligible.copy()
    candidates = np.flatnonzero(eligible)
    if min_distance <= 0.0 or candidates.size < 2:
        return keep  # every distance is >= 0
    pairs = cKDTree(points[candidates]).query_pairs(min_distance, output_type="ndarray")
    first, later = pairs[:, 0], pairs[:, 1]  # query_pairs gives first < later
    close = np.sqrt(((points[candidates[first]] - points[candidates[later]]) ** 2).sum(axis=1))
    strict = close < min_distance  # the tree's radius is inclusive; MRT itself is allowed
    first, later = first[strict], later[strict]
    order = np.argsort(later, kind="stable")
    earlier = first[order].tolist()
    bounds = np.searchsorted(later[order], np.arange(candidates.size + 1)).tolist()
    kept = [True] * candidates.size
    for p in range(candidates.size):
        kept[p] = not any(kept[q] for q in earlier[bounds[p] : bounds[p + 1]])
    keep[candidates] = kept
    return keep


def chain_cleanup(
    points: np.ndarray, point_circle: np.ndarray, chain: np.ndarray, min_distance: float
) -> np.ndarray:
    """Mask of the points that survive the per-chain MRT cleanup (the paper's X points go).

    Circles of a chain are visited in chain order; a point closer than MRT to a kept point of an
    earlier circle of the same chain is dropped, so one point of each close pair survives.
    """
    keep = np.ones(points.shape[0], dtype=bool)
    starts = np.searchsorted(point_circle, np.arange(chain.shape[0] + 1))
    for cid in np.unique(chain[chain != _STANDALONE]):
        survivors = np.zeros((0, 2))
        for c in np.flatnonzero(chain == cid):
            own = np.arange(starts[c], starts[c + 1])
            if survivors.shape[0] and own.size:
                nearest, _ = cKDTree(survivors).query(points[own], k=1)
                near = nearest < min_distance
                keep[own[near]] = False
                own = own[~near]
            survivors = np.concatenate([survivors, points[own]])
    return keep


# ---------------------------------------------------------------------------------- phase 3


def initial_groups(point_circle: np.ndarray, chain: np.ndarray) -> list[np.ndarray]:
    """Point indices per standalone circle and per chain, ordered by their first circle."""
    # A standalone circle c is its own group; chain ids are shifted past the circle indices.
    key = np.where(chain == _STANDALONE, np.arange(chain.shape[0]), chain.shape[0] + chain)
    first_circle: dict[int, int] = {}
    for c, k in enumerate(key.tolist()):
        first_circle.setdefault(k, c)
    point_key = key[point_circle]
    order = sorted(first_circle, key=first_circle.__getitem__)
    groups = [np.flatnonzero(point_key == k) for k in order]
    return [g for g in groups if g.size]


def group_hull(points: np.ndarray, group: np.ndarray, k: int) -> tuple[np.ndarray, int] | None:
    """The obstacle ring of one group (global point indices) and its k, or None if degenerate.

    `concave_hull` guarantees a valid simple ring holding every point of the group (it raises k
    itself and ends at the convex hull).
    """
    try:
        ring, k_used = concave_hull(points[group], k)
    except HullError:
        return None  # fewer than 3 distinct points, or all collinear: no obstacle
    return group[np.asarray(ring, dtype=np.int64)], int(k_used)


def hull_obstacles(
    points: np.ndarray, groups: list[np.ndarray], k: int
) -> tuple[list[np.ndarray], list[np.ndarray], list[int]]:
    """Phase 3: one hull per group, merging groups whose hulls meet until none do.

    Returns:
        ``(groups, rings, ks)`` of the obstacles in order: point indices of each obstacle's
        group, its ring (point indices, counter-clockwise) and the k its hull succeeded at.
    """
    # Each entry: (group, ring, k). Degenerate groups never become obstacles and never merge.
    obstacles = [(g, *h) for g in groups if (h := group_hull(points, g, k)) is not None]
    while len(obstacles) > 1:
        polys = [Polygon(points[ring]) for _, ring, _ in obstacles]
        pairs = shapely.STRtree(polys).query(polys, predicate="intersects")
        pairs = pairs[:, pairs[0] < pairs[1]]
        if not pairs.shape[1]:
            break
        roots = union_find(len(obstacles), pairs.T)
        merged: list[tuple[np.ndarray, np.ndarray, int]] = []
        for root in dict.fromkeys(roots.tolist()):  # roots in order of first member
            members = np.flatnonzero(roots == root)
            if members.size == 1:
                merged.append(obstacles[members[0]])
                continue
            group = np.sort(np.concatenate([obstacles[i][0] for i in members]))
            hull = group_hull(points, group, k)
            assert hull is not None  # a union of non-degenerate groups is not degenerate
            merged.append((group, *hull))
        obstacles = merged
    return [o[0] for o in obstacles], [o[1] for o in obstacles], [o[2] for o in obstacles]


def union_find(n: int, pairs: np.ndarray) -> np.ndarray:
    """``(n,)`` component label of each item given ``(p, 2)`` linked pairs; the label of a
    component is its smallest member, so labels appear in order of first member."""
    label = np.arange(n)

    def find(i: int) -> int:
        while label[i] != i:
            label[i] = label[label[i]]
            i = int(label[i])
        return i

    for a, b in pairs.tolist():
        ra, rb = find(a), find(b)
        if ra != rb:
            label[max(ra, rb)] = min(ra, rb)
    return np.array([find(i) for i in range(n)])


def _frozen(array: np.ndarray) -> np.ndarray:
    """The array, made read-only (the construction record is immutable)."""
    array.setflags(write=False)
    return array
