"""The interactive page: a colony on Mesa's SolaraViz machinery, served by ``colony viz``.

The page is laid out as Mesa's `SolaraViz` lays a model out, and its Step, Play/Pause and Reset
buttons are Mesa's own (`mesa.visualization.solara_viz.ModelController`, as in SolaraViz), with
the step counter under them. The rest is colony's, where SolaraViz's own parts fell short:

- the sidebar's controls (`ModelSettings`): terrain preset, foragers, view radius, strategy,
  sharing, seed. Every slider shows its number and the seed is a number field; a control that
  differs from the model shown says so ("press Reset") until Reset makes a model with it;
- how fast Play goes (`FrameStride`): Mesa's controller runs ``render_interval`` steps, then
  redraws the page. "Steps per frame" is "auto" by default: as many steps as fit in
  `STEP_BUDGET_S` of the model's own measured step time, so that the map is redrawn several
  times a second however fast or slow the machine is, and the model runs at most of its speed;
- the map (`ColonyMap`, drawn by `colony.viz.live.LiveMap`: the terrain once, the moving parts
  each frame): obstacles, nest, food patches, foragers coloured by state with their trails.
  Click a forager (or pick it in the panel) to lay its memory (explored area, known edges, cut
  nodes, links, planned path) over the map, and zoom the map to it;
- the colony panel (`ColonyPanel`) beside it: the picker, the colony's numbers now and the
  picked forager's, the legend with the number of foragers in each state;
- three charts under them (`ColonyCharts`, inline SVG, `colony.viz.charts`): foragers by
  state, food delivered and coverage over the steps, from the datacollector's model variables.

There are no tabs: SolaraViz's component view always shows a tab bar, even for one page.

A preset supplies the terrain (generated from the preset's own ``[run] seed``, so that the seed
control redraws food and foragers on the same terrain), the food and the other colony settings;
the controls override the rest (`model_kwargs`).

``solara run colony.viz.app`` serves `Page`, built from the scenario named by the environment
variable ``COLONY_SCENARIO`` (default: ``scenarios/quickstart.toml`` of this repository);
`make_page` builds the same from any scenario path.
"""

from __future__ import annotations

import base64
import html
import math
import os
import statistics
import time
import tomllib
import warnings
from collections import deque
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import ipyvue
import solara
import traitlets

with warnings.catch_warnings():
    # Solara's hook checker flags Mesa's own ComponentsView (a hook after an early return) as
    # Mesa is imported: nothing for colony to act on.
    warnings.filterwarnings("ignore", category=UserWarning, module="solara.validate_hooks")
    from mesa.visualization.solara_viz import ModelController
    from mesa.visualization.utils import update_counter

from colony.community.agents import ForagerState
from colony.community.model import SHARING, ColonyModel, scenario_kwargs
from colony.community.strategies import STRATEGIES
from colony.scenario import Scenario, ScenarioError, load_scenario
from colony.viz.charts import Series, line_chart
from colony.viz.draw import (
    CAPSULE_COLOR,
    CUT_COLOR,
    FOOD_COLOR,
    FORAGER_STATE_COLORS,
    LINK_STATE_COLORS,
    MEMORY_COLOR,
    NEST_COLOR,
    PATH_COLOR,
)
from colony.viz.live import LiveMap, nearest_forager, pick_radius
from colony.viz.server import DEFAULT_SCENARIO, SCENARIO_ENV

__all__ = [
    "CONTROLS",
    "DEFAULT_SCENARIO",
    "MAP_HEIGHT_PX",
    "SCENARIO_ENV",
    "STEPS_PER_FRAME",
    "STEP_BUDGET_S",
    "ColonyCharts",
    "ColonyMap",
    "ColonyPanel",
    "FrameStride",
    "MapImage",
    "ModelSettings",
    "PageModel",
    "Presets",
    "initial_values",
    "load_presets",
    "make_page",
    "model_kwargs",
    "model_params",
    "page_from_environment",
    "pending_changes",
]

SCENARIOS_DIR = DEFAULT_SCENARIO.parent

# The ColonyModel keywords the page's controls set; everything else comes from the preset.
CONTROLS = ("foragers", "view_radius", "strategy", "sharing", "seed")

MAP_HEIGHT_PX = 520
NO_FORAGER = "none"

# Play: with "auto" steps per frame, the model steps for about this long between two frames.
# A frame (map, panel, charts, sent to the browser) costs the server 50 ms on a quiet machine
# and 100-200 ms on a busy one: the map is redrawn about eight times a second on the first, three
# to five on the second, and the model keeps most of its speed on the first, 20-30 steps a
# second on quickstart on the second.
STEP_BUDGET_S = 0.07
MAX_STEPS_PER_FRAME = 100
STEP_TIMES_KEPT = 30
STEPS_PER_FRAME = ("auto", "1", "2", "5", "10", "20", "50")
# Mesa's pause between two frames of Play (its ``play_interval``), in milliseconds: short, as
# the frames themselves pace Play; long enough for the page to take a click in between.
PLAY_INTERVAL_MS = 5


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
    """A `ColonyModel` made from the page's controls (the Reset button calls this class).

    It also times its own steps (`step_seconds`), so that the page can choose how many steps
    to run between two frames of the map (`FrameStride`).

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
        # What the page's controls said when this model was made (a control that differs now
        # waits for Reset).
        self.settings: dict[str, Any] = {
            "preset": preset,
            "foragers": int(foragers),
            "view_radius": float(view_radius),
            "strategy": strategy,
            "sharing": sharing,
            "seed": int(seed),
        }
        self._step_times: deque[float] = deque(maxlen=STEP_TIMES_KEPT)

    def step(self) -> None:
        """One step of the colony (`ColonyModel.step`), timed."""
        t0 = time.perf_counter()
        super().step()
        self._step_times.append(time.perf_counter() - t0)

    @property
    def step_seconds(self) -> float:
        """Mean wall time of the last `STEP_TIMES_KEPT` steps but the slowest (NaN before
        the first). A mean, not a median: the steps that update the coverage cost several
        times the others, and Play must count them. Without the slowest: the first step may
        compile a kernel, for seconds."""
        times = sorted(self._step_times)
        if len(times) > 1:
            times = times[:-1]
        return statistics.fmean(times) if times else math.nan


def model_params(scenario: Scenario, presets: Presets) -> dict[str, Any]:
    """The page's controls for `PageModel`, starting at the scenario's settings, in Mesa's
    ``model_params`` form (a dict describes a control; anything else is a fixed keyword)."""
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
        # A number field: any seed can be typed, and what is not a whole number is refused
        # where it is typed.
        "seed": {
            "type": "InputInt",
            "value": scenario.run.seed,
            "min": 0,
            "label": "Seed",
        },
    }


def initial_values(params: Mapping[str, Any]) -> dict[str, Any]:
    """The keywords `params` starts at: what Reset passes to the model class, unchanged."""
    return {k: (v["value"] if isinstance(v, dict) else v) for k, v in params.items()}


def pending_changes(params: Mapping[str, Any], model: ColonyModel) -> list[str]:
    """The labels of the controls whose value differs from what `model` was made with.

    Args:
        params: The keywords Reset would pass (`initial_values` of the controls, as changed).
        model: The model the page shows (a `PageModel`; any other model has nothing pending).
    """
    made = getattr(model, "settings", None)
    if made is None:
        return []
    return [
        LABELS.get(name, name)
        for name in ("preset", *CONTROLS)
        if name in params and params[name] != made.get(name)
    ]


LABELS = {
    "preset": "Terrain preset",
    "foragers": "Foragers",
    "view_radius": "View radius",
    "strategy": "Strategy",
    "sharing": "Sharing at the nest",
    "seed": "Seed",
}


class FrameStride:
    """How many model steps Play runs per frame: what Mesa's controller reads as its
    ``render_interval`` (it reads ``.value`` each frame).

    Args:
        model: The page's model (a reactive: Reset replaces it).
        choice: One of `STEPS_PER_FRAME`: "auto", or a number of steps.
    """

    def __init__(self, model: solara.Reactive[ColonyModel], choice: solara.Reactive[str]):
        self.model = model
        self.choice = choice

    @property
    def value(self) -> int:
        """The steps of the next frame: the choice, or for "auto" as many as fit in
        `STEP_BUDGET_S` at the model's measured step time (1 until it has one)."""
        if self.choice.value != "auto":
            return max(1, int(self.choice.value))
        seconds = getattr(self.model.value, "step_seconds", math.nan)
        if not seconds > 0:  # NaN before the first step
            return 1
        return int(min(MAX_STEPS_PER_FRAME, max(1, round(STEP_BUDGET_S / seconds))))


# ---------------------------------------------------------------------- the controls


@solara.component
def ValueSlider(spec: Mapping[str, Any], value: float, on_value: Callable[[Any], None]):
    """A slider with its label and its number above it (the number always shows)."""
    is_int = spec["type"] == "SliderInt"
    shown = f"{int(value)}" if is_int else f"{float(value):g}"
    with solara.Column(gap="0px", classes=["colony-control"]) as main:
        with solara.Row(justify="space-between", style={"font-size": "14px"}):
            solara.Text(spec["label"], classes=["colony-label"])
            solara.Text(shown, classes=["colony-value"])
        slider = solara.SliderInt if is_int else solara.SliderFloat
        slider(
            "",
            value=value,
            on_value=on_value,
            min=spec["min"],
            max=spec["max"],
            step=spec["step"],
        )
    return main


@solara.component
def ModelSettings(
    model: solara.Reactive[ColonyModel],
    params: solara.Reactive[dict[str, Any]],
    specs: Mapping[str, Any],
):
    """The model's controls; a note of what waits for Reset.

    Args:
        model: The page's model (its ``settings`` are what it was made with).
        params: What Reset passes to the model class; the controls change it.
        specs: The controls (`model_params`: a dict describes a control).
    """
    error = solara.use_reactive("")

    def setter(name: str) -> Callable[[Any], None]:
        def set_value(value: Any) -> None:
            if name == "seed":
                if value is None or int(value) < 0:
                    error.set("Seed: a whole number, 0 or more")
                    return
                error.set("")
            params.set({**params.value, name: value})

        return set_value

    with solara.Column(classes=["colony-settings"]) as main:
        for name, spec in specs.items():
            if not isinstance(spec, dict):
                continue
            value = params.value[name]
            kind = spec["type"]
            if kind in ("SliderInt", "SliderFloat"):
                ValueSlider(spec, value, setter(name))
            elif kind == "Select":
                solara.Select(
                    spec["label"], values=spec["values"], value=value, on_value=setter(name)
                )
            else:  # InputInt
                # Every keystroke counts: the note that Reset is needed shows as one types.
                solara.InputInt(
                    spec["label"],
                    value=int(value),
                    on_value=setter(name),
                    continuous_update=True,
                )
        if error.value:
            solara.Error(error.value, classes=["colony-error"])
        waiting = pending_changes(params.value, model.value)
        if waiting:
            solara.Warning(
                f"Changed: {', '.join(waiting)}. Press Reset to apply.",
                classes=["colony-pending"],
            )
    return main


# ---------------------------------------------------------------------- the map and the panel

_MAP_TEMPLATE = """
<template>
  <img :src="src" :width="width" :height="height" alt="the map"
       style="display: block; cursor: pointer"
       @click="click = {x: $event.offsetX, y: $event.offsetY,
                        width: $event.target.clientWidth, height: $event.target.clientHeight,
                        at: Date.now()}" />
</template>
"""


class MapImage(ipyvue.VueTemplate):
    """An image that reports where it was clicked (``click``: the pixel from its top left,
    the size it was shown at, and the time, so that two clicks on one pixel both count)."""

    template = traitlets.Unicode(_MAP_TEMPLATE).tag(sync=True)
    src = traitlets.Unicode("").tag(sync=True)
    width = traitlets.Int(0).tag(sync=True)
    height = traitlets.Int(0).tag(sync=True)
    click = traitlets.Dict(default_value=None, allow_none=True).tag(sync=True)


def _picked(model: ColonyModel, forager: solara.Reactive[int | None]) -> int | None:
    """The picked forager's id, if the current model has it (a Reset may have fewer)."""
    ids = {int(f.unique_id) for f in model.foragers}
    return forager.value if forager.value in ids else None


@solara.component
def ColonyMap(
    model: ColonyModel,
    forager: solara.Reactive[int | None],
    zoom: solara.Reactive[bool] | None = None,
    steps: int = 0,
):
    """The map of the colony now; the picked forager's memory laid over it.

    Args:
        model: The model the page shows.
        forager: The ``unique_id`` of the forager whose memory to show, or None (shared with
            `ColonyPanel`); a click on the map picks the forager under it, or none.
        zoom: Zoom the map to the picked forager.
        steps: The model's step count: the page passes it so that the map is redrawn when
            the model (changed in place) has stepped.
    """
    live = solara.use_memo(lambda: LiveMap(model, MAP_HEIGHT_PX), [model])
    picked = _picked(model, forager)
    zoomed = bool(zoom is not None and zoom.value and picked is not None)

    def render() -> tuple[str, int, int]:
        jpeg = live.frame(model, forager=picked, zoom=zoomed)
        w, h = (MAP_HEIGHT_PX, MAP_HEIGHT_PX) if zoomed else live.size
        return "data:image/jpeg;base64," + base64.b64encode(jpeg).decode("ascii"), w, h

    src, w, h = solara.use_memo(render, [live, model.steps, picked, zoomed])

    def on_click(click: dict[str, Any] | None) -> None:
        if not click:
            return
        point = live.world_point(click["x"], click["y"], click["width"], click["height"])
        within = pick_radius(live.units_per_pixel(click["width"]))
        forager.set(nearest_forager(model, point, within))

    with solara.Div(classes=["colony-map"]) as main:
        MapImage.element(src=src, width=w, height=h, on_click=on_click)
    return main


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
            _swatch(next(iter(LINK_STATE_COLORS.values())), "links", shape="line"),
            _swatch(PATH_COLOR, "planned path", shape="line"),
        ]
    style = "display:flex;gap:28px;font-size:12px;line-height:1.25;white-space:nowrap"
    return f'<div style="{style}"><div>{"".join(states)}</div><div>{"".join(symbols)}</div></div>'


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
def ColonyPanel(
    model: ColonyModel,
    forager: solara.Reactive[int | None],
    zoom: solara.Reactive[bool] | None = None,
    steps: int = 0,
):
    """The forager picker for the map, the colony's numbers now, and the map's legend.

    Args:
        model: The model the page shows.
        forager: The picked forager's ``unique_id`` (None: none), read by `ColonyMap`.
        zoom: Whether the map zooms to the picked forager (a checkbox here).
        steps: The model's step count (a new one redraws the panel).
    """
    picked = _picked(model, forager)
    ids = [str(f.unique_id) for f in model.foragers]

    def pick(value: str | None) -> None:
        forager.set(None if value in (None, NO_FORAGER) else int(value))

    total = model.food.initial + model.food.regrown
    ratio = model.mean_return_ratio
    lines = [
        f"**Step {model.steps}**"
        + ("" if model.max_steps is None else f" (at most {model.max_steps})"),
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
    else:
        lines.append("Click a forager on the map (or pick it here) to see its memory.")
    with solara.Column(classes=["colony-panel"]) as main:
        with solara.Row(style={"align-items": "center"}):
            solara.Select(
                label="Show the memory of forager",
                values=[NO_FORAGER, *ids],
                value=NO_FORAGER if picked is None else str(picked),
                on_value=pick,
            )
            if zoom is not None:
                solara.Checkbox(label="Zoom to it", value=zoom, disabled=picked is None)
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


def chart_svgs(model: ColonyModel) -> list[str]:
    """The three charts of the page as SVG: foragers by state, food delivered, coverage.

    From the datacollector's model variables (one value per step, from step 0): the columns
    ``foragers_<state>``, ``food_delivered`` and ``coverage``.
    """
    cols = model.datacollector.model_vars
    states = [
        Series(s.value.replace("_", " "), FORAGER_STATE_COLORS[s], cols[f"foragers_{s.value}"])
        for s in ForagerState
    ]
    total = model.food.initial + model.food.regrown
    return [
        # The states' colours are the map's legend's, beside the map: no legend of its own.
        line_chart(
            "Foragers by state (colours as in the legend)",
            states,
            y_max=float(model.n_foragers),
            legend=False,
        ),
        line_chart(
            f"Food delivered (of {total})",
            [Series("food delivered", FOOD_COLOR, cols["food_delivered"])],
            y_max=float(max(total, 1)),
            legend=False,
        ),
        line_chart(
            "Coverage",
            [Series("coverage", MEMORY_COLOR, cols["coverage"])],
            y_max=1.0,
            percent=True,
            legend=False,
        ),
    ]


@solara.component
def ColonyCharts(model: ColonyModel, steps: int = 0):
    """Foragers by state, food delivered and coverage over the steps, side by side (redrawn
    when `steps`, the model's step count, changes)."""
    svgs = solara.use_memo(lambda: chart_svgs(model), [model, model.steps])
    with solara.Row(classes=["colony-charts"], style={"flex-wrap": "wrap"}) as main:
        for svg in svgs:
            solara.HTML(tag="div", unsafe_innerHTML=svg, style="flex: 1 1 300px; min-width: 280px")
    return main


# ---------------------------------------------------------------------- the page


@solara.component
def ColonyLive(
    model: ColonyModel,
    forager: solara.Reactive[int | None],
    zoom: solara.Reactive[bool],
):
    """What changes as the model steps: the step counter, the map and the panel, the charts.

    Mesa's controller bumps its counter after every frame; this component alone reads it and
    hands the step count down, so that a frame re-renders this part of the page only (each
    reader of the counter would cost a render pass of its own).
    """
    update_counter.get()
    steps = model.steps
    with solara.Column(classes=["colony-main"]) as main:
        solara.Text(f"Step: {steps}", classes=["colony-steps"], style={"font-size": "16px"})
        with solara.Row(style={"align-items": "flex-start", "flex-wrap": "wrap"}):
            ColonyMap(model, forager, zoom, steps)
            ColonyPanel(model, forager, zoom, steps)
        ColonyCharts(model, steps)
    return main


@solara.component
def ColonyView(
    scenario: Scenario,
    params_spec: Mapping[str, Any],
    model: solara.Reactive[ColonyModel],
    params: solara.Reactive[dict[str, Any]],
):
    """The whole page for one session: the sidebar (Mesa's controller, the steps per frame,
    the controls) and the main area (`ColonyLive`)."""
    forager = solara.use_reactive(None)
    zoom = solara.use_reactive(False)
    choice = solara.use_reactive("auto")
    stride = solara.use_memo(lambda: FrameStride(model, choice), [])
    play_interval = solara.use_reactive(PLAY_INTERVAL_MS)
    use_threads = solara.use_reactive(False)  # a frame reads the model: not while it steps

    with solara.Column(gap="0px") as main:
        with solara.AppBar():
            solara.AppBarTitle(f"colony: {scenario.name}")
        with solara.Sidebar(), solara.Column():
            with solara.Card("Controls"):
                ModelController(
                    model,
                    model_parameters=params,
                    play_interval=play_interval,
                    render_interval=stride,
                    use_threads=use_threads,
                )
                solara.Select("Steps per frame", values=list(STEPS_PER_FRAME), value=choice)
                solara.Text(
                    "auto: as many as keep the map redrawn several times a second",
                    style={"font-size": "12px", "color": "#666"},
                )
            with solara.Card("Model parameters"):
                ModelSettings(model, params, params_spec)
        ColonyLive(model.value, forager, zoom)
    return main


def make_page(scenario_path: str | Path | None = None) -> Callable[[], Any]:
    """The page of a scenario, as a Solara component.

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
    spec = model_params(scenario, load_presets(scenario, path))

    @solara.component
    def Page():
        start = solara.use_memo(lambda: initial_values(spec), [])
        model = solara.use_reactive(solara.use_memo(lambda: PageModel(**start), []))
        params = solara.use_reactive(start)
        return ColonyView(scenario, spec, model, params)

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
