"""``colony run``: a run's files, written atomically, the same bytes in any process; bad input
exits 2 naming the field and writes nothing."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import colony.outdir
from colony.cli import main
from colony.community.metrics import TRIP_COLUMNS
from colony.community.model import make_terrain
from colony.outdir import write_folder
from colony.scenario import load_scenario
from colony.terrain import Terrain
from tests.community._worlds import bad_steps

ROOT = Path(__file__).resolve().parents[2]
FILES = [
    "final.png",
    "manifest.json",
    "model.csv",
    "summary.json",
    "terrain.geojson",
    "trajectories.csv",
    "trips.csv",
]

SMALL = """
name = "small"

[terrain]
width = 400.0
height = 400.0
circles = 14
min_diameter = 30.0
max_diameter = 70.0
min_gap = 15.0
penetration = 10.0
max_chain_length = 4
min_point_distance = 6.0

[colony]
foragers = 4
speed = 3.0
view_radius = 25.0
strategy = "random"
sharing = "maps"

[food]
patches = 3
quantity = 4
regrowth = 0.02

[run]
seed = 2
steps = 250
"""


def run_colony(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "colony", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture
def small(tmp_path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.slow
@pytest.mark.parametrize("strategy", ["random", "omniscient"])
def test_two_processes_write_the_same_bytes_and_the_files_keep_their_promises(
    tmp_path, small, strategy
):
    outs = []
    for name in ("a", "b"):
        res = run_colony(
            "run", str(small), "--out", str(tmp_path / name), "--strategy", strategy, cwd=tmp_path
        )
        assert res.returncode == 0, res.stderr
        assert "wrote" in res.stdout
        outs.append(tmp_path / name)
    a, b = outs
    assert sorted(p.name for p in a.iterdir()) == FILES
    for name in FILES:
        if name not in ("summary.json", "manifest.json"):  # the manifest has summary's SHA-256
            assert (a / name).read_bytes() == (b / name).read_bytes(), name
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in outs)
    assert isinstance(sa.pop("wall_time_s"), float)
    sb.pop("wall_time_s")
    assert sa == sb
    lines_a = (a / "summary.json").read_text().splitlines()
    lines_b = (b / "summary.json").read_text().splitlines()
    differ = [x for x, y in zip(lines_a, lines_b, strict=True) if x != y]
    assert all('"wall_time_s"' in line for line in differ)  # the one field that may differ
    check_run_folder(a, strategy)


def check_run_folder(out: Path, strategy: str) -> None:
    geo = json.loads((out / "terrain.geojson").read_text())
    terrain = Terrain.from_geojson(geo)
    kinds = [f["properties"]["kind"] for f in geo["features"]]
    assert kinds.count("nest") == 1 and kinds.count("food") == 3
    nest = next(f for f in geo["features"] if f["properties"]["kind"] == "nest")
    nest_xy = tuple(nest["geometry"]["coordinates"])
    summary = json.loads((out / "summary.json").read_text())
    steps = summary["steps"]
    assert summary["seed"] == 2 and summary["scenario"] == "small"
    assert summary["settings"]["colony"]["strategy"] == strategy
    assert {"mesa", "numpy", "shapely", "colony"} <= set(summary["versions"])
    # trajectories: every forager at every step, every step free and at most the speed
    rows = np.loadtxt(out / "trajectories.csv", delimiter=",", skiprows=1)
    assert rows.shape == ((steps + 1) * 4, 4)
    for agent in np.unique(rows[:, 1]):
        track = rows[rows[:, 1] == agent][:, 2:]
        assert tuple(track[0]) == nest_xy
        assert bad_steps(terrain, track, 3.0) == []
    # trips
    with (out / "trips.csv").open() as handle:
        assert handle.readline().strip().split(",") == list(TRIP_COLUMNS)
    trips = read_csv(out / "trips.csv")
    assert trips
    for t in trips:
        ret, known, true = (
            float(t[k]) for k in ("return_length", "known_optimal_return", "true_optimal_return")
        )
        assert abs(ret - known) <= 1e-9 * known
        assert ret >= true - 1e-9
    # model.csv: a row per step, food conserved
    model = read_csv(out / "model.csv")
    assert [int(r["step"]) for r in model] == list(range(steps + 1))
    for r in model:
        held = int(r["food_delivered"]) + int(r["food_carried"]) + int(r["food_remaining"])
        assert held == 12 + int(r["food_regrown"])
    totals = summary["totals"]
    assert totals["food_delivered"] == sum(int(t["food"]) for t in trips)
    assert totals["trips"] == len(trips)
    assert summary["efficiency"]["food_per_distance"] == pytest.approx(
        totals["food_delivered"] / totals["distance_walked"]
    )
    assert (out / "final.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_default_folder_is_results_name_and_a_rerun_replaces_it(tmp_path, small):
    res = run_colony("run", str(small), "--strategy", "omniscient", "--steps", "20", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    out = tmp_path / "results" / "small"
    assert sorted(p.name for p in out.iterdir()) == FILES
    (out / "final.png").write_bytes(b"colony wrote this name, so it may replace it")
    res = run_colony(
        "run", str(small), "--strategy", "bug2", "--steps", "30", "--seed", "5", cwd=tmp_path
    )
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in out.iterdir()) == FILES
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["steps"], summary["seed"]) == (30, 5)
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["small"]  # no leftovers


def test_an_interrupted_write_leaves_no_partial_folder(tmp_path, monkeypatch):
    written = []
    real = colony.outdir.write_file_into

    def failing(folder, name, data):
        if len(written) == 2:
            raise KeyboardInterrupt
        written.append(name)
        return real(folder, name, data)

    monkeypatch.setattr(colony.outdir, "write_file_into", failing)
    out = tmp_path / "runs" / "x"
    with pytest.raises(KeyboardInterrupt):
        write_folder(out, {name: b"data" for name in FILES})
    assert len(written) == 2
    assert list((tmp_path / "runs").iterdir()) == []


def test_write_folder_replaces_an_old_folder_whole(tmp_path):
    out = tmp_path / "x"
    write_folder(out, {"a.txt": b"1", "b.txt": b"2"})
    write_folder(out, {"c.txt": b"3"})
    assert sorted(p.name for p in out.iterdir()) == ["c.txt", "manifest.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]


def nest_inside_an_obstacle() -> str:
    scenario = load_scenario(ROOT / "scenarios/quickstart.toml")
    inside = make_terrain(scenario.terrain, scenario.run.seed).obstacles[2].representative_point()
    return f"[colony]\nnest = [{inside.x!r}, {inside.y!r}]\n"


BAD = {
    "unknown_key": ("[colony]\nforagerz = 3\n", "colony.foragerz"),
    "unknown_table": ("[colonie]\nforagers = 3\n", "colonie"),
    "wrong_type": ('[colony]\nforagers = "ten"\n', "colony.foragers"),
    "negative_foragers": ("[colony]\nforagers = -4\n", "colony.foragers"),
    "view_not_above_speed": ("[colony]\nspeed = 6.0\nview_radius = 6.0\n", "colony.view_radius"),
    "misspelt_strategy": ('[colony]\nstrategy = "bugg2"\n', "colony.strategy"),
    "misspelt_sharing": ('[colony]\nsharing = "map"\n', "colony.sharing"),
    "toml_syntax": ("[colony\nforagers = 3\n", "TOML syntax error"),
    "empty": ("", "empty"),
    "huge_foragers": ("[colony]\nforagers = 1000000000000000\n", "colony.foragers"),
    "huge_speed": ("[colony]\nspeed = 1e300\nview_radius = 1e301\n", "colony.speed"),
    "infinite_quantity": ("[food]\nquantity = inf\n", "food.quantity"),
    "huge_steps": ("[run]\nsteps = 99999999999\n", "run.steps"),
    "nest_outside": ("[colony]\nnest = [-5.0, 10.0]\n", "colony.nest"),
    "food_outside": ("[food]\npositions = [[2000.0, 1.0]]\n", "food.positions[0]"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_exits_2_naming_the_field_and_writes_nothing(tmp_path, capsys, case):
    text, field = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    status = main(["run", str(path), "--out", str(out), "--strategy", "omniscient"])
    err = capsys.readouterr().err
    assert status == 2
    assert field in err
    assert all(line.startswith("error: ") for line in err.strip().splitlines())
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_a_nest_inside_an_obstacle_exits_2_without_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(
        ROOT.joinpath("scenarios/quickstart.toml")
        .read_text()
        .replace("[colony]\n", nest_inside_an_obstacle(), 1)
    )
    res = run_colony("run", str(path), "--strategy", "omniscient", cwd=tmp_path)
    assert res.returncode == 2
    assert "colony.nest: inside an obstacle" in res.stderr
    assert "Traceback" not in res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]
    res = run_colony("validate", str(path), cwd=tmp_path)  # validate checks the terrain too
    assert res.returncode == 2
    assert "colony.nest: inside an obstacle" in res.stderr


def test_missing_file_and_bad_options_exit_2(tmp_path, capsys, small):
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "file not found" in capsys.readouterr().err
    assert main(["run", str(small), "--steps", "0"]) == 2
    assert "--steps" in capsys.readouterr().err
    assert main(["run", str(small), "--seed", "-1"]) == 2
    assert "--seed" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["run", str(small), "--strategy", "ants"])
    assert info.value.code == 2
    assert "--strategy" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml"]


def test_trip_columns_are_the_documented_ones():
    assert TRIP_COLUMNS == (
        "agent_id",
        "patch_id",
        "depart_step",
        "pickup_step",
        "home_step",
        "out_length",
        "return_length",
        "known_optimal_return",
        "true_optimal_return",
        "food",
        "out_route",
    )
