"""``colony terrain --from FILE`` (issue 17, item 10): draws and checks a terrain file; a bad file
exits 2 with one line naming the feature, no traceback, nothing written (issue 21, item 5)."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

from hypothesis import HealthCheck, given, settings

from colony.cli import main
from colony.community.model import make_terrain
from colony.scenario import load_scenario
from colony.terrain import Terrain
from tests.terrain._geojson_cases import mutated

ROOT = Path(__file__).resolve().parents[2]
COLONY = [sys.executable, "-m", "colony"]


def quickstart_text() -> str:
    s = load_scenario(ROOT / "scenarios/quickstart.toml")
    return make_terrain(s.terrain, s.run.seed).to_geojson()


def test_from_file_draws_and_rewrites_it_exactly(tmp_path):
    src = tmp_path / "map.geojson"
    src.write_text(quickstart_text())
    png, geo = tmp_path / "out" / "m.png", tmp_path / "out" / "m.geojson"
    res = subprocess.run(
        [*COLONY, "terrain", "--from", str(src), "--png", str(png), "--geojson", str(geo)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert geo.read_text() == src.read_text()
    n = Terrain.from_geojson(src.read_text()).n_obstacles
    assert f"{n} obstacles" in res.stdout


def test_from_file_with_a_bad_feature_exits_2_naming_it(tmp_path):
    data = json.loads(quickstart_text())
    data["features"][4]["geometry"]["coordinates"] = [[1.0, 2.0]]
    src = tmp_path / "map.geojson"
    src.write_text(json.dumps(data))
    res = subprocess.run(
        [*COLONY, "terrain", "--from", str(src)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2
    assert "--from" in res.stderr and "features[4]" in res.stderr
    assert "Traceback" not in res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.geojson"]


def test_from_a_missing_file_exits_2(tmp_path, capsys):
    assert main(["terrain", "--from", str(tmp_path / "none.geojson")]) == 2
    err = capsys.readouterr().err
    assert "--from" in err and "not found" in err


def test_generator_options_are_refused_with_from(tmp_path, capsys):
    src = tmp_path / "map.geojson"
    src.write_text(quickstart_text())
    for extra in (["--seed", "3"], ["--construction"]):
        assert main(["terrain", "--from", str(src), *extra]) == 2
        assert extra[0] in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.geojson"]


def test_scenario_and_from_are_one_or_the_other(tmp_path, capsys):
    src = tmp_path / "map.geojson"
    src.write_text(quickstart_text())
    res = subprocess.run(
        [*COLONY, "terrain", str(ROOT / "scenarios/quickstart.toml"), "--from", str(src)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=mutated())
def test_fuzz_from_file_exits_0_or_2_never_a_traceback(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("fuzz")
    src = folder / "map.geojson"
    src.write_text(json.dumps(data))
    png = folder / "t.png"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(["terrain", "--from", str(src), "--png", str(png)])
    assert status in (0, 2)
    if status == 2:
        (line,) = err.getvalue().strip().splitlines()
        assert line.startswith(f"error: --from: {src}: ")
        assert not png.exists()
    else:
        assert png.exists()
