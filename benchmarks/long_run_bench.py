"""Long runs stay fast and bounded (issue 21, item 7): ``python -m benchmarks long-run``.

The workload: ``scenarios/quickstart.toml`` with ``regrowth = 0.05`` (the food never runs out),
20 foragers, 40,000 steps. Its foragers walk the same planned legs to the patches and home again
and again, which is what made long runs slow down (step cost 1.23 -> 4.3 ms) and grow (about 320
bytes per forager-step) before this was fixed.

Measured, in one run:

1. **Step cost.** Every step is timed in lockstep with the Boids metronome of the ``targets``
   section (`benchmarks.targets_bench.lockstep`: CPU time of this process, in units of an
   interleaved Boids agent-step, which cancels what the machine's load does to both). The first
   tenth of the steps is the warm-up (the foragers explore the terrain and learn it); the value is
   the mean cost per step of the last tenth over that of the second tenth, the first tenth after
   the warm-up (target <= 1.3). The cost of every tenth is printed below the table.
2. **Bytes per recorded forager-step.** What the run records per forager-step (trajectories,
   agent records, model columns: `ColonyModel.records_nbytes`, counted from the arrays that hold
   them), growth from the end of the warm-up to the end over the forager-steps in between
   (target <= 32).
3. **The rest** (printed, no target): the growth of everything the process holds that is not the
   records, per forager-step: Python's allocations (tracemalloc) over a further tenth of steps
   run after the timed ones (tracing slows every allocation, so those are not timed), minus the
   records' growth there, with its largest sources (file:line).

``--quick`` runs 2,000 steps (for a smoke run: the targets are not meaningful there).
"""

from __future__ import annotations

import gc
import statistics
import time
import tracemalloc
from pathlib import Path

from benchmarks import Table
from benchmarks.targets_bench import BoidsClock, Target, Trace, lockstep
from colony.community.model import ColonyModel
from colony.scenario import load_scenario

__all__ = ["long_model", "long_run_section", "measure_long_run"]

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "quickstart.toml"
FORAGERS = 20
STEPS = 40_000
REGROWTH = 0.05
TARGET_RATIO = 1.3
TARGET_BYTES = 32.0


def long_model(foragers: int = FORAGERS, steps: int = STEPS) -> ColonyModel:
    """The workload: quickstart with regrowth, ``foragers`` foragers, ``steps`` steps."""
    scenario = load_scenario(SCENARIO)
    return ColonyModel.from_scenario(
        scenario, foragers=foragers, regrowth=REGROWTH, max_steps=steps
    )


def _tenths(trace: Trace) -> list[float]:
    """Mean cost per forager-step of each tenth of the steps, in Boids agent-steps."""
    n = trace.steps
    t = max(1, n // 10)
    return [trace.rel(k * t, (k + 1) * t if k < 9 else n) for k in range(10)]


def measure_long_run(
    foragers: int = FORAGERS,
    steps: int = STEPS,
    boids: BoidsClock | None = None,
    chunk: int = 20,
    top: int = 5,
) -> tuple[list[Target], list[list]]:
    """Targets 1 and 2 and the details (see the module docstring)."""
    tenth = max(1, steps // 10)
    model = long_model(foragers, steps + tenth)  # a tenth more: traced after the timed steps
    boids = boids if boids is not None else BoidsClock()
    trace = Trace("long", model.n_foragers)
    marks: list[tuple[int, int]] = []  # (steps done, records bytes) at each segment's end

    def segment(k: int) -> None:
        got = lockstep({"long": model}, k, boids, chunk=chunk)["long"]
        trace.seconds += got.seconds
        trace.boids += got.boids
        trace.tick_of += got.tick_of
        marks.append((trace.steps, model.records_nbytes))

    segment(tenth)  # the warm-up
    segment(steps - 2 * tenth)  # up to the last tenth
    segment(tenth)  # the last tenth
    gc.collect()  # then a further tenth, traced (tracing slows it: its cost is not used)
    tracemalloc.start(1)
    try:
        before = tracemalloc.take_snapshot()
        recs_before = model.records_nbytes
        traced = 0
        while model.running and traced < tenth:
            model.step()
            traced += 1
        gc.collect()
        after = tracemalloc.take_snapshot()
        recs_after = model.records_nbytes
    finally:
        tracemalloc.stop()
    costs = _tenths(trace)
    warm_steps, warm_bytes = marks[0]
    end_steps, end_bytes = marks[-1]
    fs = max(1, (end_steps - warm_steps) * model.n_foragers)
    per_fs = (end_bytes - warm_bytes) / fs
    ratio = costs[-1] / costs[1]
    stats = after.compare_to(before, "lineno")
    grown = sum(s.size_diff for s in stats)
    rest = (grown - (recs_after - recs_before)) / max(1, traced * model.n_foragers)
    rows = [
        Target(
            f"step cost, last tenth / second tenth ({steps:,} steps, {foragers} foragers)",
            ratio,
            TARGET_RATIO,
            "<=",
            detail="quickstart.toml, regrowth 0.05; the first tenth is the warm-up",
        ),
        Target(
            "bytes recorded per forager-step (trajectories, agent records, model columns)",
            per_fs,
            TARGET_BYTES,
            "<=",
            detail=f"from step {warm_steps:,} to {end_steps:,}",
        ),
    ]
    details: list[list] = [
        ["steps run; food delivered", f"{trace.steps:,}; {model.food_delivered:,}"],
        [
            "cost per forager-step by tenth (Boids agent-steps)",
            ", ".join(f"{c:.2f}" for c in costs),
        ],
        [
            "CPU µs per forager-step: second tenth, last tenth",
            f"{trace.us(tenth, 2 * tenth):.1f}, {trace.us(trace.steps - tenth):.1f}",
        ],
        ["Boids µs per agent-step (median tick)", f"{statistics.median(boids.ticks):.2f}"],
        ["records held at the end (MB)", f"{end_bytes / 1e6:.1f}"],
        [
            f"everything else: bytes per forager-step over {traced:,} more steps (tracemalloc)",
            f"{rest:.1f}",
        ],
    ]
    for s in sorted(stats, key=lambda s: s.size_diff, reverse=True)[:top]:
        frame = s.traceback[0]
        name = Path(frame.filename)
        where = f"{name.parent.name}/{name.name}:{frame.lineno}"
        details.append(
            [f"  grew there: {where}", f"{s.size_diff / max(1, traced * foragers):.1f} B/fs"]
        )
    return rows, details


def long_run_section(quick: bool = False) -> list[Table]:
    """The ``long-run`` section: one table of targets, one of the numbers behind them."""
    start = time.perf_counter()
    rows, details = measure_long_run(steps=2000 if quick else STEPS)
    main = Table(
        "Long runs (issue 21, item 7): ratios and bytes measured in this process",
        ["measure", "value", "target", "met"],
        [r.row() for r in rows],
    )
    main.notes += [f"{r.measure}: {r.detail}" for r in rows if r.detail]
    main.notes.append(
        f"section {time.perf_counter() - start:.0f} s wall"
        + (" (--quick: 2,000 steps; targets not meaningful)" if quick else "")
    )
    return [main, Table("Long runs: the numbers behind them", ["measure", "value"], details)]
