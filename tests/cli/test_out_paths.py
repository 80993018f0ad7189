"""Output paths: colony never deletes what it did not write, and refuses a bad path before the
run (exit 2, the option named), never after it."""

from __future__ import annotations

import errno
import json
from pathlib import Path

import pytest

from colony.cli import main
from colony.community.model import ColonyModel

MANIFEST = "manifest.json"  # colony's marker in every folder it writes (colony.outdir.MANIFEST)

ROOT = Path(__file__).resolve().parents[2]
RUN_FILES = sorted(
    [
        "final.png",
        "model.csv",
        "summary.json",
        "terrain.geojson",
        "trajectories.csv",
        "trips.csv",
        MANIFEST,
    ]
)

SMALL = """
name = "small"

[terrain]
width = 300.0
height = 300.0
circles = 8
min_diameter = 30.0
max_diameter = 60.0
min_gap = 15.0
penetration = 10.0
max_chain_length = 3
min_point_distance = 6.0

[colony]
foragers = 2
speed = 3.0
view_radius = 25.0
strategy = "random"
sharing = "none"

[food]
patches = 2
quantity = 2

[run]
seed = 2
steps = 5
"""


@pytest.fixture
def small(tmp_path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


def run(capsys, *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.fixture
def no_model(monkeypatch):
    """Fail the test if the run starts: a bad output path must be refused before it."""

    def refuse(*args, **kwargs):
        raise AssertionError("the run started before its output path was checked")

    monkeypatch.setattr(ColonyModel, "from_scenario", refuse)


# ---------------------------------------------------------------------- what colony may replace


def test_a_folder_colony_did_not_write_is_refused_and_kept(tmp_path, capsys, small, no_model):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "precious.txt").write_text("keep")
    status, _, err = run(capsys, "run", str(small), "--out", str(mine))
    assert status == 2
    assert f"error: --out: {mine} exists and was not written by colony" in err
    assert "--replace" in err
    assert [p.name for p in mine.iterdir()] == ["precious.txt"]
    assert (mine / "precious.txt").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "small.toml"]


def test_replace_replaces_a_folder_colony_did_not_write(tmp_path, capsys, small):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "precious.txt").write_text("not precious after all")
    status, _, err = run(capsys, "run", str(small), "--out", str(mine), "--replace")
    assert status == 0, err
    assert sorted(p.name for p in mine.iterdir()) == RUN_FILES
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "small.toml"]


def test_a_previous_output_is_replaced_but_not_one_with_files_added(tmp_path, capsys, small):
    out = tmp_path / "out"
    assert run(capsys, "run", str(small), "--out", str(out))[0] == 0
    status, _, err = run(capsys, "run", str(small), "--out", str(out), "--seed", "7")
    assert status == 0, err
    assert json.loads((out / "summary.json").read_text())["seed"] == 7
    assert sorted(p.name for p in out.iterdir()) == RUN_FILES
    (out / "notes.txt").write_text("my notes")
    status, _, err = run(capsys, "run", str(small), "--out", str(out), "--seed", "8")
    assert status == 2
    assert f"error: --out: {out} holds files colony did not write (notes.txt)" in err
    assert (out / "notes.txt").read_text() == "my notes"
    assert json.loads((out / "summary.json").read_text())["seed"] == 7
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "small.toml"]


def test_an_empty_folder_and_an_old_colony_output_are_replaced(tmp_path, capsys, small):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run(capsys, "run", str(small), "--out", str(empty))[0] == 0
    # An output of a colony from before the marker: exactly a run's files, its summary.json
    # colony's.
    legacy = tmp_path / "legacy"
    legacy.mkdir()
    for p in empty.iterdir():
        if p.name != MANIFEST:
            (legacy / p.name).write_bytes(p.read_bytes())
    status, _, err = run(capsys, "run", str(small), "--out", str(legacy), "--seed", "3")
    assert status == 0, err
    assert sorted(p.name for p in legacy.iterdir()) == RUN_FILES
    # The same names but a summary.json that is not colony's: not recognised.
    fake = tmp_path / "fake"
    fake.mkdir()
    (fake / "summary.json").write_text('{"mine": 1}')
    (fake / "model.csv").write_text("a,b\n")
    status, _, err = run(capsys, "run", str(small), "--out", str(fake))
    assert status == 2 and "was not written by colony" in err
    assert (fake / "summary.json").read_text() == '{"mine": 1}'


@pytest.mark.parametrize("where", [".", "", "..", "sub/..", "/"])
@pytest.mark.parametrize("replace", [False, True])
def test_the_current_folder_and_its_parents_are_refused(
    tmp_path, capsys, monkeypatch, small, no_model, where, replace
):
    work = tmp_path / "work"
    work.mkdir()
    (work / "sub").mkdir()
    (work / "thesis.tex").write_text("years of work")
    monkeypatch.chdir(work)
    status, _, err = run(capsys, "run", str(small), "--out", where, *(["--replace"] * replace))
    assert status == 2
    assert err.startswith("error: --out: ")
    assert "current folder" in err or "holds the current folder" in err
    assert sorted(p.name for p in work.iterdir()) == ["sub", "thesis.tex"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml", "work"]


def test_a_symbolic_link_is_refused(tmp_path, capsys, small, no_model):
    target = tmp_path / "target"
    target.mkdir()
    (target / "data.txt").write_text("x")
    link = tmp_path / "link"
    link.symlink_to(target)
    status, _, err = run(capsys, "run", str(small), "--out", str(link), "--replace")
    assert status == 2 and f"--out: {link} is a symbolic link" in err
    assert link.is_symlink() and (target / "data.txt").read_text() == "x"


# ---------------------------------------------------------------------- bad paths, up front


def bad_out_paths(tmp_path: Path) -> dict[str, tuple[str, str]]:
    """name -> (path, what the message says); each fails for root too."""
    (tmp_path / "f").write_text("a file")
    return {
        "under_proc": ("/proc/colony-x", "cannot write into /proc"),
        "read_only_folder": ("/proc/self/colony-x", "cannot write into /proc/"),
        "under_sys": ("/sys/colony-x", "cannot write into /sys"),
        "file_in_the_way": (str(tmp_path / "f" / "sub"), f"{tmp_path / 'f'} is a file"),
        "deeper_under_a_file": (str(tmp_path / "f" / "a" / "b"), f"{tmp_path / 'f'} is a file"),
        "is_a_file": (str(tmp_path / "f"), "exists and is not a folder"),
    }


@pytest.mark.parametrize(
    "case",
    [
        "under_proc",
        "read_only_folder",
        "under_sys",
        "file_in_the_way",
        "deeper_under_a_file",
        "is_a_file",
    ],
)
def test_run_refuses_a_bad_out_before_the_run(tmp_path, capsys, small, no_model, case):
    path, says = bad_out_paths(tmp_path)[case]
    status, _, err = run(capsys, "run", str(small), "--out", path)
    assert status == 2, err
    assert err.startswith("error: --out: ") and says in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f", "small.toml"]
    assert (tmp_path / "f").read_text() == "a file"


@pytest.fixture
def no_walk(monkeypatch):
    """Fail the test if the explorer starts walking before its --png was checked."""
    from colony.explorer import Explorer

    def refuse(*args, **kwargs):
        raise AssertionError("the explorer started before --png was checked")

    monkeypatch.setattr(Explorer, "go_to", refuse)


@pytest.mark.parametrize("case", ["folder", "under_proc", "file_in_the_way", "under_sys"])
def test_explore_refuses_a_bad_png_before_it_walks(tmp_path, capsys, small, no_walk, case):
    (tmp_path / "f").write_text("a file")
    (tmp_path / "pics").mkdir()
    path, says = {
        "folder": (str(tmp_path / "pics"), "is a folder"),
        "under_proc": ("/proc/colony-x.png", "cannot write into /proc"),
        "under_sys": ("/sys/colony-x.png", "cannot write into /sys"),
        "file_in_the_way": (str(tmp_path / "f" / "x.png"), "is a file"),
    }[case]
    status, _, err = run(capsys, "explore", str(small), "--goal", "10", "10", "--png", path)
    assert status == 2, err
    assert err.startswith("error: --png: ") and says in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f", "pics", "small.toml"]
    assert list((tmp_path / "pics").iterdir()) == []


@pytest.mark.parametrize("option", ["--png", "--geojson"])
def test_terrain_refuses_a_bad_path_and_writes_neither_file(tmp_path, capsys, small, option):
    good = {"--png": tmp_path / "t.png", "--geojson": tmp_path / "t.geojson"}
    argv = ["terrain", str(small)]
    for flag, path in good.items():
        argv += [flag, "/proc/colony-x" if flag == option else str(path)]
    status, _, err = run(capsys, *argv)
    assert status == 2, err
    assert err.startswith(f"error: {option}: ") and "cannot write into /proc" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml"]


def test_a_write_that_fails_at_the_end_keeps_the_old_output_and_says_so(
    tmp_path, capsys, small, monkeypatch
):
    out = tmp_path / "out"
    assert run(capsys, "run", str(small), "--out", str(out))[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    import colony.outdir

    real = colony.outdir.write_file_into

    def full(folder, name, data):
        if name == "trips.csv":
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(folder, name, data)

    monkeypatch.setattr(colony.outdir, "write_file_into", full)
    status, _, err = run(capsys, "run", str(small), "--out", str(out), "--seed", "9")
    assert status == 1
    assert f"error: --out: cannot write {out}: No space left on device" in err
    assert f"{out} is as it was" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "small.toml"]


def test_terrain_whose_second_write_fails_keeps_both_old_files_and_says_so(
    tmp_path, capsys, small, monkeypatch
):
    png, geo = tmp_path / "t.png", tmp_path / "t.geojson"
    png.write_bytes(b"old png")
    geo.write_bytes(b"old geojson")
    import colony.outdir

    real = colony.outdir.os.replace
    calls = []

    def failing(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(errno.EIO, "Input/output error")
        return real(src, dst)

    monkeypatch.setattr(colony.outdir.os, "replace", failing)
    argv = ["terrain", str(small), "--png", str(png), "--geojson", str(geo)]
    status, out, err = run(capsys, *argv)
    assert status == 1
    assert "wrote" not in out
    assert f"error: --geojson: cannot write {geo}: Input/output error" in err
    assert f"nothing written: {png} and {geo} are as they were" in err
    assert (png.read_bytes(), geo.read_bytes()) == (b"old png", b"old geojson")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml", "t.geojson", "t.png"]


def test_terrain_and_explore_files_in_a_run_folder_are_colonys(
    tmp_path, capsys, small, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    # Into the default folder, new: it gets a manifest, so a run may replace it afterwards.
    assert run(capsys, "terrain", str(small))[0] == 0
    folder = tmp_path / "results" / "small"
    assert sorted(p.name for p in folder.iterdir()) == [MANIFEST, "terrain.png"]
    assert run(capsys, "run", str(small))[0] == 0
    assert sorted(p.name for p in folder.iterdir()) == RUN_FILES
    # Into a run's folder: noted in its manifest, so the next run may replace the folder.
    assert run(capsys, "explore", str(small), "--goal", "150", "150", "--max-steps", "20")[0] == 0
    assert (folder / "explore.png").exists()
    status, _, err = run(capsys, "run", str(small), "--seed", "4")
    assert status == 0, err
    assert sorted(p.name for p in folder.iterdir()) == RUN_FILES
    # Into a folder of the user's: the file is written, the folder gets no manifest.
    mine = tmp_path / "mine"
    mine.mkdir()
    assert run(capsys, "terrain", str(small), "--png", str(mine / "t.png"))[0] == 0
    assert [p.name for p in mine.iterdir()] == ["t.png"]


@pytest.mark.parametrize("where", ["/proc/colony-x", "f/sub"])
def test_sweep_refuses_an_out_it_cannot_make_before_any_run(
    tmp_path, capsys, monkeypatch, small, where
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "f").write_text("a file")
    (tmp_path / "sw.toml").write_text('[sweep]\nscenario = "small.toml"\nseeds = 1\n')
    monkeypatch.setattr("colony.sweep.run_point", lambda spec: pytest.fail("a run started"))
    status, _, err = run(capsys, "sweep", "sw.toml", "--out", where)
    assert status == 2 and err.startswith("error: --out: "), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f", "small.toml", "sw.toml"]
