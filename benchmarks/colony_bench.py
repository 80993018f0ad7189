"""Colony benchmark: a quick look at the cost per forager-step against Mesa's BoidFlockers.

The explorer strategy on ``scenarios/valley.toml`` with 10 and with 100 foragers for the first
300 steps (exploring from the nest, the dearest phase of a run), against an agent-step of Mesa's
BoidFlockers example (200 boids), timed one after the other in this process, each on a fresh
terrain whose shared tables it builds in its first steps. A rough figure, printed without a
verdict: issue 8's target (a forager-step at most 1.0 x a Boids agent-step, 50 foragers for
2,000 steps) is measured by the ``targets`` section (`benchmarks.targets_bench`), interleaved
with Boids and after a warm-up.
"""

from __future__ import annotations

import time

from mesa.examples.basic.boid_flockers.model import BoidFlockers

from colony.community.model import ColonyModel
from colony.scenario import load_scenario

__all__ = ["run"]

STEPS = 300


def _boids_us_per_agent_step(agents: int = 200, steps: int = 100) -> float:
    model = BoidFlockers(population_size=agents, width=100, height=100, seed=1)
    for _ in range(5):
        model.step()
    start = time.perf_counter()
    for _ in range(steps):
        model.step()
    return (time.perf_counter() - start) / (steps * agents) * 1e6


def _colony_us_per_forager_step(foragers: int, steps: int = STEPS) -> float:
    scenario = load_scenario("scenarios/valley.toml")
    model = ColonyModel.from_scenario(
        scenario, foragers=foragers, strategy="explorer", max_steps=steps, coverage_every=steps
    )
    start = time.perf_counter()
    done = 0
    while model.running and done < steps:
        model.step()
        done += 1
    return (time.perf_counter() - start) / (done * foragers) * 1e6


def run() -> list[tuple[str, str]]:
    """Rows of (measure, value)."""
    boids = _boids_us_per_agent_step()
    rows = [("Mesa BoidFlockers, 200 boids: µs per agent-step", f"{boids:.1f}")]
    for n in (10, 100):
        cost = _colony_us_per_forager_step(n)
        rows.append(
            (
                f"valley.toml, explorer, {n} foragers, first {STEPS} steps: µs per forager-step",
                f"{cost:.1f} ({cost / boids:.2f} x Boids; the target: see the targets section)",
            )
        )
    return rows
