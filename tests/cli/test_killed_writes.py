"""Fault injection: real ``colony run``, ``terrain`` and ``sweep`` processes killed with SIGKILL
at many moments of their writes. After every kill each output path holds the complete old or
the complete new output, never neither and never a mix, and what the next run does first
(`colony.outdir.recover`, a sweep's resume) leaves no temporary behind.

Two kinds of moment: every `colony.output.fault_point` of the write in turn (the process kills
itself there, ``COLONY_TEST_KILL_AT=N``: the moments between the write's steps), and a few kills
from outside at delays after the write's temporary folder appears (moments inside the steps).
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shutil
import signal
import time
from pathlib import Path

import pytest

from colony.cli import main
from colony.outdir import MANIFEST, is_complete, recover
from colony.output import KILL_ENV, TRACE_ENV
from tests.cli import _forked

SMALL = """
name = "small"

[terrain]
width = 200.0
height = 200.0
circles = 5
min_diameter = 20.0
max_diameter = 40.0
min_gap = 10.0
penetration = 8.0
max_chain_length = 3
min_point_distance = 5.0

[colony]
foragers = 2
speed = 3.0
view_radius = 20.0
strategy = "random"
sharing = "none"

[food]
patches = 2
quantity = 2
min_distance = 25.0

[run]
seed = 2
steps = 3
"""

TIMEOUT = 120.0
DELAYS = (0.0, 0.002)  # seconds after the write's first temporary appears


def start(tmp_path: Path, argv: list[str], env: dict[str, str], *, no_exchange: bool = False):
    log = tmp_path / f"log{time.monotonic_ns()}.txt"
    proc = _forked.context().Process(
        target=_forked.command, args=(argv, str(tmp_path), env, str(log), no_exchange)
    )
    proc.start()
    return proc, log


def finish(proc, log: Path) -> int:
    proc.join(TIMEOUT)
    if proc.exitcode is None:
        proc.kill()
        proc.join()
        pytest.fail(f"colony did not end in {TIMEOUT} s:\n{log.read_text()}")
    return proc.exitcode


def traced(tmp_path: Path, argv: list[str], reset) -> list[str]:
    """The labels of the fault points of one uninterrupted run of ``colony ARGV``."""
    reset()
    trace = tmp_path / "trace.txt"
    trace.unlink(missing_ok=True)
    proc, log = start(tmp_path, argv, {TRACE_ENV: str(trace)})
    assert finish(proc, log) == 0, log.read_text()
    labels = [line.split(" ", 1)[1] for line in trace.read_text().splitlines()]
    assert labels, "no fault point was reached"
    return labels


def kill_at(tmp_path: Path, argv: list[str], point: int, **kw) -> str:
    """Run ``colony ARGV`` killing itself at fault point `point`; its log."""
    proc, log = start(tmp_path, argv, {KILL_ENV: str(point)}, **kw)
    assert finish(proc, log) == -signal.SIGKILL, log.read_text()
    return log.read_text()


def kill_after(tmp_path: Path, argv: list[str], watch: Path, pattern: str, delay: float) -> None:
    """Run ``colony ARGV``; SIGKILL it `delay` s after a name matching `pattern` is in `watch`."""
    proc, _ = start(tmp_path, argv, {})
    found = re.compile(pattern)
    deadline = time.monotonic() + TIMEOUT
    while proc.is_alive() and time.monotonic() < deadline:
        try:
            names = os.listdir(watch)
        except FileNotFoundError:
            names = []
        if any(found.match(n) for n in names):
            if delay:
                time.sleep(delay)
            break
    if proc.is_alive():
        os.kill(proc.pid, signal.SIGKILL)
    proc.join(TIMEOUT)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def same_run(a: dict[str, bytes], b: dict[str, bytes]) -> bool:
    """Two run folders' files equal, wall time (in summary.json, and so its hash) aside."""
    if sorted(a) != sorted(b):
        return False
    for name in a:
        if name == "summary.json":
            sa, sb = json.loads(a[name]), json.loads(b[name])
            sa.pop("wall_time_s"), sb.pop("wall_time_s")
            if sa != sb:
                return False
        elif name != MANIFEST and a[name] != b[name]:
            return False
    return True


def leftovers(parent: Path, name: str) -> list[str]:
    return sorted(n for n in os.listdir(parent) if n.startswith(f".{name}."))


# ---------------------------------------------------------------------- colony run


@pytest.mark.slow
def test_colony_run_killed_anywhere_leaves_the_old_or_the_new_output(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "small.toml").write_text(SMALL)
    out = tmp_path / "out"
    assert main(["run", "small.toml", "--out", str(tmp_path / "old"), "--seed", "4"]) == 0
    old = snapshot(tmp_path / "old")
    argv = ["run", "small.toml", "--out", "out"]

    def reset() -> None:
        shutil.rmtree(out, ignore_errors=True)
        shutil.copytree(tmp_path / "old", out)

    labels = traced(tmp_path, argv, reset)
    new = snapshot(out)
    assert is_complete(out) and not same_run(old, new)
    assert any("in place" in label for label in labels)

    def check(what: str) -> str:
        assert out.is_dir(), f"{what}: no output folder"
        now = snapshot(out)
        if now == old:
            return "old"
        assert same_run(now, new) and is_complete(out), f"{what}: a mix of old and new"
        return "new"

    seen = []
    for point in range(1, len(labels) + 1):
        what = f"killed at {labels[point - 1]!r}"
        reset()
        kill_at(tmp_path, argv, point)
        seen.append(check(what))  # at once: never neither, never a mix
        recover(out)  # what the next run does first
        assert check(what) == seen[-1] and leftovers(tmp_path, "out") == [], what
    assert "old" in seen and "new" in seen  # the kills straddled the swap
    for delay in DELAYS:
        reset()
        kill_after(tmp_path, argv, tmp_path, r"^\.out\.\w{8}\.tmp$", delay)
        check(f"killed {delay} s into the write")
        recover(out)
        assert leftovers(tmp_path, "out") == []
    # Into a new folder: nothing, or the complete new output.
    for point in (1, len(labels) // 2, len(labels) - 1):
        shutil.rmtree(out, ignore_errors=True)
        kill_at(tmp_path, argv, point)
        assert not out.exists() or same_run(snapshot(out), new)
        recover(out)
        assert leftovers(tmp_path, "out") == []


@pytest.mark.slow
def test_colony_run_without_the_exchange_is_made_whole_by_the_next_run(
    tmp_path, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)
    # The fallback (no renameat2): two renames; a kill between them leaves the folder aside,
    # and the next run puts a complete one back before anything else.
    (tmp_path / "small.toml").write_text(SMALL)
    out = tmp_path / "out"
    assert main(["run", "small.toml", "--out", str(tmp_path / "old"), "--seed", "4"]) == 0
    old = snapshot(tmp_path / "old")
    argv = ["run", "small.toml", "--out", "out"]

    def reset() -> None:
        shutil.rmtree(out, ignore_errors=True)
        shutil.copytree(tmp_path / "old", out)

    reset()
    trace = tmp_path / "trace.txt"
    proc, log = start(tmp_path, argv, {TRACE_ENV: str(trace)}, no_exchange=True)
    assert finish(proc, log) == 0, log.read_text()
    labels = [line.split(" ", 1)[1] for line in trace.read_text().splitlines()]
    new = snapshot(out)
    aside = next(i for i, label in enumerate(labels, 1) if "moved aside" in label)
    for point in (aside - 1, aside, aside + 1):
        reset()
        kill_at(tmp_path, argv, point, no_exchange=True)
        recover(out)
        now = snapshot(out)
        assert now == old or same_run(now, new), labels[point - 1]
        assert leftovers(tmp_path, "out") == []
    # Killed between the renames, the next `colony run` itself restores and then replaces.
    reset()
    kill_at(tmp_path, argv, aside, no_exchange=True)
    assert not out.exists() and leftovers(tmp_path, "out")
    assert main(["run", "small.toml", "--out", str(out), "--seed", "5"]) == 0
    assert json.loads((out / "summary.json").read_text())["seed"] == 5
    assert leftovers(tmp_path, "out") == []


# ---------------------------------------------------------------------- colony terrain


@pytest.mark.slow
def test_colony_terrain_killed_anywhere_leaves_each_file_old_or_new(tmp_path) -> None:
    (tmp_path / "small.toml").write_text(SMALL)
    png, geo = tmp_path / "t.png", tmp_path / "t.geojson"
    argv = ["terrain", "small.toml", "--png", "t.png", "--geojson", "t.geojson"]
    olds = {png: b"old png", geo: b"old geojson"}

    def reset() -> None:
        for path, data in olds.items():
            path.write_bytes(data)

    labels = traced(tmp_path, argv, reset)
    news = {path: path.read_bytes() for path in olds}
    states = set()
    for point in range(1, len(labels) + 1):
        reset()
        kill_at(tmp_path, argv, point)
        state = tuple(
            "old" if path.read_bytes() == olds[path] else "new"
            for path in olds
            if path.read_bytes() in (olds[path], news[path])
        )
        assert len(state) == 2, f"killed at {labels[point - 1]!r}: a file is neither"
        states.add(state)
    assert ("old", "old") in states and ("new", "new") in states
    for delay in DELAYS:
        reset()
        kill_after(tmp_path, argv, tmp_path, r"^\.t\.(png|geojson)\.\w{8}\.tmp$", delay)
        for path in olds:
            assert path.read_bytes() in (olds[path], news[path])


# ---------------------------------------------------------------------- colony sweep

BASE = SMALL.replace('name = "small"', 'name = "tiny"').replace("steps = 3", "steps = 30")


def sweep_table(out: Path) -> list[list[str]]:
    return list(csv.reader(io.StringIO((out / "sweep.csv").read_text())))


@pytest.mark.slow
def test_colony_sweep_killed_anywhere_keeps_complete_runs_and_resumes_to_the_same_bytes(
    tmp_path, capsys, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "sw.toml").write_text(
        '[sweep]\nscenario = "base.toml"\nseeds = 2\n[sweep.grid]\ncolony.foragers = [1, 2]\n'
    )
    assert main(["sweep", "sw.toml", "--out", str(tmp_path / "clean")]) == 0
    capsys.readouterr()
    clean = (tmp_path / "clean" / "sweep.csv").read_bytes()
    out = tmp_path / "out"
    argv = ["sweep", "sw.toml", "--out", "out"]
    labels = traced(tmp_path, argv, lambda: shutil.rmtree(out, ignore_errors=True))
    # The first moments of the first run folder's write and of sweep.csv's, then every 9th.
    points = [i for i, label in enumerate(labels, 1) if "r0000" in label or "sweep.csv" in label]
    points = sorted({*points[:6], *range(1, len(labels) + 1, 9)})
    for point in points:
        what = f"killed at {labels[point - 1]!r}"
        shutil.rmtree(out, ignore_errors=True)
        kill_at(tmp_path, argv, point)
        runs = out / "runs"
        done = (
            sorted(p.name for p in runs.iterdir() if not p.name.startswith("."))
            if runs.is_dir()
            else []
        )
        for name in done:
            assert is_complete(runs / name), f"{what}: {name} is not complete"
        if (out / "sweep.csv").exists():
            table = sweep_table(out)
            assert table[0][0] == "run_id", what
            assert {r[0] for r in table[1:]} <= set(done), what
        assert main([*argv[:2], "--out", str(out)]) == 0, what
        assert (out / "sweep.csv").read_bytes() == clean, what
        assert not [n for n in os.listdir(runs) if n.startswith(".")], what
        capsys.readouterr()
    for delay in DELAYS:
        shutil.rmtree(out, ignore_errors=True)
        kill_after(tmp_path, argv, out / "runs", r"^\.r\d{4}\.\w{8}\.tmp$", delay)
        assert main([*argv[:2], "--out", str(out)]) == 0
        assert (out / "sweep.csv").read_bytes() == clean
        capsys.readouterr()
