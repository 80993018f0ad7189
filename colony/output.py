"""Atomic writers for a run's files: a reader never sees a half-written file.

Each writer writes to a temporary file in the destination's folder and renames it into place
(`os.replace` is atomic on POSIX), so an interrupted run leaves either the old file or the new one.
Whole output folders (their marker, the checks before a run, the atomic swap) are
`colony.outdir`'s.

`fault_point` marks the moments of a write at which the tests kill the writing process
(``COLONY_TEST_KILL_AT``); without that variable it does nothing.
"""

from __future__ import annotations

import math
import os
import signal
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

__all__ = [
    "KILL_ENV",
    "TRACE_ENV",
    "atomic_write",
    "csv_bytes",
    "csv_value",
    "fault_point",
    "json_safe",
    "umask",
    "write_bytes",
    "write_text",
]

KILL_ENV = "COLONY_TEST_KILL_AT"
"""Tests only: the number of the `fault_point` at which the process kills itself (SIGKILL)."""
TRACE_ENV = "COLONY_TEST_TRACE"
"""Tests only: a file to which each `fault_point` appends its number and label."""

_faults = 0


def fault_point(label: str) -> None:
    """A moment of a write at which a kill must leave the old or the new output, never neither.

    Counts the moments of this process. With ``COLONY_TEST_KILL_AT=N`` in the environment the
    N-th kills the process with SIGKILL, as a power cut or ``kill -9`` would; with
    ``COLONY_TEST_TRACE=FILE`` each appends ``N label`` to FILE. Without either it does nothing.
    """
    at = os.environ.get(KILL_ENV)
    trace = os.environ.get(TRACE_ENV)
    if at is None and trace is None:
        return
    global _faults
    _faults += 1
    if trace:
        with open(trace, "a", encoding="utf-8") as handle:
            handle.write(f"{_faults} {label}\n")
    if at is not None and at.strip() == str(_faults):
        os.kill(os.getpid(), signal.SIGKILL)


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
        os.chmod(tmp, 0o666 & ~umask())
        fault_point(f"{path.name}: written beside")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fault_point(f"{path.name}: replaced")
    return path


def umask() -> int:
    """This process's umask (the mode bits new files and folders do not get)."""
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
