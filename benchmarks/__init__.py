"""Benchmarks of the colony package, run with ``make bench`` (``python -m benchmarks``).

Each benchmark module contributes *sections*: functions that take no argument (or ``quick``) and
return a list of `Table`. `benchmarks.__main__` holds the registry of sections and prints them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Table", "best_of", "format_table", "rows_section"]


@dataclass
class Table:
    """One printed table: a title, column headers, rows of cells, and notes printed below."""

    title: str
    headers: Sequence[str]
    rows: list[Sequence[Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _cell(value: Any) -> str:
    if isinstance(value, float):
        if value == 0 or 0.01 <= abs(value) < 1e6:
            return f"{value:,.3g}" if abs(value) < 100 else f"{value:,.0f}"
        return f"{value:.2e}"
    if isinstance(value, int) and not isinstance(value, bool):
        return f"{value:,}"
    return str(value)


def format_table(table: Table) -> str:
    """The table as aligned plain text (text columns left, numbers right)."""
    cells = [[_cell(v) for v in row] for row in table.rows]
    numeric = [
        all(isinstance(row[k], (int, float)) and not isinstance(row[k], bool) for row in table.rows)
        for k in range(len(table.headers))
    ]
    widths = [max([len(h)] + [len(r[k]) for r in cells]) for k, h in enumerate(table.headers)]

    def line(values: Sequence[str]) -> str:
        parts = [
            v.rjust(w) if num else v.ljust(w)
            for v, w, num in zip(values, widths, numeric, strict=True)
        ]
        return "  ".join(parts).rstrip()

    out = [table.title, "=" * len(table.title), line(list(table.headers))]
    out.append("  ".join("-" * w for w in widths))
    out.extend(line(r) for r in cells)
    out.extend(f"  {n}" for n in table.notes)
    return "\n".join(out)


def best_of(fn: Callable[[], Any], repeat: int = 3) -> float:
    """Least wall time of ``repeat`` calls of ``fn`` (seconds)."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def rows_section(
    title: str, run: Callable[[], list[tuple[str, str]]]
) -> Callable[[bool], list[Table]]:
    """A section from a module whose ``run()`` returns ``(label, value)`` rows.

    Register one in ``benchmarks.__main__.SECTIONS`` as
    ``"memory": rows_section("Explorer memory", memory_bench.run)``.
    """

    def section(quick: bool = False) -> list[Table]:
        del quick  # such modules have no quick mode
        return [Table(title, ["measure", "value"], [list(r) for r in run()])]

    return section
