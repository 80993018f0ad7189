"""``colony warm-up``: compile the numba kernels of a run once, where setup is expected.

The hot loops are numba kernels (`colony.geometry.jit.njit`), compiled on their first call and
cached on disk (next to the sources, or in ``NUMBA_CACHE_DIR``). On a fresh clone the first
``colony run`` would pay that compilation, 25-50 s, inside its first steps. `warm_up` pays it
instead, with a progress line: it runs small colonies of every strategy on a small terrain,
through every phase of a trip (exploring, fetching food, carrying it home along known edges,
sharing at the nest), so that exactly the kernels a run calls, with the argument types a run
gives them, are compiled. Kernels no run calls are not compiled. Later processes load the
machine code from the cache.
"""

from __future__ import annotations

import importlib
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, TextIO

__all__ = [
    "KERNEL_MODULES",
    "WARM_UP_COLONIES",
    "add_arguments",
    "kernels",
    "notice_if_slow",
    "warm_up",
    "warm_up_command",
]

KERNEL_MODULES: tuple[str, ...] = (
    "colony.geometry.capsule",
    "colony.terrain.kernels",
    "colony.terrain.pair_index",
    "colony.explorer.known",
    "colony.explorer.links",
    "colony.community.strategies",
)
"""The modules that define numba kernels."""

_TERRAIN = {
    "width": 300.0,
    "height": 300.0,
    "circles": 8,
    "min_diameter": 30.0,
    "max_diameter": 60.0,
    "min_gap": 10.0,
    "penetration": 8.0,
    "max_chain_length": 4,
    "min_point_distance": 6.0,
}

WARM_UP_COLONIES: tuple[dict[str, Any], ...] = (
    {"strategy": "explorer", "sharing": "maps", "replan": "eager"},
    {"strategy": "explorer", "sharing": "patches", "replan": "lazy"},
    {"strategy": "random", "sharing": "none"},
    {"strategy": "bug2", "sharing": "none"},
    {"strategy": "omniscient", "sharing": "none"},
)
"""The colonies `warm_up` runs (on the same small terrain, each until its first trips)."""


def kernels() -> list[Any]:
    """Every numba dispatcher defined at the top level of `KERNEL_MODULES`."""
    from numba.core.registry import CPUDispatcher

    found: dict[int, Any] = {}
    for name in KERNEL_MODULES:
        module = importlib.import_module(name)
        for value in vars(module).values():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == name:
                found[id(value)] = value
    return list(found.values())


def _ready(dispatchers: list[Any]) -> int:
    return sum(1 for d in dispatchers if d.signatures)


def _colony(spec: dict[str, Any], steps: int) -> int:
    """Run one warm-up colony until two trips are done or `steps`; its step count."""
    from colony.community.model import ColonyModel
    from colony.terrain import TerrainParams

    model = ColonyModel(
        foragers=3,
        speed=3.0,
        view_radius=25.0,
        food_patches=2,
        food_quantity=2,
        food_min_distance=40.0,
        terrain=TerrainParams(**_TERRAIN),
        terrain_seed=1,
        seed=1,
        coverage_every=5,
        **spec,
    )
    while model.running and model.steps < steps and len(model.trips) < 2:
        model.step()
    return model.steps


def warm_up(
    *, out: TextIO | None = None, steps: int = 400, tick: float = 1.0
) -> tuple[int, int, float]:
    """Compile (or load from the cache) the kernels of a run, showing progress on `out`.

    Args:
        out: Where the progress goes (default: standard error).
        steps: Most steps of each warm-up colony.
        tick: Seconds between progress lines while compiling.

    Returns:
        ``(kernels compiled or loaded, kernels defined, seconds)``.
    """
    out = sys.stderr if out is None else out
    start = time.perf_counter()
    print("compiling kernels, once (later runs load them from numba's cache) ...", file=out)
    out.flush()
    dispatchers = kernels()
    total = len(dispatchers)
    done = threading.Event()
    phase = ["importing"]
    tty = out.isatty()

    def report() -> None:
        # A line every `tick` seconds (on a terminal, one line rewritten), so that no wait is
        # silent; numba holds the GIL for stretches of compiling, so a line may come late.
        last = ""
        while not done.wait(tick):
            elapsed = time.perf_counter() - start
            # Loaded from the cache, a kernel's helpers are part of its machine code, so the
            # count is of kernels compiled or loaded so far, not a fraction of `total`.
            line = f"  {phase[0]}: {_ready(dispatchers)} kernels ready ({elapsed:.0f} s)"
            if tty:
                print(f"\r{line:<78}", end="", file=out)
            elif line.split("(")[0] != last.split("(")[0] or int(elapsed) % 4 == 0:
                print(line, file=out)
            last = line
            out.flush()
        if tty:
            print(file=out)

    thread = threading.Thread(target=report, name="colony-warm-up", daemon=True)
    thread.start()
    try:
        for spec in WARM_UP_COLONIES:
            phase[0] = f"{spec['strategy']} colony (sharing {spec['sharing']})"
            _colony(spec, steps)
    finally:
        done.set()
        thread.join()
    seconds = time.perf_counter() - start
    ready = _ready(dispatchers)
    print(f"kernels ready in {seconds:.1f} s; runs now load them from the cache", file=out)
    return ready, total, seconds


@contextmanager
def notice_if_slow(
    message: str, *, after: float = 3.0, out: TextIO | None = None
) -> Iterator[None]:
    """Print `message` on `out` (default standard error) if the block runs past `after` s.

    ``colony run`` wraps its first step in it: on a fresh clone without ``colony warm-up``,
    that step is where numba compiles, and the user should be told why nothing moves.
    """
    stream = sys.stderr if out is None else out

    def say() -> None:
        print(message, file=stream)
        stream.flush()

    timer = threading.Timer(after, say)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def warm_up_command(args: Any) -> int:
    """Run ``colony warm-up``; returns the exit status."""
    warm_up(steps=args.steps)
    return 0


def add_arguments(parser: Any) -> None:
    """Add the ``colony warm-up`` options to `parser`."""
    parser.add_argument(
        "--steps",
        type=int,
        default=400,
        help="most steps of each small warm-up colony (default 400)",
    )
