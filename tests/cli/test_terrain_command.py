"""``colony terrain``: draws a scenario's terrain; bad input exits 2 and writes nothing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from colony.terrain import Terrain

ROOT = Path(__file__).resolve().parents[2]


def run_colony(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "colony", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_terrain_writes_png_and_geojson(tmp_path):
    png, geo = tmp_path / "t.png", tmp_path / "t.geojson"
    res = run_colony(
        "terrain",
        str(ROOT / "scenarios/quickstart.toml"),
        "--png",
        str(png),
        "--geojson",
        str(geo),
        "--construction",
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    terrain = Terrain.from_geojson(geo.read_text())
    assert terrain.n_obstacles > 10
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.geojson", "t.png"]


def test_seed_option_changes_the_terrain(tmp_path):
    outs = []
    for seed in ("1", "2", "1"):
        geo = tmp_path / f"{len(outs)}.geojson"
        res = run_colony(
            "terrain",
            str(ROOT / "scenarios/quickstart.toml"),
            "--seed",
            seed,
            "--geojson",
            str(geo),
            cwd=tmp_path,
        )
        assert res.returncode == 0, res.stderr
        outs.append(geo.read_bytes())
    assert outs[0] == outs[2]
    assert outs[0] != outs[1]


BAD = {
    "unknown_key": ("[terrain]\nwidht = 100.0\n", "terrain.widht"),
    "wrong_type": ('[terrain]\ncircles = "many"\n', "terrain.circles"),
    "min_above_max": (
        "[terrain]\nmin_diameter = 90.0\nmax_diameter = 40.0\n",
        "terrain.max_diameter",
    ),
    "probability_1_5": ("[terrain]\nlink_probability = 1.5\n", "terrain.link_probability"),
    "hull_k_2": ("[terrain]\nhull_k = 2\n", "terrain.hull_k"),
    "negative_width": ("[terrain]\nwidth = -5.0\n", "terrain.width"),
    "toml_syntax": ("[terrain\nwidth = 1\n", "TOML syntax error"),
    "unknown_table": ("[terain]\nwidth = 1.0\n", "terain"),
    "empty": ("", "empty"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_exits_2_names_field_writes_nothing(tmp_path, case):
    text, field = BAD[case]
    scenario = tmp_path / "bad.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    res = run_colony(
        "terrain",
        str(scenario),
        "--png",
        str(out / "t.png"),
        "--geojson",
        str(out / "t.geojson"),
        cwd=tmp_path,
    )
    assert res.returncode == 2
    assert field in res.stderr
    assert "Traceback" not in res.stderr
    assert not out.exists()
    assert not (tmp_path / "results").exists()


def test_missing_file_exits_2(tmp_path):
    res = run_colony("terrain", str(tmp_path / "nope.toml"), cwd=tmp_path)
    assert res.returncode == 2
    assert "file not found" in res.stderr
    assert "Traceback" not in res.stderr
    assert list(tmp_path.iterdir()) == []


def test_validate_reports_each_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[run]\nseed = -1\n")
    res = run_colony("validate", str(ROOT / "scenarios/quickstart.toml"), str(bad), cwd=tmp_path)
    assert res.returncode == 2
    assert "quickstart.toml: ok" in res.stdout
    assert "run.seed" in res.stderr


def test_usage_error_exits_2(tmp_path):
    res = run_colony("terrain", cwd=tmp_path)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith("colony: error:")
    assert "scenario" in last
