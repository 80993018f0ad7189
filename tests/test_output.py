"""Atomic writers: all or nothing, ordinary file modes."""

from __future__ import annotations

import os
import stat

import pytest

from colony.output import atomic_write, write_text


def test_write_text_creates_parents_and_normal_mode(tmp_path):
    path = write_text(tmp_path / "a" / "b.txt", "hello\n")
    assert path.read_text() == "hello\n"
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask


def test_failed_write_leaves_old_file_and_no_temporaries(tmp_path):
    path = write_text(tmp_path / "x.txt", "old")

    def boom(handle):
        handle.write(b"partial")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        atomic_write(path, boom)
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]
