"""Every size the schema allows runs, or is refused up front with an estimate (issue 21, item 4)."""

from __future__ import annotations

import re

import pytest

from colony import limits
from colony.cli import main
from colony.scenario import ScenarioError, parse_scenario


def problems(data: dict) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    return info.value.problems


def test_the_largest_colony_the_schema_allows_is_refused_or_fits():
    # foragers = 100000 took 8 GB and never reached step 5.
    (problem,) = problems({"colony": {"foragers": 100_000}})
    assert problem.startswith("colony.foragers:")


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"run": {"steps": 10_000_000}}, "run.steps"),
        ({"colony": {"foragers": 20_000}, "run": {"steps": 10_000}}, "colony.foragers"),
    ],
)
def test_a_run_too_big_for_the_machine_is_refused_with_its_estimate(data, field):
    (problem,) = problems(data)
    assert problem.startswith(f"{field}:")
    gb = float(re.search(r"about ([\d.]+) GB of memory", problem).group(1))
    foragers = data.get("colony", {}).get("foragers", 10)
    steps = data["run"]["steps"]
    per_step = limits.BYTES_PER_FORAGER_STEP
    expected = foragers * limits.BYTES_PER_FORAGER + foragers * steps * per_step
    assert gb == pytest.approx(expected / 1e9, abs=0.05)
    assert gb * 1e9 > limits.MEMORY_BUDGET


def test_a_terrain_that_would_draw_too_many_points_is_refused():
    data = {
        "terrain": {
            "width": 1e6,
            "height": 1e6,
            "circles": 5000,
            "min_diameter": 100.0,
            "max_diameter": 5000.0,
            "points_per_diameter": 1.0,
        }
    }
    (problem,) = problems(data)
    assert problem.startswith("terrain.points_per_diameter:")
    assert "2.5e+07 points" in problem


def test_the_shipped_scenarios_and_the_defaults_fit():
    parse_scenario({"run": {"steps": 1000}})
    for foragers, steps in ((10_000, 1000), (1, 1_000_000)):
        parse_scenario({"colony": {"foragers": foragers}, "run": {"steps": steps}})


def test_the_cli_refuses_a_too_big_run_before_it_starts(tmp_path, capsys):
    path = tmp_path / "big.toml"
    path.write_text("[run]\nsteps = 10000000\n")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "run.steps" in err and "GB" in err
    assert not (tmp_path / "out").exists()


def test_circles_are_bounded_by_what_the_generator_can_place():
    (problem,) = problems({"terrain": {"circles": 100_000}})
    assert problem.startswith("terrain.circles:")
