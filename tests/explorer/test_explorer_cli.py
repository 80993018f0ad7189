"""``colony explore``: one explorer out and home (figure 17); bad input exits 2, writes nothing."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from colony.cli import main
from colony.scenario import load_scenario
from colony.terrain import generate_terrain

ROOT = Path(__file__).resolve().parents[2]
SMALL = """
name = "small"
[terrain]
width = 300.0
height = 300.0
circles = 10
min_diameter = 30.0
max_diameter = 80.0
min_gap = 10.0
penetration = 10.0
[run]
seed = 3
"""


@pytest.fixture
def scenario(tmp_path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


def numbers(text: str, label: str) -> float:
    m = re.search(rf"{label}: ([0-9.]+)", text)
    assert m, text
    return float(m.group(1))


def test_explore_out_and_home(scenario, tmp_path, capsys):
    png = tmp_path / "fig17.png"
    terrain = generate_terrain(load_scenario(scenario).terrain, 3)
    goal = next(
        (x, y)
        for x, y in ((280.0, 280.0), (20.0, 280.0), (280.0, 20.0), (20.0, 20.0))
        if not terrain.contains((x, y))
    )
    code = main(["explore", str(scenario), "--goal", str(goal[0]), str(goal[1]), "--png", str(png)])
    out = capsys.readouterr().out
    assert code == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    walked = numbers(out, "out length")
    back = numbers(out, "return length")
    true = numbers(out, "true shortest path")
    assert walked >= true - 1e-3 and back >= true - 1e-3
    assert back <= walked + 1e-3
    assert "known optimum" in out


def test_explore_goal_inside_an_obstacle_prints_unreachable(scenario, tmp_path, capsys):
    terrain = generate_terrain(load_scenario(scenario).terrain, 3)
    inside = terrain.obstacles[0].representative_point()
    png = tmp_path / "x.png"
    code = main(
        ["explore", str(scenario), "--goal", str(inside.x), str(inside.y), "--png", str(png)]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "unreachable: walked" in out
    assert "return length" in out  # and it came home
    assert "true shortest path: none" in out
    assert png.exists()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--goal", "900", "10"], "--goal"),
        (["--goal", "10", "10", "--start", "-5", "10"], "--start"),
        (["--goal", "10", "10", "--view-radius", "1", "--speed", "2"], "--view-radius"),
        (["--goal", "10", "10", "--speed", "0"], "--speed"),
    ],
)
def test_explore_bad_input_exits_2_and_writes_nothing(scenario, tmp_path, capsys, extra, message):
    png = tmp_path / "never.png"
    code = main(["explore", str(scenario), *extra, "--png", str(png)])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err
    assert not png.exists()


def test_explore_start_inside_an_obstacle_is_an_error(scenario, tmp_path, capsys):
    terrain = generate_terrain(load_scenario(scenario).terrain, 3)
    inside = terrain.obstacles[0].representative_point()
    png = tmp_path / "never.png"
    code = main(
        [
            "explore",
            str(scenario),
            "--goal",
            "10",
            "10",
            "--start",
            str(inside.x),
            str(inside.y),
            "--png",
            str(png),
        ]
    )
    assert code == 2
    assert "inside an obstacle" in capsys.readouterr().err
    assert not png.exists()


def test_explore_missing_goal_is_a_usage_error(scenario, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["explore", str(scenario)])
    assert exc.value.code == 2


def test_explore_default_start_is_a_free_point_near_the_centre(scenario, tmp_path, capsys):
    terrain = generate_terrain(load_scenario(scenario).terrain, 3)
    goal = next(
        (x, y)
        for x, y in ((20.0, 20.0), (280.0, 20.0), (20.0, 280.0), (280.0, 280.0))
        if not terrain.contains((x, y))
    )
    png = tmp_path / "a.png"
    code = main(["explore", str(scenario), "--goal", str(goal[0]), str(goal[1]), "--png", str(png)])
    out = capsys.readouterr().out
    assert code == 0
    m = re.search(r"start: ([0-9.]+) ([0-9.]+)", out)
    assert m
    start = (float(m.group(1)), float(m.group(2)))
    assert not terrain.contains(start)
    assert abs(start[0] - 150) <= 60 and abs(start[1] - 150) <= 60
    assert "out length" in out
