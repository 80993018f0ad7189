"""The interactive page: a colony on Mesa's SolaraViz, served by ``colony viz``.

The page is Mesa's `SolaraViz`: its sidebar holds the Step, Play/Pause and Reset buttons, the
step counter and the model's controls; its main area holds four components of ours, two by two:

- the map (`ColonyMap`): obstacles, nest, food patches, foragers coloured by state with their
  recent trails, drawn by ``colony.viz.draw.model_figure``; with a forager picked, that
  forager's memory (explored area, known edges, cut nodes, links, planned path) laid over it;
- the colony panel (`ColonyPanel`) beside it: the picker of the forager whose memory the map
  shows, the colony's numbers now (step, food, trips, return ratio, coverage; the picked
  forager's own) and the map's legend, with the number of foragers in each state;
- food delivered over time and coverage over time (Mesa's `make_plot_component` on the
  datacollector's ``food_delivered`` and ``coverage`` model variables).

The controls are the scenario's foragers, view radius, strategy, sharing and seed, and the
terrain preset: the scenario given and every ``scenarios/*.toml`` that has a ``[colony]`` table.
A preset supplies the terrain (generated from the preset's own ``[run] seed``, so that the seed
control redraws food and foragers on the same terrain), the food and the other colony settings;
the controls override the rest (`model_kwargs`). As everywhere in SolaraViz, a change of the
controls takes effect on Reset.

``solara run colony.viz.app`` serves `Page`, built from the scenario named by the environment
variable ``COLONY_SCENARIO`` (default: ``scenarios/quickstart.toml`` of this repository);
`make_page` builds the same from any scenario path.
"""

from __future__ import annotations

import html
import math
import os
import tomllib
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import solara
from matplotlib.figure import Figure

with warnings.catch_warnings():
    # Solara's hook checker flags Mesa's own ComponentsView (a hook after an early return) as
    # Mesa is imported: nothing for colony to act on.
    warnings.filterwarnings("ignore", category=UserWarning, module="solara.validate_hooks")
    from mesa.visualization import SolaraViz, make_plot_component
    from mesa.visualization.utils import update_counter

from colony.community.agents import ForagerState
from colony.community.model import SHARING, ColonyModel, scenario_kwargs
from colony.community.strategies import STRATEGIES
from colony.scenario import Scenario, ScenarioError, load_scenario
from colony.viz.draw import (
    CAPSULE_COLOR,
    CUT_COLOR,
    FOOD_COLOR,
    FORAGER_STATE_COLORS,
    MEMORY_COLOR,
    NEST_COLOR,
    PATH_COLOR,
    model_figure,
)
from colony.viz.server import DEFAULT_SCENARIO, SCENARIO_ENV

__all__ = [
    "CONTROLS",
    "DEFAULT_SCENARIO",
    "MAP_HEIGHT_PX",
    "SCENARIO_ENV",
    "ColonyMap",
    "ColonyPanel",
    "PageModel",
    "Presets",
    "draw_map",
    "initial_values",
    "load_presets",
    "make_page",
    "model_kwargs",
    "model_params",
    "page_from_environment",
]

SCENARIOS_DIR = DEFAULT_SCENARIO.parent

# The ColonyModel keywords the page's controls set; everything else comes from the preset.
CONTROLS = ("foragers", "view_radius", "strategy", "sharing", "seed")

# SolaraViz lays its components out on a grid whose cells are 390 px high (10 rows of 30 px,
# 10 px apart): an image taller than that spills over the cell below it.
MAP_HEIGHT_PX = 380
NO_FORAGER = "none"


# ---------------------------------------------------------------------- presets and controls


@dataclass(frozen=True)
class Presets:
    """The terrain presets of a page, by name, the page's own scenario first.

    Not a dict on purpose: SolaraViz takes a dict model parameter for a control's description.
    """

    scenarios: tuple[tuple[str, Scenario], ...]

    @property
    def names(self) -> list[str]:
        """The preset names, in menu order."""
        return [name for name, _ in self.scenarios]

    def __getitem__(self, name: str) -> Scenario:
        for key, scenario in self.scenarios:
            if key == name:
                return scenario
        raise KeyError(f"preset: one of {self.names} (got {name!r})")

    def __iter__(self) -> Iterator[tuple[str, Scenario]]:
        return iter(self.scenarios)


def _has_colony(path: Path) -> bool:
    try:
        return "colony" in tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False


def load_presets(scenario: Scenario, path: str | Path | None = None) -> Presets:
    """The scenario itself and the repository's scenarios that have a colony.

    Args:
        scenario: The page's scenario (the first preset, under its own name).
        path: Its file, so that the same file is not listed twice.

    Returns:
        The presets. A repository scenario whose name is taken already, or that does not load,
        is left out: the menu must not break on a file the page was not asked to show.
    """
    found: list[tuple[str, Scenario]] = [(scenario.name, scenario)]
    own = Path(path).resolve() if path is not None else None
    for file in sorted(SCENARIOS_DIR.glob("*.toml")):
        if file.resolve() == own or not _has_colony(file):
            continue
        try:
            other = load_scenario(file)
        except ScenarioError:
            continue
        if other.name not in {name for name, _ in found}:
            found.append((other.name, other))
    return Presets(tuple(found))


def model_kwargs(
    scenario: Scenario,
    *,
    foragers: int,
    view_radius: float,
    strategy: str,
    sharing: str,
    seed: int,
) -> dict[str, Any]:
    """`ColonyModel` keywords: a preset's scenario with the page's controls over it.

    The terrain keeps the preset's own seed (``terrain_seed``): the seed control redraws the
    food and the foragers' choices on the same terrain.
    """
    return {
        **scenario_kwargs(scenario),
        "terrain_seed": scenario.run.seed,
        "foragers": int(foragers),
        "view_radius": float(view_radius),
        "strategy": strategy,
        "sharing": sharing,
        "seed": int(seed),
    }


class PageModel(ColonyModel):
    """A `ColonyModel` made from the page's controls (SolaraViz's Reset calls this class).

    Args:
        presets: The page's presets (a fixed parameter, not a control).
        preset: Name of the preset that supplies terrain, food and the other settings.
        foragers: Number of foragers.
        view_radius: Radius of a forager's view.
        strategy: Navigation strategy.
        sharing: What foragers share at the nest.
        seed: Seed of the model's generator (food placement, foragers).
    """

    def __init__(
        self,
        *,
        presets: Presets,
        preset: str,
        foragers: int,
        view_radius: float,
        strategy: str,
        sharing: str,
        seed: int,
    ) -> None:
        kwargs = model_kwargs(
            presets[preset],
            foragers=foragers,
            view_radius=view_radius,
            strategy=strategy,
            sharing=sharing,
            seed=seed,
        )
        super().__init__(**kwargs)
        self.preset = preset
        self.seed = int(seed)


def model_params(scenario: Scenario, presets: Presets) -> dict[str, Any]:
    """SolaraViz's ``model_params`` for `PageModel`, starting at the scenario's settings."""
    colony = scenario.colony
    fastest = max(s.colony.speed for _, s in presets)
    # Every radius on the slider must suit every preset: the radius must exceed the speed.
    lo = float(max(5, math.floor(fastest) + 1))
    hi = max(100.0, float(colony.view_radius))
    return {
        "presets": presets,
        "preset": {
            "type": "Select",
            "value": scenario.name,
            "values": presets.names,
            "label": "Terrain preset",
        },
        "foragers": {
            "type": "SliderInt",
            "value": colony.foragers,
            "min": 1,
            "max": max(100, colony.foragers),
            "step": 1,
            "label": "Foragers",
        },
        "view_radius": {
            "type": "SliderFloat",
            "value": float(min(max(colony.view_radius, lo), hi)),
            "min": lo,
            "max": hi,
            "step": 1.0,
            "label": "View radius",
        },
        "strategy": {
            "type": "Select",
            "value": colony.strategy,
            "values": sorted(STRATEGIES),
            "label": "Strategy",
        },
        "sharing": {
            "type": "Select",
            "value": colony.sharing,
            "values": list(SHARING),
            "label": "Sharing at the nest",
        },
        # A slider, not a text box: SolaraViz's Reset has no way to report a seed that is not
        # a number, and the page would show the traceback instead.
        "seed": {
            "type": "SliderInt",
            "value": scenario.run.seed,
            "min": 0,
            "max": max(999, scenario.run.seed),
            "step": 1,
            "label": "Seed",
        },
    }


def initial_values(params: Mapping[str, Any]) -> dict[str, Any]:
    """The keywords `params` starts at: what SolaraViz passes to the model class on Reset."""
    return {k: (v["value"] if isinstance(v, dict) else v) for k, v in params.items()}


# ---------------------------------------------------------------------- the map and the panel


def draw_map(model: ColonyModel, *, forager: int | None = None) -> Figure:
    """The map now, `MAP_HEIGHT_PX` high; `forager` (a ``unique_id``) has its memory over it.

    No legend and no title: at this size they would be too small to read, so the panel beside
    the map (`ColonyPanel`) shows them as text.
    """
    fig = model_figure(model, forager=forager, size=4.0, legend=False)
    # Scale the whole figure to the height of SolaraViz's grid cell.
    fig.set_dpi(MAP_HEIGHT_PX / fig.get_size_inches()[1])
    return fig


def _swatch(color: str, label: str, *, shape: str = "dot") -> str:
    radius = "50%" if shape == "dot" else "2px"
    height = "3px" if shape == "line" else "11px"
    return (
        f'<div style="display:flex;align-items:center;gap:6px;margin:2px 0">'
        f'<span style="display:inline-block;width:11px;height:{height};border-radius:{radius};'
        f'background:{color}"></span><span>{html.escape(label)}</span></div>'
    )


def _legend_html(model: ColonyModel, overlay: bool) -> str:
    """The map's legend: the foragers' states with how many are in each, and the symbols."""
    states = [
        _swatch(FORAGER_STATE_COLORS[s], f"{s.value.replace('_', ' ')}: {model.count_state(s)}")
        for s in ForagerState
    ]
    symbols = [_swatch(NEST_COLOR, "nest"), _swatch(FOOD_COLOR, "food patch (fill: food left)")]
    if overlay:
        symbols += [
            _swatch(CAPSULE_COLOR, "explored area", shape="square"),
            _swatch(MEMORY_COLOR, "known edges", shape="line"),
            _swatch(CUT_COLOR, "cut nodes"),
            _swatch(PATH_COLOR, "planned path", shape="line"),
        ]
    style = "display:flex;gap:28px;font-size:12px;line-height:1.25;white-space:nowrap"
    return f'<div style="{style}"><div>{"".join(states)}</div><div>{"".join(symbols)}</div></div>'


def _picked(model: ColonyModel, forager: solara.Reactive[int | None]) -> int | None:
    """The picked forager's id, if the current model has it (a Reset may have fewer)."""
    ids = {int(f.unique_id) for f in model.foragers}
    return forager.value if forager.value in ids else None


@solara.component
def ColonyMap(model: ColonyModel, forager: solara.Reactive[int | None]):
    """The map of the colony now; the picked forager's memory laid over it.

    Args:
        model: The model SolaraViz shows.
        forager: The ``unique_id`` of the forager whose memory to show, or None (shared with
            `ColonyPanel`, which picks it).
    """
    update_counter.get()  # SolaraViz bumps this after every step: redraw then
    picked = _picked(model, forager)
    deps = [model, model.steps, picked]
    fig = solara.use_memo(lambda: draw_map(model, forager=picked), deps)
    with solara.Div(classes=["colony-map"]) as main:
        solara.FigureMatplotlib(fig, format="png", dependencies=deps)
    return main


def _forager_lines(model: ColonyModel, fid: int) -> list[str]:
    f = next(f for f in model.foragers if int(f.unique_id) == fid)
    lines = [
        f"**Forager {fid}**: {f.state_name.replace('_', ' ')}, carrying {f.carrying}, "
        f"walked {f.distance_walked:.0f}, delivered {f.food_delivered}",
    ]
    memory = f.navigator.memory
    if memory is None:
        lines.append(f"The {model.strategy} strategy keeps no map.")
    else:
        lines.append(
            f"Memory: {len(memory.known_edges())} known edges, "
            f"{len(memory.cut_node_ids())} cut nodes, {len(memory.all_capsules())} capsules."
        )
    return lines


@solara.component
def ColonyPanel(model: ColonyModel, forager: solara.Reactive[int | None]):
    """The forager picker for the map, the colony's numbers now, and the map's legend.

    Args:
        model: The model SolaraViz shows.
        forager: The picked forager's ``unique_id`` (None: none), read by `ColonyMap`.
    """
    update_counter.get()
    picked = _picked(model, forager)
    ids = [str(f.unique_id) for f in model.foragers]

    def pick(value: str | None) -> None:
        forager.set(None if value in (None, NO_FORAGER) else int(value))

    total = model.food.initial + model.food.regrown
    ratio = model.mean_return_ratio
    lines = [
        f"**Step {model.steps}** (at most {model.max_steps})",
        f"Food delivered: **{model.food_delivered}** of {total} "
        f"({model.food_carried} carried, {model.food.remaining} on the patches)",
        f"Trips: {len(model.trips)}; mean return ratio: "
        + ("-" if math.isnan(ratio) else f"{ratio:.3f}"),
        f"Coverage: {model.coverage:.1%}; distance walked: {model.distance_walked:.0f}",
        f"{model.n_foragers} {model.strategy} foragers, sharing {model.sharing}, "
        f"view radius {model.view_radius:g}"
        + (f", seed {model.seed}" if isinstance(model, PageModel) else "")
        + ("" if model.running else "; **the run has ended**"),
    ]
    if picked is not None:
        lines += _forager_lines(model, picked)
    with solara.Column(classes=["colony-panel"]) as main:
        solara.Select(
            label="Show the memory of forager",
            values=[NO_FORAGER, *ids],
            value=NO_FORAGER if picked is None else str(picked),
            on_value=pick,
        )
        # HTML, not solara.Markdown: Markdown brings its own scripts (mermaid, KaTeX).
        solara.HTML(tag="div", unsafe_innerHTML=_paragraphs(lines))
        solara.HTML(tag="div", unsafe_innerHTML=_legend_html(model, picked is not None))
    return main


def _paragraphs(lines: list[str]) -> str:
    """Lines as HTML paragraphs; ``**text**`` is bold, everything else is escaped."""
    out = []
    for line in lines:
        parts = html.escape(line).split("**")
        text = "".join(f"<b>{p}</b>" if i % 2 else p for i, p in enumerate(parts))
        out.append(f'<p style="margin:0 0 6px 0">{text}</p>')
    return f'<div style="font-size:13px;line-height:1.35">{"".join(out)}</div>'


def _plot_style(title: str, *, top: float | None = None):
    """A ``post_process`` for Mesa's plots: a title, a wide figure that fits its cell, and a
    y axis from 0 (to `top` if given, else to at least 1: a flat zero line is not centred)."""

    def post(ax) -> None:
        ax.figure.set_size_inches(6.4, 3.2)  # Mesa's 6.4 x 4.8 spills over a wide cell
        ax.set_title(title, fontsize=11)
        ax.set_ylabel("")
        ax.set_ylim(0.0, top if top is not None else max(1.0, ax.get_ylim()[1]))
        ax.grid(alpha=0.3)

    return post


# ---------------------------------------------------------------------- the page


def make_components(forager: solara.Reactive[int | None]) -> list[Any]:
    """SolaraViz's components: map, panel, food plot, coverage plot (in grid order)."""

    def map_view(model: ColonyModel):
        return ColonyMap(model, forager)

    def panel_view(model: ColonyModel):
        return ColonyPanel(model, forager)

    return [
        (map_view, 0),
        (panel_view, 0),
        make_plot_component("food_delivered", post_process=_plot_style("Food delivered")),
        make_plot_component("coverage", post_process=_plot_style("Coverage", top=1.0)),
    ]


def make_page(scenario_path: str | Path | None = None) -> Callable[[], Any]:
    """The page of a scenario: a Solara component that renders Mesa's `SolaraViz`.

    Each browser session gets its own model, built at its first render, and its own picked
    forager, so that two tabs do not step one colony.

    Args:
        scenario_path: A scenario file (default `DEFAULT_SCENARIO`).

    Returns:
        The page component; its ``scenario`` attribute is the scenario it shows.

    Raises:
        ScenarioError: if the file is not a valid scenario.
    """
    path = Path(scenario_path) if scenario_path is not None else DEFAULT_SCENARIO
    scenario = load_scenario(path)
    params = model_params(scenario, load_presets(scenario, path))

    @solara.component
    def Page():
        model = solara.use_memo(lambda: PageModel(**initial_values(params)), [])
        forager = solara.use_reactive(None)
        # Built once per session: new component functions each render would remount them all.
        components = solara.use_memo(lambda: make_components(forager), [])
        return SolaraViz(
            model, components=components, model_params=params, name=f"colony: {scenario.name}"
        )

    Page.scenario = scenario  # type: ignore[attr-defined]  # which page this is, for its users
    return Page


def page_from_environment(environ: Mapping[str, str] = os.environ) -> Callable[[], Any]:
    """`make_page` of the scenario named by ``COLONY_SCENARIO`` (default `DEFAULT_SCENARIO`).

    Raises:
        ScenarioError: if that file is not a valid scenario.
    """
    return make_page(environ.get(SCENARIO_ENV) or None)


# What `solara run colony.viz.app` serves (``colony viz`` sets COLONY_SCENARIO for it).
Page = page_from_environment()
