"""The drawings: the figure-2 terrains with their construction, the grid's tiles (figure 3), the
colony's map (foragers by state with trails, patches by food left) and one forager's memory
(capsules, chains, cut nodes, link graph by state, planned path: figures 10, 14, 17)."""

from __future__ import annotations

import gc
import io
import weakref

import matplotlib.colors as mcolors
import matplotlib.image as mimage
import numpy as np
import pytest
from matplotlib.figure import Figure

from colony.community.agents import ForagerState
from colony.community.model import ColonyModel
from colony.explorer import Explorer, LinkState
from colony.scenario import load_scenario
from colony.terrain import Terrain, generate_terrain
from colony.terrain.grid import GridIndex, TileType
from colony.viz.draw import (
    CAPSULE_COLOR,
    CIRCLE_COLOR,
    CUT_COLOR,
    FOOD_COLOR,
    FORAGER_STATE_COLORS,
    LINK_STATE_COLORS,
    MEMORY_COLOR,
    NEST_COLOR,
    OBSTACLE_COLOR,
    PATH_COLOR,
    TILE_COLORS,
    Route,
    draw_link_graph,
    draw_model,
    draw_patches,
    draw_route,
    draw_terrain,
    draw_tiles,
    explorer_figure,
    explorer_of,
    figure_bytes,
    figure_rgba,
    find_forager,
    model_figure,
    pending_links,
    planned_route,
    terrain_figure,
    tiles_figure,
)
from tests.community._worlds import MODEL_KW, one_box, square


def pixels_near(png: bytes, color: str, tol: float = 0.03) -> float:
    """Fraction of pixels within `tol` of `color`."""
    img = mimage.imread(io.BytesIO(png))[..., :3]
    target = np.array(mcolors.to_rgb(color))
    return float((np.abs(img - target).max(axis=-1) < tol).mean())


@pytest.mark.parametrize("name", ["figure2a", "figure2b", "figure2c"])
def test_figure2_scenarios_render(name):
    scenario = load_scenario(f"scenarios/{name}.toml")
    terrain = generate_terrain(scenario.terrain, scenario.run.seed)
    png = figure_bytes(terrain_figure(terrain))
    share = pixels_near(png, OBSTACLE_COLOR)
    blocked = 1.0 - terrain.free_area / (terrain.width * terrain.height)
    # The obstacle colour covers about the obstacles' share of the plot area.
    assert 0.4 * blocked < share < 1.2 * blocked


def test_figure2_scenarios_differ_as_the_paper_says():
    terrains = {}
    for name in ("figure2a", "figure2b", "figure2c"):
        s = load_scenario(f"scenarios/{name}.toml")
        terrains[name] = generate_terrain(s.terrain, s.run.seed)
    a, b, c = terrains["figure2a"], terrains["figure2b"], terrains["figure2c"]
    assert a.n_obstacles == 1  # one chain
    assert c.n_obstacles > 5 * b.n_obstacles  # many small islands
    mean_edge = {
        k: float(np.linalg.norm(np.diff(t.edge_segments, axis=1), axis=-1).mean())
        for k, t in terrains.items()
    }
    assert mean_edge["figure2b"] > 2 * mean_edge["figure2a"]  # sharper, longer edges


def test_construction_overlay_shows_circles():
    s = load_scenario("scenarios/figure2b.toml")
    terrain = generate_terrain(s.terrain, s.run.seed)
    plain = figure_bytes(terrain_figure(terrain))
    built = figure_bytes(terrain_figure(terrain, construction=True))
    assert pixels_near(built, CIRCLE_COLOR, tol=0.08) > 0.001
    assert pixels_near(plain, CIRCLE_COLOR, tol=0.08) < 0.0001


def test_construction_needs_a_generated_terrain():
    t = Terrain.from_polygons([[(1, 1), (2, 1), (2, 2)]], 5, 5)
    with pytest.raises(ValueError, match="construction"):
        terrain_figure(t, construction=True)


def test_same_figure_same_bytes():
    s = load_scenario("scenarios/quickstart.toml")
    t1 = generate_terrain(s.terrain, s.run.seed)
    t2 = generate_terrain(s.terrain, s.run.seed)
    assert figure_bytes(terrain_figure(t1)) == figure_bytes(terrain_figure(t2))


# ====================================================================== tiles, colony, memory
#
# Every figure is rendered to pixels (`figure_rgba`) and checked for the colours it must show:
# exact colours where a colour is drawn opaque (markers, fills), and blends of a colour with the
# white background where it is drawn thin or translucent (links, trails, the explored area).

WHITE = np.ones(3)


def rgb(fig: Figure) -> np.ndarray:
    """``(h, w, 3)`` floats in [0, 1]."""
    return figure_rgba(fig)[..., :3] / 255.0


def near(img: np.ndarray, color: str, tol: float = 0.03) -> int:
    """Pixels within `tol` of `color` (every channel)."""
    return int((np.abs(img - np.array(mcolors.to_rgb(color))).max(axis=-1) < tol).sum())


def blended(
    img: np.ndarray, color: str, *, least: float = 0.3, tol: float = 0.035, base=WHITE
) -> int:
    """Pixels that are `color` laid over `base` (white) with an opacity of at least `least`.

    A thin or translucent line of a colour shows as such blends (antialiasing, alpha).
    """
    c = np.array(mcolors.to_rgb(color))
    b = np.array(mcolors.to_rgb(base) if isinstance(base, str) else base)
    d = c - b
    a = ((img - b) @ d) / float(d @ d)
    off = np.abs(img - (b + a[..., None] * d)).max(axis=-1)
    return int(((a >= least) & (a <= 1.05) & (off < tol)).sum())


def empty_map(width: float, height: float, size: float = 5.0) -> tuple[Figure, object]:
    fig = Figure(figsize=(size, size * height / width), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_axis_off()
    return fig, ax


def pixel_of(fig: Figure, ax, x: float, y: float) -> tuple[int, int]:
    """(row, column) of a data point in the rendered image."""
    px, py = ax.transData.transform((x, y))
    height = round(fig.get_figheight() * fig.dpi)
    return height - 1 - int(py), int(px)


@pytest.fixture(scope="module")
def colony():
    """A small explorer colony after 200 steps: several states, memories with cut nodes, link
    graphs with links and pending candidates."""
    model = ColonyModel(**{**MODEL_KW, "foragers": 6, "view_radius": 40.0, "seed": 1})
    for _ in range(200):
        model.step()
    return model


def rich_forager(model: ColonyModel):
    """The forager with the most links and pending links (deterministic)."""

    def key(f):
        links = explorer_of(f).links
        return (len(pending_links(links)) > 0, links.n_links, -f.unique_id)

    return max(model.foragers, key=key)


# ---------------------------------------------------------------------- figure 3


def test_every_tile_is_drawn_in_the_colour_of_its_type():
    terrain = one_box()  # 200 x 200, a 60 x 60 square in the middle
    grid = GridIndex.build(terrain, tile_size=25.0)  # 8 x 8 tiles: 2 x 2 of them filled
    fig, ax = empty_map(terrain.width, terrain.height)
    counts = draw_tiles(ax, grid)
    types = np.asarray(grid.tile_type).reshape(grid.nrows, grid.ncols)
    assert counts == {t: int((types == t).sum()) for t in TileType}
    assert counts[TileType.FILLED] == 4 and counts[TileType.CROSSED] > 0
    img = rgb(fig)
    xs, ys = grid.lattice.xs, grid.lattice.ys
    for row in range(grid.nrows):
        for col in range(grid.ncols):
            # Off the tile's diagonals (the filled tiles' crosses) and borders.
            x = xs[col] + 0.5 * (xs[col + 1] - xs[col])
            y = ys[row] + 0.3 * (ys[row + 1] - ys[row])
            r, c = pixel_of(fig, ax, x, y)
            want = np.array(mcolors.to_rgb(TILE_COLORS[TileType(types[row, col])]))
            assert np.abs(img[r, c] - want).max() < 0.02, (row, col)
    # The filled tiles are crossed out (paper, figure 3): dark pixels on their diagonals.
    filled = np.argwhere(types == TileType.FILLED)
    row, col = filled[0]
    x = xs[col] + 0.25 * (xs[col + 1] - xs[col])
    y = ys[row] + 0.25 * (ys[row + 1] - ys[row])
    r, c = pixel_of(fig, ax, x, y)
    assert img[r - 1 : r + 2, c - 1 : c + 2].max(axis=-1).min() < 0.5


def test_tiles_figure_shows_the_grid_of_a_generated_terrain_in_proportion():
    s = load_scenario("scenarios/quickstart.toml")
    terrain = generate_terrain(s.terrain, s.run.seed)
    img = rgb(tiles_figure(terrain, title="figure 3"))
    types = np.asarray(terrain.grid.tile_type)
    n = {t: int((types == t).sum()) for t in TileType}
    px = {t: near(img, TILE_COLORS[t], tol=0.02) for t in TileType}
    assert all(v > 0 for v in px.values()), px
    # Pixels of each colour in proportion to the tiles of each type (borders, crosses and
    # obstacle outlines take a share of every tile).
    ratio = (px[TileType.CROSSED] / px[TileType.FREE]) / (n[TileType.CROSSED] / n[TileType.FREE])
    assert 0.7 < ratio < 1.3
    assert px[TileType.FILLED] < px[TileType.CROSSED]
    # Obstacles as outlines only: the tiles under them show, not the obstacle fill.
    filled = rgb(terrain_figure(terrain))
    assert near(img, OBSTACLE_COLOR) < 0.05 * near(filled, OBSTACLE_COLOR)


# ---------------------------------------------------------------------- the colony


def test_model_figure_colours_the_foragers_by_state(colony):
    states = {f.state for f in colony.foragers}
    assert len(states) >= 2  # the fixture shows more than one state
    img = rgb(model_figure(colony, trails=0, legend=False))
    for state in ForagerState:
        count = near(img, FORAGER_STATE_COLORS[state], tol=0.02)
        if state in states:
            assert count > 12, state  # a disc of that colour (markers may overlap)
        elif state is not ForagerState.IDLE:  # (idle's light grey also edges obstacles)
            assert count == 0, state
    assert near(img, NEST_COLOR) > 30
    assert near(img, FOOD_COLOR) > 30
    blocked = 1.0 - colony.terrain.free_area / (colony.terrain.width * colony.terrain.height)
    share = near(img, OBSTACLE_COLOR) / (img.shape[0] * img.shape[1])
    assert 0.4 * blocked < share < 1.2 * blocked


def test_trails_are_drawn_in_the_state_colours(colony):
    bare = rgb(model_figure(colony, trails=0, legend=False))
    trailed = rgb(model_figure(colony, trails=60, legend=False))
    whole = rgb(model_figure(colony, trails=None, legend=False))
    moving = {f.state for f in colony.foragers}
    gain = sum(
        blended(trailed, FORAGER_STATE_COLORS[s], least=0.1)
        - blended(bare, FORAGER_STATE_COLORS[s], least=0.1)
        for s in moving
    )
    assert gain > 500
    more = sum(blended(whole, FORAGER_STATE_COLORS[s], least=0.1) for s in moving)
    assert more > sum(blended(trailed, FORAGER_STATE_COLORS[s], least=0.1) for s in moving)


def test_patches_are_sized_by_the_food_left():
    def food_pixels(remaining: int) -> tuple[int, int]:
        fig, ax = empty_map(100, 100)
        draw_patches(ax, [(50.0, 50.0, 20, remaining)])
        img = rgb(fig)
        return near(img, FOOD_COLOR, tol=0.02), blended(img, FOOD_COLOR)

    (full, _), (half, _), (empty, ring) = food_pixels(20), food_pixels(10), food_pixels(0)
    assert empty == 0 and ring > 20  # an emptied patch: the bare ring
    assert full > half > 0
    # The disc's area follows the food left.
    assert full == pytest.approx(2 * half, rel=0.15)


def test_draw_model_returns_what_it_added_and_changes_nothing(colony):
    f = rich_forager(colony)
    ex = explorer_of(f)
    before = (f.navigator.memory.version, dict(ex.links.stats), ex.path_manager.plans)
    _, ax = empty_map(colony.terrain.width, colony.terrain.height)
    old = list(ax.get_children())
    added = draw_model(ax, colony, forager=f.unique_id, tiles=True)
    assert added and not any(a in old for a in added)
    for artist in added:
        artist.remove()
    assert list(ax.get_children()) == old
    after = (f.navigator.memory.version, dict(ex.links.stats), ex.path_manager.plans)
    assert after == before  # drawing never updates the link graph or plans


def test_an_unknown_forager_is_refused(colony):
    with pytest.raises(ValueError, match="forager"):
        model_figure(colony, forager=10_000)
    assert find_forager(colony, colony.foragers[2].unique_id) is colony.foragers[2]


# ---------------------------------------------------------------------- one forager's memory


def test_the_memory_overlay_shows_capsules_chains_cut_nodes_links_and_the_view(colony):
    f = rich_forager(colony)
    memory = f.navigator.memory
    assert len(memory.cut_node_ids()) and len(memory.known_edges())
    plain = rgb(model_figure(colony, legend=False))
    over = rgb(model_figure(colony, forager=f.unique_id, legend=False))
    # The explored area: the capsule colour at the overlay's opacity over white.
    shade = 0.4 * np.array(mcolors.to_rgb(CAPSULE_COLOR)) + 0.6 * WHITE
    shade_hex = mcolors.to_hex(shade)
    assert near(over, shade_hex, tol=0.02) > 2000
    assert near(plain, shade_hex, tol=0.02) < 50
    assert near(over, MEMORY_COLOR) > 100 and near(plain, MEMORY_COLOR) == 0
    assert near(over, CUT_COLOR, tol=0.05) > 10 and near(plain, CUT_COLOR, tol=0.05) == 0
    # Links lie in the explored area: green blended over its shade.
    exists = LINK_STATE_COLORS[LinkState.EXISTS]
    assert blended(over, exists, base=shade) > 50 and blended(plain, exists, base=shade) < 5


def test_the_link_graph_is_coloured_by_link_state(colony):
    f = rich_forager(colony)
    links = explorer_of(f).links
    pairs = pending_links(links)
    assert pairs  # the fixture's forager has candidates waiting for test (b)
    g = links.nx_graph
    assert all(links.state(u, w) is LinkState.POSSIBLE_2 for u, w in pairs)
    assert not any(g.has_edge(u, w) for u, w in pairs)
    fig, ax = empty_map(colony.terrain.width, colony.terrain.height, size=7.0)
    counts = draw_link_graph(ax, links)
    assert counts == {LinkState.EXISTS: g.number_of_edges(), LinkState.POSSIBLE_2: len(pairs)}
    img = rgb(fig)
    assert blended(img, LINK_STATE_COLORS[LinkState.EXISTS]) > 50
    assert blended(img, LINK_STATE_COLORS[LinkState.POSSIBLE_2]) > 10
    # Only the asked states are drawn.
    fig, ax = empty_map(colony.terrain.width, colony.terrain.height, size=7.0)
    assert draw_link_graph(ax, links, states=[LinkState.POSSIBLE_2]) == {
        LinkState.POSSIBLE_2: len(pairs)
    }
    assert blended(rgb(fig), LINK_STATE_COLORS[LinkState.EXISTS]) < 5


def test_explorer_figure_draws_the_link_graph_of_figure_14():
    # Two boxes; the explorer walks up the gap between them and links their near corners.
    terrain = Terrain.from_polygons(
        [square(60.0, 100.0, 20.0), square(140.0, 100.0, 20.0)], 200.0, 200.0
    )
    ex = Explorer(terrain, (100.0, 10.0), speed=2.0, view_radius=50.0)
    ex.go_to((100.0, 190.0))
    out = [(100.0, 10.0)]
    for _ in range(90):
        ex.step()
        out.append(tuple(ex.position))
    ex.links.update()  # our own explorer: bring its links up to date before drawing them
    across = [(u, w) for u, w in ex.links.edges() if u >= 0 and w >= 0]
    assert len(across) >= 4
    plain = rgb(explorer_figure(terrain, ex.memory, out_path=out))
    linked = rgb(explorer_figure(terrain, ex.memory, out_path=out, link_graph=ex.links))
    exists = LINK_STATE_COLORS[LinkState.EXISTS]
    shade = 0.25 * np.array(mcolors.to_rgb(CAPSULE_COLOR)) + 0.75 * WHITE  # explored area
    assert blended(linked, exists, base=shade) > 200
    assert blended(plain, exists, base=shade) == 0
    assert near(linked, MEMORY_COLOR) > 200  # the four known edges facing the gap


def test_routes_are_solid_where_known_and_dashed_where_assumed():
    pts = np.array([(10.0, 10.0), (50.0, 80.0), (90.0, 20.0)])

    def dark(known: int) -> int:
        fig, ax = empty_map(100, 100)
        draw_route(ax, Route(pts, known, (90.0, 20.0)))
        return int((rgb(fig).max(axis=-1) < 0.35).sum())

    known, half, assumed = dark(2), dark(1), dark(0)
    assert known > half > assumed > 0
    # The goal is a cross, drawn even where the path is not.
    fig, ax = empty_map(100, 100)
    draw_route(ax, Route(np.array([(10.0, 10.0), (10.0, 10.0)]), 0, (70.0, 70.0)))
    img = rgb(fig)
    r, c = pixel_of(fig, ax, 70.0, 70.0)
    assert (
        np.abs(img[r - 1 : r + 2, c - 1 : c + 2] - mcolors.to_rgb(PATH_COLOR)).max(-1).min() < 0.2
    )
    assert img.min(axis=-1)[: r - 15].min() > 0.9  # and nothing else (no path, start = end)


def test_planned_routes_of_the_colony(colony):
    routes = {f.unique_id: planned_route(f) for f in colony.foragers}
    assert any(r is not None for r in routes.values())
    for f in colony.foragers:
        route = routes[f.unique_id]
        if route is None:
            continue
        assert np.allclose(route.points[0], f.position)  # from where it stands
        assert 0 <= route.known <= len(route.points) - 1
        if f.state is ForagerState.CARRY_HOME:
            # The way home: the known shortest path, all of it through explored ground.
            assert tuple(route.points[-1]) == pytest.approx(colony.nest)
            assert route.known == len(route.points) - 1
        else:
            # Heading out: the last stretch, to the current target, is only assumed.
            assert route.known < len(route.points) - 1
            assert tuple(route.points[-1]) == explorer_of(f).path_manager.goal


def test_figures_are_not_kept_alive_by_matplotlib(colony):
    fig = model_figure(colony, forager=colony.foragers[0].unique_id)
    figure_rgba(fig)
    ref = weakref.ref(fig)
    del fig
    gc.collect()
    assert ref() is None  # no pyplot registry holds our figures


def test_draw_terrain_outline_only():
    terrain = one_box()
    fig, ax = empty_map(terrain.width, terrain.height)
    draw_terrain(ax, terrain, fill=False)
    img = rgb(fig)
    r, c = pixel_of(fig, ax, 100.0, 100.0)  # the middle of the square stays white
    assert img[r, c].min() > 0.99
    assert (img.max(axis=-1) < 0.5).sum() > 500  # dark outlines
    fig, ax = empty_map(terrain.width, terrain.height)
    draw_terrain(ax, terrain)
    assert near(img, OBSTACLE_COLOR) < 0.1 * near(rgb(fig), OBSTACLE_COLOR)
