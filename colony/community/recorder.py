"""What a colony run records, stored compactly: trajectories, agent records, model columns.

Why (issue 21): a run kept every forager's position after every step as a Python tuple of two
floats, and Mesa's `DataCollector` kept one tuple of seven Python objects per forager-step and one
Python object per model column and step: about 300 bytes per forager-step, without bound (a run
of 40,000 steps with 20 foragers held 250 MB). Here:

- `Track`: the positions, ``(steps + 1, foragers, 2)`` float64 in fixed-size chunks (no slack
  past the last chunk, nothing copied when it grows): 16 bytes per forager-step.
- `AgentRecords`: Mesa's ``_agent_records`` (``step -> [(step, agent id, *values), ...]``) as a
  read-only mapping built on demand. Per forager-step it keeps the values that change every step
  in chunked float64 (8 bytes each), the others as runs (a value and the step it starts at, kept
  only when the value changes: a state, food delivered), and values equal to the track's position
  (the ``x``, ``y`` reporters) not at all.
- `Column`: a model reporter's values (Mesa's ``model_vars[name]``) as runs of equal values.

Every value comes back as it went in: the same type and, for floats, the same bits (``-0.0`` and
NaN included), so data frames, ``batch_run`` rows and written files are unchanged. A value that is
neither a float nor an int (a string, None, a numpy scalar) is kept as the object itself.
"""

from __future__ import annotations

import bisect
import math
import sys
from array import array
from collections.abc import Iterator, Mapping, Sequence
from operator import is_ as _is
from typing import Any

import numpy as np

__all__ = ["AgentRecords", "Column", "Track"]

CHUNK = 1024  # rows (steps) per chunk


class _Chunked:
    """Rows of ``width`` float64 in chunks of `CHUNK` rows."""

    def __init__(self, width: int) -> None:
        self.width = int(width)
        self._chunks: list[np.ndarray] = []
        self.n = 0

    def append(self, row: Sequence[float]) -> None:
        i = self.n % CHUNK
        if i == 0:
            self._chunks.append(np.empty((CHUNK, self.width)))
        self._chunks[-1][i] = row
        self.n += 1

    def row(self, k: int) -> np.ndarray:
        return self._chunks[k // CHUNK][k % CHUNK]

    def rows(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Rows ``start .. stop - 1`` as one new ``(k, width)`` array."""
        stop = self.n if stop is None else min(stop, self.n)
        if start >= stop:
            return np.empty((0, self.width))
        c0, c1 = start // CHUNK, (stop - 1) // CHUNK
        parts = [self._chunks[c] for c in range(c0, c1 + 1)]
        whole = np.concatenate(parts) if len(parts) > 1 else parts[0]
        off = c0 * CHUNK
        return whole[start - off : stop - off].copy()

    def nbytes(self) -> int:
        return sum(c.nbytes for c in self._chunks)


def _same(a: Any, b: Any) -> bool:
    """Whether ``b`` may stand for ``a``: the same type and value, floats bit for bit."""
    if type(a) is not type(b):
        return False
    if type(a) is float:
        return (a == b and math.copysign(1.0, a) == math.copysign(1.0, b)) or (a != a and b != b)
    return a is b or a == b


class Column(Sequence):
    """One model reporter's values, one per collected step, kept as runs of equal values.

    A list's interface for what reads it (``len``, indexing, iteration, ``append``): Mesa's data
    frame, ``batch_run`` and the CSV writers. A run keeps its start, a kind and its value as a
    float64 (an int too, when exact), other values as objects: 17 bytes a run. A reporter seen
    to change at most steps (a window of `_WINDOW` values with more runs than half, all floats)
    is kept densely from then on: 8 bytes a value, any value that is not a float an exception.
    """

    _WINDOW = 64

    def __init__(self) -> None:
        self._starts = array("q")  # the index where each run starts
        self._kinds = bytearray()  # per run: "d" float, "q" int, "o" object
        self._vals = array("d")  # per run its float, or its int as a float
        self._o: list[Any] = []  # the objects of the object runs, in order
        self._last: Any = None
        self._n = 0
        self._dense: _Chunked | None = None  # dense floats from index `_dense_from` on
        self._dense_from = 0
        self._odd: dict[int, Any] = {}  # dense: index -> a value that is not a float
        self._window_runs = 0

    def append(self, value: Any) -> None:
        """Record the next value."""
        dense = self._dense
        if dense is not None:
            if type(value) is float:
                dense.append((value,))
            else:
                dense.append((0.0,))
                self._odd[self._n] = value
            self._n += 1
            return
        if not (self._n and (value is self._last or _same(self._last, value))):
            self._new_run(value)
        self._last = value
        self._n += 1
        if self._n % self._WINDOW == 0:
            if 2 * self._window_runs > self._WINDOW and type(value) is float:
                self._dense = _Chunked(1)
                self._dense_from = self._n
            self._window_runs = 0

    def _new_run(self, value: Any) -> None:
        self._starts.append(self._n)
        self._window_runs += 1
        t = type(value)
        if t is float:
            self._kinds.append(ord("d"))
            self._vals.append(value)
        elif t is int and -(2**53) <= value <= 2**53:
            self._kinds.append(ord("q"))
            self._vals.append(float(value))
        else:
            self._kinds.append(ord("o"))
            self._vals.append(float(len(self._o)))  # its index among the objects
            self._o.append(value)

    def _run(self, r: int) -> Any:
        kind = self._kinds[r]
        if kind == ord("d"):
            return self._vals[r]
        if kind == ord("q"):
            return int(self._vals[r])
        return self._o[int(self._vals[r])]

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, k: Any) -> Any:
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(self._n))]
        k = int(k)
        if k < 0:
            k += self._n
        if not 0 <= k < self._n:
            raise IndexError("Column index out of range")
        if self._dense is not None and k >= self._dense_from:
            if self._odd and k in self._odd:
                return self._odd[k]
            return float(self._dense.row(k - self._dense_from)[0])
        return self._run(bisect.bisect_right(self._starts, k) - 1)

    def __iter__(self) -> Iterator[Any]:
        starts = self._starts
        end_runs = self._dense_from if self._dense is not None else self._n
        for r in range(len(starts)):
            value = self._run(r)
            end = starts[r + 1] if r + 1 < len(starts) else end_runs
            for _ in range(end - starts[r]):
                yield value
        if self._dense is not None:
            values = self._dense.rows()[:, 0].tolist()
            for k, v in enumerate(values, start=self._dense_from):
                yield self._odd[k] if self._odd and k in self._odd else v

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Sequence) and not isinstance(other, str):
            return list(self) == list(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # mutable, as a list

    def __repr__(self) -> str:
        return repr(list(self))

    def nbytes(self) -> int:
        """Bytes of the runs and dense values (objects of object runs and exceptions counted
        by ``sys.getsizeof``, with their dict slots)."""
        total = 8 * (len(self._starts) + len(self._vals)) + len(self._kinds)
        total += 8 * len(self._o) + sum(sys.getsizeof(v) + 64 for v in self._odd.values())
        return total + (self._dense.nbytes() if self._dense is not None else 0)


class Track:
    """Every forager's position after every step: ``(steps + 1, foragers, 2)`` in chunks.

    Args:
        foragers: Number of foragers (positions per step).
    """

    def __init__(self, foragers: int) -> None:
        self.foragers = int(foragers)
        self._xy = _Chunked(2 * self.foragers)
        self._last: Sequence[tuple[float, float]] = ()

    def append(self, xys: Sequence[tuple[float, float]]) -> None:
        """Record one step: each forager's ``(x, y)``, in order."""
        self._xy.append([c for xy in xys for c in xy])
        self._last = xys

    def last(self) -> Sequence[tuple[float, float]]:
        """The positions appended last, as given (the objects themselves)."""
        return self._last

    def __len__(self) -> int:
        return self._xy.n

    def position(self, k: int, i: int) -> tuple[float, float]:
        """Forager ``i``'s position in row ``k`` (after step ``k``), as floats."""
        row = self._xy.row(k)
        return float(row[2 * i]), float(row[2 * i + 1])

    def array(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Steps ``start .. stop - 1`` as a new ``(k, foragers, 2)`` array."""
        return self._xy.rows(start, stop).reshape(-1, self.foragers, 2)

    def nbytes(self) -> int:
        """Bytes of the chunks."""
        return self._xy.nbytes()


class _Runs:
    """Values by row kept as runs: a run starts where the value changes (`_same`)."""

    __slots__ = ("_last", "_starts", "_values")

    def __init__(self) -> None:
        self._starts = array("q")
        self._values = Column()  # one value per run
        self._last: Any = None

    def set(self, row: int, value: Any) -> None:
        """The value at ``row`` (rows ascending; the value holds on until the next call)."""
        if self._starts and _same(self._last, value):
            return
        self._starts.append(row)
        self._values.append(value)
        self._last = value

    def get(self, row: int) -> Any:
        return self._values[bisect.bisect_right(self._starts, row) - 1]


class _Steps:
    """Ascending step numbers, kept as runs of consecutive ones (a run normally holds all)."""

    __slots__ = ("_first", "_starts", "n")

    def __init__(self) -> None:
        self._starts = array("q")  # per run its first step
        self._first = array("q")  # per run the index of its first step
        self.n = 0

    def append(self, step: int) -> None:
        if not (self.n and step == self[-1] + 1):
            self._starts.append(step)
            self._first.append(self.n)
        self.n += 1

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, k: int) -> int:
        if k < 0:
            k += self.n
        if not 0 <= k < self.n:
            raise IndexError("step index out of range")
        r = bisect.bisect_right(self._first, k) - 1
        return self._starts[r] + k - self._first[r]

    def index(self, step: int) -> int:
        """The index of ``step`` (KeyError if not there)."""
        r = bisect.bisect_right(self._starts, step) - 1
        if r >= 0:
            k = self._first[r] + step - self._starts[r]
            end = self._first[r + 1] if r + 1 < len(self._first) else self.n
            if k < end:
                return k
        raise KeyError(step)

    def __iter__(self) -> Iterator[int]:
        for r in range(len(self._starts)):
            end = self._first[r + 1] if r + 1 < len(self._first) else self.n
            yield from range(self._starts[r], self._starts[r] + end - self._first[r])

    def nbytes(self) -> int:
        return 8 * (len(self._starts) + len(self._first))


class AgentRecords(Mapping):
    """Mesa's agent records, ``step -> [(step, agent id, *values), ...]``, kept compactly.

    `add` takes one step's records, as Mesa's collector makes them. A value that is the
    forager's position in ``track`` at that step (the ``x`` and ``y`` reporters: the same float
    objects) is not stored; a value that changes at most steps (distance walked) is kept densely
    as float64 once that shows (`_DENSE_AFTER` steps); the others per forager as runs (a state,
    food delivered change seldom). Values that do not fit their reporter's way (not a float
    where dense, not the position where taken from the track) are kept as exceptions.

    Args:
        track: The run's positions (`Track`), recorded before each step's records.
        ids: The foragers' agent ids, in order (the records list them so).
    """

    _DENSE_AFTER = 64

    def __init__(self, track: Track, ids: Sequence[int]) -> None:
        self._track = track
        self._ids = [int(i) for i in ids]
        self._steps = _Steps()  # the collected steps, ascending
        self._rows = _Steps()  # per collected step, the track's row then (its last)
        self._width = -1
        self._mode: list[str] = []  # per value: "x" or "y" (the track's), "runs", "dense"
        self._runs: list[list[_Runs]] = []  # per value, per forager
        self._last: list[list[Any]] = []  # per value, the last step's values
        self._changes: list[int] = []  # per value: forager-steps that changed, first steps
        self._dense: list[_Chunked | None] = []
        self._dense_from: list[int] = []  # per value: the first dense row
        self._odd: dict[tuple[int, int, int], Any] = {}  # (row, value, forager) -> value

    def add(self, step: int, records: Sequence[tuple[Any, ...]]) -> None:
        """Record the agent records of ``step`` (Mesa's tuples ``(step, id, *values)``), the
        step after the last one added, once the track holds the positions of ``step``.

        Per step a handful of C-level passes (``zip``, ``map``) over the foragers, not a Python
        loop per forager and value: this runs every step.
        """
        n = len(self._ids)
        cols = list(zip(*records, strict=True)) if n else []
        if len(records) != n or (n and list(cols[1]) != self._ids):
            raise ValueError("agent records: one per forager, in forager order")
        if self._steps and step <= self._steps[-1]:
            raise ValueError(f"agent records: step {step} after step {self._steps[-1]}")
        row = len(self._steps)
        width = max(len(cols) - 2, 0)
        track = list(zip(*self._track.last(), strict=True)) if n else [(), ()]
        if self._width < 0:
            self._width = width
            for j in range(width):
                same = j < 2 and all(map(_is, cols[2 + j], track[j]))
                self._mode.append("xy"[j] if same else "runs")
                self._runs.append([_Runs() for _ in range(n)] if not same else [])
                self._last.append([self] * n)  # nothing is `self`: the first values are runs
                self._changes.append(0)
                self._dense.append(None)
                self._dense_from.append(0)
        elif width != self._width:
            raise ValueError("agent records: the same reporters at every step")
        self._steps.append(step)
        self._rows.append(len(self._track) - 1)
        for j in range(width):
            vals = cols[2 + j]
            mode = self._mode[j]
            if mode == "x" or mode == "y":
                there = track[0 if mode == "x" else 1]
                if not all(map(_is, vals, there)):
                    for i, (v, w) in enumerate(zip(vals, there, strict=True)):
                        if v is not w and not _same(w, v):
                            self._odd[(row, j, i)] = v
                continue
            if mode == "dense":
                dense = self._dense[j]
                assert dense is not None
                if set(map(type, vals)) == {float}:
                    dense.append(vals)
                else:
                    dense.append([v if type(v) is float else 0.0 for v in vals])
                    for i, v in enumerate(vals):
                        if type(v) is not float:
                            self._odd[(row, j, i)] = v
                continue
            last = self._last[j]
            if not all(map(_is, vals, last)):
                runs = self._runs[j]
                for i, (v, w) in enumerate(zip(vals, last, strict=True)):
                    if v is not w:
                        runs[i].set(row, v)
                        self._changes[j] += 1
                self._last[j] = vals
            if (row + 1) % self._DENSE_AFTER == 0:  # changed at most forager-steps: dense
                if 2 * self._changes[j] > self._DENSE_AFTER * n and set(map(type, vals)) == {float}:
                    self._mode[j] = "dense"
                    self._dense[j] = _Chunked(n)
                    self._dense_from[j] = row + 1
                self._changes[j] = 0

    def _value(self, row: int, j: int, i: int) -> Any:
        if self._odd:
            odd = self._odd.get((row, j, i), self)
            if odd is not self:
                return odd
        mode = self._mode[j]
        if mode == "x" or mode == "y":
            return self._track.position(self._rows[row], i)[0 if mode == "x" else 1]
        if mode == "dense" and row >= self._dense_from[j]:
            dense = self._dense[j]
            assert dense is not None
            return float(dense.row(row - self._dense_from[j])[i])
        return self._runs[j][i].get(row)

    def _row(self, step: int) -> int:
        return self._steps.index(step)

    def __getitem__(self, step: int) -> list[tuple[Any, ...]]:
        row = self._row(int(step))
        return [
            (step, uid, *(self._value(row, j, i) for j in range(self._width)))
            for i, uid in enumerate(self._ids)
        ]

    def __iter__(self) -> Iterator[int]:
        return iter(self._steps)

    def __len__(self) -> int:
        return len(self._steps)

    def nbytes(self) -> int:
        """Bytes kept per step and forager: steps, runs, dense values, exceptions (the track's
        positions not counted: `Track.nbytes`)."""
        total = (
            self._steps.nbytes()
            + self._rows.nbytes()
            + sum(d.nbytes() for d in self._dense if d is not None)
        )
        for runs in self._runs:
            total += sum(8 * len(r._starts) + r._values.nbytes() for r in runs)
        return total + sum(sys.getsizeof(v) + 64 for v in self._odd.values())

    def __contains__(self, step: object) -> bool:
        try:
            self._row(int(step))  # type: ignore[call-overload]
        except (KeyError, TypeError, ValueError):
            return False
        return True
