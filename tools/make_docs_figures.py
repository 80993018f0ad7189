"""Regenerate the README's pictures of the colony: ``python tools/make_docs_figures.py``.

Writes, from ``scenarios/quickstart.toml`` (seed 7) and nothing else, so that the same code gives
the same bytes:

- ``tiles.png``: the uniform grid (MBP) over the terrain, tiles by type (paper, figure 3);
- ``colony.png``: the colony at step 600, foragers by state with their trails, patches sized by
  the food left;
- ``memory.png``: one forager's memory at step 250, zoomed on what it has explored: capsules,
  path of turning points, chains and cut nodes, link graph by state, planned path (figures 10,
  14 and 17);
- ``run.gif``: the first 900 steps, a frame every 6 steps.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from colony.community.model import ColonyModel
from colony.output import write_bytes
from colony.scenario import load_scenario
from colony.viz.animate import GifRecorder
from colony.viz.draw import (
    explorer_of,
    figure_bytes,
    model_figure,
    model_title,
    planned_route,
    tiles_figure,
)

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "quickstart.toml"
MEMORY_STEP = 250
COLONY_STEP = 600
GIF_STEPS = 900


def memory_forager(model: ColonyModel) -> int:
    """The forager to show: the one with the most memory nodes among those heading somewhere
    through the unknown with a plan of known nodes (ties: lowest id)."""
    best: tuple[int, int] | None = None
    for f in model.foragers:
        route = planned_route(f)
        ex = explorer_of(f)
        if route is None or ex is None or route.known < 1 or route.known == len(route.points) - 1:
            continue  # wants a plan with a known part and an assumed part (figure 14)
        key = (f.navigator.memory.n_nodes, -int(f.unique_id))
        if best is None or key > best:
            best = key
    if best is None:
        return int(model.foragers[0].unique_id)
    return -best[1]


def window_of(model: ColonyModel, forager: int, pad: float) -> tuple[float, float, float, float]:
    """A square window around the forager's explored area, inside the terrain."""
    f = next(f for f in model.foragers if int(f.unique_id) == forager)
    caps = f.navigator.memory.all_capsules()
    pts = np.concatenate([caps[:, 0:2], caps[:, 2:4]])
    r = float(caps[:, 4].max())
    lo = pts.min(axis=0) - r - pad
    hi = pts.max(axis=0) + r + pad
    side = float(max(hi - lo))
    mid = (lo + hi) / 2
    t = model.terrain
    side = min(side, t.width, t.height)
    x0 = float(np.clip(mid[0] - side / 2, 0, t.width - side))
    y0 = float(np.clip(mid[1] - side / 2, 0, t.height - side))
    return (x0, y0, x0 + side, y0 + side)


def main(argv: list[str] | None = None) -> int:
    """Write the four pictures into ``--out``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs")
    args = parser.parse_args(argv)
    scenario = load_scenario(SCENARIO)
    name = f"{scenario.name}, seed {scenario.run.seed}"

    model = ColonyModel.from_scenario(scenario)
    fig = tiles_figure(
        model.terrain,
        title=f"{name}: the grid (MBP), {model.terrain.grid.ncols} x "
        f"{model.terrain.grid.nrows} tiles, by type (paper, figure 3)",
    )
    outputs = {"tiles.png": figure_bytes(fig)}

    while model.steps < MEMORY_STEP:
        model.step()
    who = memory_forager(model)
    fig = model_figure(
        model,
        forager=who,
        trails=30,
        window=window_of(model, who, pad=10.0),
        title=f"{name}: forager {who}'s memory at step {model.steps} (paper, figures 10, 14, 17)",
    )
    outputs["memory.png"] = figure_bytes(fig)

    while model.steps < COLONY_STEP:
        model.step()
    fig = model_figure(model, trails=120, title=f"{name}, {model_title(model)}")
    outputs["colony.png"] = figure_bytes(fig)

    model = ColonyModel.from_scenario(scenario)
    recorder = GifRecorder(model, stride=6, max_frames=200, width=420)
    while model.running and model.steps < GIF_STEPS:
        model.step()
        recorder.capture(model)
    outputs["run.gif"] = recorder.finish()

    for file, data in outputs.items():
        write_bytes(args.out / file, data)
        print(f"wrote {args.out / file} ({len(data) / 1024:.0f} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
