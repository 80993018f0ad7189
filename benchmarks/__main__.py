"""Run the benchmarks and print their tables: ``python -m benchmarks [SECTION ...] [--quick]``.

`SECTIONS` is the registry: a benchmark module adds its sections there (name -> function taking
``quick`` and returning a list of `benchmarks.Table`; `benchmarks.rows_section` adapts a module
whose ``run()`` returns ``(label, value)`` rows). With no section named, all of them run, in
registry order.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

from benchmarks import (
    Table,
    colony_bench,
    explorer_bench,
    format_table,
    long_run_bench,
    memory_bench,
    rows_section,
    targets_bench,
    terrain_bench,
)

SECTIONS: dict[str, Callable[[bool], list[Table]]] = {
    "collision": terrain_bench.collision_section,
    "visibility": terrain_bench.visibility_section,
    "shortest-path": terrain_bench.shortest_path_section,
    "memory": rows_section("Explorer memory (TerrainMemory.update, bytes held)", memory_bench.run),
    "explorer": rows_section("Explorer (out/return ratios, cost per step)", explorer_bench.run),
    "colony": rows_section("Colony: cost per forager-step vs Mesa's Boids", colony_bench.run),
    "targets": targets_bench.targets_section,
    "long-run": long_run_bench.long_run_section,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument(
        "sections", nargs="*", metavar="SECTION", help=f"default: all of {', '.join(SECTIONS)}"
    )
    parser.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke run")
    args = parser.parse_args(argv)
    unknown = [name for name in args.sections if name not in SECTIONS]
    if unknown:
        parser.error(f"unknown section(s) {', '.join(unknown)}; known: {', '.join(SECTIONS)}")
    names = args.sections or list(SECTIONS)
    start = time.perf_counter()
    for name in names:
        for table in SECTIONS[name](args.quick):
            print(format_table(table), end="\n\n", flush=True)
    print(f"benchmarks done in {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
