"""``colony warm-up`` compiles what a run needs, saying so; a run after it compiles nothing; a
run without it says why its first step is slow."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from colony.warmup import kernels, notice_if_slow
from tests.cli.test_run_command import SMALL


def cache_state(folder: Path) -> dict[str, tuple[int, int]]:
    """Every file of a numba cache folder: its size and modification time."""
    return {
        str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in folder.rglob("*")
        if p.is_file()
    }


def colony(*args: str, cache: Path, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    return subprocess.run(
        [sys.executable, "-m", "colony", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=1200,
    )


@pytest.mark.slow
def test_warm_up_compiles_once_and_a_run_after_it_compiles_nothing(tmp_path):
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    scenario = tmp_path / "small.toml"
    scenario.write_text(SMALL.replace('strategy = "random"', 'strategy = "explorer"'))
    # Without the warm-up, setting up compiles: the run says so instead of sitting silent.
    res = colony(
        "run",
        str(scenario),
        "--out",
        str(tmp_path / "a"),
        "--steps",
        "3",
        cache=cache,
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    assert "compiles numba kernels, once" in res.stderr
    assert "colony warm-up" in res.stderr
    res = colony("warm-up", cache=cache, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    lines = res.stderr.splitlines()
    assert lines[0].startswith("compiling kernels, once")
    assert any("explorer colony" in line and "kernels ready" in line for line in lines)
    assert lines[-1].startswith("kernels ready in")
    before = cache_state(cache)
    assert len(before) > 20  # the kernels' cache files
    res = colony("run", str(scenario), "--out", str(tmp_path / "b"), cache=cache, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "wrote" in res.stdout
    assert "compiling" not in res.stderr
    assert cache_state(cache) == before  # nothing compiled (nor written) during the run


def test_notice_if_slow_speaks_only_when_the_block_is_slow():
    out = io.StringIO()
    with notice_if_slow("slow!", after=0.05, out=out):
        time.sleep(0.3)
    assert out.getvalue() == "slow!\n"
    out = io.StringIO()
    with notice_if_slow("slow!", after=0.5, out=out):
        pass
    time.sleep(0.6)
    assert out.getvalue() == ""


def test_the_warm_up_knows_the_kernels():
    found = kernels()
    names = {f"{d.py_func.__module__}.{d.py_func.__name__}" for d in found}
    assert len(found) == len(names) > 50
    # Every module that uses the project's njit is listed (a new one would be missed).
    root = Path(__file__).resolve().parents[2] / "colony"
    users = {
        ".".join(p.relative_to(root.parent).with_suffix("").parts)
        for p in root.rglob("*.py")
        if "colony.geometry.jit import njit" in p.read_text(encoding="utf-8")
    }
    assert users == {n.rsplit(".", 1)[0] for n in names}
