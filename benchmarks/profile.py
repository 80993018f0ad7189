"""Profile the reference workload under pyinstrument and print the top of the profile.

``python -m benchmarks.profile [--foragers 50] [--steps 2000] [--html out.html] [--top 15]``

The reference workload is the one of the ``targets`` section (`benchmarks.targets_bench`):
``scenarios/valley.toml``, explorer strategy, 50 foragers, 2,000 steps, built exactly as the
targets section builds it. The model is built (terrain and its shared tables too), and a small
colony is run once (`benchmarks.targets_bench.warm_up`: compiled kernels loaded), before the
profiler starts, so the profile holds the steps only (``--setup`` profiles all of it).

Printed: the functions with the most *self* time (time in the function's own code, not in what it
calls) and with the most *total* time (the function and everything it calls, each stack counted
once however often the function recurses in it), each as seconds and share of the profiled wall
time, then pyinstrument's call tree down to the frames of at least ``--tree-min`` % of the time.
``--html FILE`` also writes pyinstrument's interactive HTML page.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

from pyinstrument import Profiler

from benchmarks.targets_bench import FORAGERS, STEPS, reference_model, run_steps, warm_up

__all__ = ["main", "top_functions"]


def _label(frame: Any) -> str:
    path = frame.file_path_short or frame.file_path or "?"
    return f"{frame.function} ({path}:{frame.line_no})"


def top_functions(root: Any) -> tuple[dict[str, float], dict[str, float]]:
    """Self and total seconds per function of a pyinstrument frame tree.

    Self time of a frame is its time minus its real children's (pyinstrument's synthetic
    ``[self]`` children count as the frame's own); the total of a function counts each frame
    whose ancestors do not already include the same function (so recursion is not counted
    twice). The harness above the workload (the chain of frames from the root while one child
    holds nearly all the time, down to the colony's step) is left out of the totals.
    """
    tops = [root]  # the harness chain; a function may recur as several sibling frames
    while True:
        groups: dict[str, list[Any]] = defaultdict(list)
        for frame in tops:
            for c in frame.children:
                if not c.is_synthetic:
                    groups[_label(c)].append(c)
        whole = sum(f.time for f in tops)
        big = [fs for fs in groups.values() if sum(f.time for f in fs) >= 0.95 * whole]
        if len(big) != 1 or big[0][0].function == "step":
            break
        tops = big[0]
    own: dict[str, float] = defaultdict(float)
    total: dict[str, float] = defaultdict(float)
    stack: list[tuple[Any, frozenset[str]]] = [(frame, frozenset()) for frame in tops]
    while stack:
        frame, above = stack.pop()
        label = _label(frame)
        real = [c for c in frame.children if not c.is_synthetic]
        own[label] += frame.time - sum(c.time for c in real)
        if label not in above:
            total[label] += frame.time
        inner = above | {label}
        stack.extend((child, inner) for child in real)
    return dict(own), dict(total)


def _print_top(title: str, seconds: dict[str, float], wall: float, top: int) -> None:
    print(title)
    print("-" * len(title))
    ranked = sorted(seconds.items(), key=lambda kv: kv[1], reverse=True)[:top]
    for k, (label, s) in enumerate(ranked, 1):
        print(f"{k:3d}. {s / wall:6.1%}  {s:8.2f} s  {label}")
    print()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.profile",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--foragers", type=int, default=FORAGERS, help="default %(default)s")
    parser.add_argument("--steps", type=int, default=STEPS, help="default %(default)s")
    parser.add_argument("--top", type=int, default=15, help="functions listed (default 15)")
    parser.add_argument("--html", type=Path, default=None, help="also write pyinstrument's HTML")
    parser.add_argument(
        "--tree-min", type=float, default=2.0, help="call tree: hide frames below this %% of time"
    )
    parser.add_argument(
        "--interval", type=float, default=0.001, help="sampling interval, s (default 0.001)"
    )
    parser.add_argument("--setup", action="store_true", help="profile building the model too")
    args = parser.parse_args(argv)
    if args.foragers < 1 or args.steps < 1:
        parser.error("--foragers and --steps must be at least 1")

    profiler = Profiler(interval=args.interval)
    if not args.setup:
        warm_up()  # numba compiling or loading kernels is not what the steps cost
    if args.setup:
        profiler.start()
    start = time.perf_counter()
    model = reference_model(foragers=args.foragers, steps=args.steps)
    built = time.perf_counter() - start
    if not args.setup:
        profiler.start()
    start = time.perf_counter()
    done = run_steps(model, args.steps)
    stepping = time.perf_counter() - start
    profiler.stop()

    session = profiler.last_session
    wall = session.duration
    print(
        f"reference workload: valley.toml, explorer, {args.foragers} foragers, {done} steps "
        f"(asked {args.steps}); model built in {built:.1f} s, steps took {stepping:.1f} s = "
        f"{stepping / max(done * args.foragers, 1) * 1e6:.1f} µs per forager-step "
        f"(under the profiler); food delivered {model.food_delivered}"
    )
    print(f"profiled wall time {wall:.1f} s ({session.sample_count:,} samples)\n")
    root = session.root_frame()
    if root is None:
        print("no samples")
        return 0
    own, total = top_functions(root)
    _print_top(f"Top {args.top} by self time", own, wall, args.top)
    _print_top(f"Top {args.top} by total time (callees included)", total, wall, args.top)
    print(
        profiler.output_text(
            unicode=True,
            color=False,
            processor_options={"filter_threshold": args.tree_min / 100.0},
        )
    )
    if args.html is not None:
        args.html.write_text(profiler.output_html(), encoding="utf-8")
        print(f"wrote {args.html}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
