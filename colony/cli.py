"""The ``colony`` command.

Every subcommand validates all of its input before it writes anything; a bad input prints one
line per problem, naming the field, on standard error and exits with status 2 (no traceback).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from colony.scenario import Scenario, ScenarioError, load_scenario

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
        if seed < 0:
            raise ScenarioError([f"--seed: must be >= 0 (got {seed})"])
        scenario = scenario.model_copy(
            update={"run": scenario.run.model_copy(update={"seed": seed})}
        )
    return scenario


def _cmd_terrain(args: argparse.Namespace) -> int:
    from colony.output import write_bytes
    from colony.terrain import generate_terrain
    from colony.viz.draw import figure_bytes, terrain_figure

    scenario = _load(args.scenario, args.seed)
    png = args.png
    geojson = args.geojson
    if png is None and geojson is None:
        png = Path("results") / scenario.name / "terrain.png"
    terrain = generate_terrain(scenario.terrain, scenario.run.seed)
    # Render everything in memory first, so that a failure writes nothing.
    outputs: list[tuple[Path, bytes]] = []
    if png is not None:
        title = f"{scenario.name}, seed {scenario.run.seed}: {terrain.n_obstacles} obstacles"
        fig = terrain_figure(terrain, construction=args.construction, title=title)
        outputs.append((Path(png), figure_bytes(fig)))
    if geojson is not None:
        outputs.append((Path(geojson), terrain.to_geojson().encode()))
    for path, data in outputs:
        write_bytes(path, data)
        print(f"wrote {path}")
    print(
        f"{terrain.n_obstacles} obstacles, {terrain.n_vertices} vertices, "
        f"free area {terrain.free_area / (terrain.width * terrain.height):.1%}"
    )
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    status = 0
    for path in args.scenarios:
        try:
            load_scenario(path)
        except ScenarioError as exc:
            print(f"{path}: invalid", file=sys.stderr)
            _fail(exc.problems)
            status = EXIT_BAD_INPUT
        else:
            print(f"{path}: ok")
    return status


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``colony`` command."""
    parser = _Parser(prog="colony", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("terrain", help="generate a scenario's terrain and draw it")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--seed", type=int, default=None, help="override [run] seed")
    p.add_argument("--png", type=Path, default=None, help="write the drawing here")
    p.add_argument("--geojson", type=Path, default=None, help="write the obstacles here")
    p.add_argument(
        "--construction",
        action="store_true",
        help="also draw the circles, chains and points the generator used (paper, figure 1)",
    )
    p.set_defaults(func=_cmd_terrain)

    p = sub.add_parser("validate", help="check scenario files without running them")
    p.add_argument("scenarios", nargs="+", help="scenario TOML files")
    p.set_defaults(func=_cmd_validate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``colony`` command; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ScenarioError as exc:
        return _fail(exc.problems)


if __name__ == "__main__":
    sys.exit(main())
