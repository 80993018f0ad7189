"""``colony sweep``: a grid of runs over seeds, the same rows wherever they ran, resumable after
any interruption, and bad input refused before anything is written."""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import pickle
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import colony.sweep
from colony.cli import main
from colony.community.model import ColonyModel, make_terrain
from colony.scenario import load_scenario
from colony.sweep import METRICS, RUN_FILES, load_sweep, run_point

ROOT = Path(__file__).resolve().parents[1]

# A small world: each run of it takes a few hundredths of a second.
BASE = """
name = "tiny"

[terrain]
width = 200.0
height = 200.0
circles = 5
min_diameter = 20.0
max_diameter = 40.0
link_probability = 0.5
min_gap = 10.0
penetration = 8.0
chain_gap = 5.0
max_chain_length = 3
points_per_diameter = 0.3
min_point_distance = 5.0

[colony]
foragers = 2
speed = 3.0
view_radius = 20.0
strategy = "explorer"
sharing = "patches"

[food]
patches = 4
quantity = 2
min_distance = 25.0

[run]
seed = 99
steps = 60
"""

GRID = """
[sweep.grid]
colony.foragers = [1, 2]
colony.strategy = ["explorer", "random"]
"""


def write_sweep(
    folder: Path, *, seeds: str = "2", grid: str = GRID, extra: str = "", name: str = "sw.toml"
) -> Path:
    """A sweep file over ``base.toml`` (written beside it) in `folder`."""
    (folder / "base.toml").write_text(BASE)
    path = folder / name
    path.write_text(f'[sweep]\nscenario = "base.toml"\nseeds = {seeds}\n{grid}\n{extra}')
    return path


def sweep(capsys, path: Path, out: Path, *flags: str) -> tuple[int, str, str]:
    """``colony sweep`` in this process: status, stdout, stderr."""
    status = main(["sweep", str(path), "--out", str(out), *flags])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def ran_now(stdout: str) -> int:
    """How many runs the sweep reports having run (not skipped as finished)."""
    return int(re.search(r"(\d+) run now", stdout).group(1))


def finished_folders(out: Path) -> list[Path]:
    """The run folders under ``out/runs`` (hidden temporaries aside), sorted."""
    runs = out / "runs"
    return sorted(p for p in runs.iterdir() if not p.name.startswith(".")) if runs.exists() else []


def assert_complete(out: Path, n_runs: int) -> None:
    """Every run folder complete and parseable, one per run, nothing hidden left behind."""
    folders = finished_folders(out)
    assert [p.name for p in folders] == [f"r{i:04d}" for i in range(n_runs)]
    assert not [p for p in (out / "runs").iterdir() if p.name.startswith(".")]
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    for folder in folders:
        assert sorted(p.name for p in folder.iterdir()) == sorted([*RUN_FILES, "manifest.json"])
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["run_id"] == folder.name
        rows = list(csv.reader(io.StringIO((folder / "summary.csv").read_text())))
        assert len(rows) == 2 and rows[1][0] == folder.name
        model_rows = list(csv.reader(io.StringIO((folder / "model.csv").read_text())))
        assert model_rows[0][0] == "step" and len(model_rows) == summary["steps"] + 2
        list(csv.reader(io.StringIO((folder / "trips.csv").read_text())))
    table = list(csv.reader(io.StringIO((out / "sweep.csv").read_text())))
    assert [r[0] for r in table[1:]] == [f"r{i:04d}" for i in range(n_runs)]


# ---------------------------------------------------------------------- rows and layout


def test_rows_in_grid_order_and_equal_to_a_direct_run(tmp_path, capsys) -> None:
    path = write_sweep(tmp_path)
    status, stdout, err = sweep(capsys, path, tmp_path / "out")
    assert status == 0, err
    assert ran_now(stdout) == 8
    out = tmp_path / "out"
    assert_complete(out, 8)
    table = list(csv.reader(io.StringIO((out / "sweep.csv").read_text())))
    assert table[0] == ["run_id", "seed", "colony.foragers", "colony.strategy", *METRICS]
    # Grid order: the first key varies slowest, the seeds fastest.
    expected = [
        (str(f), s, str(seed)) for f in (1, 2) for s in ("explorer", "random") for seed in (0, 1)
    ]
    assert [(r[2], r[3], r[1]) for r in table[1:]] == expected
    # Every run folder's row is its line of sweep.csv.
    for folder, line in zip(finished_folders(out), table[1:], strict=True):
        assert list(csv.reader(io.StringIO((folder / "summary.csv").read_text())))[1] == line
    # A row holds what the model measured for that scenario and seed, run directly.
    scenario = load_scenario(tmp_path / "base.toml")
    scenario = scenario.model_copy(
        update={
            "colony": scenario.colony.model_copy(update={"foragers": 2, "strategy": "random"}),
            "run": scenario.run.model_copy(update={"seed": 1}),
        }
    )
    model = ColonyModel.from_scenario(scenario)
    while model.running:
        model.step()
    row = dict(zip(table[0], table[1 + 7], strict=True))
    assert row["run_id"] == "r0007"
    assert int(row["food_delivered"]) == model.food_delivered
    assert float(row["distance_walked"]) == model.distance_walked
    assert float(row["coverage"]) == model.coverage
    assert int(row["steps"]) == model.steps
    # What was swept is recorded with the output.
    assert (out / "sweep.toml").read_bytes() == path.read_bytes()
    record = json.loads((out / "sweep.json").read_text())
    assert record["runs"] == 8 and record["seeds"] == [0, 1]
    assert record["grid"] == {"colony.foragers": [1, 2], "colony.strategy": ["explorer", "random"]}
    # The progress bar counted every run.
    assert "8/8" in err


def test_run_point_is_plain_data_in_and_out_and_draws_nothing(tmp_path) -> None:
    plan = load_sweep(write_sweep(tmp_path))
    spec = plan.spec(5)
    # What a worker gets and gives back pickles (Dask and process pools need it).
    fn = pickle.loads(pickle.dumps(run_point))
    files = fn(pickle.loads(pickle.dumps(spec)))
    assert sorted(files) == sorted(RUN_FILES)
    assert all(isinstance(v, bytes) for v in files.values())
    assert not any(name.endswith(".png") for name in files)
    again = run_point(spec)
    for name in ("summary.csv", "model.csv", "trips.csv"):
        assert again[name] == files[name]
    one = json.loads(files["summary.json"])
    two = json.loads(again["summary.json"])
    assert one.pop("wall_time_s") >= 0 and two.pop("wall_time_s") >= 0
    assert one == two
    assert one["point"] == {"colony.foragers": 2, "colony.strategy": "explorer"}
    assert one["seed"] == 1


@pytest.mark.slow
def test_same_bytes_sequentially_on_processes_and_on_a_local_cluster(tmp_path, capsys) -> None:
    path = write_sweep(tmp_path)
    outs = {}
    for label, flags in (
        ("sequential", ()),
        ("processes", ("--workers", "2")),
        ("cluster", ("--scheduler", "local:2")),
    ):
        out = tmp_path / label
        status, stdout, err = sweep(capsys, path, out, *flags)
        assert status == 0, err
        assert ran_now(stdout) == 8
        assert_complete(out, 8)
        outs[label] = out
    reference = (outs["sequential"] / "sweep.csv").read_bytes()
    assert reference.count(b"\n") == 9
    for label in ("processes", "cluster"):
        assert (outs[label] / "sweep.csv").read_bytes() == reference, label
        for folder in finished_folders(outs["sequential"]):
            other = outs[label] / "runs" / folder.name
            for name in ("summary.csv", "model.csv", "trips.csv"):
                assert (other / name).read_bytes() == (folder / name).read_bytes(), (label, name)


def test_a_cluster_reached_by_its_address(tmp_path, capsys) -> None:
    import logging

    from distributed import LocalCluster

    path = write_sweep(tmp_path, seeds="[3]")
    status, _, err = sweep(capsys, path, tmp_path / "here")
    assert status == 0, err
    # A scheduler and a worker in this process (threads: quick to start), reached over TCP as
    # a remote cluster would be; worker processes are the test above's.
    with LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        protocol="tcp://",
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        status, stdout, err = sweep(capsys, path, tmp_path / "there", "--scheduler", address)
    assert status == 0, err
    assert f"on the Dask cluster at {address}" in stdout
    assert ran_now(stdout) == 4
    here = (tmp_path / "here" / "sweep.csv").read_bytes()
    assert (tmp_path / "there" / "sweep.csv").read_bytes() == here


# ---------------------------------------------------------------------- resuming


def test_resume_skips_finished_runs_redoes_the_rest_and_cleans_up(
    tmp_path, capsys, monkeypatch
) -> None:
    path = write_sweep(tmp_path)
    out = tmp_path / "out"
    assert sweep(capsys, path, out)[0] == 0
    clean = (out / "sweep.csv").read_bytes()
    # An interruption's leftovers: two runs never written, one folder incomplete (not from
    # colony: its writer renames whole folders), hidden temporaries of runs and of sweep.csv.
    runs = out / "runs"
    for name in ("r0001", "r0004"):
        for f in (runs / name).iterdir():
            f.unlink()
        (runs / name).rmdir()
    (runs / "r0006" / "summary.json").unlink()
    (runs / ".r0001.x1y2.tmp").mkdir()
    (runs / ".r0001.x1y2.tmp" / "model.csv").write_text("step,food\n0,")
    (runs / ".r0003.q9.old").mkdir()
    (out / ".sweep.csv.abc.tmp").write_text("run_id,se")
    kept = {
        p.name: (p / "summary.json").stat().st_ino
        for p in finished_folders(out)
        if p.name != "r0006"
    }
    calls = []
    real = colony.sweep.run_point

    def counting(spec):
        calls.append(spec["run_id"])
        return real(spec)

    monkeypatch.setattr(colony.sweep, "run_point", counting)
    status, stdout, err = sweep(capsys, path, out)
    assert status == 0, err
    assert sorted(calls) == ["r0001", "r0004", "r0006"]
    assert ran_now(stdout) == 3 and "5 finished before" in stdout
    assert "5/8" in err  # the bar starts with the finished runs counted
    assert_complete(out, 8)
    assert (out / "sweep.csv").read_bytes() == clean
    # Finished runs were not written again.
    for name, inode in kept.items():
        assert (runs / name / "summary.json").stat().st_ino == inode
    calls.clear()
    status, stdout, _ = sweep(capsys, path, out)
    assert status == 0 and calls == [] and ran_now(stdout) == 0
    assert (out / "sweep.csv").read_bytes() == clean


def test_resume_redoes_every_run_folder_that_is_not_complete(tmp_path, capsys, monkeypatch) -> None:
    path = write_sweep(tmp_path)
    out = tmp_path / "out"
    assert sweep(capsys, path, out)[0] == 0
    clean = (out / "sweep.csv").read_bytes()
    runs = out / "runs"
    model = runs / "r0002" / "model.csv"
    model.write_bytes(model.read_bytes()[: model.stat().st_size // 2])  # cut short
    (runs / "r0003" / "trips.csv").write_bytes(b"")  # emptied
    (runs / "r0005" / "model.csv").unlink()  # missing
    (runs / "r0007" / "manifest.json").unlink(missing_ok=True)  # no marker: nothing vouches
    calls = []
    real = colony.sweep.run_point

    def counting(spec):
        calls.append(spec["run_id"])
        return real(spec)

    monkeypatch.setattr(colony.sweep, "run_point", counting)
    status, _, err = sweep(capsys, path, out)
    assert status == 0, err
    assert sorted(calls) == ["r0002", "r0003", "r0005", "r0007"]
    assert_complete(out, 8)
    assert (out / "sweep.csv").read_bytes() == clean
    # A run folder to redo that holds a file colony did not write is refused, before any run.
    (runs / "r0004" / "model.csv").unlink()
    (runs / "r0004" / "notes.txt").write_text("mine")
    calls.clear()
    status, _, err = sweep(capsys, path, out)
    assert status == 2 and calls == []
    assert f"error: --out: {runs / 'r0004'} holds files colony did not write (notes.txt)" in err
    assert (runs / "r0004" / "notes.txt").read_text() == "mine"


@pytest.mark.slow
def test_killed_midway_then_run_again_ends_complete(tmp_path, capsys) -> None:
    # Runs long enough (tenths of a second) that the kill lands while some are in flight.
    path = write_sweep(tmp_path, extra="[run]\nsteps = 400\n")
    out = tmp_path / "out"
    log = tmp_path / "stderr.txt"  # a file, not a pipe: nobody reads it while it runs
    # faulthandler: should it ever hang, SIGABRT makes every process print where it is.
    cmd = [sys.executable, "-X", "faulthandler", "-m", "colony", "sweep", str(path)]
    with log.open("wb") as stderr:
        proc = subprocess.Popen(
            [*cmd, "--out", str(out), "--workers", "2"],
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=stderr,
            start_new_session=True,  # its own process group: the kill takes the workers too
        )
    try:
        deadline = time.monotonic() + 120
        while not finished_folders(out) and proc.poll() is None:
            if time.monotonic() > deadline:
                os.killpg(proc.pid, signal.SIGABRT)
                time.sleep(2)
                pytest.fail(f"no run finished in 120 s:\n{log.read_text()}")
            time.sleep(0.01)
        assert proc.poll() is None, log.read_text()
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    survivors = {p.name: (p / "summary.json").stat().st_ino for p in finished_folders(out)}
    assert 1 <= len(survivors) < 8
    status, stdout, err = sweep(capsys, path, out)
    assert status == 0, err
    assert ran_now(stdout) == 8 - len(survivors)
    assert_complete(out, 8)
    for name, inode in survivors.items():
        assert (out / "runs" / name / "summary.json").stat().st_ino == inode
    status, _, err = sweep(capsys, path, tmp_path / "clean")
    assert status == 0, err
    assert (out / "sweep.csv").read_bytes() == (tmp_path / "clean" / "sweep.csv").read_bytes()


def test_failed_and_interrupted_runs_are_retried(tmp_path, capsys, monkeypatch) -> None:
    path = write_sweep(tmp_path)
    out = tmp_path / "out"
    real = colony.sweep.run_point

    def flaky(spec):
        if spec["run_id"] == "r0002":
            raise RuntimeError("worker fell over")
        if spec["run_id"] == "r0005":
            raise KeyboardInterrupt
        return real(spec)

    monkeypatch.setattr(colony.sweep, "run_point", flaky)
    status, _, err = sweep(capsys, path, out)
    # Ctrl-C at r0005: what finished is kept (and sweep.csv written), the rest is left to do.
    assert status == 130
    assert 'error: run r0002 (seed 0, colony.foragers = 1, colony.strategy = "random")' in err
    assert "worker fell over" in err and "resume" in err
    assert [p.name for p in finished_folders(out)] == ["r0000", "r0001", "r0003", "r0004"]
    table = list(csv.reader(io.StringIO((out / "sweep.csv").read_text())))
    assert [r[0] for r in table[1:]] == ["r0000", "r0001", "r0003", "r0004"]

    def failing(spec):
        if spec["run_id"] == "r0002":
            raise RuntimeError("worker fell over again")
        return real(spec)

    monkeypatch.setattr(colony.sweep, "run_point", failing)
    status, stdout, err = sweep(capsys, path, out)
    assert status == 1  # a run failed: reported, the others written
    assert "worker fell over again" in err and "1 failed" in stdout
    assert len(finished_folders(out)) == 7
    monkeypatch.setattr(colony.sweep, "run_point", real)
    status, stdout, err = sweep(capsys, path, out)
    assert status == 0, err
    assert ran_now(stdout) == 1
    assert_complete(out, 8)


# ---------------------------------------------------------------------- refusals


BAD_SWEEPS = [
    (
        GRID.replace("colony.foragers", "colony.foragerz"),
        "2",
        "sweep.grid.colony.foragerz: unknown key",
    ),
    (GRID.replace("[1, 2]", "[1, 0]"), "2", "sweep.grid.colony.foragers: Input should be greater"),
    (GRID.replace("[1, 2]", "[2, 2]"), "2", "sweep.grid.colony.foragers: lists 2 twice"),
    (
        GRID.replace('["explorer", "random"]', '"random"'),
        "2",
        "sweep.grid.colony.strategy: must be a list",
    ),
    (GRID.replace('"random"', '"teleport"'), "2", "sweep.grid.colony.strategy: Input should be"),
    (GRID.replace("[1, 2]", "[]"), "2", "sweep.grid.colony.foragers: must list at least one value"),
    (GRID + "run.seed = [1, 2]\n", "2", "sweep.grid.run.seed: give the seeds as sweep.seeds"),
    (GRID + "terrain = [1]\n", "2", "sweep.grid.terrain: a table of settings"),
    (GRID, "0", "sweep.seeds: a count must be from 1"),
    (GRID, "[1, -1]", "sweep.seeds[1]: must be a whole number"),
    (GRID, "[3, 3]", "sweep.seeds[1]: 3 is listed twice"),
    (GRID, '"many"', "sweep.seeds: must be a list of seeds or a count"),
    (GRID + "[colony]\nforagerz = 3\n", "2", "colony.foragerz: unknown key"),
    (GRID + "[run]\nseed = 3\n", "2", "run.seed: the seeds are given by sweep.seeds"),
    (
        "[sweep.grid]\ncolony.speed = [3.0, 40.0]\n",
        "2",
        "colony.view_radius: must be above speed (40.0) (got 20.0)",
    ),
]


@pytest.mark.parametrize(("grid", "seeds", "message"), BAD_SWEEPS)
def test_a_bad_sweep_file_exits_2_naming_the_field(tmp_path, capsys, grid, seeds, message) -> None:
    path = write_sweep(tmp_path, grid=grid, seeds=seeds)
    status, _, err = sweep(capsys, path, tmp_path / "out")
    assert status == 2
    lines = err.strip().splitlines()
    assert all(line.startswith("error: ") for line in lines), err
    assert any(line.startswith(f"error: {message}") for line in lines), err
    assert not (tmp_path / "out").exists()


def test_every_problem_is_reported_at_once(tmp_path, capsys) -> None:
    (tmp_path / "base.toml").write_text(BASE)
    path = tmp_path / "sw.toml"
    path.write_text(
        '[sweep]\nscenario = "base.toml"\nseeds = [-1]\nseedz = 1\n'
        "[sweep.grid]\ncolony.foragerz = [1]\ncolony.foragers = [0]\n"
    )
    status, _, err = sweep(capsys, path, tmp_path / "out")
    assert status == 2
    assert err.splitlines() == [
        "error: sweep.seedz: unknown key",
        "error: sweep.seeds[0]: must be a whole number from 0 to 2**63-1 (got -1)",
        "error: sweep.grid.colony.foragerz: unknown key",
        "error: sweep.grid.colony.foragers: Input should be greater than or equal to 1 (got 0)",
    ]
    assert not (tmp_path / "out").exists()


def test_problems_name_where_the_field_was_set(tmp_path, capsys) -> None:
    # The grid, the sweep file's own tables, or the base scenario; and at which grid point.
    (tmp_path / "base.toml").write_text(BASE.replace("quantity = 2", "quantity = 0"))
    path = tmp_path / "sw.toml"
    path.write_text(
        '[sweep]\nscenario = "base.toml"\nseeds = 1\n'
        "[sweep.grid]\ncolony.speed = [3.0, 40.0]\ncolony.foragers = [1, 0]\n"
        "[run]\nsteps = 0\n"
    )
    status, _, err = sweep(capsys, path, tmp_path / "out")
    assert status == 2
    base = tmp_path / "base.toml"
    assert err.splitlines() == [
        f"error: food.quantity: Input should be greater than or equal to 1 (got 0) (in the base "
        f"scenario {base})",
        "error: run.steps: Input should be greater than or equal to 1 (got 0)",
        "error: sweep.grid.colony.foragers: Input should be greater than or equal to 1 (got 0) "
        "(at colony.speed = 3.0; and 1 more grid points)",
        f"error: colony.view_radius: must be above speed (40.0) (got 20.0) (in the "
        f"base scenario {base}) (at colony.speed = 40.0, colony.foragers = 1; and 1 more grid "
        "points)",
    ]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[sweep]\nscenario = "nope.toml"\nseeds = 1\n', "sweep.scenario: file not found"),
        ("[sweep]\nseeds = 1\n", "sweep.scenario: missing"),
        ('[sweep]\nscenario = "base.toml"\n', "sweep.seeds: missing"),
        ('[sweep]\nscenario = "base.toml"\nseeds = 1\nsedes = 2\n', "sweep.sedes: unknown key"),
        ("[colony]\nforagers = 3\n", "sweep: missing; a sweep file needs a [sweep] table"),
        ("[sweep\n", "sweep: TOML syntax error"),
    ],
)
def test_a_broken_sweep_file_exits_2(tmp_path, capsys, text, message) -> None:
    (tmp_path / "base.toml").write_text(BASE)
    path = tmp_path / "sw.toml"
    path.write_text(text)
    status, _, err = sweep(capsys, path, tmp_path / "out")
    assert status == 2
    assert f"error: {message}" in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_terrain_problems_are_found_before_any_run_starts(tmp_path, capsys, monkeypatch) -> None:
    # A nest inside an obstacle for one grid point and seed only: check_scenario's rule.
    seed = 4
    write_sweep(tmp_path)
    terrain = make_terrain(load_scenario(tmp_path / "base.toml").terrain, seed)
    inside = terrain.obstacles[0].representative_point()
    grid = f"[sweep.grid]\ncolony.nest = [[{inside.x!r}, {inside.y!r}], [100.0, 100.0]]\n"
    assert not terrain.contains((100.0, 100.0))
    path = write_sweep(tmp_path, grid=grid, seeds=f"[{seed}]")
    calls = []
    monkeypatch.setattr(colony.sweep, "run_point", lambda spec: calls.append(spec))
    status, _, err = sweep(capsys, path, tmp_path / "out")
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: sweep.grid.colony.nest: inside an obstacle")
    assert lines[0].endswith(f"(at seed {seed})")  # one of the two points: the first named
    assert calls == []
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (("--workers", "0"), "--workers: must be from 1 to 1024 (got 0)"),
        (("--workers", "two"), "--workers: must be a whole number"),
        (("--scheduler", "example.org"), "--scheduler: must be tcp://HOST:PORT"),
        (("--scheduler", "tcp://example.org:99999"), "--scheduler: must be tcp://HOST:PORT"),
        (("--scheduler", "local:0"), "--scheduler local:N: must be from 1"),
        (("--scheduler", "local:x"), "--scheduler local:N: must be a whole number"),
        (("--workers", "2", "--scheduler", "local:2"), "--workers: not used with --scheduler"),
        (("--connect-timeout", "0"), "--connect-timeout: must be from 0 to 3600"),
    ],
)
def test_bad_flags_exit_2_naming_the_flag(tmp_path, capsys, flags, message) -> None:
    status, _, err = sweep(capsys, write_sweep(tmp_path), tmp_path / "out", *flags)
    assert status == 2
    assert f"error: {message}" in err
    assert not (tmp_path / "out").exists()


def test_an_unreachable_scheduler_exits_2(tmp_path, capsys) -> None:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.monotonic()
    status, _, err = sweep(
        capsys,
        write_sweep(tmp_path),
        tmp_path / "out",
        "--scheduler",
        f"tcp://127.0.0.1:{port}",
        "--connect-timeout",
        "1",
    )
    assert status == 2
    assert f"error: --scheduler: cannot reach tcp://127.0.0.1:{port}" in err
    assert time.monotonic() - start < 30
    assert not (tmp_path / "out").exists()


def test_a_different_sweep_into_the_same_folder_is_refused(tmp_path, capsys) -> None:
    path = write_sweep(tmp_path, seeds="[5]")
    out = tmp_path / "out"
    assert sweep(capsys, path, out)[0] == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def refused(text: str, what: str) -> None:
        other = tmp_path / "other.toml"
        other.write_text(text)
        status, _, err = sweep(capsys, other, out)
        assert status == 2
        assert f"error: --out: {out} holds a different sweep ({what}" in err, err
        assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before

    text = path.read_text()
    refused(text.replace("seeds = [5]", "seeds = [5, 6]"), "its seeds differ")
    refused(text.replace("[1, 2]", "[1, 3]"), "its grid differs")
    refused(text + "[run]\nsteps = 61\n", "its base settings differ")
    # The base scenario is part of the sweep too.
    (tmp_path / "base.toml").write_text(BASE.replace("quantity = 2", "quantity = 3"))
    status, _, err = sweep(capsys, path, out)
    assert status == 2 and "its base settings differ" in err
    (tmp_path / "base.toml").write_text(BASE)
    # The same sweep written otherwise (a comment, the same number as a float) resumes.
    same = tmp_path / "same.toml"
    same.write_text("# the same runs\n" + text + "[colony]\nspeed = 3\n")
    status, stdout, err = sweep(capsys, same, out)
    assert status == 0, err
    assert ran_now(stdout) == 0


def test_an_output_folder_of_something_else_or_in_use_is_refused(tmp_path, capsys) -> None:
    path = write_sweep(tmp_path)
    other = tmp_path / "papers"
    other.mkdir()
    (other / "draft.txt").write_text("mine")
    status, _, err = sweep(capsys, path, other)
    assert status == 2 and f"error: --out: {other} is not empty and holds no sweep.json" in err
    assert sorted(p.name for p in other.iterdir()) == ["draft.txt"]
    status, _, err = sweep(capsys, path, tmp_path / "base.toml")
    assert status == 2 and "exists and is not a folder" in err
    # Another sweep holds the folder: this one must not write into it.
    busy = tmp_path / "busy"
    busy.mkdir()
    fd = os.open(busy, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        status, _, err = sweep(capsys, path, busy)
    finally:
        os.close(fd)
    assert status == 2 and f"error: --out: another colony sweep is writing into {busy}" in err
    assert not (busy / "sweep.csv").exists()


# ---------------------------------------------------------------------- the examples


def test_the_example_sweeps(tmp_path, capsys) -> None:
    plan = load_sweep(ROOT / "scenarios/sweeps/quickstart-sweep.toml")
    assert plan.n_runs == 54 and plan.seeds == (7, 8, 9)
    assert plan.keys == ("colony.foragers", "colony.strategy", "colony.sharing")
    assert plan.scenario(0)["run"]["steps"] == 500
    status, stdout, err = sweep(capsys, ROOT / "scenarios/sweeps/tiny.toml", tmp_path / "tiny")
    assert status == 0, err
    assert ran_now(stdout) == 8
    assert_complete(tmp_path / "tiny", 8)
