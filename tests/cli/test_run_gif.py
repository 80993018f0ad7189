"""``colony run --gif``: run.gif beside the other files, a frame every --gif-stride steps, at most
--gif-frames frames, the same bytes in another process; bad options exit 2 and write nothing."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from colony.cli import main

ROOT = Path(__file__).resolve().parents[2]
QUICKSTART = str(ROOT / "scenarios" / "quickstart.toml")


def test_run_gif_writes_an_animation_of_the_run(tmp_path, capsys):
    out = tmp_path / "tmp"
    status = main(["run", QUICKSTART, "--steps", "40", "--gif", "--out", str(out)])
    assert status == 0, capsys.readouterr().err
    assert {"run.gif", "final.png", "summary.json"} <= {p.name for p in out.iterdir()}
    im = Image.open(out / "run.gif")
    assert im.format == "GIF"
    assert im.n_frames == 9  # steps 0, 5, ..., 40 (default stride 5)
    assert im.size[0] == 480
    frames = set()
    for i in range(im.n_frames):
        im.seek(i)
        frames.add(im.convert("RGB").tobytes())
    assert len(frames) == 9  # every frame differs: the foragers move, the title counts steps


def test_gif_frames_cap_doubles_the_stride(tmp_path, capsys):
    out = tmp_path / "few"
    args = ["run", QUICKSTART, "--steps", "40", "--gif", "--gif-frames", "4", "--out", str(out)]
    assert main(args) == 0, capsys.readouterr().err
    # Stride 5 would make 9 frames; 4 at most: stride 20, steps 0, 20, 40.
    assert Image.open(out / "run.gif").n_frames == 3


def test_without_gif_no_gif_is_written(tmp_path, capsys):
    out = tmp_path / "plain"
    assert main(["run", QUICKSTART, "--steps", "3", "--out", str(out)]) == 0
    assert "run.gif" not in {p.name for p in out.iterdir()}


@pytest.mark.parametrize(
    ("option", "value"), [("--gif-stride", "0"), ("--gif-stride", "-3"), ("--gif-frames", "1")]
)
def test_bad_gif_options_exit_2_and_write_nothing(tmp_path, capsys, option, value):
    out = tmp_path / "bad"
    status = main(["run", QUICKSTART, "--steps", "5", "--gif", option, value, "--out", str(out)])
    assert status == 2
    err = capsys.readouterr().err
    assert option in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.slow
def test_another_process_writes_the_same_gif(tmp_path, capsys):
    here, there = tmp_path / "here", tmp_path / "there"
    args = ["run", QUICKSTART, "--steps", "25", "--gif", "--gif-stride", "4"]
    assert main([*args, "--out", str(here)]) == 0, capsys.readouterr().err
    res = subprocess.run(
        [sys.executable, "-m", "colony", *args, "--out", str(there)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    data = (here / "run.gif").read_bytes()
    assert data == (there / "run.gif").read_bytes()
    assert Image.open(io.BytesIO(data)).n_frames == 8  # 0, 4, ..., 24, then 25
