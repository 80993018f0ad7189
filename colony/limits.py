"""What one machine of this project can run: a scenario's memory and time, estimated up front.

The schema's bounds keep every single value sane; some costs are products of several values (a
run keeps every forager's position at every step; the generator draws OBT points per unit of
every circle's diameter). `estimate_problems` estimates those products from the scenario alone
and refuses, naming the field and giving the estimate, what would not fit: a run that would
need more than `MEMORY_BUDGET` bytes or more than `TIME_BUDGET` seconds, a terrain whose
generator would draw more than `MAX_POINT_TRIES` points.

The rates were measured on this project's machine (2 cores shared by several users, 24 GB; see
the README, "Limits"); they are upper-end figures, so an estimate errs on the side of refusing.
A run may stop before ``run.steps`` (all food delivered), so what is estimated is its longest
possible run.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "BYTES_PER_FORAGER",
    "BYTES_PER_FORAGER_STEP",
    "MAX_POINT_TRIES",
    "MEMORY_BUDGET",
    "SECONDS_PER_FORAGER_STEP",
    "TIME_BUDGET",
    "estimate_problems",
]

#: Memory a run may take: half of the machine's 24 GB, which its users share.
MEMORY_BUDGET = 12e9
#: Longest run accepted: a day.
TIME_BUDGET = 24 * 3600.0
#: A forager's memory and strategy when the run starts (measured 36-63 KB at 1,000-4,000).
BYTES_PER_FORAGER = 64e3
#: What a run keeps per forager and step: its position and collected values during the run
#: (measured 476 bytes before the compact recorder, about 60 with it), then its
#: trajectories.csv row as the files are rendered (283 more). Kept at the older, larger figure
#: until the rendering streams too: a refusal should never be too late.
BYTES_PER_FORAGER_STEP = 800.0
#: One forager step of the explorer strategy (measured 0.27-0.30 ms at 1,000-4,000 foragers).
SECONDS_PER_FORAGER_STEP = 0.4e-3
#: Most points the generator may try (each circle makes OBT x diameter tries).
MAX_POINT_TRIES = 2_000_000


def _gb(n: float) -> str:
    return f"{n / 1e9:.1f} GB"


def _hours(s: float) -> str:
    return f"{s / 3600:.1f} h"


def estimate_problems(scenario: Any) -> list[str]:
    """The problems of a scenario too big for this machine, one message each naming a field.

    Args:
        scenario: A `colony.scenario.Scenario` whose fields passed their own checks.
    """
    problems = []
    colony, run, terrain = scenario.colony, scenario.run, scenario.terrain
    forager_steps = colony.foragers * run.steps
    memory = colony.foragers * BYTES_PER_FORAGER + forager_steps * BYTES_PER_FORAGER_STEP
    seconds = forager_steps * SECONDS_PER_FORAGER_STEP
    if memory > MEMORY_BUDGET or seconds > TIME_BUDGET:
        field = "run.steps" if run.steps > colony.foragers else "colony.foragers"
        need = []
        if memory > MEMORY_BUDGET:
            need.append(f"about {_gb(memory)} of memory (this machine gives {_gb(MEMORY_BUDGET)})")
        if seconds > TIME_BUDGET:
            need.append(f"about {_hours(seconds)} (at most {_hours(TIME_BUDGET)} accepted)")
        problems.append(
            f"{field}: {colony.foragers} foragers x {run.steps} steps is too big a run: it "
            f"would need {' and '.join(need)}; give fewer foragers or steps"
        )
    tries = terrain.circles * terrain.points_per_diameter * terrain.max_diameter
    if tries > MAX_POINT_TRIES:
        problems.append(
            f"terrain.points_per_diameter: {terrain.circles} circles of diameter up to "
            f"{terrain.max_diameter:g} at {terrain.points_per_diameter:g} points per unit would "
            f"draw up to {tries:.3g} points; at most {MAX_POINT_TRIES:,} fit this machine "
            "(fewer or smaller circles, or a lower points_per_diameter)"
        )
    return problems
