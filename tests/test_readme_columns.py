"""The README's tables of output columns list exactly the columns a run and a sweep write."""

from __future__ import annotations

import csv
import re
from pathlib import Path

from colony.cli import main
from colony.sweep import load_sweep
from tests.cli.test_run_command import SMALL

ROOT = Path(__file__).resolve().parents[1]
GRID_ROW = "*each grid key*"


def readme_tables() -> dict[str, list[str]]:
    """File name -> the first cells of its table, from the README's output section."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## What the output files hold", 1)[1].split("\n## ", 1)[0]
    tables: dict[str, list[str]] = {}
    current = None
    for line in section.splitlines():
        head = re.match(r"^`([a-z_]+\.csv)`", line)
        if head:
            current = head.group(1)
            tables[current] = []
        elif line.startswith("| ") and current is not None:
            cell = line.split("|")[1].strip()
            if cell not in ("Column",):
                tables[current].append(cell.strip("`"))
    return tables


def header(path: Path) -> list[str]:
    with path.open(newline="") as handle:
        return next(csv.reader(handle))


def test_the_readme_lists_every_column_a_run_writes_with_a_unit(tmp_path):
    tables = readme_tables()
    assert set(tables) == {"model.csv", "trips.csv", "trajectories.csv", "sweep.csv"}
    scenario = tmp_path / "small.toml"
    scenario.write_text(SMALL)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--steps", "3"]) == 0
    for name in ("model.csv", "trips.csv", "trajectories.csv"):
        assert tables[name] == header(out / name), name
    plan = load_sweep(ROOT / "scenarios" / "sweeps" / "tiny.toml")
    columns = [c for c in plan.columns if c not in plan.keys]
    assert len(columns) == len(plan.columns) - len(plan.keys) > 2
    assert [c for c in tables["sweep.csv"] if c != GRID_ROW] == columns
    assert tables["sweep.csv"].index(GRID_ROW) == plan.columns.index(plan.keys[0])
    # Every row names a unit (the second cell).
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## What the output files hold", 1)[1].split("\n## ", 1)[0]
    for line in section.splitlines():
        if line.startswith("| ") and not line.startswith("| Column"):
            assert line.split("|")[2].strip(), line
