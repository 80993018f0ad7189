"""Atomic writers for a run's files: a reader never sees a half-written file.

Each writer writes to a temporary file in the destination's folder and renames it into place
(`os.replace` is atomic on POSIX), so an interrupted run leaves either the old file or the new one.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

__all__ = [
    "atomic_write",
    "csv_bytes",
    "csv_value",
    "json_safe",
    "write_bytes",
    "write_folder",
    "write_text",
]


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], Any]) -> Path:
    """Call ``write(handle)`` on a temporary file, then move it to `path`.

    Args:
        path: Destination; its parent folders are created.
        write: Writes the content to a binary file handle.

    Returns:
        The destination path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        # mkstemp makes the file private (0600); give it the usual mode for new files.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write bytes atomically."""
    return atomic_write(path, lambda h: h.write(data))


def write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 text atomically."""
    return write_bytes(path, text.encode("utf-8"))


def csv_value(value: Any) -> str:
    """A value as CSV text that reads back exactly and is the same in every process."""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, int):
        return str(value)
    if hasattr(value, "item"):  # numpy scalar
        return csv_value(value.item())
    if isinstance(value, float):
        return repr(value)
    return str(value)


def csv_bytes(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> bytes:
    """CSV bytes: a header line and one line per row, numbers in a form that reads back exactly."""
    lines = [",".join(header)]
    lines.extend(",".join(csv_value(v) for v in row) for row in rows)
    return ("\n".join(lines) + "\n").encode()


def json_safe(value: Any) -> Any:
    """`value` with numpy scalars made plain and non-finite floats made ``None`` (JSON null)."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_folder(out: Path, files: dict[str, bytes]) -> Path:
    """Write files into a new folder and rename it to ``out`` (replacing an old one).

    The files go into a hidden temporary folder beside ``out``; only when all are written is it
    renamed into place, so an interrupted run leaves no partial ``out``.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"--out: {out} exists and is not a folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        for name, data in files.items():
            write_bytes(tmp / name, data)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o777 & ~mask)
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
            os.rename(out, old)
            os.rename(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out
