"""colony.outdir: the marker, the atomic swap and its fallback, and the recovery of leftovers."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

import pytest

import colony.outdir
from colony.outdir import (
    MANIFEST,
    exchange,
    foreign_entries,
    is_complete,
    read_manifest,
    recover,
    write_folder,
)


def names(folder: Path) -> list[str]:
    return sorted(os.listdir(folder))


def test_exchange_swaps_two_folders_in_one_step(tmp_path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "from_a").write_text("a")
    (b / "from_b").write_text("b")
    assert exchange(a, b)  # Linux: renameat2 is there
    assert names(a) == ["from_b"] and names(b) == ["from_a"]
    with pytest.raises(FileNotFoundError):
        exchange(a, tmp_path / "missing")


@pytest.mark.parametrize("has_exchange", [True, False])
def test_write_folder_replaces_whole_with_a_manifest_and_no_leftovers(
    tmp_path, monkeypatch, has_exchange
) -> None:
    if not has_exchange:
        monkeypatch.setattr(colony.outdir, "exchange", lambda a, b: False)
    out = tmp_path / "out"
    write_folder(out, {"a.csv": b"1,2\n", "b.json": b"{}"})
    first = (out / "a.csv").stat().st_ino
    write_folder(out, {"c.csv": b"3\n"})
    assert names(out) == ["c.csv", MANIFEST]
    assert (out / "c.csv").stat().st_ino != first
    record = read_manifest(out)
    assert record is not None and record["files"]["c.csv"]["bytes"] == 2
    assert is_complete(out) and is_complete(out, ["c.csv"]) and not is_complete(out, ["a.csv"])
    assert names(tmp_path) == ["out"]


def test_is_complete_wants_every_listed_file_at_its_size(tmp_path) -> None:
    out = write_folder(tmp_path / "out", {"a.csv": b"12345", "b.csv": b"x"})
    assert is_complete(out)
    (out / "a.csv").write_bytes(b"123")
    assert not is_complete(out)
    (out / "a.csv").write_bytes(b"12345")
    (out / "b.csv").unlink()
    assert not is_complete(out)
    (out / "b.csv").mkdir()
    assert not is_complete(out)
    (out / "b.csv").rmdir()
    (out / MANIFEST).write_text('{"written_by": "someone else", "files": {}}')
    assert not is_complete(out) and foreign_entries(out) is None


def test_foreign_entries(tmp_path) -> None:
    out = write_folder(tmp_path / "out", {"model.csv": b"x"})
    assert foreign_entries(out) == []
    (out / "mine.txt").write_text("x")
    assert foreign_entries(out) == ["mine.txt"]
    empty = tmp_path / "empty"
    empty.mkdir()
    assert foreign_entries(empty) == []
    other = tmp_path / "other"
    other.mkdir()
    (other / "model.csv").write_text("x")  # a run's name, but no colony summary.json
    assert foreign_entries(other) is None
    assert foreign_entries(other, proof=False) == []


def leftover(parent: Path, name: str, token: str, kind: str, files: dict[str, bytes]) -> Path:
    """A temporary folder as a killed write leaves it; with a manifest if `files` is given."""
    path = parent / f".{name}.{token}.{kind}"
    path.mkdir()
    for n, data in files.items():
        (path / n).write_bytes(data)
    return path


def test_recover_after_a_kill_between_the_fallback_renames(tmp_path) -> None:
    # Old folder aside, the new complete one not yet in place: the new one goes in.
    out = tmp_path / "out"
    new = write_folder(tmp_path / "staging", {"a.csv": b"new"})
    os.rename(new, tmp_path / ".out.abcd1234.tmp")
    leftover(tmp_path, "out", "efgh5678", "old", {"a.csv": b"old"})
    done = recover(out)
    assert (out / "a.csv").read_bytes() == b"new" and is_complete(out)
    assert names(tmp_path) == ["out"]
    assert any("restored" in d for d in done)
    # Only the old one aside (the new one incomplete): the old one comes back.
    os.rename(out, tmp_path / ".out.ijkl9012.old")
    leftover(tmp_path, "out", "mnop3456", "tmp", {"a.csv": b"ne"})  # no manifest: partial
    recover(out)
    assert (out / "a.csv").read_bytes() == b"new"
    assert names(tmp_path) == ["out"]


def test_recover_leaves_a_live_writers_folder_and_what_is_not_its_own(tmp_path) -> None:
    out = write_folder(tmp_path / "out", {"a.csv": b"1"})
    live = leftover(tmp_path, "out", "live0000", "tmp", {"a.csv": b"2"})
    dead = leftover(tmp_path, "out", "dead0000", "tmp", {"a.csv": b"3"})
    (tmp_path / ".out.keep.txt").write_text("not ours: other name")
    (tmp_path / ".outer.abcd1234.tmp").mkdir()  # another folder's
    fd = os.open(live, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        recover(out)
    finally:
        os.close(fd)
    assert live.exists() and not dead.exists()
    assert names(tmp_path) == [".out.keep.txt", ".out.live0000.tmp", ".outer.abcd1234.tmp", "out"]
    assert (out / "a.csv").read_bytes() == b"1"
