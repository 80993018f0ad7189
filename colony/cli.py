"""The ``colony`` command.

Every subcommand validates all of its input before it writes anything; a bad input prints one
line per problem, naming the field, on standard error and exits with status 2 (no traceback).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, get_args

from colony.output import csv_bytes, json_safe
from colony.scenario import (
    Scenario,
    ScenarioError,
    StrategyName,
    check_scenario,
    load_scenario,
    override,
)

if TYPE_CHECKING:
    from colony.community.model import ColonyModel

__all__ = ["main"]

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors follow the same rule: status 2, one line, no traceback."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"colony: error: {message}\n")


def _fail(problems: list[str]) -> int:
    for line in problems:
        print(f"error: {line}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _load(path: str, seed: int | None) -> Scenario:
    scenario = load_scenario(path)
    if seed is not None:
        scenario = override(scenario, "run.seed", seed, option="--seed")
    return scenario


def _write_files(outputs: list[tuple[str, Path, bytes]], command: str) -> int:
    """Write a command's files all or nothing (`colony.outdir.write_files`); the exit status."""
    from colony.outdir import write_files

    try:
        write_files([(path, data) for _, path, data in outputs], command=command)
    except OSError as exc:
        where = exc.filename or outputs[0][1]
        option = next((o for o, p, _ in outputs if str(p) == str(where)), outputs[0][0])
        kept = " and ".join(str(p) for _, p, _ in outputs)
        were = "is as it was" if len(outputs) == 1 else "are as they were"
        print(
            f"error: {option}: cannot write {where}: {exc.strerror}; nothing written: "
            f"{kept} {were}",
            file=sys.stderr,
        )
        return 1
    for _, path, _ in outputs:
        print(f"wrote {path}")
    return 0


def _cmd_terrain(args: argparse.Namespace) -> int:
    from colony.outdir import check_out_file
    from colony.terrain import Terrain, TerrainError
    from colony.viz.draw import figure_bytes, terrain_figure

    if args.source is not None:  # a terrain file, checked and drawn
        for given, option in ((args.seed, "--seed"), (args.construction or None, "--construction")):
            if given is not None:
                raise ScenarioError([f"{option}: only for a generated terrain, not with --from"])
        try:
            terrain = Terrain.from_geojson_file(args.source)
        except TerrainError as exc:
            problem = str(exc).removeprefix("geojson: ")
            raise ScenarioError([f"--from: {args.source}: {problem}"]) from None
        name, label = args.source.stem, args.source.name
    else:
        from colony.community.model import make_terrain

        scenario = _load(args.scenario, args.seed)
        if args.construction and scenario.terrain.file is not None:
            raise ScenarioError(["--construction: the scenario's terrain is a file, not generated"])
        terrain = None  # generated once the output paths are known to be writable
        name, label = scenario.name, f"{scenario.name}, seed {scenario.run.seed}"
    png = args.png
    geojson = args.geojson
    if png is None and geojson is None:
        png = Path("results") / name / "terrain.png"
    problems = []
    for option, path in (("--png", png), ("--geojson", geojson)):
        if path is not None:
            problems += check_out_file(path, option=option)
    if problems:
        return _fail(problems)
    if terrain is None:
        terrain = make_terrain(scenario.terrain, scenario.run.seed)
    # Render everything in memory first, so that a failure writes nothing.
    outputs: list[tuple[str, Path, bytes]] = []
    if png is not None:
        title = f"{label}: {terrain.n_obstacles} obstacles"
        fig = terrain_figure(terrain, construction=args.construction, title=title)
        outputs.append(("--png", Path(png), figure_bytes(fig)))
    if geojson is not None:
        outputs.append(("--geojson", Path(geojson), terrain.to_geojson().encode()))
    if _write_files(outputs, "terrain"):
        return 1
    print(
        f"{terrain.n_obstacles} obstacles, {terrain.n_vertices} vertices, "
        f"free area {terrain.free_area / (terrain.width * terrain.height):.1%}"
    )
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from colony.sweep import check_sweep, is_sweep_file

    status = 0
    for path in args.scenarios:
        what = ""
        if is_sweep_file(path):
            runs, problems = check_sweep(path)
            what = f" (sweep of {runs} runs)"
        else:
            try:
                problems = check_scenario(load_scenario(path))
            except ScenarioError as exc:
                problems = exc.problems
        if problems:
            print(f"{path}: invalid", file=sys.stderr)
            _fail(problems)
            status = EXIT_BAD_INPUT
        else:
            print(f"{path}: ok{what}")
    return status


def _with_settings(scenario: Scenario, settings: Sequence[str]) -> Scenario:
    """`scenario` with ``--set KEY=VALUE`` overrides (dotted names, as a sweep grid's keys).

    A value is read as a TOML value (``3``, ``2.5``, ``"maps"``, ``[[1.0, 2.0]]``); one that
    is not TOML is taken as a string, so ``colony.strategy=random`` works unquoted.

    Raises:
        ScenarioError: naming the field (``--set colony.foragerz: unknown field``, or the
            scenario's own message for a bad value).
    """
    import tomllib

    from colony.scenario import parse_scenario
    from colony.sweep import set_field

    # Only what was set (as `scenario.override` does): a dump of every default would put the
    # generator's parameters beside a terrain file, which the scenario refuses.
    data = scenario.model_dump(mode="json", exclude_unset=True)
    problems = []
    for text in settings:
        key, eq, raw = text.partition("=")
        key = key.strip()
        if not eq or not key:
            problems.append(f"--set {text}: give KEY=VALUE, e.g. colony.foragers=50")
            continue
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        problem = set_field(data, key, value)
        if problem is not None:
            problems.append(f"--set {problem}")
    if problems:
        raise ScenarioError(problems)
    return parse_scenario(data, name=scenario.name)


# ---------------------------------------------------------------------- colony run


def _versions() -> dict[str, str]:
    import platform
    from importlib.metadata import PackageNotFoundError, version

    import colony

    out = {"python": platform.python_version(), "colony": colony.__version__}
    for name in ("mesa", "numpy", "shapely", "scipy", "networkx", "pydantic", "matplotlib"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "missing"
    return out


def run_outputs(model: ColonyModel, scenario: Scenario, wall_time: float) -> dict[str, bytes]:
    """The files of a run, rendered in memory: name -> bytes (see ``colony run --help``).

    Everything but ``summary.json``'s ``wall_time_s`` is the same, byte for byte, for the same
    scenario and seed in any process.
    """
    from colony.community.metrics import TRIP_COLUMNS
    from colony.viz.draw import colony_figure, figure_bytes

    dc = model.datacollector
    names = list(dc.model_vars)
    n_rows = len(dc.model_vars[names[0]])
    model_rows = [[step, *(dc.model_vars[k][step] for k in names)] for step in range(n_rows)]
    tracks = model.trajectories
    ids = [int(f.unique_id) for f in model.foragers]
    traj_rows = [
        (step, ids[i], float(tracks[step, i, 0]), float(tracks[step, i, 1]))
        for step in range(tracks.shape[0])
        for i in range(tracks.shape[1])
    ]
    patches = [(p.position[0], p.position[1], p.initial, p.quantity) for p in model.food.patches]
    title = (
        f"{scenario.name}, seed {scenario.run.seed}: {model.n_foragers} {model.strategy} "
        f"foragers, {model.food_delivered} food in {model.steps} steps"
    )
    fig = colony_figure(
        model.terrain, nest=model.nest, patches=patches, trajectories=tracks, title=title
    )
    summary = {
        "scenario": scenario.name,
        "settings": scenario.model_dump(mode="json"),
        "seed": scenario.run.seed,
        "versions": _versions(),
        "steps": model.steps,
        "nest": list(model.nest),
        "totals": {
            "foragers": model.n_foragers,
            "food_initial": model.food.initial,
            "food_regrown": model.food.regrown,
            "food_delivered": model.food_delivered,
            "food_carried": model.food_carried,
            "food_remaining": model.food.remaining,
            "trips": len(model.trips),
            "distance_walked": model.distance_walked,
            "unreachable_patch_draws": len(model.food.unreachable),
        },
        "efficiency": {
            "food_per_distance": model.food_per_distance,
            "food_per_forager_step": model.food_per_forager_step,
        },
        "coverage": model.coverage,
        "mean_return_ratio": model.mean_return_ratio,
        "wall_time_s": wall_time,
    }
    text = json.dumps(json_safe(summary), indent=1, sort_keys=True, allow_nan=False) + "\n"
    return {
        "terrain.geojson": model.terrain.to_geojson(model.geojson_features()).encode(),
        "model.csv": csv_bytes(["step", *names], model_rows),
        "trajectories.csv": csv_bytes(["step", "agent_id", "x", "y"], traj_rows),
        "trips.csv": csv_bytes(TRIP_COLUMNS, [t.row() for t in model.trips]),
        "summary.json": text.encode(),
        "final.png": figure_bytes(fig),
    }


def _cmd_run(args: argparse.Namespace) -> int:
    scenario = _load(args.scenario, args.seed)
    if args.set:
        scenario = _with_settings(scenario, args.set)
    if args.steps is not None:
        if not 1 <= args.steps <= 10_000_000:
            raise ScenarioError([f"--steps: must be between 1 and 10000000 (got {args.steps})"])
        scenario = scenario.model_copy(
            update={"run": scenario.run.model_copy(update={"steps": args.steps})}
        )
    if args.gif_stride < 1:
        raise ScenarioError([f"--gif-stride: must be at least 1 (got {args.gif_stride})"])
    if args.gif_frames < 2:
        raise ScenarioError([f"--gif-frames: must be at least 2 (got {args.gif_frames})"])
    if args.strategy is not None:
        scenario = scenario.model_copy(
            update={"colony": scenario.colony.model_copy(update={"strategy": args.strategy})}
        )
    from tqdm import tqdm

    from colony.community.model import ColonyModel
    from colony.community.strategies import StrategyUnavailableError
    from colony.outdir import check_out_folder, write_folder
    from colony.warmup import notice_if_slow

    out = args.out if args.out is not None else Path("results") / scenario.name
    # Checking the scenario (it builds the terrain), building the model and its first step are
    # where numba compiles when `colony warm-up` has not run: said if slow, and kept out of the
    # progress bar's rate (which would estimate hours from it).
    with notice_if_slow(
        f"{scenario.name}: setting up; a first run also compiles numba kernels, once "
        "(`colony warm-up` does this ahead) ..."
    ):
        problems = check_out_folder(out, option="--out", replace=args.replace)
        problems += check_scenario(scenario)
        if problems:
            return _fail(problems)
        try:
            model = ColonyModel.from_scenario(scenario)
        except StrategyUnavailableError as exc:
            return _fail([f"colony.strategy: {exc}"])
        recorder = None
        if args.gif:
            from colony.viz.animate import GifRecorder

            recorder = GifRecorder(model, stride=args.gif_stride, max_frames=args.gif_frames)
        start = time.perf_counter()  # the run's wall time, as before: its steps, not its set-up
        model.step()
    if recorder is not None:
        recorder.capture(model)
    with tqdm(
        total=scenario.run.steps,
        initial=model.steps,
        file=sys.stderr,
        unit="step",
        desc=scenario.name,
        leave=False,
    ) as bar:
        while model.running:
            model.step()
            if recorder is not None:
                recorder.capture(model)
            bar.update()
    wall = time.perf_counter() - start
    files = run_outputs(model, scenario, wall)
    if recorder is not None:
        files["run.gif"] = recorder.finish()
    try:
        write_folder(out, files)
    except OSError as exc:
        kept = f"{out} is as it was" if out.exists() else f"nothing is at {out}"
        print(f"error: --out: cannot write {out}: {exc.strerror}; {kept}", file=sys.stderr)
        return 1
    print(
        f"wrote {out}: {model.steps} steps, {model.food_delivered} of "
        f"{model.food.initial + model.food.regrown} food delivered in {len(model.trips)} trips, "
        f"coverage {model.coverage:.1%}, {wall:.1f} s"
    )
    return 0


# ---------------------------------------------------------------------- colony explore


def _cmd_explore(args: argparse.Namespace) -> int:
    """One explorer from the start to the goal and back home, drawn as the paper's figure 17."""
    from colony.community.model import make_terrain
    from colony.explorer import Explorer, ExplorerStatus
    from colony.outdir import check_out_file
    from colony.viz.draw import explorer_figure, figure_bytes

    scenario = _load(args.scenario, args.seed)
    problems = []
    if not (math.isfinite(args.speed) and args.speed > 0):
        problems.append(f"--speed: must be a positive number (got {args.speed})")
    if not (math.isfinite(args.view_radius) and args.view_radius > args.speed):
        problems.append(f"--view-radius: must exceed the speed (got {args.view_radius})")
    if args.max_steps < 1:
        problems.append(f"--max-steps: must be at least 1 (got {args.max_steps})")
    png = args.png if args.png is not None else Path("results") / scenario.name / "explore.png"
    problems += check_out_file(png, option="--png")
    if problems:
        return _fail(problems)
    terrain = make_terrain(scenario.terrain, scenario.run.seed)

    def free_near_centre() -> tuple[float, float]:
        """The free point nearest to the terrain's centre on a fine lattice (default start)."""
        import numpy as np

        cx, cy = terrain.width / 2.0, terrain.height / 2.0
        step = max(terrain.width, terrain.height) / 400.0
        for k in range(401):
            span = range(-k, k + 1)
            ring = [(i, j) for i in span for j in span if max(abs(i), abs(j)) == k]
            pts = np.array([(cx + i * step, cy + j * step) for i, j in ring])
            pts = pts[(pts[:, 0] >= 0) & (pts[:, 0] <= terrain.width)]
            pts = pts[(pts[:, 1] >= 0) & (pts[:, 1] <= terrain.height)]
            free = pts[~np.asarray(terrain.contains_points(pts), dtype=bool)] if len(pts) else pts
            if len(free):
                best = free[np.argmin(np.hypot(free[:, 0] - cx, free[:, 1] - cy))]
                return (float(best[0]), float(best[1]))
        return (cx, cy)

    goal = (float(args.goal[0]), float(args.goal[1]))
    start = free_near_centre() if args.start is None else tuple(map(float, args.start))
    size = f"[0, {terrain.width:g}] x [0, {terrain.height:g}]"
    if not all(math.isfinite(c) for c in (*start, *goal)):
        problems.append("--start/--goal: coordinates must be finite numbers")
    else:
        if not terrain.in_bounds(start):
            problems.append(f"--start: {start} lies outside the terrain {size}")
        elif terrain.contains(start):
            problems.append(f"--start: {start} lies inside an obstacle")
        if not terrain.in_bounds(goal):
            problems.append(f"--goal: {goal} lies outside the terrain {size}")
    if problems:
        return _fail(problems)

    ex = Explorer(
        terrain, start, speed=args.speed, view_radius=args.view_radius, replan=args.replan
    )
    ex.go_to(goal)
    out = [start]
    while ex.status is ExplorerStatus.MOVING and ex.steps < args.max_steps:
        ex.step()
        out.append((float(ex.position[0]), float(ex.position[1])))
    reached = ex.status is ExplorerStatus.REACHED
    walked_out = ex.distance_walked
    steps_out = ex.steps
    gave_up = ex.status is ExplorerStatus.MOVING
    known = ex.return_home(start)
    back = [out[-1]]
    while ex.status is ExplorerStatus.MOVING and ex.steps < steps_out + args.max_steps:
        ex.step()
        back.append((float(ex.position[0]), float(ex.position[1])))
    walked_back = ex.distance_walked - walked_out
    true, _ = terrain.shortest_path(start, goal)

    verdict = "reached" if reached else ("gave up" if gave_up else "unreachable")
    title = (
        f"{scenario.name}, seed {scenario.run.seed}: speed {args.speed:g}, view radius "
        f"{args.view_radius:g}, {args.replan}; {verdict}"
    )
    fig = explorer_figure(
        terrain, ex.memory, out_path=out, back_path=back, start=start, goal=goal, title=title
    )
    if _write_files([("--png", Path(png), figure_bytes(fig))], "explore"):
        return 1
    print(f"start: {start[0]:.3f} {start[1]:.3f}")
    if reached:
        print(f"out length: {walked_out:.3f} ({steps_out} steps)")
    elif gave_up:
        print(f"gave up after {steps_out} steps: walked {walked_out:.3f}")
    else:
        print(f"unreachable: walked {walked_out:.3f} before giving up ({steps_out} steps)")
    if ex.status is ExplorerStatus.REACHED:
        print(f"return length: {walked_back:.3f} (known optimum {known:.3f})")
    else:
        print(f"return: not home after {ex.steps - steps_out} steps, walked {walked_back:.3f}")
    print(f"true shortest path: {true:.3f}" if math.isfinite(true) else "true shortest path: none")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``colony`` command."""
    import colony

    parser = _Parser(prog="colony", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--version",
        action="version",
        version=f"colony {colony.__version__}",
        help="print the version and exit",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("terrain", help="generate a scenario's terrain and draw it")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("scenario", nargs="?", default=None, help="scenario TOML file")
    what.add_argument(
        "--from",
        dest="source",
        type=Path,
        default=None,
        metavar="FILE",
        help="check and draw a terrain GeoJSON file instead of generating one",
    )
    p.add_argument("--seed", type=int, default=None, help="override [run] seed")
    p.add_argument("--png", type=Path, default=None, help="write the drawing here")
    p.add_argument("--geojson", type=Path, default=None, help="write the obstacles here")
    p.add_argument(
        "--construction",
        action="store_true",
        help="also draw the circles, chains and points the generator used (paper, figure 1)",
    )
    p.set_defaults(func=_cmd_terrain)

    p = sub.add_parser(
        "run",
        help="run a scenario",
        description="Run a scenario and write terrain.geojson, model.csv, trajectories.csv, "
        "trips.csv, summary.json, final.png and manifest.json (colony's marker: what it wrote) "
        "into a folder. A previous output is replaced atomically (at every instant the folder "
        "holds the old or the new output); a folder colony did not write is refused unless "
        "--replace is given.",
    )
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument(
        "--out", type=Path, default=None, help="output folder (default results/<scenario name>)"
    )
    p.add_argument(
        "--replace",
        action="store_true",
        help="replace --out even if colony did not write it (everything in it is deleted)",
    )
    p.add_argument("--steps", type=int, default=None, help="override [run] steps")
    p.add_argument("--seed", type=int, default=None, help="override [run] seed")
    p.add_argument(
        "--strategy", choices=get_args(StrategyName), default=None, help="override the strategy"
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any scenario field by its dotted name, as a sweep grid does "
        "(e.g. --set colony.foragers=50 --set food.patches=3); repeatable; a value is TOML "
        "(a bare word is a string)",
    )
    p.add_argument(
        "--gif",
        action="store_true",
        help="also write run.gif, an animation of the run (one frame every --gif-stride steps)",
    )
    p.add_argument(
        "--gif-stride", type=int, default=5, help="steps between frames of run.gif (default 5)"
    )
    p.add_argument(
        "--gif-frames",
        type=int,
        default=200,
        help="most frames kept in run.gif: past that the stride doubles, so memory stays "
        "bounded however long the run (default 200)",
    )
    p.set_defaults(func=_cmd_run)

    from colony import sweep as _sweep

    p = sub.add_parser(
        "sweep",
        help="run a grid of scenarios over seeds, locally or on a Dask cluster (resumable)",
        description=_sweep.DESCRIPTION,
    )
    _sweep.add_arguments(p)
    p.set_defaults(func=_sweep.sweep_command)

    from colony.viz import server as _server

    p = sub.add_parser(
        "viz",
        help="start the interactive page (Mesa's SolaraViz) on localhost",
        description=_server.DESCRIPTION,
    )
    _server.add_arguments(p)
    p.set_defaults(func=_server.serve_command)

    p = sub.add_parser(
        "explore",
        help="one explorer out to a goal and home again (the paper's figure 17)",
        description="One explorer on the scenario's terrain ([terrain], [run] seed) from the "
        "start to the goal and back home; draws the terrain, the explorer's chains, cut nodes, "
        "explored area and both ways, and prints the lengths.",
    )
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument(
        "--goal", nargs=2, type=float, required=True, metavar=("X", "Y"), help="the goal point"
    )
    p.add_argument(
        "--start",
        nargs=2,
        type=float,
        default=None,
        metavar=("X", "Y"),
        help="the start point (default: the free point nearest to the terrain's centre)",
    )
    p.add_argument("--seed", type=int, default=None, help="override [run] seed")
    p.add_argument("--speed", type=float, default=2.0, help="step length (default 2)")
    p.add_argument("--view-radius", type=float, default=30.0, help="view radius (default 30)")
    p.add_argument(
        "--replan",
        choices=("eager", "lazy"),
        default="eager",
        help="when the explorer replans its path (default eager)",
    )
    p.add_argument("--max-steps", type=int, default=1_000_000, help="safety cap on steps per way")
    p.add_argument(
        "--png",
        type=Path,
        default=None,
        help="write the drawing here (default results/<scenario name>/explore.png)",
    )
    p.set_defaults(func=_cmd_explore)

    from colony import warmup as _warmup

    p = sub.add_parser(
        "warm-up",
        help="compile the numba kernels a run needs, once (make demo's install step runs it)",
        description=_warmup.__doc__.splitlines()[0] if _warmup.__doc__ else None,
    )
    _warmup.add_arguments(p)
    p.set_defaults(func=_warmup.warm_up_command)

    p = sub.add_parser(
        "validate",
        help="check scenario and sweep files without running them",
        description="Check scenario files, and sweep files (a [sweep] table) with every run "
        "they make, as colony run and colony sweep would before running; one line per problem, "
        "naming the field; exit status 2 if any file is invalid.",
    )
    p.add_argument("scenarios", nargs="+", help="scenario or sweep TOML files")
    p.set_defaults(func=_cmd_validate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``colony`` command; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ScenarioError as exc:
        return _fail(exc.problems)
    except KeyboardInterrupt:
        print("colony: interrupted; nothing written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
